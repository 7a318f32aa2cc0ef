"""The limit no filter can beat (docs/theory.md section 4), judged before any optimisation.

Since ``d(c) <= |c|``, (3.55) needs ``gamma |delta/c| < 1`` at every frequency,
and ``delta/c`` does not depend on Q: ``B G_b`` for the position scheme,
``K G_b / A`` for the force scheme. Where that bound reaches 1 no filter helps.
For the position scheme with the servo of eq. 3.57 the bound grows with alpha;
the report says how small alpha must be for it to drop below 1. The curve itself is the
model's (:mod:`synth.model.bound_curve`).

Frequencies in rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.model.bound_curve import alpha_below_one, bound_peak
from synth.model.plant import Plant, servo_gains
from synth.problem.kinds import Scheme
from synth.problem.spec import Problem

__all__ = ["BoundReport", "no_filter_bound"]


@dataclass(frozen=True)
class BoundReport:
    """Outcome of the check of ``gamma |delta/c| < 1``.

    ``band`` is the frequency interval [rad/s] where the bound is at least 1 (or
    None), ``alpha`` the servo scale it was evaluated at, and ``alpha_below`` the
    largest alpha for which the bound stays below 1 (position scheme with an
    alpha servo; None if not applicable or not found).
    """

    feasible: bool
    peak: float
    at_frequency: float
    band: tuple[float, float] | None
    alpha: float | None
    alpha_below: float | None
    low_limit: float = 0.0

    def message(self) -> str:
        """One-paragraph diagnosis."""
        if self.low_limit >= 1.0:
            return (
                "no filter Q can meet (3.55): as w -> 0, gamma|delta| tends to gamma k_d sum(1/k_b) = "
                f"{self.low_limit:.4g} >= 1 "
                "whatever Q is (Q(0) = 1 keeps the static stiffness); stiffen the base, lower k_d or lower gamma"
            )
        if self.feasible:
            return (
                f"bound gamma|delta/c| peaks at {self.peak:.4g} < 1 (at {self.at_frequency:.4g} rad/s): "
                "a filter may exist"
            )
        assert self.band is not None  # an infeasible report names the band where the bound is >= 1
        lo, hi = self.band
        msg = (
            f"no filter Q can meet (3.55): the bound gamma|delta/c|, which no Q changes, is >= 1 on "
            f"[{lo:.4g}, {hi:.4g}] rad/s (peak {self.peak:.4g} at {self.at_frequency:.4g} rad/s"
            + (f", alpha = {self.alpha:.4g})" if self.alpha is not None else ")")
        )
        if self.alpha_below is not None:
            # rounded down: the printed alpha must itself keep the bound below 1
            step = 10.0 ** (math.floor(math.log10(self.alpha_below)) - 3)
            msg += f"; with alpha <= {math.floor(self.alpha_below / step) * step:.4g} the bound drops below 1"
        elif self.alpha is not None:
            msg += "; no alpha > 0 brings it below 1"
        else:
            msg += "; add damping to the base mode, lower gamma, or change the desired impedance"
        return msg


def no_filter_bound(problem: Problem, plant: Plant) -> BoundReport:
    """Check the limits no filter can beat before any optimisation.

    ``gamma |delta/c| < 1`` over all frequencies, and ``gamma |delta(0)| < 1``:
    since ``d <= 1`` and ``Q(0) = 1``, ``delta(0) = k_d G_b(0)`` in both schemes.
    """
    nat = np.concatenate([np.sqrt(mo[:, 2] / mo[:, 0]) for mo in plant.modes])
    low = plant.gamma * max(plant.kd * float(np.sum(1.0 / mo[:, 2])) for mo in plant.modes)
    lo = min(problem.grid.w_min, nat.min()) / 1e3
    hi = max(problem.grid.w_max, nat.max()) * 1e3
    candidates: list[tuple[float | None, float, float]]
    sv = problem.servo
    if problem.scheme == Scheme.FORCE:
        candidates = [(None, 0.0, 0.0)]
    else:
        assert sv is not None  # Problem._consistent: a position problem has a servo
        if sv.alpha is None:
            assert sv.kp is not None and sv.kd is not None  # Servo._one_form: without alpha both gains are given
            candidates = [(None, sv.kp.min, sv.kd.min)]
        else:
            alphas = list(np.unique(np.geomspace(sv.alpha.min, sv.alpha.max, 12 if not sv.alpha.fixed else 1)))
            candidates = [(a, *servo_gains(plant, a)) for a in alphas]
    best: tuple[float | None, float, float, np.ndarray, np.ndarray] | None = None
    for alpha, kp, kd in candidates:
        peak, at, w, b = bound_peak(plant, kp, kd, lo, hi, nat)
        if best is None or peak < best[1]:
            best = (alpha, peak, at, w, b)
        if peak < 1.0:
            break  # one servo for which a filter may exist is enough
    assert best is not None  # candidates is never empty
    alpha, peak, at, w, b = best
    if low >= 1.0:
        return BoundReport(False, peak, at, (0.0, float(w[0])), alpha, None, low)
    if peak < 1.0:
        return BoundReport(True, peak, at, None, alpha, None, low)
    over = np.flatnonzero(b >= 1.0)
    band = (float(w[over[0]]), float(w[over[-1]]))
    below = None
    if alpha is not None:
        below = alpha_below_one(plant, lo, hi, nat, min(a for a, _, _ in candidates if a is not None))
    return BoundReport(False, peak, at, band, alpha, below, low)
