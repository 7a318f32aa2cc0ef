"""Where every command writes: results on standard output; warnings, progress and errors on standard error.

- ``--json``: the command's result as one JSON object on standard output, with
  ``schema_version`` (:data:`JSON_SCHEMA_VERSION`) and ``command``; no table, no
  progress bar. A number that is not finite (an unbounded wall range) is ``null``.
  Errors print nothing on standard output: exit 2 or 3 and one line on standard error.
- ``--quiet``: no result text and no progress bar; warnings and errors still print.
- warnings (``synth: warning: ...``) go to standard error whatever the options.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

__all__ = ["JSON_SCHEMA_VERSION", "add_output_options", "emit_json", "json_ready", "quiet", "result", "warn"]

#: Version of the JSON objects ``--json`` prints (not of controller.json). Minor: fields added; major: changed.
JSON_SCHEMA_VERSION = "1.0"


def add_output_options(p: argparse.ArgumentParser) -> None:
    """Add ``--quiet`` and ``--json`` to a command's parser."""
    p.add_argument("--quiet", action="store_true", help="print no result and no progress, only warnings and errors (on standard error)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object on standard output (with schema_version); no table, no progress bar")


def quiet(args) -> bool:
    """Whether progress bars are off: ``--quiet`` or ``--json``."""
    return bool(getattr(args, "quiet", False) or getattr(args, "json", False))


def warn(text: str) -> None:
    """One warning on standard error, always (``--quiet`` and ``--json`` keep warnings)."""
    print(f"synth: warning: {text}", file=sys.stderr, flush=True)


def result(args, lines) -> None:
    """The result as text on standard output, unless ``--quiet`` or ``--json``."""
    if not quiet(args):
        for line in lines:
            print(line)
        sys.stdout.flush()


def json_ready(value):
    """``value`` with tuples as lists, paths as strings, NumPy scalars as numbers and non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if hasattr(value, "__fspath__"):
        return str(value)
    if hasattr(value, "__index__"):
        return int(value.__index__())
    try:
        number = float(value)
    except (TypeError, ValueError):
        return str(value)
    return number if math.isfinite(number) else None


def emit_json(args, fields: dict) -> None:
    """Print ``fields`` as the command's JSON object on standard output (when ``--json`` was given)."""
    if getattr(args, "json", False):
        obj = {"schema_version": JSON_SCHEMA_VERSION, "command": args.command, **json_ready(fields)}
        print(json.dumps(obj, indent=2, allow_nan=False))
        sys.stdout.flush()
