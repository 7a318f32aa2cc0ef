"""The control law as it runs, and its discretisation.

Both schemes are implemented in one form (docs/theory.md section 7):

    F = H(s) F_e + kp (X_0 - X_r) - kd V_r

with ``X_r = X - X_b`` the measured relative position [m], ``V_r`` its measured
velocity [m/s], ``X_0`` the set-point [m] and ``H`` biproper:

- position scheme: ``H = G_s G_f = (m s^2 + G_s) G_d / Q - 1``, ``(kp, kd)`` the servo gains;
- force scheme: ``H = (m/m_d)/Q - 1``, ``(kp, kd) = (m/m_d)(k_d, b_d)``.

Both are affine in the law's mass ``m`` [kg]: ``H = m H_a - 1``, ``kp = m kp_a``,
``kd = m kd_a``, with the mass-free parts the law built for 1 kg
(:func:`mass_free_parts`). A law whose mass is a runtime input (the arm's mass
along the contact normal at the current pose) runs those parts and scales them
(:class:`MassFreeLaw`, :func:`mass_free_law`).

The sampled law (:func:`discrete_law`) discretises ``H`` with
:mod:`synth.model.sections` at the prewarp of :func:`prewarp_rule`, the one rule the
sampled certificate, the runtimes and every export follow.

Polynomials are in descending powers of s (continuous) or of z (discrete).

Terms: *certificate*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from synth.errors import DesignError, ProblemError
from synth.model.cplx import Cplx
from synth.model.design import Design
from synth.model.loop import force_path_polys, poly_eval
from synth.model.plant import Plant, filter_time_constant
from synth.model.sections import discretise, to_sos, tustin_gain
from synth.model.stock_law import StockDesign, StockLaw, stock_law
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
    "MassFreeLaw",
    "MASS_FREE_LAW",
    "mass_free_parts",
    "mass_free_law",
]


def force_path(plant: Plant, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the biproper force-path block ``H(s)``
    (:func:`synth.model.loop.force_path_polys`)."""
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
            "runtime.prewarp",
            f"{prewarp:g} rad/s is not below the Nyquist frequency pi/Ts = {nyquist:.6g} rad/s",
            "give a lower prewarp frequency or a shorter sample_time",
        )
    return float(prewarp)


def characteristic_value(plant: Plant, scheme: str, sections, kp, kd, s: Cplx, zd_pow: Cplx, responses) -> Cplx:
    """The sampled loop's characteristic polynomial at ``z``, up to design-independent factors.

    With ``H = N/D`` (:func:`force_path_values` at ``s = k (z - 1)/(z + 1)``, the
    Tustin point of ``z``), ``zd_pow = z^d`` (``d`` samples of delay) and
    ``responses = (P_x, P_v, P_f)`` the plant-and-wall responses at ``z`` from the
    held force to the sampled relative position, relative velocity and the force
    H reads (:func:`synth.model.closed_loop.loop_responses`),

        ``D (z^d + kp P_x + kd P_v) - N P_f = a(z) / ((z + 1)^n A(z) c0)``,

    ``a`` the closed-loop characteristic polynomial (docs/theory.md section 7), ``A``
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
    #: the same law per unit mass, for a runtime that takes the law's mass as an input; None: the mass is fixed
    mass_free: "MassFreeLaw | None" = None


def discrete_law(
    plant: Plant,
    design: Design,
    *,
    sample_time: float,
    delay_samples: int = 1,
    method: str = "tustin",
    prewarp: float | None = None,
    force_filter: float | None = None,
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
    return DiscreteLaw(
        float(sample_time),
        int(delay_samples),
        method,
        None if prewarp is None else float(prewarp),
        nz,
        dz,
        kp,
        kd,
        sos,
        ff,
    )


def runtime_law(plant: Plant, design: Design, runtime) -> DiscreteLaw | StockLaw:
    """:func:`discrete_law` at the settings of ``runtime`` (a :class:`synth.problem.spec.Runtime`), its force filter
    included.

    A stock design (:class:`synth.model.stock_law.StockDesign`) gives its :class:`~synth.model.stock_law.StockLaw`.
    """
    if isinstance(design, StockDesign):
        return stock_law(design, delay_samples=runtime.delay_samples)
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


#: The sampled law of a runtime that takes the law's mass ``m[k]`` [kg] as an input.
MASS_FREE_LAW = "F[k] = m[k] (H_a(z) f[k] + kp_a (x_set[k] - x_rel[k]) - kd_a v_rel[k]) - f[k]"


@dataclass(frozen=True)
class MassFreeLaw:
    """The sampled law per unit of the law's mass: :data:`MASS_FREE_LAW`.

    With ``m[k] = m`` for every k it is the :class:`DiscreteLaw` built with the mass
    ``m``, ``H(z) = m H_a(z) - 1``, ``(kp, kd) = m (kp_a, kd_a)``, to rounding.
    ``num``/``den`` are ``H_a(z)`` (descending powers of z, ``den[0] == 1``), ``sos``
    the same as sections ``[b0 b1 b2 1 a1 a2]`` (:func:`synth.model.sections.to_sos`),
    ``continuous`` ``H_a(s)``; ``kp`` [N/(m kg)] and ``kd`` [N s/(m kg)] the gains per
    kilogram. ``nominal_mass`` [kg] is the mass the design was built with, the one a
    runtime uses until it reads a good one; ``mass_range`` ``(min, max)`` [kg] the
    masses the design was verified for, outside which a runtime does not use a reading.
    """

    num: np.ndarray
    den: np.ndarray
    sos: np.ndarray
    continuous: tuple[np.ndarray, np.ndarray]
    kp: float
    kd: float
    nominal_mass: float
    mass_range: tuple[float, float]


def mass_free_parts(plant: Plant, design: Design) -> tuple[tuple[np.ndarray, np.ndarray], tuple[float, float]]:
    """``((num, den), (kp_a, kd_a))``: ``H_a(s) = (H(s) + 1)/m`` and the gains per kilogram.

    They are the law built for ``m = 1`` kg (the position servo's gains divided by
    the law's mass ``plant.m``), with 1 added to its force path:
    ``H_a = (s^2 + G_s/m) G_d/Q`` (position), ``1/(m_d Q)`` (force).
    """
    unit = replace(plant, m=1.0, m_plant=None, mass_range=None)
    per_kg = Design(
        design.scheme,
        design.kp / plant.m,
        design.kd / plant.m,
        design.sections,
        design.alpha,
        design.structure,
        described=design.described,
    )
    num, den = force_path(unit, per_kg)
    return (np.polyadd(num, den), den), feedback_gains(unit, per_kg)


def mass_free_law(plant: Plant, design: Design, law: DiscreteLaw, mass_range: tuple[float, float]) -> MassFreeLaw:
    """The law of ``design`` per unit mass, sampled as ``law`` (its :func:`discrete_law`) is.

    Parameters
    ----------
    mass_range : (float, float)
        ``(min, max)`` [kg] of the masses the design holds at, ``0 < min <= plant.m <= max``.

    Raises
    ------
    DesignError
        When ``mass_range`` is not two positive finite masses around ``plant.m``, the nominal mass.
    """
    lo, hi = (float(v) for v in mass_range)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= plant.m <= hi):
        raise DesignError(
            f"mass range [{lo!r}, {hi!r}] kg is not two positive finite masses around the law's mass {plant.m!r} kg; "
            "give the range of the arm's mass along the normal over the poses the design holds at"
        )
    (num, den), (kp, kd) = mass_free_parts(plant, design)
    nz, dz = discretise(num, den, law.sample_time, method=law.method, prewarp=law.prewarp)
    sos = to_sos(num, den, law.sample_time, method=law.method, prewarp=law.prewarp)
    return MassFreeLaw(nz, dz, sos, (num, den), float(kp), float(kd), float(plant.m), (lo, hi))
