"""Command-line interface: ``synth run|...``.

Exit status: 0 success (design verified), 2 bad input, 3 infeasible or not
verified (with a diagnosis), 1 an internal error.
"""

from __future__ import annotations

import argparse
import importlib
import sys

__all__ = ["main", "COMMANDS"]

#: sub-command name -> module in ``synth.commands`` with ``add_arguments(parser)`` and ``run(args) -> int``
COMMANDS = {
    "run": "Design the controller of a problem file and write controller.json.",
    "verify": "Prove a controller.json: continuous certificate and sampled loop (exit 0 verified, 3 not).",
    "simulate": "Run the contact test of a controller.json in the time domain (timeseries.csv, contact.png, summary.json).",
    "export": "Discretise a controller.json and write it for runtimes: JSON, C99, ROS 2 parameters.",
    "tradeoff": "The best J against the stiffest wall the sampled loop holds, per sample time (table, plot, controllers).",
    "report": "Write report.html and report.md for a controller.json: figures, certificates, sampled loop, contact test.",
    "reproduce": "Regenerate the seed's figures 3.11-3.16 and 4.5-4.9 and numbers.json (default results/seed).",
}

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(EXIT_INPUT, f"synth: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="synth", description="Robust impedance control synthesis for manipulators on flexible bases (SI units, rad/s).")
    from synth import __version__

    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, help_ in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        importlib.import_module(f"synth.commands.{name}").add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``synth`` console script; returns the exit status."""
    from synth.errors import DesignError, ProblemError

    args = build_parser().parse_args(argv)
    module = importlib.import_module(f"synth.commands.{args.command}")
    try:
        return module.run(args)
    except (ProblemError, DesignError) as exc:
        print(f"synth: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except ImportError as exc:  # an optional dependency that is not installed: name the extra
        from synth.extras import missing_extra

        message = missing_extra(exc)
        if message is None:
            raise
        print(f"synth: error: {message}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("synth: interrupted; no partial result was written", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
