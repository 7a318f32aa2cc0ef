"""The ``law`` and ``admittance`` keys of a problem: the stock ros2_control admittance_controller's parameters.

``law: admittance_controller`` designs the parameters the stock controller runs along the
contact axis (:mod:`synth.model.stock_law`); ``law: seed`` (default) the seed's law with Q.
``admittance``: ``mass`` [kg], ``damping_ratio`` [-], ``stiffness`` [N/m] and
``filter_coefficient`` [-], each a number (fixed) or ``{min, max}`` (designed). The defaults
are the bounds the controller's parameter definition
(``admittance_controller/src/admittance_controller_parameters.yaml``) puts on them, where it
puts any: mass in [1e-4, 1e6] kg, stiffness up to 1e8 N/m (from 1 N/m here: the definition
allows 0, but 0 gives the law no damping), the coefficient in (0, 1] (1e-3 to 1 here: the
smoothing ``c F_e + (1 - c) f`` is an average only there; the definition gives no bound);
the damping ratio, unbounded there, from 0.05 to 10.

Terms: *seed*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, model_validator

from synth.errors import ProblemError

__all__ = ["Law", "Bounds", "Admittance", "check_law"]

#: the values of the problem's ``law`` key
Law = Literal["seed", "admittance_controller"]

_ZERO_STIFFNESS = (
    "is 0: the stock controller computes its damping as D = 2 damping_ratio sqrt(mass stiffness), "
    "so with no stiffness it has no damping at all"
)


class Bounds(BaseModel):
    """``[min, max]`` of one parameter; a bare number fixes it (``min == max``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    min: float
    max: float

    @model_validator(mode="before")
    @classmethod
    def _number_fixes(cls, value: Any) -> Any:
        if isinstance(value, bool):
            raise ValueError("must be a number or {min, max}, not a boolean")
        if isinstance(value, str):  # as everywhere in a problem: text is never read as a number
            raise ValueError(f"must be a number or {{min, max}}, not text (got {value!r})")
        if isinstance(value, (int, float)):
            return {"min": value, "max": value}
        return value

    @model_validator(mode="after")
    def _ordered(self) -> "Bounds":
        if not (math.isfinite(self.min) and math.isfinite(self.max)):
            raise ProblemError("min", "is not finite", "give finite numbers")
        if self.min > self.max:
            raise ProblemError("min", f"is above max ({self.min:g} > {self.max:g})", "swap them or widen the range")
        return self

    @property
    def fixed(self) -> bool:
        """True when the parameter is fixed."""
        return self.min == self.max


def _stiffness(value: Any) -> Any:
    low = value.get("min") if isinstance(value, dict) else value
    if isinstance(low, (int, float)) and not isinstance(low, bool) and float(low) == 0.0:
        raise ProblemError("", _ZERO_STIFFNESS, "give a stiffness above 0 N/m (or a range with min > 0)")
    return value


#: (low, high) each parameter may take, and the default range
LIMITS = {
    "mass": ((1e-4, 1e6), (1e-4, 1e6)),
    "damping_ratio": ((0.0, 1e6), (0.05, 10.0)),
    "stiffness": ((0.0, 1e8), (1.0, 1e8)),
    "filter_coefficient": ((0.0, 1.0), (1e-3, 1.0)),
}


class Admittance(BaseModel):
    """The stock controller's parameters along the contact axis, each fixed or a range to design over.

    ``mass`` [kg], ``damping_ratio`` [-], ``stiffness`` [N/m] (> 0), ``filter_coefficient`` in (0, 1].
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    mass: Bounds = Bounds(min=LIMITS["mass"][1][0], max=LIMITS["mass"][1][1])
    damping_ratio: Bounds = Bounds(min=LIMITS["damping_ratio"][1][0], max=LIMITS["damping_ratio"][1][1])
    stiffness: Annotated[Bounds, BeforeValidator(_stiffness)] = Bounds(
        min=LIMITS["stiffness"][1][0], max=LIMITS["stiffness"][1][1]
    )
    filter_coefficient: Bounds = Bounds(min=LIMITS["filter_coefficient"][1][0], max=LIMITS["filter_coefficient"][1][1])

    @model_validator(mode="after")
    def _within(self) -> "Admittance":
        for key, ((lo, hi), _) in LIMITS.items():
            b = getattr(self, key)
            open_low = key != "mass"
            if b.min < lo or (open_low and b.min <= lo) or b.max > hi:
                low = f"above {lo:g}" if open_low else f"at least {lo:g}"
                raise ProblemError(
                    key,
                    f"[{b.min:g}, {b.max:g}] is outside what the stock controller takes",
                    f"give values {low} and at most {hi:g}",
                )
        return self


def check_law(problem: Any) -> None:
    """Refuse what the stock law cannot run: the force scheme, a designed servo, a second force filter.

    Raises
    ------
    ProblemError
        Naming the key, why and how to fix it.
    """
    if problem.law != "admittance_controller":
        if problem.admittance is not None:
            raise ProblemError(
                "admittance",
                "is given but law is seed",
                "set law: admittance_controller or remove the admittance block",
            )
        return
    if str(problem.scheme) != "position":
        raise ProblemError(
            "scheme", "is force, but the stock admittance_controller commands a position", "set scheme: position"
        )
    sv = problem.servo
    if sv is None or sv.kp is None or not (sv.kp.fixed and sv.kd.fixed):
        raise ProblemError(
            "servo",
            "must give the robot's fixed position loop as kp and kd numbers with law: admittance_controller",
            "write servo: {kp: N/m, kd: N s/m}, the robot's own gains",
        )
    if problem.runtime.force_filter is not None:
        raise ProblemError(
            "runtime.force_filter",
            "is given with law: admittance_controller, whose smoothing is its own",
            "remove it and set admittance.filter_coefficient",
        )
