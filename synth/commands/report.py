"""``synth report CONTROLLER.json [--out DIR]``: ``report.html`` and ``report.md`` for a design.

A *design* is the controller ``synth run`` chose (servo gains and filter ``Q``), stored with its
problem in ``controller.json``. The report (:func:`synth.report.document.write_report`) shows it
beside the seed's hand design (the *seed* is the research report this project implements): the
figures, the *certificate* (the exact checks of the continuous loop: stability, crossings of the
negative real axis, the robust condition (3.55)), the sampled loop at the runtime's sample time and
the contact test in the time domain. ``report.html`` embeds its figures; ``report.md`` has them as
PNG files beside it. ``DIR`` defaults to the folder of the controller file.

Terms: *(3.55)*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from synth.commands.controller_arg import add_controller_argument
from synth.commands.output import add_output_options, emit_json, quiet, result
from synth.progress import bar, callback

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_controller_argument(p)
    p.add_argument("--out", metavar="DIR", help="output folder (default: the folder of the controller file)")

    add_output_options(p)


def write_with_progress(controller, out, *, quiet: bool) -> list[Path]:
    """Write the report of ``controller`` into ``out`` with a progress bar on a terminal (unless ``quiet``)."""
    from synth.report.document import STEPS, write_report

    with bar(STEPS, "report", quiet=quiet) as prog:
        return write_report(controller, out, progress=callback(prog))


def run(args) -> int:
    out = Path(args.out) if args.out else Path(args.controller).resolve().parent
    try:
        paths = write_with_progress(args.controller, out, quiet=quiet(args))
    except OSError as exc:
        print(
            f"synth: error: {out}: cannot be written ({exc.strerror or exc}); choose a writable --out folder",
            file=sys.stderr,
        )
        return 2
    emit_json(args, {"controller": args.controller, "out": str(out), "files": [str(p) for p in paths]})
    result(args, [f"wrote {p}" for p in paths])
    return 0
