"""Where every command writes: results on standard output; warnings, progress and errors on standard error.

- ``--json``: the command's result as one JSON object on standard output, with
  ``schema_version`` (:data:`JSON_SCHEMA_VERSION`) and ``command``; no table, no
  progress bar. A number that is not finite (an unbounded wall range) is ``null``.
  Errors print nothing on standard output: exit 2 or 3 and one line on standard error.
- ``-q``/``--quiet``: no result text, no progress bar and no notes; warnings and errors still print.
- ``-v``/``--verbose``: every note on every run (by default a note is printed once, see below).
- warnings (``synth: warning: ...``) ask for an action (a file not written, a setting outside
  what the design holds) and go to standard error whatever the options.
- notes (``synth: note: ...``) need no action: what the files written say about themselves.
  Each distinct note is printed the first time only; the texts already shown are remembered
  (as SHA-256 digests) in ``notes-shown.json`` under ``$SYNTH_STATE_DIR``, else
  ``$XDG_STATE_HOME/synth``, else ``~/.local/state/synth``. ``--json`` lists every note
  and warning in its object whatever was shown.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

__all__ = [
    "JSON_SCHEMA_VERSION",
    "add_output_options",
    "emit_json",
    "json_ready",
    "note",
    "notes_state_file",
    "quiet",
    "result",
    "verbose",
    "warn",
]

#: Version of the JSON objects ``--json`` prints (not of controller.json). Minor: fields added; major: changed.
JSON_SCHEMA_VERSION = "1.1"


def add_output_options(p: argparse.ArgumentParser) -> None:
    """Add ``-q``/``--quiet``, ``-v``/``--verbose`` and ``--json`` to a command's parser."""
    level = p.add_mutually_exclusive_group()
    level.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="print no result, no progress and no notes, only warnings and errors (on standard error)",
    )
    level.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="print every note on every run (by default each distinct note is printed once)",
    )
    p.add_argument(
        "--json",
        action="store_true",
        help="print the result as one JSON object on standard output (with schema_version); no table, no progress bar",
    )


def quiet(args) -> bool:
    """Whether progress bars are off: ``--quiet`` or ``--json``."""
    return bool(getattr(args, "quiet", False) or getattr(args, "json", False))


def verbose(args) -> bool:
    """Whether ``-v``/``--verbose`` was given."""
    return bool(getattr(args, "verbose", False))


def warn(text: str, args=None, *, action: bool = True) -> None:
    """One warning on standard error; with ``action=False`` a :func:`note` instead.

    A warning that asks for an action prints whatever the options (``--quiet`` and
    ``--json`` keep it).
    """
    if not action:
        note(text, args)
        return
    print(f"synth: warning: {text}", file=sys.stderr, flush=True)


def notes_state_file() -> Path:
    """Where the digests of the notes already shown are kept (see the module docstring)."""
    import os

    base = os.environ.get("SYNTH_STATE_DIR")
    if not base:
        xdg = os.environ.get("XDG_STATE_HOME")
        base = str(Path(xdg) / "synth") if xdg else str(Path.home() / ".local" / "state" / "synth")
    return Path(base) / "notes-shown.json"


_MAX_REMEMBERED = 1000  # digests kept; the oldest are forgotten first


def _shown_before(text: str) -> bool:
    """Whether ``text`` was shown on an earlier run; remembers it otherwise (an unwritable memory is no error)."""
    import hashlib

    from synth.atomic import write_text_atomic

    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    try:
        path = notes_state_file()
    except (RuntimeError, KeyError):  # no home folder to remember in: say it every time
        return False
    try:
        seen = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else []
    except (OSError, ValueError):
        seen = []
    seen = [d for d in seen if isinstance(d, str)] if isinstance(seen, list) else []
    if digest in seen:
        return True
    try:
        write_text_atomic(path, json.dumps((seen + [digest])[-_MAX_REMEMBERED:]))
    except OSError:
        pass
    return False


def note(text: str, args=None) -> None:
    """Information that needs no action, on standard error: never with ``-q``, always with ``-v``, else once.

    "Once": a note whose exact text was printed on an earlier run is not printed again
    (:func:`notes_state_file` remembers it).
    """
    if getattr(args, "quiet", False):
        return
    if verbose(args):
        print(f"synth: note: {text}", file=sys.stderr, flush=True)
    elif not _shown_before(text):
        print(f"synth: note: {text} (shown once; -v shows every note on every run)", file=sys.stderr, flush=True)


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
