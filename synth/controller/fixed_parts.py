"""A problem given in place of a controller file's own must fit the controller's fixed parts.

The servo, the law and the sample time are parts of the controller itself: the runtime
files run them as written. A problem may replace the stored one to check the same
controller against other base models or walls, but a problem whose servo range excludes
the design's gains, whose law (scheme, desired impedance ``m_d``, ``b_d``, ``k_d`` and the
mass ``m`` the law is built with) differs, or whose ``runtime.sample_time`` differs from the
one the controller's ``discrete`` section runs at, describes another controller: its
verdict would not be about the file. Units: N/m, N s/m, kg, s.

Terms: *seed*, *scheme*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math

from synth.errors import DesignError
from synth.model.design import Design
from synth.problem.spec import Problem

__all__ = ["check_fixed_parts"]

_RTOL = 1e-9  # gains and times are written with 17 significant digits; a genuine difference is far larger
_FIX = (
    "give the problem the design was made for (leave --problem out to use the stored one), "
    "or design a controller for this problem with synth run"
)


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=_RTOL, abs_tol=0.0)


def _servo_difference(problem: Problem, design: Design) -> str | None:
    servo = problem.servo
    if servo is None:
        return None
    values = {"alpha": (design.alpha, ""), "kp": (design.kp, " N/m"), "kd": (design.kd, " N s/m")}
    for key, (value, unit) in values.items():
        spec = getattr(servo, key)
        if spec is None or value is None:
            continue
        lo, hi = float(spec.min), float(spec.max)
        if (lo <= value <= hi) or _close(value, lo) or _close(value, hi):
            continue
        allowed = f"fixed at {lo:g}{unit}" if spec.fixed else f"limited to [{lo:g}, {hi:g}]{unit}"
        return f"servo.{key} is {allowed}, the design's {key} is {value:.6g}{unit}"
    return None


def _law_of(problem: Problem) -> dict[str, object]:
    man = problem.manipulator
    law_mass: object = "pose" if man.law_mass_is_pose else man.law_mass_value
    d = problem.desired
    return {
        "scheme": str(problem.scheme),
        "desired.mass": d.mass,
        "desired.damping": d.damping,
        "desired.stiffness": d.stiffness,
        "manipulator.law_mass": law_mass,
    }


def _law_difference(problem: Problem, own: Problem | None) -> str | None:
    if own is None:
        return None
    try:
        mine, theirs = _law_of(own), _law_of(problem)
    except ValueError:  # a law mass that cannot be told (an arm without law_mass): nothing to compare
        return None
    for key, want in mine.items():
        got = theirs[key]
        same = _close(float(got), float(want)) if isinstance(want, float) and isinstance(got, float) else got == want
        if not same:
            shown = [f"{v:g}" if isinstance(v, float) else str(v) for v in (got, want)]
            return f"the law differs: {key} is {shown[0]} where the design's law has {shown[1]}"
    return None


def _sample_time_difference(data: dict, problem: Problem, own: Problem | None) -> str | None:
    disc = data.get("discrete")
    ts = disc.get("sample_time") if isinstance(disc, dict) else None
    if not isinstance(ts, (int, float)) or isinstance(ts, bool):
        ts = None if own is None else own.runtime.sample_time
    if ts is None or _close(float(ts), problem.runtime.sample_time):
        return None
    return (
        f"runtime.sample_time is {problem.runtime.sample_time:g} s, the controller runs at {float(ts):g} s; "
        "to check another sample time, write the controller for it first: synth export FILE --sample-time T"
    )


def check_fixed_parts(data: dict, problem: Problem, own: Problem | None, design: Design | None) -> None:
    """Refuse ``problem`` in place of the file's own when the controller's fixed parts differ from it.

    Parameters
    ----------
    data : dict
        The controller file's content (its ``discrete.sample_time`` [s] is the one the controller runs at).
    problem : Problem
        The problem given instead of the stored one.
    own : Problem or None
        The stored problem (None when absent or invalid: the law is then not compared).
    design : Design or None
        The design read from the file (None: it holds none, nothing to compare).

    Raises
    ------
    DesignError
        One line naming the part that differs and how to fix it.
    """
    if design is None:
        return
    checks = (
        _servo_difference(problem, design),
        _law_difference(problem, own),
        _sample_time_difference(data, problem, own),
    )
    for what in checks:
        if what is not None:
            sample = what.startswith("runtime.sample_time")
            raise DesignError(f"--problem: does not fit the controller: {what}" + ("" if sample else f"; {_FIX}"))
