"""The numeric plant of a problem: the law's and the plant's masses, the desired impedance, the base models.

Units SI: masses [kg], damping [N s/m], stiffness [N/m], frequencies [rad/s].
With ``base.ranges`` the base models are drawn from the box (:func:`box_models`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from synth.problem.spec import Problem

__all__ = ["Plant", "plant_of", "box_models", "servo_gains", "filter_time_constant"]


@dataclass(frozen=True)
class Plant:
    """Numeric parameters of a problem, SI units.

    ``modes`` holds, per scenario, an ``(n_modes, 3)`` array of (mass, damping, stiffness).
    """

    scheme: str
    m: float
    md: float
    bd: float
    kd: float
    modes: tuple[np.ndarray, ...]
    gamma: float
    #: time constant [s] of the force sensor's smoothing in continuous time, ``1/(tau_f s + 1)`` ahead of H (0: none)
    tau_f: float = 0.0
    #: the plant's mass [kg] when it differs from ``m``, the mass the law is built with (MATH.md section 9); None: the same
    m_plant: float | None = None
    #: ``(min, max)`` of the plant's mass [kg] when only a range is known (``manipulator.mass: {min, max}``); None: the plant is ``mp``
    mass_range: tuple[float, float] | None = None

    @property
    def general(self) -> bool:
        """True when the loop needs the general form of ``(c, delta)``: a force filter, or a plant mass other than the law's."""
        return self.tau_f > 0.0 or (self.m_plant is not None and self.m_plant != self.m)

    @property
    def mp(self) -> float:
        """The plant's mass [kg] (``m_plant``, else ``m``)."""
        return self.m if self.m_plant is None else float(self.m_plant)

    def with_plant_mass(self, mass: float) -> "Plant":
        """The same law and base models against a plant of mass ``mass`` [kg]."""
        return replace(self, m_plant=None if mass == self.m else float(mass))

    def plant_masses(self, points: int = 2) -> tuple[float, ...]:
        """Plant masses [kg] the criteria are checked at: ``mp``, or ``points`` log-spaced masses across ``mass_range`` (its ends included)."""
        if self.mass_range is None or self.mass_range[0] == self.mass_range[1]:
            return (self.mp,)
        lo, hi = self.mass_range
        return tuple(float(v) for v in np.geomspace(lo, hi, max(2, points)))

    @property
    def first_mode(self) -> float:
        """Lowest undamped natural frequency over all scenarios [rad/s]."""
        return float(min(np.min(np.sqrt(mo[:, 2] / mo[:, 0])) for mo in self.modes))


def plant_of(problem: Problem, *, box_points: int | None = None) -> Plant:
    """Extract the numeric plant of ``problem``.

    With ``base.scenarios`` each scenario is one model. With ``base.ranges`` the
    models are the centre (geometric mean) of the box and its corners (or, when
    there are more than 16 corners, the two ends of every interval around the
    centre); ``box_points`` instead asks for a full log-spaced grid of that many
    points per uncertain parameter (capped at 4096 models), for worst-case checks.
    """
    d = problem.desired
    if problem.base.scenarios is not None:
        modes = tuple(
            np.array([[mo.mass, mo.damping, mo.stiffness] for mo in sc.modes], dtype=float)
            for sc in problem.base.scenarios
        )
    else:
        modes = box_models(problem, box_points)
    rt = problem.runtime
    ff = rt.force_filter
    tau_f = 0.0 if ff is None else filter_time_constant(ff.coefficient, rt.sample_time)
    man = problem.manipulator
    lo, hi = man.mass_range
    m_law = man.law_mass_value
    return Plant(
        problem.scheme, m_law, d.mass, d.damping, d.stiffness, modes, problem.base.uncertainty_factor, tau_f,
        None if lo == hi == m_law else (lo if lo == hi else None), None if lo == hi else (lo, hi),
    )


def filter_time_constant(coefficient: float, sample_time: float) -> float:
    """``tau = -Ts/ln(1 - c)`` [s]: the continuous lag ``1/(tau s + 1)`` equivalent to the force sensor's smoothing ``c z/(z - (1 - c))`` (0 for ``c = 1``)."""
    return 0.0 if coefficient >= 1.0 else -sample_time / math.log1p(-coefficient)


def box_models(problem: Problem, points: int | None = None) -> tuple[np.ndarray, ...]:
    """Base models drawn from ``base.ranges``: centre and corners, or a grid (see :func:`plant_of`)."""
    ranges = problem.base.ranges
    assert ranges is not None  # callers draw box models only for a base given by ranges
    lo = np.array([[r.mass.min, r.damping.min, r.stiffness.min] for r in ranges], dtype=float)
    hi = np.array([[r.mass.max, r.damping.max, r.stiffness.max] for r in ranges], dtype=float)
    centre = np.sqrt(lo * hi)
    free = [idx for idx in np.ndindex(lo.shape) if hi[idx] > lo[idx]]
    if points is not None:
        per = max(2, int(points))
        while per > 2 and per ** len(free) > 4096:
            per -= 1
        axes = [np.geomspace(lo[i], hi[i], per) for i in free]
        out = []
        for combo in itertools.product(*axes):
            m = centre.copy()
            for i, v in zip(free, combo):
                m[i] = v
            out.append(m)
        return tuple(out) if out else (centre,)
    out = [centre]
    if problem.base.box_corners:
        for combo in itertools.product((0, 1), repeat=len(free)):
            m = centre.copy()
            for i, c in zip(free, combo):
                m[i] = (lo, hi)[c][i]
            out.append(m)
    else:
        for i in free:
            for edge in (lo, hi):
                m = centre.copy()
                m[i] = edge[i]
                out.append(m)
    return tuple(out)


def servo_gains(plant: Plant, alpha: Any) -> tuple[Any, Any]:
    """Servo gains ``(kp, kd)`` of eq. 3.57, ``G_s = alpha (m/m_d) (b_d s + k_d)``.

    ``alpha`` is a number, a NumPy array or a CasADi expression; the gains are of the same kind.
    """
    scale = alpha * plant.m / plant.md
    return scale * plant.kd, scale * plant.bd
