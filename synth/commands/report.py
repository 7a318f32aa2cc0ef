"""``synth report CONTROLLER.json [--out DIR]``: ``report.html`` and ``report.md`` for a design."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("controller", help="controller.json written by synth run")
    p.add_argument("--out", metavar="DIR", help="output folder (default: the folder of the controller file)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--json", action="store_true", help="print the files written as JSON on standard output")


def write_with_progress(controller, out, *, quiet: bool) -> list[Path]:
    """Write the report of ``controller`` into ``out`` with a progress bar on a terminal (unless ``quiet``)."""
    from synth.progress import bar, callback
    from synth.report.document import STEPS, write_report

    with bar(STEPS, "report", quiet=quiet) as prog:
        return write_report(controller, out, progress=callback(prog))


def run(args) -> int:
    out = Path(args.out) if args.out else Path(args.controller).resolve().parent
    try:
        paths = write_with_progress(args.controller, out, quiet=args.quiet or args.json)
    except OSError as exc:
        print(f"synth: error: {out}: cannot be written ({exc.strerror or exc}); choose a writable --out folder", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps({"files": [str(p) for p in paths]}, indent=2))
    elif not args.quiet:
        for p in paths:
            print(f"wrote {p}")
    sys.stdout.flush()
    return 0
