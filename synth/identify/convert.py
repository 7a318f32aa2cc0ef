"""From a fitted mode to the base model's ``{mass, damping, stiffness}`` (docs/theory.md section 12).

A driving-point receptance of lightly coupled modes is ``G_b(s) = sum A_i / (s^2 + 2 zeta_i w_i s + w_i^2)``
with real modal constants ``A_i`` [1/kg]; the base model's mode ``1/(m s^2 + b s + k)`` is the same
term with ``m = 1/A_i``, ``k = m w_i^2`` [N/m], ``b = 2 zeta_i w_i m`` [N s/m]. A mobility is
``s G_b`` and an accelerance ``s^2 G_b``: the same poles and the same constants ``A_i`` times
``s`` or ``s^2``, so the conversion is the same once the kind's power of ``s`` is divided out
(:func:`to_receptance`). Frequencies in rad/s.
"""

from __future__ import annotations

import numpy as np

from synth.errors import ProblemError
from synth.identify.measurement import KINDS

__all__ = ["to_receptance", "from_receptance", "base_mode", "window_corrected"]


def to_receptance(w: np.ndarray, frf: np.ndarray, kind: str) -> np.ndarray:
    """The receptance [m/N] of an FRF of ``kind`` at ``w`` [rad/s]: ``frf / (j w)^p``, p = 0, 1, 2."""
    return np.asarray(frf) / (1j * np.asarray(w, dtype=float)) ** KINDS[kind]


def from_receptance(w: np.ndarray, receptance: np.ndarray, kind: str) -> np.ndarray:
    """The FRF of ``kind`` of a receptance at ``w`` [rad/s]: ``G (j w)^p``."""
    return np.asarray(receptance) * (1j * np.asarray(w, dtype=float)) ** KINDS[kind]


def window_corrected(w_n: float, zeta: float, decay: float) -> float:
    """The damping ratio with an exponential window's ``decay = 1/tau_w`` [1/s] taken off ``zeta w_n``.

    A window ``e^{-t/tau_w}`` on the response moves every pole by ``-1/tau_w``: the measured
    ``zeta_m w_m`` is ``zeta w_n + 1/tau_w`` with ``w_m^2 = w_n^2 + 2 zeta w_n / tau_w + 1/tau_w^2``
    (the damped frequency is unchanged). Returns the ``zeta`` of the unwindowed mode for the
    measured pole's ``w_n`` [rad/s] and ``zeta``.
    """
    if decay == 0.0:
        return zeta
    sigma = zeta * w_n - decay
    damped = w_n * np.sqrt(max(0.0, 1.0 - zeta * zeta))
    return float(sigma / np.hypot(sigma, damped))


def base_mode(
    constant: float, w_n: float, zeta: float, *, where: str = "", index: int = 0
) -> tuple[float, float, float]:
    """``(mass [kg], damping [N s/m], stiffness [N/m])`` of the mode ``constant / (s^2 + 2 zeta w_n s + w_n^2)``.

    Raises
    ------
    ProblemError
        When the constant is not positive (a negative modal mass: the data are not a
        driving point, or the sign of force or response is reversed).
    """
    if not (np.isfinite(constant) and constant > 0.0):
        raise ProblemError(
            where,
            f"mode {index + 1} at {w_n:.4g} rad/s comes out with a negative modal mass "
            f"({1.0 / constant if constant else float('inf'):.4g} kg)",
            "give the driving-point FRF (response at the force's point and direction) "
            "with the sign of force and response as measured",
        )
    m = 1.0 / constant
    return m, 2.0 * zeta * w_n * m, m * w_n * w_n
