"""The ``discrete`` section of ``controller.json``: the sampled controller every runtime runs.

``discrete`` records the sampled controller (docs/theory.md section 7): the settings
(``sample_time`` [s], ``method``, ``prewarp`` [rad/s], ``delay_samples``), and per
block its discrete transfer function (``num``/``den``, descending powers of z), its
second-order sections (``sos``, SciPy layout ``[b0 b1 b2 a0 a1 a2]``) and its state
space (``A``, ``B``, ``C``, ``D``, the sections in cascade, direct form II transposed):

- ``filter``: ``Q(z)``;
- ``prefilter``: ``G_f(z)`` (position scheme) or the force feed-forward (force scheme),
  for a runtime that implements the seed's structure ``F = G_s (G_f F_e - x_rel)``;
- ``servo``: ``kp`` [N/m] and ``kd`` [N s/m] on the measured relative position and the
  measured relative velocity (no derivative filter, nothing to discretise);
- ``force_path``: ``H(z)``, the block the exported runtimes run,
  ``F[k] = H(z) F_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]``;
- ``mass_input`` (only for a law whose mass is a runtime input, :func:`mass_is_input`):
  the law per unit mass (:class:`synth.model.law.MassFreeLaw`), ``H_a(z)`` as a block,
  ``kp_a``, ``kd_a``, the nominal mass and the range of masses [kg] a runtime may use;
  ``force_path`` and ``servo`` are then the law at the nominal mass.

Terms: *seed*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from synth.errors import DesignError
from synth.model.design import Design
from synth.model.discretise import DiscreteBlock, DiscreteController, discretise_block, discretise_design
from synth.model.law import MASS_FREE_LAW, MassFreeLaw, mass_free_law
from synth.model.plant import Plant, plant_of
from synth.problem.kinds import Method, Scheme
from synth.problem.spec import Problem

__all__ = [
    "LAW",
    "SIGN",
    "REALISATION",
    "MASS_SOURCE",
    "MASS_FAULT",
    "mass_is_input",
    "discrete_section",
    "discrete_for",
]

#: The sampled law every exported runtime implements.
LAW = (
    "F[k] = H(z) f[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k], f[k] = f[k-1] + c (F_e[k] - f[k-1]) (f = F_e "
    "without force_filter), then |F[k]| <= output_limit and |F[k] - F[k-1]| <= rate_limit sample_time"
)
#: The sign of the measured force every runtime expects.
SIGN = (
    "F_e is the force the environment exerts on the arm along the contact normal X, X pointing from the robot "
    "into the environment (m s^2 X = F + F_e): a wall the tool presses into pushes back, F_e < 0"
)
#: How the runtimes realise ``H(z)``.
REALISATION = "force_path.sos in cascade, each section in direct form II transposed"
#: Where a runtime that takes the mass reads it, each sample.
MASS_SOURCE = (
    "m[k] [kg]: the arm's mass along the contact normal n at the current pose q, m_n = 1/(n^T J(q) M(q)^-1 J(q)^T n) "
    "with the tangential directions free, n^T (J(q) M(q)^-1 J(q)^T)^-1 n when a stiff tangential impedance holds them"
)
#: What a runtime that takes the mass does with a mass it cannot use.
MASS_FAULT = (
    "a non-finite or non-positive mass, or one outside mass_range, is not used: the runtime keeps the last good mass "
    "(nominal_mass after a reset) and sets the mass flag until reset"
)


def mass_is_input(problem: Problem) -> bool:
    """Whether the law of ``problem`` takes its mass as a runtime input (``manipulator.law_mass: pose``)."""
    return bool(getattr(problem.manipulator, "law_mass_is_pose", False))


def _f(x) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise DesignError(
            f"the sampled controller has a non-finite coefficient ({x!r}); "
            "check the sample time and the prewarp frequency"
        )
    return x


def _vec(a) -> list[float]:
    return [_f(v) for v in np.asarray(a, dtype=float).ravel()]


def _mat(a) -> list[list[float]]:
    a = np.atleast_2d(np.asarray(a, dtype=float))
    return [_vec(row) for row in a]


def _block(b: DiscreteBlock) -> dict:
    return {
        "num": _vec(b.num),
        "den": _vec(b.den),
        "sos": _mat(b.sos) if b.sos.size else [],
        "state_space": {
            "A": _mat(b.A) if b.A.size else [],
            "B": _mat(b.B) if b.B.size else [],
            "C": _mat(b.C) if b.C.size else [],
            "D": _mat(b.D),
        },
        "continuous": {"num": _vec(b.continuous[0]), "den": _vec(b.continuous[1])},
    }


def _mass_input(ctrl: DiscreteController, law: MassFreeLaw) -> dict:
    h = _block(
        discretise_block(*law.continuous, ctrl.sample_time, method=ctrl.method, prewarp=ctrl.prewarp, sos=law.sos)
    )
    h["form"] = (
        "H_a = (H + 1)/m = (s^2 + G_s/m) G_d / Q" if ctrl.scheme == Scheme.POSITION else "H_a = (H + 1)/m = 1/(m_d Q)"
    )
    return {
        "law": MASS_FREE_LAW,
        "mass": MASS_SOURCE,
        "nominal_mass": _f(law.nominal_mass),
        "mass_range": _vec(law.mass_range),
        "force_path": h,
        "servo": {"kp": _f(law.kp), "kd": _f(law.kd), "form": "m[k] (kp_a (x_set - x_rel) - kd_a v_rel)"},
        "units": {"m": "kg", "nominal_mass": "kg", "mass_range": "kg", "kp": "N/(m kg)", "kd": "N s/(m kg)"},
        "fault": MASS_FAULT,
    }


def discrete_section(ctrl: DiscreteController) -> dict:
    """The ``discrete`` section of ``controller.json`` for a discretised controller (with ``mass_input`` when its law
    has one)."""
    pre = _block(ctrl.prefilter)
    pre["kind"] = "G_f" if ctrl.scheme == Scheme.POSITION else "force_feedforward"
    h = _block(ctrl.force_path)
    h["form"] = "H = (m s^2 + G_s) G_d / Q - 1" if ctrl.scheme == Scheme.POSITION else "H = (m/m_d)/Q - 1"
    return {
        "sample_time": _f(ctrl.sample_time),
        "method": ctrl.method,
        "prewarp": None if ctrl.prewarp is None else _f(ctrl.prewarp),
        "delay_samples": int(ctrl.delay_samples),
        "law": LAW,
        "realisation": REALISATION,
        "units": {
            "F": "N",
            "F_e": "N",
            "x_rel": "m",
            "v_rel": "m/s",
            "x_set": "m",
            "output_limit": "N",
            "rate_limit": "N/s",
        },
        "f_e_sign": SIGN,
        "force_filter": None if ctrl.force_filter is None else {"coefficient": _f(ctrl.force_filter)},
        "output_limit": None if ctrl.output_limit is None else _f(ctrl.output_limit),
        "rate_limit": None if ctrl.rate_limit is None else _f(ctrl.rate_limit),
        "fault": "a non-finite input, state or command holds the last good command and sets the fault flag until reset",
        "filter": _block(ctrl.filter),
        "prefilter": pre,
        "servo": {
            "kp": _f(ctrl.kp),
            "kd": _f(ctrl.kd),
            "velocity": ctrl.velocity,
            "form": "kp (x_set - x_rel) - kd v_rel",
            "discretisation": "none: the gains act on the sampled relative position x_rel = x "
            "- x_b and the measured relative velocity v_rel",
        },
        "force_path": h,
    } | ({} if ctrl.law.mass_free is None else {"mass_input": _mass_input(ctrl, ctrl.law.mass_free)})


def discrete_for(
    problem: Problem,
    design: Design,
    *,
    plant: Plant | None = None,
    sample_time: float | None = None,
    method: str | None = None,
    prewarp: float | None = None,
    mass_input: bool | None = None,
    mass_range: tuple[float, float] | None = None,
) -> DiscreteController:
    """Discretise ``design`` with the problem's ``runtime`` settings, each overridable.

    Parameters
    ----------
    sample_time : float, optional
        [s]; default ``runtime.sample_time``.
    method : {"tustin", "zoh"}, optional
        Default ``runtime.method``.
    prewarp : float, optional
        [rad/s]; default ``runtime.prewarp``, or the first base mode when that is unset and below half the Nyquist
        frequency (synth.model.law.prewarp_rule).
    mass_input : bool, optional
        Whether the law takes its mass as a runtime input; default :func:`mass_is_input`.
        When it does, ``law.mass_free`` holds the law per unit mass.
    mass_range : (float, float), optional
        ``(min, max)`` [kg] of the masses the design was verified for, the ones a runtime
        may use; default the range of the masses the problem's models cover (an arm's poses).
    """
    rt = problem.runtime
    plant = plant_of(problem) if plant is None else plant
    method = rt.method if method is None else method
    prewarp = rt.prewarp if prewarp is None else prewarp
    ctrl = discretise_design(
        plant,
        design,
        sample_time=rt.sample_time if sample_time is None else sample_time,
        method=method,
        prewarp=prewarp if method == Method.TUSTIN else None,
        delay_samples=rt.delay_samples,
        force_filter=None if rt.force_filter is None else rt.force_filter.coefficient,
        output_limit=rt.output_limit,
        rate_limit=rt.rate_limit,
    )
    if not (mass_is_input(problem) if mass_input is None else mass_input):
        return ctrl
    held = plant.mass_range or (plant.mp, plant.mp)
    free = mass_free_law(plant, design, ctrl.law, held if mass_range is None else mass_range)
    return replace(ctrl, law=replace(ctrl.law, mass_free=free))
