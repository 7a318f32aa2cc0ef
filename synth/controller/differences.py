"""What in a controller file differs from what its design gives: the ``discrete`` section and the servo.

Numbers are compared with a relative tolerance ``rtol`` of the largest entry of
their array (rounding); every difference is one line naming its key path, the
value in the file and the value the design gives.
"""

from __future__ import annotations

import math

import numpy as np

from synth.controller.discrete import discrete_for, discrete_section
from synth.errors import DesignError
from synth.model.design import Design
from synth.model.plant import Plant, plant_of, servo_gains
from synth.problem.spec import Problem

__all__ = ["discrete_differences", "servo_differences", "file_differences"]


def _leaf_differs(got, want, rtol: float) -> bool:
    if isinstance(want, (int, float)) and not isinstance(want, bool):
        if isinstance(got, bool) or not isinstance(got, (int, float)):
            return True
        return not math.isclose(float(got), float(want), rel_tol=rtol, abs_tol=1e-300)
    return got != want


def _array_difference(got: list, want: list, where: str, rtol: float) -> tuple[bool, str | None]:
    """``(compared, difference)`` of two lists of numbers of one shape; ``(False, None)`` when they are no such
    arrays."""
    try:
        w = np.asarray(want, dtype=float)
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return False, None
    if g.shape != w.shape or not w.size:
        return False, None
    scale = float(np.max(np.abs(w))) or 1.0
    bad = np.argwhere(~(np.abs(g - w) <= rtol * scale))
    if not bad.size:
        return True, None
    idx = tuple(int(v) for v in bad[0])
    return True, f"{where}{''.join(f'[{v}]' for v in idx)}: {g[idx]!r} in the file, {w[idx]!r} from the design"


def _first_difference(got, want, where: str, rtol: float) -> str | None:
    """Path and values of the first entry of ``got`` that differs from ``want`` beyond ``rtol`` (numbers scaled by
    their array)."""
    if isinstance(want, dict):
        if not isinstance(got, dict):
            return f"{where}: is {type(got).__name__}, the design gives an object"
        for key in sorted(set(want) | set(got)):
            if key not in got or key not in want:
                return f"{where}.{key}: {'missing' if key not in got else 'not part of the design'}"
            d = _first_difference(got[key], want[key], f"{where}.{key}", rtol)
            if d:
                return d
        return None
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return f"{where}: has {len(got) if isinstance(got, list) else 'no'} entries, the design gives {len(want)}"
        compared, diff = _array_difference(got, want, where, rtol)
        if compared:
            return diff
        for i, (a, b) in enumerate(zip(got, want)):
            d = _first_difference(a, b, f"{where}[{i}]", rtol)
            if d:
                return d
        return None
    return f"{where}: {got!r} in the file, {want!r} from the design" if _leaf_differs(got, want, rtol) else None


def discrete_differences(data: dict, problem: Problem, design: Design, *, rtol: float = 1e-9) -> list[str]:
    """Where the file's ``discrete`` section differs from the one the design gives by the one discretisation rule.

    The section is recomputed with :func:`discrete_for` at the problem's runtime
    settings and compared block by block (``filter``, ``prefilter``, ``force_path``,
    ``servo`` and the settings); numbers may differ by ``rtol`` of the largest
    entry of their array (rounding). Returns one line per differing block; empty
    when the file has no ``discrete`` section (nothing in it runs).
    """
    disc = data.get("discrete")
    if disc is None:
        return []
    try:
        want = discrete_section(discrete_for(problem, design))
    except DesignError as exc:
        return [f"discrete: the design cannot be discretised at the problem's runtime settings ({exc})"]
    if not isinstance(disc, dict):
        return ["discrete: is not an object"]
    out = []
    for key in want:
        d = (
            _first_difference(disc.get(key), want[key], f"discrete.{key}", rtol)
            if key in disc
            else f"discrete.{key}: missing"
        )
        if d:
            block = key if isinstance(want[key], dict) else "settings"
            out.append(
                f"discrete {block}: {d}; the runtimes would run a controller that is "
                "not the design (export it again with synth export)"
            )
    extra = sorted(set(disc) - set(want))
    if extra:
        out.append(
            f"discrete: keys {', '.join(extra)} are not part of the design's "
            "sampled controller; export it again with synth export"
        )
    return out


def servo_differences(data: dict, plant: Plant, *, rtol: float = 1e-9) -> list[str]:
    """Where ``servo.kp``/``servo.kd`` are not the gains its ``alpha`` gives (eq. 3.57), or ``discrete.servo`` not
    ``servo``."""
    servo = data.get("servo")
    if not isinstance(servo, dict):
        return []
    out = []
    alpha = servo.get("alpha")
    if alpha is not None:
        kp, kd = servo_gains(plant, float(alpha))
        for key, want in (("kp", kp), ("kd", kd)):
            if _leaf_differs(servo.get(key), want, rtol):
                out.append(
                    f"servo: {key} = {servo.get(key)!r} is not the gain alpha = {alpha!r} "
                    f"gives ({want!r}); the servo's alpha, kp and kd must agree"
                )
    return out


def file_differences(data: dict, problem: Problem, design: Design) -> list[str]:
    """What in a controller file is not what its design gives: the servo's alpha against kp and kd, the ``discrete``
    section block by block."""
    return servo_differences(data, plant_of(problem)) + discrete_differences(data, problem, design)
