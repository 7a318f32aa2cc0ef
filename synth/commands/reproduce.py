"""``synth reproduce [--out results/seed]``: the seed's figures and the numbers behind them.

The *seed* is the research report this project implements (*Robust impedance control of flexible
structure mounted manipulators performing contact tasks*); its figures 3.11-3.16 (the one-DOF
example: magnitudes, Nyquist plots, step responses) and 4.5-4.9 (the contact experiments on its
two-link rig) are computed again by :func:`synth.seed.reproduce.reproduce` and written as PNG files
with ``numbers.json``, the values each figure's claims rest on. The committed copy lives in
``results/seed``; write elsewhere to compare.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from synth.commands.output import add_output_options, emit_json, quiet, result
from synth.progress import bar, callback

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default="results/seed", help="output folder (default results/seed)")

    add_output_options(p)


def run(args) -> int:
    from synth.seed.reproduce import FIGURES, reproduce

    t0 = time.perf_counter()
    out = Path(args.out)
    try:
        with bar(16, "reproduce", quiet=quiet(args)) as prog:
            reproduce(out, progress=callback(prog))
    except OSError as exc:
        print(
            f"synth: error: {out}: cannot be written ({exc.strerror or exc}); choose a writable --out folder",
            file=sys.stderr,
        )
        return 2
    seconds = time.perf_counter() - t0
    files = [str(out / name) for name in (*FIGURES, "numbers.json")]
    emit_json(args, {"out": str(out), "files": files, "seconds": round(seconds, 3)})
    result(args, [*(f"wrote {f}" for f in files), f"time {seconds:.1f} s"])
    return 0
