"""The identified modes' uncertainty: intervals per mode and the factor gamma (docs/theory.md sections 4, 12).

Stated rules, in SI units and rad/s:

- the *relative residual* ``eps`` is the RMS of ``|H - H_fit|`` over the RMS of ``|H|`` on the band's
  lines where the coherence is good (at least :data:`COHERENCE_GOOD`);
- natural frequency: from the lowest to the highest stable pole of the mode over the model
  orders, widened by ``eps zeta`` of the frequency on each side (a resonance's frequency is
  known to about its half-power width times the magnitude error);
- damping ratio and modal mass: from the lowest to the highest over the model orders (the mass
  by LSFD with that order's pole), widened by ``2 eps`` (relative) on each side;
- stiffness ``k = m w^2`` and damping ``b = 2 zeta w m`` over those intervals (their extremes
  are at the intervals' ends);
- ``uncertainty_factor`` gamma: the largest ``|H|/|H_fit|`` on the good lines where the fitted
  receptance is at least :data:`GAMMA_LEVEL` of its peak, at least 1, so that ``gamma |G_fit|``
  bounds the data where the base's compliance matters; below that level the data check
  (:mod:`synth.criteria.measured`) judges the design on the measured FRF itself.

The problem's box allows at most ``synth.problem.limits.MAX_FREE_PARAMETERS`` uncertain
parameters: when three per mode are more, the masses are fixed at their estimates (the peak
of a mode is set by its damping and frequency), then the stiffnesses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.problem import limits

__all__ = ["COHERENCE_GOOD", "GAMMA_LEVEL", "ModeRanges", "relative_residual", "gamma_of", "mode_ranges", "box_of"]

#: coherence at or above which a frequency line is trusted
COHERENCE_GOOD = 0.9
#: gamma covers the lines where the fitted receptance is at least this fraction of its peak
GAMMA_LEVEL = 0.1


@dataclass(frozen=True)
class ModeRanges:
    """Intervals ``(lo, hi)`` of one mode: natural frequency [rad/s], damping ratio, modal mass [kg]."""

    w: tuple[float, float]
    zeta: tuple[float, float]
    mass: tuple[float, float]

    def stiffness(self) -> tuple[float, float]:
        return self.mass[0] * self.w[0] ** 2, self.mass[1] * self.w[1] ** 2

    def damping(self) -> tuple[float, float]:
        return 2 * self.zeta[0] * self.w[0] * self.mass[0], 2 * self.zeta[1] * self.w[1] * self.mass[1]


def relative_residual(data: np.ndarray, fitted: np.ndarray) -> float:
    """``RMS|data - fitted| / RMS|data|`` over the given lines."""
    return float(np.sqrt(np.mean(np.abs(data - fitted) ** 2) / np.mean(np.abs(data) ** 2)))


def gamma_of(data: np.ndarray, fitted: np.ndarray, receptance: np.ndarray) -> float:
    """The smallest gamma >= 1 with ``|data| <= gamma |fitted|``.

    Over the lines where ``|receptance|`` (the fit's) is at least :data:`GAMMA_LEVEL` of its peak.
    """
    rec = np.abs(receptance)
    keep = rec >= GAMMA_LEVEL * np.max(rec)
    return float(max(1.0, np.max(np.abs(data[keep]) / np.maximum(np.abs(fitted[keep]), np.finfo(float).tiny))))


def mode_ranges(
    w_orders: np.ndarray, zeta_orders: np.ndarray, mass_orders: np.ndarray, zeta: float, eps: float
) -> ModeRanges:
    """The intervals of one mode from its values over the model orders and the residual ``eps`` (module docstring)."""
    dw = eps * zeta
    return ModeRanges(
        (float(np.min(w_orders)) * (1 - dw), float(np.max(w_orders)) * (1 + dw)),
        (float(np.min(zeta_orders)) * (1 - 2 * eps), float(np.max(zeta_orders)) * (1 + 2 * eps)),
        (float(np.min(mass_orders)) * (1 - 2 * eps), float(np.max(mass_orders)) * (1 + 2 * eps)),
    )


def box_of(ranges: list[ModeRanges], estimates: list[tuple[float, float, float]]) -> tuple[list[dict], str]:
    """``base.ranges`` entries (``{mass, damping, stiffness}`` each ``{min, max}``) and which parameters were fixed.

    ``estimates``: each mode's ``(mass, damping, stiffness)``. Fixed parameters take the estimate;
    the others their whole intervals of :class:`ModeRanges` (over the mass's interval too, so a
    free parameter's interval still holds its true value when the mass is fixed).
    """
    free_per_mode = limits.MAX_FREE_PARAMETERS // max(1, len(ranges))
    keep = ("damping", "stiffness", "mass")[: min(3, free_per_mode)]
    out = []
    for r, (m, b, k) in zip(ranges, estimates):
        entry = {
            "mass": r.mass if "mass" in keep else (m, m),
            "damping": r.damping() if "damping" in keep else (b, b),
            "stiffness": r.stiffness() if "stiffness" in keep else (k, k),
        }
        out.append({key: {"min": float(lo), "max": float(hi)} for key, (lo, hi) in entry.items()})
    fixed = [p for p in ("mass", "stiffness", "damping") if p not in keep]
    return out, ("none" if not fixed else " and ".join(fixed) + " fixed at the estimates")
