"""``synth reproduce [--out results/seed]``: the seed's figures and the numbers behind them."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default="results/seed", help="output folder (default results/seed)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--json", action="store_true", help="print a JSON summary (files written, seconds) on standard output")


def run(args) -> int:
    from synth.progress import bar, callback
    from synth.seed.reproduce import FIGURES, reproduce

    t0 = time.perf_counter()
    out = Path(args.out)
    try:
        with bar(16, "reproduce", quiet=args.quiet or args.json) as prog:
            reproduce(out, progress=callback(prog))
    except OSError as exc:
        print(f"synth: error: {out}: cannot be written ({exc.strerror or exc}); choose a writable --out folder", file=sys.stderr)
        return 2
    seconds = time.perf_counter() - t0
    files = [str(out / name) for name in (*FIGURES, "numbers.json")]
    if args.json:
        print(json.dumps({"out": str(out), "files": files, "seconds": round(seconds, 3)}, indent=2))
    elif not args.quiet:
        for f in files:
            print(f"wrote {f}")
        print(f"time {seconds:.1f} s")
    sys.stdout.flush()
    return 0
