"""The curve no filter can go below: ``gamma max_i |delta_i/c|`` (docs/theory.md section 4).

``delta/c`` does not depend on the filter Q: it is ``B G_b`` for the position scheme
and ``K G_b / A`` for the force scheme, so the curve is a property of the plant and
the servo alone. This module gives the curve, its peak, and the largest servo scale at
which the peak stays below 1; :mod:`synth.criteria.bounds` says what they mean for a
problem (the report and its diagnosis); the figures draw the curve.

Frequencies in rad/s; servo gains in N/m and N s/m.
"""

from __future__ import annotations

import numpy as np

from synth.model.cplx import jw
from synth.model.loop import delta_over_c
from synth.model.plant import Plant, servo_gains

__all__ = ["bound_curve", "bound_peak", "alpha_below_one"]


def bound_curve(plant: Plant, w: np.ndarray, kp: float = 0.0, kd: float = 0.0) -> np.ndarray:
    """``gamma max_i |delta_i/c|`` at ``w`` [rad/s] for the servo gains ``kp`` [N/m] and ``kd`` [N s/m], worst over
    the plant's models (:func:`synth.model.loop.delta_over_c`).
    """
    s = jw(np.asarray(w, dtype=float))
    worst = np.zeros(np.shape(w))
    for p, modes in plant.models():
        g = plant.gain_scale(p.m)
        worst = np.maximum(worst, np.sqrt(delta_over_c(p, modes, s, kp * g, kd * g).abs2()))
    return plant.gamma * worst


def bound_peak(
    plant: Plant, kp: float, kd: float, lo: float, hi: float, nat: np.ndarray
) -> tuple[float, float, np.ndarray, np.ndarray]:
    """The peak of :func:`bound_curve` on ``[lo, hi]`` [rad/s] and where it is, and the curve on its grid.

    The grid has 400 points per decade plus the base's natural frequencies ``nat`` [rad/s]; a peak inside
    it is refined by a bounded scalar search between its neighbours. Returns ``(peak, at, w, b)``; a NaN of
    the curve counts as infinite.
    """
    from scipy.optimize import minimize_scalar  # heavy library: imported where it is used

    w = np.unique(np.concatenate([np.logspace(np.log10(lo), np.log10(hi), int(np.log10(hi / lo) * 400) + 1), nat]))
    with np.errstate(divide="ignore", invalid="ignore"):
        b = bound_curve(plant, w, kp, kd)
    b = np.where(np.isnan(b), np.inf, b)
    i = int(np.argmax(b))
    peak, at = float(b[i]), float(w[i])
    if np.isfinite(peak) and 0 < i < w.size - 1:
        found = minimize_scalar(
            lambda lw: -float(bound_curve(plant, np.array([np.exp(lw)]), kp, kd)[0]),
            bounds=(np.log(w[i - 1]), np.log(w[i + 1])),
            method="bounded",
            options={"xatol": 1e-10},
        )
        x, fun = found.x, found.fun
        if -fun > peak:
            peak, at = float(-fun), float(np.exp(x))
    return peak, at, w, b


def alpha_below_one(plant: Plant, lo: float, hi: float, nat: np.ndarray, alpha_hi: float) -> float | None:
    """The largest servo scale alpha ``<= alpha_hi`` (eq. 3.57's servo) at which :func:`bound_peak` on ``[lo, hi]``
    [rad/s] is below 1, by bisection on log alpha to a relative width of 1e-4; None when none is found within
    forty quarterings of ``alpha_hi``.
    """
    peak = lambda a: bound_peak(plant, *servo_gains(plant, a), lo, hi, nat)[0]  # noqa: E731
    a_lo = alpha_hi
    for _ in range(40):
        a_lo /= 4.0
        if peak(a_lo) < 1.0:
            break
    else:
        return None
    a_hi = a_lo * 4.0
    for _ in range(40):
        mid = np.sqrt(a_lo * a_hi)
        if peak(mid) < 1.0:
            a_lo = mid
        else:
            a_hi = mid
        if a_hi / a_lo < 1.0 + 1e-4:
            break
    return float(a_lo)
