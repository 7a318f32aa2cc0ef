"""The control law as it runs, and its discretisation.

Both schemes are implemented in one form (MATH.md section 7):

    F = H(s) F_e + kp (X_0 - X_r) - kd V_r

with ``X_r = X - X_b`` the measured relative position [m], ``V_r`` its measured
velocity [m/s], ``X_0`` the set-point [m] and ``H`` biproper:

- position scheme: ``H = G_s G_f = (m s^2 + G_s) G_d / Q - 1``, ``(kp, kd)`` the servo gains;
- force scheme: ``H = (m/m_d)/Q - 1``, ``(kp, kd) = (m/m_d)(k_d, b_d)``.

Polynomials are in descending powers of s (continuous) or of z (discrete).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.errors import ProblemError
from synth.model import Design, Plant, filter_polys

__all__ = ["force_path", "feedback_gains", "discretise", "DiscreteLaw", "discrete_law"]


def force_path(plant: Plant, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the biproper force-path block ``H(s)``."""
    nq, dq = filter_polys(design)
    if design.scheme == "position":
        gs = np.array([design.kd, design.kp])
        zd = np.array([plant.md, plant.bd, plant.kd])
        num = np.polysub(np.polymul(np.polyadd([plant.m, 0.0, 0.0], gs), dq), np.polymul(zd, nq))
        den = np.polymul(zd, nq)
    else:
        num = np.polysub(plant.m / plant.md * dq, nq)
        den = np.asarray(nq, dtype=float)
    return np.asarray(num, dtype=float), np.asarray(den, dtype=float)


def feedback_gains(plant: Plant, design: Design) -> tuple[float, float]:
    """Gains ``(kp, kd)`` [N/m, N s/m] on the measured relative position and velocity."""
    if design.scheme == "position":
        return float(design.kp), float(design.kd)
    r = plant.m / plant.md
    return r * plant.kd, r * plant.bd


def discretise(num, den, sample_time: float, *, method: str = "tustin", prewarp: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Discretise ``num/den`` at ``sample_time`` [s] with python-control.

    Parameters
    ----------
    method : {"tustin", "zoh"}
    prewarp : float, optional
        Frequency [rad/s] at which Tustin matches the continuous response exactly.

    Returns
    -------
    (numz, denz) : ndarray
        Coefficients in descending powers of z, ``denz[0] == 1``.
    """
    import control

    sys_c = control.tf(np.asarray(num, dtype=float), np.asarray(den, dtype=float))
    kwargs = {"prewarp_frequency": prewarp} if (method == "tustin" and prewarp is not None) else {}
    sys_d = control.sample_system(sys_c, sample_time, method=method, **kwargs)
    nz = np.asarray(sys_d.num[0][0], dtype=float)
    dz = np.asarray(sys_d.den[0][0], dtype=float)
    nz = np.concatenate([np.zeros(dz.size - nz.size), nz]) if nz.size < dz.size else nz
    return nz / dz[0], dz / dz[0]


@dataclass(frozen=True)
class DiscreteLaw:
    """The sampled controller exactly as it runs.

    ``F[k] = H(z) F_e[k] + kp (X_0[k] - X_r[k]) - kd V_r[k]``, applied
    ``delay_samples`` samples later through a zero-order hold. ``num``/``den``
    are ``H(z)`` in descending powers of z with ``den[0] == 1``. ``sos`` is the
    same ``H(z)`` as second-order sections ``[b0 b1 b2 1 a1 a2]`` factored from the
    continuous poles and zeros (:func:`synth.export.discrete.to_sos`), not from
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


def discrete_law(plant: Plant, design: Design, *, sample_time: float, delay_samples: int = 1, method: str = "tustin", prewarp: float | None = None) -> DiscreteLaw:
    """Discretise the force path of ``design`` (Tustin prewarped at the first base mode by default).

    Parameters
    ----------
    sample_time : float
        [s].
    prewarp : float, optional
        [rad/s]; None means the first base mode for Tustin (or no prewarp when
        that mode is above half the Nyquist frequency), ignored for ZOH.

    Raises
    ------
    ProblemError
        When an explicit ``prewarp`` is not below the Nyquist frequency ``pi/Ts``.
    """
    nyquist = math.pi / sample_time
    if method == "tustin" and prewarp is None:
        prewarp = plant.first_mode if plant.first_mode < 0.5 * nyquist else None
    elif method == "tustin" and prewarp >= nyquist:
        raise ProblemError(
            "runtime.prewarp", f"{prewarp:g} rad/s is not below the Nyquist frequency pi/Ts = {nyquist:.6g} rad/s", "give a lower prewarp frequency or a shorter sample_time"
        )
    if method != "tustin":
        prewarp = None
    num, den = force_path(plant, design)
    nz, dz = discretise(num, den, sample_time, method=method, prewarp=prewarp)
    from synth.export.discrete import to_sos

    sos = to_sos(num, den, sample_time, method=method, prewarp=prewarp)
    kp, kd = feedback_gains(plant, design)
    return DiscreteLaw(float(sample_time), int(delay_samples), method, None if prewarp is None else float(prewarp), nz, dz, kp, kd, sos)
