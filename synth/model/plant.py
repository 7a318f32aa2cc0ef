"""The numeric plant of a problem: the law's and the plant's masses, the desired impedance, the base models.

The *law's mass* ``m`` is the one the controller is built with; the *plant's mass* is the one it acts
on, which may differ or be known only as a range, or, for an arm, be the arm's mass along the contact
normal at each pose. The *base models* are the flexible base's modes, one ``(mass, damping,
stiffness)`` array per scenario; with ``base.ranges`` they are drawn from the box of intervals
(:func:`box_models`). The optimiser designs against the *design models*; the *judge*, the exact checks
that decide the status (certificate and sampled loop), may check more pairs of masses besides (a grid
across a mass range, an arm's check poses). Units SI: masses [kg], damping [N s/m], stiffness [N/m],
frequencies [rad/s].
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from synth.problem.spec import Problem

__all__ = [
    "Plant",
    "plant_of",
    "certificate_plant",
    "check_plant",
    "arm_check_list",
    "box_models",
    "servo_gains",
    "filter_time_constant",
]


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
    #: the plant's mass [kg] when it differs from ``m``, the mass the law is built with (docs/theory.md section 9);
    #: None: the same
    m_plant: float | None = None
    #: ``(min, max)`` of the plant's mass [kg] when only a range is known (``manipulator.mass: {min, max}``); None: the
    #: plant is ``mp``
    mass_range: tuple[float, float] | None = None
    #: the ``(law mass, plant mass)`` pairs [kg] the criteria hold at, each with every base model
    #: (an arm's poses, the ends and centre of a mass range); empty: the one pair ``(m, mp)``
    mass_models: tuple[tuple[float, float], ...] = ()
    #: pairs the judge checks besides (a grid across the range or the arm's workspace); empty: :attr:`mass_models`
    mass_checks: tuple[tuple[float, float], ...] = ()
    #: True when the law is built with the mass of the model it runs on (``manipulator.law_mass: pose``):
    #: its servo gains then scale with that mass, ``kp = m kp_a`` (``m`` [kg] the reference law mass)
    law_follows_mass: bool = False

    @property
    def general(self) -> bool:
        """True when the loop needs the general form of ``(c, delta)``: a force filter, or a plant mass other than
        the law's (in any mass model)."""
        return self.tau_f > 0.0 or any(law != mp for law, mp in self.mass_pairs)

    @property
    def mass_pairs(self) -> tuple[tuple[float, float], ...]:
        """The ``(law mass, plant mass)`` pairs [kg] of the design models: :attr:`mass_models`, else ``((m, mp),)``."""
        return self.mass_models or ((self.m, self.mp),)

    @property
    def n_models(self) -> int:
        """How many models the criteria hold at: mass pairs times base models."""
        return len(self.mass_pairs) * len(self.modes)

    def at_masses(self, law: float, plant_mass: float) -> "Plant":
        """This plant with one mass model: the law built with ``law`` [kg], the plant of mass ``plant_mass`` [kg]."""
        return replace(
            self,
            m=float(law),
            m_plant=None if plant_mass == law else float(plant_mass),
            mass_models=(),
            mass_checks=(),
            law_follows_mass=False,
        )

    @property
    def nominal(self) -> "Plant":
        """The one model a time-domain run uses: an arm's first design pose (a box's centre), the law's own mass for
        a mass range, else this plant."""
        if not self.mass_models:
            return self
        if self.mass_checks:
            return self.at_masses(*self.mass_models[0])
        return self.at_masses(self.m, self.m)

    def gain_scale(self, law: float) -> float:
        """The law's servo gains at law mass ``law`` [kg] relative to the design's: ``law/m`` when the law follows
        the mass, else 1."""
        return law / self.m if self.law_follows_mass else 1.0

    def models(self) -> list[tuple["Plant", np.ndarray]]:
        """Every design model: ``(plant of one mass pair, base modes)``, mass pairs outermost.

        A plant without :attr:`mass_models` gives ``(self, modes)`` for each base model.
        """
        if not self.mass_models:
            return [(self, mo) for mo in self.modes]
        return [(self.at_masses(law, mp), mo) for law, mp in self.mass_models for mo in self.modes]

    def with_mass_pairs(self, pairs) -> "Plant":
        """The same plant with the design's mass pairs ``pairs`` [kg] (the base models and the judge's pairs kept)."""
        return replace(self, mass_models=tuple((float(a), float(b)) for a, b in pairs))

    @property
    def mp(self) -> float:
        """The plant's mass [kg] (``m_plant``, else ``m``)."""
        return self.m if self.m_plant is None else float(self.m_plant)

    def with_plant_mass(self, mass: float) -> "Plant":
        """The same law and base models against a plant of mass ``mass`` [kg]."""
        return replace(self, m_plant=None if mass == self.m else float(mass))

    def with_model(self, pair: tuple[float, float], modes: np.ndarray) -> "Plant | None":
        """The same plant with the mass pair ``pair`` [kg] and the base modes ``modes`` joined to its design models
        (each only when new); None when both are there already.
        """
        new_pair = bool(self.mass_models) and pair not in self.mass_models
        new_modes = not any(np.array_equal(modes, mo) for mo in self.modes)
        if not (new_pair or new_modes):
            return None
        return replace(
            self,
            modes=(*self.modes, modes) if new_modes else self.modes,
            mass_models=(*self.mass_models, pair) if new_pair else self.mass_models,
        )

    def check_pairs(self, points: int = 2) -> tuple[tuple[float, float], ...]:
        """The ``(law mass, plant mass)`` pairs [kg] the judge checks: :attr:`mass_checks`; or ``points`` log-spaced
        plant masses across ``mass_range`` (its ends included); else :attr:`mass_pairs`."""
        if self.mass_checks:
            return self.mass_checks
        if self.mass_range is None or self.mass_range[0] == self.mass_range[1]:
            return self.mass_pairs
        lo, hi = self.mass_range
        return tuple((self.m, float(v)) for v in np.geomspace(lo, hi, max(2, points)))

    @property
    def first_mode(self) -> float:
        """Lowest undamped natural frequency over all scenarios [rad/s]."""
        return float(min(np.min(np.sqrt(mo[:, 2] / mo[:, 0])) for mo in self.modes))


def plant_of(problem: Problem, *, box_points: int | None = None, checks: bool = False) -> Plant:
    """Extract the numeric plant of ``problem``.

    With ``base.scenarios`` each scenario is one model. With ``base.ranges`` the
    models are the centre (geometric mean) of the box and its corners (or, when
    there are more than 16 corners, the two ends of every interval around the
    centre); ``box_points`` instead asks for a full log-spaced grid of that many
    points per uncertain parameter (capped at 4096 models), for worst-case checks.

    The manipulator's masses (docs/theory.md sections 9 and 10): one mass is one model;
    ``mass: {min, max}`` gives the law's mass against the range's ends and the law
    mass; an ``arm`` gives one model per design pose (its mass ``m_n`` along the
    normal, the law's too with ``law_mass: pose``). ``checks`` makes the judge's
    pairs the design models: a grid across a mass range, or the arm's check poses.
    """
    d = problem.desired
    if problem.base.scenarios is not None:
        modes = tuple(
            np.array([[mo.mass, mo.damping, mo.stiffness] for mo in sc.modes], dtype=float)
            for sc in problem.base.scenarios
        )
    else:
        modes = box_models(problem, box_points)
    # the continuous criteria judge the idealised law (no sampling, delay or force smoothing): the runtime's
    # smoothing is judged exactly, with the sampling, by the sampled loop (tau_f stays 0; docs/search.md)
    common: dict[str, Any] = {
        "scheme": problem.scheme,
        "md": d.mass,
        "bd": d.damping,
        "kd": d.stiffness,
        "modes": modes,
        "gamma": problem.base.uncertainty_factor,
    }
    man = problem.manipulator
    if getattr(man, "arm", None) is not None:
        return _arm_plant(problem, common, checks)
    lo, hi = man.mass_range
    m_law = man.law_mass_value
    if lo == hi:
        return Plant(m=m_law, m_plant=None if lo == m_law else lo, **common)
    plant = Plant(m=m_law, mass_range=(lo, hi), mass_models=((m_law, lo), (m_law, m_law), (m_law, hi)), **common)
    return plant.with_mass_pairs(plant.check_pairs(MASS_CHECKS)) if checks else plant


#: plant masses the judge checks across ``manipulator.mass: {min, max}`` (log-spaced, ends included)
MASS_CHECKS = 5


def certificate_plant(problem: Problem) -> Plant:
    """The base models the continuous certificate covers (the judge's): the scenarios, or a 5-point grid per
    uncertain parameter of ``base.ranges``; across a mass range or an arm's workspace, the check pairs.
    """
    return plant_of(problem, box_points=5 if problem.base.ranges is not None else None, checks=True)


def check_plant(problem: Problem, plant: Plant) -> Plant | None:
    """The judge's models (:func:`certificate_plant`) when they are more than ``plant``'s, the design's: a grid over
    ``base.ranges``, across a mass range or an arm's workspace; else None (the design's models are the judge's).
    """
    if problem.base.ranges is None and not plant.mass_range and len(plant.mass_checks) <= len(plant.mass_models):
        return None
    return certificate_plant(problem)


def _arm_plant(problem: Problem, common: dict, checks: bool) -> Plant:
    """The plant of an ``arm``: one mass model a design pose, the check poses the judge's (docs/theory.md section
    10)."""
    from synth.model.arm import arm_masses

    am = arm_masses(problem.manipulator)
    design = [float(v) for v in am.masses]
    extra = [float(v) for v in _check_list(am)[1][len(design) :]]
    follows = am.law_mass is None
    ref = design[0] if am.law_mass is None else float(am.law_mass)

    def pairs(masses):
        return tuple((mp if follows else ref, mp) for mp in masses)

    lo, hi = min(design + extra), max(design + extra)
    plant = Plant(
        m=ref,
        mass_range=(lo, hi) if lo < hi else None,
        mass_models=pairs(design),
        mass_checks=pairs(design + extra),
        law_follows_mass=follows,
        **common,
    )
    return plant.with_mass_pairs(plant.mass_checks) if checks else plant


def arm_check_list(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """The poses [rad] and masses along the normal [kg] of an arm problem's judge, in the order of
    :attr:`Plant.mass_checks`.

    The design poses, then the check poses whose mass is not among theirs.
    """
    from synth.model.arm import arm_masses

    return _check_list(arm_masses(problem.manipulator))


def _check_list(am) -> tuple[np.ndarray, np.ndarray]:
    design = [float(v) for v in am.masses]
    keep = [i for i, v in enumerate(am.check_masses) if float(v) not in design]
    poses = np.vstack([am.poses, am.check_poses[keep]]) if keep else np.asarray(am.poses, dtype=float)
    return poses, np.r_[np.asarray(am.masses, dtype=float), np.asarray(am.check_masses, dtype=float)[keep]]


def filter_time_constant(coefficient: float, sample_time: float) -> float:
    """``tau = -Ts/ln(1 - c)`` [s]: the continuous lag ``1/(tau s + 1)`` equivalent to the force sensor's smoothing
    ``c z/(z - (1 - c))`` (0 for ``c = 1``)."""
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
