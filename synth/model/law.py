"""The control law as it runs, and its discretisation.

Both schemes are implemented in one form (MATH.md section 7):

    F = H(s) F_e + kp (X_0 - X_r) - kd V_r

with ``X_r = X - X_b`` the measured relative position [m], ``V_r`` its measured
velocity [m/s], ``X_0`` the set-point [m] and ``H`` biproper:

- position scheme: ``H = G_s G_f = (m s^2 + G_s) G_d / Q - 1``, ``(kp, kd)`` the servo gains;
- force scheme: ``H = (m/m_d)/Q - 1``, ``(kp, kd) = (m/m_d)(k_d, b_d)``.

The sampled law (:func:`discrete_law`) discretises ``H`` with
:mod:`synth.model.sections` at the prewarp of :func:`prewarp_rule`, the one rule the
sampled certificate, the runtimes and every export follow.

Polynomials are in descending powers of s (continuous) or of z (discrete).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.errors import ProblemError
from synth.model.cplx import Cplx
from synth.model.loop import Design, Plant, force_path_polys, poly_eval
from synth.model.plant import filter_time_constant
from synth.model.sections import discretise, to_sos, tustin_gain
from synth.problem.kinds import Method, Scheme

__all__ = [
    "force_path",
    "force_path_values",
    "feedback_gains",
    "discretise",
    "prewarp_rule",
    "tustin_gain",
    "filter_time_constant",
    "characteristic_value",
    "DiscreteLaw",
    "discrete_law",
    "runtime_law",
]


def force_path(plant: Plant, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the biproper force-path block ``H(s)`` (:func:`synth.model.loop.force_path_polys`)."""
    return force_path_polys(plant, design)


def force_path_values(plant: Plant, scheme: str, sections, kp, kd, s: Cplx) -> tuple[Cplx, Cplx]:
    """Numerator and denominator of ``H`` (:func:`force_path`) evaluated at ``s``, over :class:`Cplx`.

    ``sections`` are the filter's ``(num, den)`` coefficients (numbers or CasADi
    expressions), ``kp``, ``kd`` the servo gains (ignored by the force scheme);
    the same polynomials as :func:`force_path`, so CasADi graphs and NumPy
    values agree with the law that runs.
    """
    nq = dq = Cplx.lift(1.0)
    for num, den in sections:
        nq, dq = nq * poly_eval(num, s), dq * poly_eval(den, s)
    if scheme == Scheme.POSITION:
        zd = (plant.md * s + plant.bd) * s + plant.kd
        return (plant.m * s * s + kd * s + kp) * dq - zd * nq, zd * nq
    return (plant.m / plant.md) * dq - nq, nq


def feedback_gains(plant: Plant, design: Design) -> tuple[float, float]:
    """Gains ``(kp, kd)`` [N/m, N s/m] on the measured relative position and velocity."""
    if design.scheme == Scheme.POSITION:
        return float(design.kp), float(design.kd)
    r = plant.m / plant.md
    return r * plant.kd, r * plant.bd


def prewarp_rule(plant: Plant, sample_time: float, method: str, prewarp: float | None) -> float | None:
    """The prewarp frequency [rad/s] the force path is discretised with (None: none).

    Tustin with no ``prewarp`` given: the first base mode, unless it is not below
    half the Nyquist frequency ``pi/Ts``; ZOH: none.

    Raises
    ------
    ProblemError
        When an explicit ``prewarp`` is not below the Nyquist frequency ``pi/Ts``.
    """
    nyquist = math.pi / sample_time
    if method != Method.TUSTIN:
        return None
    if prewarp is None:
        return float(plant.first_mode) if plant.first_mode < 0.5 * nyquist else None
    if prewarp >= nyquist:
        raise ProblemError(
            "runtime.prewarp", f"{prewarp:g} rad/s is not below the Nyquist frequency pi/Ts = {nyquist:.6g} rad/s", "give a lower prewarp frequency or a shorter sample_time"
        )
    return float(prewarp)


def characteristic_value(plant: Plant, scheme: str, sections, kp, kd, s: Cplx, zd_pow: Cplx, responses) -> Cplx:
    """The sampled loop's characteristic polynomial at ``z``, up to design-independent factors.

    With ``H = N/D`` (:func:`force_path_values` at ``s = k (z - 1)/(z + 1)``, the
    Tustin point of ``z``), ``zd_pow = z^d`` (``d`` samples of delay) and
    ``responses = (P_x, P_v, P_f)`` the plant-and-wall responses at ``z`` from the
    held force to the sampled relative position, relative velocity and the force
    H reads (:func:`synth.criteria.sampled.loop_responses`),

        ``D (z^d + kp P_x + kd P_v) - N P_f = a(z) / ((z + 1)^n A(z) c0)``,

    ``a`` the closed-loop characteristic polynomial (MATH.md section 7), ``A``
    the plant's, ``n`` the degree of ``H`` and ``c0 > 0`` a constant of the
    design. ``kp``, ``kd`` are the feedback gains (:func:`feedback_gains`).
    """
    num, den = force_path_values(plant, scheme, sections, kp, kd, s)
    px, pv, pf = responses
    g = feedback_gains(plant, Design(scheme)) if scheme == Scheme.FORCE else (kp, kd)
    return den * (zd_pow + g[0] * px + g[1] * pv) - num * pf


@dataclass(frozen=True)
class DiscreteLaw:
    """The sampled controller exactly as it runs.

    ``F[k] = H(z) F_e[k] + kp (X_0[k] - X_r[k]) - kd V_r[k]``, applied
    ``delay_samples`` samples later through a zero-order hold. ``num``/``den``
    are ``H(z)`` in descending powers of z with ``den[0] == 1``. ``sos`` is the
    same ``H(z)`` as second-order sections ``[b0 b1 b2 1 a1 a2]`` factored from the
    continuous poles and zeros (:func:`synth.model.sections.to_sos`), not from
    ``num``/``den``, whose roots lose digits as they crowd around ``z = 1``; it is
    the realisation the exported runtimes run.
    """

    sample_time: float
    delay_samples: int
    method: str
    prewarp: float | None
    num: np.ndarray
    den: np.ndarray
    kp: float
    kd: float
    sos: np.ndarray | None = None
    #: the force sensor's smoothing coefficient c (``f[k] = f[k-1] + c (F_e[k] - f[k-1])``, ahead of H), None when none
    force_filter: float | None = None


def discrete_law(
    plant: Plant, design: Design, *, sample_time: float, delay_samples: int = 1, method: str = "tustin", prewarp: float | None = None, force_filter: float | None = None
) -> DiscreteLaw:
    """Discretise the force path of ``design`` (Tustin prewarped at the first base mode by default).

    Parameters
    ----------
    sample_time : float
        [s].
    prewarp : float, optional
        [rad/s]; None means the first base mode for Tustin (or no prewarp when
        that mode is above half the Nyquist frequency), ignored for ZOH
        (:func:`prewarp_rule`).
    force_filter : float, optional
        The smoothing coefficient ``c`` in (0, 1] of the measured force
        (``runtime.force_filter.coefficient``); None or 1 means none.

    Raises
    ------
    ProblemError
        When an explicit ``prewarp`` is not below the Nyquist frequency ``pi/Ts``.
    """
    prewarp = prewarp_rule(plant, sample_time, method, prewarp)
    num, den = force_path(plant, design)
    nz, dz = discretise(num, den, sample_time, method=method, prewarp=prewarp)
    sos = to_sos(num, den, sample_time, method=method, prewarp=prewarp)
    kp, kd = feedback_gains(plant, design)
    ff = None if force_filter is None or force_filter >= 1.0 else float(force_filter)
    return DiscreteLaw(float(sample_time), int(delay_samples), method, None if prewarp is None else float(prewarp), nz, dz, kp, kd, sos, ff)


def runtime_law(plant: Plant, design: Design, runtime) -> DiscreteLaw:
    """:func:`discrete_law` at the settings of ``runtime`` (a :class:`synth.problem.spec.Runtime`), its force filter included."""
    ff = runtime.force_filter
    return discrete_law(
        plant,
        design,
        sample_time=runtime.sample_time,
        delay_samples=runtime.delay_samples,
        method=runtime.method,
        prewarp=runtime.prewarp,
        force_filter=None if ff is None else ff.coefficient,
    )
