"""Strict reading of a YAML problem file: one meaning for every value, or an error naming its key path.

The file is read from PyYAML's event stream (which nests without recursion),
with the YAML 1.2 core schema for plain scalars: ``true``/``false``, ``null``,
decimal integers and floats such as ``1e-3``. The YAML 1.1 readings that
silently change a number are refused instead: base 60 (``1:30`` read as 90),
hexadecimal, octal, binary and leading-zero integers, ``_`` digit separators.
Duplicate keys, tags other than the core ones, more than one document,
nesting deeper than :data:`synth.problem.limits.MAX_NESTING`, more than
:data:`synth.problem.limits.MAX_NODES` values (aliases counted at each use), integers
beyond int64 and floats beyond the double range are refused too.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from synth.errors import ProblemError
from synth.problem import limits

__all__ = ["parse_yaml", "read_yaml"]

_INT = re.compile(r"[-+]?[0-9]+\Z")
_FLOAT = re.compile(r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?\Z")
_SPECIAL = {".inf": math.inf, ".nan": math.nan}
_NULL = {"", "~", "null", "Null", "NULL"}
_BOOL = {"true": True, "True": True, "TRUE": True, "false": False, "False": False, "FALSE": False}
_ODD = (
    (re.compile(r"[-+]?0[xX][0-9a-fA-F_]*\Z"), "is a hexadecimal integer"),
    (re.compile(r"[-+]?0[oO][0-7_]*\Z"), "is an octal integer"),
    (re.compile(r"[-+]?0[bB][01_]*\Z"), "is a binary integer"),
    (re.compile(r"[-+]?0[0-9_]+\Z"), "is an integer with a leading zero (octal in YAML 1.1)"),
    (
        re.compile(r"[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+(?:\.[0-9_]*)?\Z"),
        "is a base-60 number (YAML 1.1 reads 1:30 as 90)",
    ),
    (re.compile(r"[-+]?[0-9._]*_[0-9._]*(?:[eE][-+]?[0-9]+)?\Z"), "has '_' digit separators"),
)
_CORE_TAGS = {
    "tag:yaml.org,2002:str",
    "tag:yaml.org,2002:int",
    "tag:yaml.org,2002:float",
    "tag:yaml.org,2002:null",
    "tag:yaml.org,2002:bool",
    "tag:yaml.org,2002:seq",
    "tag:yaml.org,2002:map",
    "!",
}


def _key_text(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _line(event) -> str:
    mark = getattr(event, "start_mark", None)
    return f" (line {mark.line + 1})" if mark is not None else ""


def _number(text: str, path: str, event) -> int | float:
    if _INT.match(text):
        value: int | float = int(text) if len(text) <= 40 else limits.MAX_INT + 1
        if abs(value) > limits.MAX_INT:
            raise ProblemError(
                path,
                f"integer of {len(text.lstrip('+-'))} digits is out of range{_line(event)}",
                "write it as a float such as 1e30, within the README's problem limits",
            )
        return value
    value = float(text)
    if not math.isfinite(value):
        raise ProblemError(
            path,
            f"{text} is beyond the range of a double (about 1.8e308){_line(event)}",
            "use a value within the README's problem limits",
        )
    return value


def _scalar(event, path: str) -> Any:
    text, tag = event.value, event.tag
    if tag not in (None, "!") and tag not in _CORE_TAGS:
        raise ProblemError(path, f"tag {tag!r} is not supported{_line(event)}", "remove the tag")
    if event.style is not None or tag in ("!", "tag:yaml.org,2002:str"):
        return text  # quoted or explicitly text
    if text in _NULL:
        return None
    if text in _BOOL:
        return _BOOL[text]
    low = text.lower().lstrip("+-")
    if low in _SPECIAL:
        return -math.inf if text.startswith("-") and low == ".inf" else _SPECIAL[low]
    for pattern, what in _ODD:  # before the decimals: 010 is 8 in YAML 1.1
        if pattern.match(text):
            raise ProblemError(
                path,
                f"{text!r} {what}{_line(event)}",
                "write a decimal number such as 90 or 16.0 (or quote it if text is meant)",
            )
    if _INT.match(text) or _FLOAT.match(text):
        return _number(text, path, event)
    return text


class _Builder:
    """Builds Python values from YAML events, with key paths for every error."""

    def __init__(self) -> None:
        self.stack: list[list] = []  # [container, path, pending key, key event, key -> line, size, anchor]
        self.anchors: dict[str, tuple[Any, int]] = {}
        self.nodes = 0
        self.root: Any = None
        self.done = False

    def _path(self) -> str:
        if not self.stack:
            return ""
        frame = self.stack[-1]
        if isinstance(frame[0], list):
            return f"{frame[1]}[{len(frame[0])}]"
        return frame[1] if frame[2] is _NO_KEY else _key_text(frame[1], frame[2])

    def _count(self, size: int, event) -> None:
        self.nodes += size
        if self.nodes > limits.MAX_NODES:
            raise ProblemError(
                self._path(),
                f"the file expands to more than {limits.MAX_NODES} values{_line(event)}",
                "write a smaller problem (see the README's problem limits)",
            )

    def _add(self, value: Any, size: int, event) -> None:
        if not self.stack:
            if self.done:
                raise ProblemError(
                    "", f"holds more than one YAML document{_line(event)}", "keep one document (no second '---')"
                )
            self.root, self.done = value, True
            return
        frame = self.stack[-1]
        frame[5] += size
        container = frame[0]
        if isinstance(container, list):
            container.append(value)
        elif frame[2] is _NO_KEY:
            if isinstance(value, (dict, list)):
                raise ProblemError(
                    frame[1], f"has a key that is a list or mapping{_line(event)}", "write keys as names"
                )
            if value in container:
                raise ProblemError(
                    _key_text(frame[1], value),
                    f"duplicate key{_line(event)}, first given{frame[4][value]}",
                    "keep one of them",
                )
            frame[2], frame[3] = value, event
        else:
            key = frame[2]
            container[key] = value
            frame[4][key] = _line(frame[3]).replace(" (", " at ").replace(")", "")
            frame[2] = _NO_KEY

    def event(self, ev) -> None:
        import yaml

        if isinstance(ev, (yaml.StreamStartEvent, yaml.StreamEndEvent, yaml.DocumentStartEvent, yaml.DocumentEndEvent)):
            return
        if isinstance(ev, yaml.AliasEvent):
            if ev.anchor not in self.anchors:
                raise ProblemError(
                    self._path(), f"alias *{ev.anchor} has no anchor{_line(ev)}", f"define &{ev.anchor} first"
                )
            value, size = self.anchors[ev.anchor]
            self._count(size, ev)
            self._add(value, size, ev)
            return
        if isinstance(ev, yaml.ScalarEvent):
            path = self._path()
            value = _scalar(ev, path)
            self._count(1, ev)
            if ev.anchor:
                self.anchors[ev.anchor] = (value, 1)
            self._add(value, 1, ev)
            return
        if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            path = self._path()
            if ev.tag not in (None, "!") and ev.tag not in _CORE_TAGS:
                raise ProblemError(path, f"tag {ev.tag!r} is not supported{_line(ev)}", "remove the tag")
            if len(self.stack) >= limits.MAX_NESTING:
                raise ProblemError(
                    path,
                    f"is nested more than {limits.MAX_NESTING} levels deep{_line(ev)}",
                    "write a flatter file (see the README for the keys)",
                )
            self._count(1, ev)
            container: Any = {} if isinstance(ev, yaml.MappingStartEvent) else []
            self.stack.append([container, path, _NO_KEY, None, {}, 1, ev.anchor])
            return
        frame = self.stack.pop()  # MappingEndEvent or SequenceEndEvent
        if frame[6]:
            self.anchors[frame[6]] = (frame[0], frame[5])
        self._add(frame[0], frame[5], ev)


_NO_KEY = object()


def parse_yaml(text: str, where: str = "") -> Any:
    """The value of the YAML document ``text`` (None when empty), read strictly (see the module).

    Raises
    ------
    ProblemError
        Naming the key path, what is wrong and how to fix it.
    """
    import yaml

    builder = _Builder()
    try:
        for ev in yaml.parse(text, Loader=yaml.SafeLoader):
            builder.event(ev)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ProblemError(where, f"is not valid YAML{at}", "fix the YAML syntax") from None
    return builder.root


def read_yaml(path: str | Path, *, max_bytes: int = limits.MAX_PROBLEM_BYTES) -> Any:
    """Read the YAML file ``path`` strictly; at most ``max_bytes`` are read (a larger file is refused unparsed).

    Raises
    ------
    ProblemError
        For a missing, unreadable, too large or malformed file.
    """
    from synth.files import NotRegularFile, read_regular

    p = Path(path)
    try:
        raw = read_regular(p, max_bytes)
    except FileNotFoundError:
        raise ProblemError(str(p), "no such file", "check the path") from None
    except NotRegularFile as exc:
        raise ProblemError(str(p), f"is {exc.kind}, not a regular file", "give the path of a YAML file") from None
    except OSError as exc:
        raise ProblemError(
            str(p), f"cannot be read ({exc.__class__.__name__})", "give a readable UTF-8 YAML file"
        ) from None
    if len(raw) > max_bytes:
        raise ProblemError(
            str(p), f"is larger than {max_bytes} bytes", "a problem file is a few kB; remove what it does not need"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ProblemError(str(p), "cannot be read (UnicodeDecodeError)", "give a readable UTF-8 YAML file") from None
    try:
        return parse_yaml(text, str(p))
    except ProblemError as err:
        if err.path == str(p) or not err.path:
            raise ProblemError(str(p), err.what, err.fix) from None
        raise
