"""Command-line interface: ``synth run|...``.

Exit status: 0 success (design verified), 2 bad input, 3 infeasible, not
verified or a numerical failure (with a diagnosis), 1 an internal error; every
failure is one line on standard error, never a traceback. Results go to standard
output, warnings, notes and progress to standard error; every command takes ``-q``/``--quiet``,
``-v``/``--verbose`` and ``--json`` (:mod:`synth.commands.output`).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from synth.errors import DesignError, ProblemError, one_line
from synth.extras import missing_extra
from synth.problem import limits
from synth.synthesis.budget import check_seconds
from synth.version import __version__

__all__ = ["COMMANDS", "main"]

#: sub-command name -> module in ``synth.commands`` with ``add_arguments(parser)`` and ``run(args) -> int``
COMMANDS = {
    "run": "Design the controller of a problem file and write controller.json.",
    "verify": "Prove a controller.json: continuous certificate and sampled loop (exit 0 verified, 3 not).",
    "simulate": "Run the contact test of a controller.json in the time domain "
    "(timeseries.csv, contact.png, summary.json).",
    "export": "Discretise a controller.json and write it for runtimes: JSON, C99, ROS 2 parameters.",
    "sweep": "One synthesis per point of a grid of problem keys, on Dask (sweep.csv, sweep.png, controllers).",
    "tradeoff": "The best J against the stiffest wall the sampled loop "
    "holds, per sample time (table, plot, controllers).",
    "report": "Write report.html and report.md for a controller.json: "
    "figures, certificates, sampled loop, contact test.",
    "identify": "The base's modes and their uncertainty from a hammer test or an FRF (UFF or CSV): base.yaml.",
    "reproduce": "Regenerate the seed's figures 3.11-3.16 and 4.5-4.9 and numbers.json (default results/seed).",
    "examples": "List the shipped problem files, or copy one into a folder to work on (synth examples copy NAME DIR).",
}

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INFEASIBLE = 0, 1, 2, 3
#: standard output closed by its reader: 128 + SIGPIPE, what the shell reports for ``ls | head``
EXIT_PIPE = 141


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: one line, exit 2
        self.exit(EXIT_INPUT, one_line(f"synth: error: {message}") + "\n")


def _usage() -> int:
    """A bare ``synth``: the usage and the commands on standard error, exit 2 (no command given)."""
    width = max(map(len, COMMANDS))
    lines = [
        "usage: synth [--version] COMMAND [options]   (synth COMMAND --help for a command's options)",
        "",
        "commands:",
    ]
    lines += [f"  {name:<{width}}  {help_}" for name, help_ in COMMANDS.items()]
    print("\n".join(lines), file=sys.stderr)
    return EXIT_INPUT


def _pipe_closed() -> int:
    """Standard output closed by its reader (``synth ... | head``): stop quietly, as ``ls | head`` does.

    Standard output is pointed at the null device so that the interpreter's last flush
    raises nothing; the status is the shell's for a command ended by SIGPIPE.
    """
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file behind sys.stdout (in-process callers)
        pass
    return EXIT_PIPE


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every sub-command, or with ``command`` the options of that one only.

    Each sub-command's options come from its module; with ``command`` the others
    are not imported (``synth run`` does not load the sweep's or the report's code).
    """
    parser = _Parser(
        prog="synth",
        description="Robust impedance control synthesis for manipulators on flexible bases (SI units, rad/s).",
    )
    parser.add_argument("--version", action="version", version=f"synth {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, help_ in COMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if command in (None, name):
            importlib.import_module(f"synth.commands.{name}").add_arguments(p)
    return parser


def _command_of(argv: list[str]) -> str | None:
    """The sub-command ``argv`` names (its first word that is not an option), if it is one."""
    first = next((token for token in argv if not token.startswith("-")), None)
    return first if first in COMMANDS else None


def _check_options(args) -> None:
    """Every float option finite, ``--out`` not empty: a :class:`ProblemError` naming the option otherwise."""
    import math

    for dest, value in vars(args).items():
        if isinstance(value, float) and not math.isfinite(value):
            raise ProblemError(
                f"--{dest.replace('_', '-')}",
                f"must be a finite number (got {value!r})",
                "give a finite number (SI units)",
            )
    for dest, (bounds, unit) in {
        "sample_time": (limits.SAMPLE_TIME_RANGE, "s"),
        "prewarp": (limits.FREQUENCY_RANGE, "rad/s"),
    }.items():
        value = getattr(args, dest, None)
        if isinstance(value, float) and not bounds[0] <= value <= bounds[1]:
            raise ProblemError(
                f"--{dest.replace('_', '-')}",
                f"{value:g} {unit} is outside the allowed [{bounds[0]:g}, {bounds[1]:g}] {unit}",
                "see the README's 'Problem limits'",
            )
    try:
        check_seconds(getattr(args, "time_limit", None))
    except ValueError:
        raise ProblemError(
            "--time-limit",
            f"must be a positive number of seconds (got {args.time_limit:g})",
            "give the seconds the search may take, or leave --time-limit out for no limit",
        ) from None
    starts = getattr(args, "starts", None)
    if starts is not None and not 1 <= starts <= limits.MAX_STARTS:
        raise ProblemError(
            "--starts",
            f"must be 1 to {limits.MAX_STARTS} (got {starts})",
            f"give 1 to {limits.MAX_STARTS} optimiser starts (default 3)",
        )
    out = getattr(args, "out", None)
    if out is not None and not str(out).strip():
        raise ProblemError("--out", "is empty", "give a folder name, or leave --out out for the default folder")


def _numeric_failure(exc: BaseException) -> tuple[int, str]:
    """Exit status and one-line message for a failure of the numerics (never a traceback)."""
    kind = type(exc).__name__
    detail = str(exc).splitlines()[0][:200] if str(exc) else "no detail"
    if isinstance(exc, (RecursionError, MemoryError)):
        return EXIT_INPUT, (
            "synth: error: the input is too large or too deeply nested to compute with "
            f"({kind}); keep it within the limits of the README's 'Problem limits'"
        )
    return EXIT_INFEASIBLE, (
        f"synth: error: numerical failure ({kind}: {detail}); no result of this run can be trusted; "
        "bring the problem's values within the README's 'Problem limits' or rescale it"
    )


#: options whose value may start with a minus sign (a list of angles: ``--pose -1.2,1.2``)
_SIGNED_LISTS = ("--pose",)


def _values_joined(argv: list[str]) -> list[str]:
    """``argv`` with ``--pose -1.2,1.2`` written ``--pose=-1.2,1.2``, which argparse would take for an option."""
    out: list[str] = []
    it = iter(argv)
    for token in it:
        value = next(it, None) if token in _SIGNED_LISTS else None
        out.append(token if value is None else f"{token}={value}")
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``synth`` console script; returns the exit status.

    0 success, 2 bad input, 3 infeasible, unverified or a numerical failure
    (one line, never a traceback), 1 an internal error (one line; set
    ``SYNTH_TRACEBACK=1`` to see the traceback), 130 interrupted, 141 standard output
    closed by its reader (``synth verify FILE | head``: quiet, as ``ls | head``).
    A bare ``synth`` prints the usage and the commands on standard error (exit 2).
    """
    argv = _values_joined(sys.argv[1:] if argv is None else list(argv))
    if not argv:
        return _usage()
    try:
        code = _main(argv)
        sys.stdout.flush()  # what is still buffered, while a closed pipe can be caught
        return code
    except BrokenPipeError:
        return _pipe_closed()


def _main(argv: list[str]) -> int:
    """:func:`main` after the bare-``synth`` check: the command run, every failure one line."""
    import os

    import numpy as np

    args = build_parser(_command_of(argv)).parse_args(argv)
    module = importlib.import_module(f"synth.commands.{args.command}")
    try:
        _check_options(args)
        return module.run(args)
    except BrokenPipeError:
        raise
    except (ProblemError, DesignError) as exc:
        print(one_line(f"synth: error: {exc}"), file=sys.stderr)
        return EXIT_INPUT
    except ImportError as exc:  # an optional dependency that is not installed: name the extra
        message = missing_extra(exc)
        if message is None:
            raise
        print(one_line(f"synth: error: {message}"), file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("synth: interrupted; no partial result was written", file=sys.stderr)
        return 130
    except (ArithmeticError, RecursionError, MemoryError, ValueError, np.linalg.LinAlgError) as exc:
        if os.environ.get("SYNTH_TRACEBACK"):
            raise
        code, message = _numeric_failure(exc)
        print(one_line(message), file=sys.stderr)
        return code
    except Exception as exc:  # a defect of synth: one line, the traceback on request
        if os.environ.get("SYNTH_TRACEBACK"):
            raise
        print(
            f"synth: internal error: {type(exc).__name__}: {str(exc)[:200]}; please "
            "report it with the input (SYNTH_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
