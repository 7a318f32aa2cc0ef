"""Bounds on a controller file, checked before anything is computed from it.

:func:`read_bounded_json` reads a JSON file of at most
:data:`synth.problem.limits.MAX_CONTROLLER_BYTES`, nested at most
:data:`synth.problem.limits.MAX_NESTING` levels (measured before parsing, so no
recursion limit is reached), without duplicate keys and with integers within
int64. :func:`check_controller` bounds the filter of its content: at most
:data:`synth.problem.limits.MAX_SECTIONS` sections, polynomials of degree at most
:data:`synth.problem.limits.MAX_POLY_DEGREE`.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from synth.errors import DesignError
from synth.problem import limits

__all__ = ["check_controller", "read_bounded_json"]

_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)
_FIX = "give the controller.json that synth run wrote"


def _depth(raw: bytes) -> int:
    import numpy as np

    bare = np.frombuffer(_STRING.sub(b'""', raw), dtype=np.uint8)
    step = np.isin(bare, (ord("["), ord("{"))).astype(np.int64) - np.isin(bare, (ord("]"), ord("}")))
    return int(np.max(np.cumsum(step), initial=0))


def _int(text: str) -> int:
    value = int(text) if len(text) <= 40 else limits.MAX_INT + 1
    if abs(value) > limits.MAX_INT:
        raise DesignError(f"controller: an integer of {len(text.lstrip('-'))} digits is out of range; {_FIX}")
    return value


def _pairs(pairs: list) -> dict:
    out: dict = {}
    for key, value in pairs:
        if key in out:
            raise DesignError(f"controller: duplicate key {key!r}; keep one of them or {_FIX}")
        out[key] = value
    return out


def read_bounded_json(path: str | Path, *, max_bytes: int = limits.MAX_CONTROLLER_BYTES):
    """The JSON value of the file ``path``, read within the bounds of the module.

    Raises
    ------
    DesignError
        A missing, unreadable, too large, too deeply nested or malformed file.
    """
    from synth.files import NotRegularFile, read_regular

    p = Path(path)
    try:
        raw = read_regular(p, max_bytes)
    except FileNotFoundError:
        raise DesignError(f"{p}: no such file; check the path") from None
    except NotRegularFile as exc:
        raise DesignError(f"{p}: is {exc.kind}, not a regular file; give the path of a controller.json") from None
    except OSError as exc:
        raise DesignError(f"{p}: cannot be read ({exc.__class__.__name__}); give a readable UTF-8 JSON file") from None
    if len(raw) > max_bytes:
        raise DesignError(f"{p}: is larger than {max_bytes} bytes; {_FIX}")
    if _depth(raw) > limits.MAX_NESTING:
        raise DesignError(f"{p}: is nested more than {limits.MAX_NESTING} levels deep; {_FIX}")
    try:
        return json.loads(raw.decode("utf-8"), parse_int=_int, object_pairs_hook=_pairs)
    except UnicodeDecodeError:
        raise DesignError(f"{p}: cannot be read (UnicodeDecodeError); give a readable UTF-8 JSON file") from None
    except json.JSONDecodeError as exc:
        raise DesignError(f"{p}: is not valid JSON (line {exc.lineno}, column {exc.colno}); {_FIX}") from None
    except DesignError as err:
        raise DesignError(f"{p}: {err}") from None


def _poly_length(value, where: str, most: int) -> None:
    if isinstance(value, list) and len(value) > most + 1:
        raise DesignError(
            f"controller: {where} has degree {len(value) - 1}, above the {most} a "
            f"filter of at most {limits.MAX_SECTIONS} sections has; {_FIX}"
        )


def check_controller(data) -> None:
    """Refuse controller content whose filter is larger than any problem allows (see the module)."""
    if not isinstance(data, dict) or not isinstance(data.get("filter"), dict):
        return
    filt = data["filter"]
    sections = filt.get("sections")
    if isinstance(sections, list) and len(sections) > limits.MAX_SECTIONS:
        raise DesignError(
            f"controller: filter.sections has {len(sections)} sections, more than {limits.MAX_SECTIONS}; {_FIX}"
        )
    for key in ("num", "den"):
        _poly_length(filt.get(key), f"filter.{key}", limits.MAX_POLY_DEGREE)
        for i, sec in enumerate(sections if isinstance(sections, list) else ()):
            if isinstance(sec, dict):
                _poly_length(sec.get(key), f"filter.sections[{i}].{key}", limits.MAX_POLY_DEGREE)
    pre = data.get("prefilter")
    for key in ("num", "den"):
        if isinstance(pre, dict):
            _poly_length(pre.get(key), f"prefilter.{key}", 4 * limits.MAX_POLY_DEGREE)
