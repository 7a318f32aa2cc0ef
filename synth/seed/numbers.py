"""The numbers behind the seed's figures: certificates of a design, the sampled loop's walls, step metrics, rounding.

Every number of ``numbers.json`` is rounded by :func:`round_numbers` to six
significant digits (infinite values are ``null``). Frequencies in rad/s, walls in
N/m, times in s.

Terms: *seed*, *certificate*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math

import numpy as np

from synth.criteria.certify import certify
from synth.criteria.sampled_loop import check_sampled
from synth.model.loop import admittance_polys
from synth.synthesis.objective import band_of, objective_value

__all__ = [
    "crossing_list",
    "design_numbers",
    "first_above",
    "intervals",
    "rightmost_pole",
    "round_numbers",
    "sampled_numbers",
    "step_metrics",
]


def round_numbers(value, digits: int = 6):
    """``value`` with every float rounded to ``digits`` significant digits (non-finite to None)."""
    if isinstance(value, dict):
        return {str(k): round_numbers(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [round_numbers(v, digits) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if not math.isfinite(x):
            return None
        return float(f"{x:.{digits}g}")
    return value


def intervals(pairs):
    """``[[lo, hi], ...]`` as plain floats."""
    return [[float(a), float(b)] for a, b in pairs]


def crossing_list(cross):
    """Each crossing of the negative real axis as ``{w [rad/s], T [m/N], wall_stiffness [N/m]}``."""
    return [{"w": c.w, "T": c.value, "wall_stiffness": c.wall_stiffness} for c in cross]


def first_above(w, ratio):
    """First frequency where ``ratio`` rises through 1, by linear interpolation (None if never)."""
    idx = np.nonzero((ratio[:-1] < 1.0) & (ratio[1:] >= 1.0))[0]
    if idx.size == 0:
        return None
    i = idx[0]
    return float(w[i] + (1.0 - ratio[i]) * (w[i + 1] - w[i]) / (ratio[i + 1] - ratio[i]))


def step_metrics(t, y):
    """Final value, peak, overshoot [%] and 2 % settling time [s] of a step response ``y`` over ``t``."""
    final = float(y[-1])
    peak = float(np.max(y))
    outside = np.nonzero(np.abs(y - final) > 0.02 * abs(final))[0]
    settle = (
        float(t[outside[-1] + 1])
        if outside.size and outside[-1] + 1 < t.size
        else (0.0 if not outside.size else float("inf"))
    )
    return {
        "final": final,
        "peak": peak,
        "overshoot_percent": 100.0 * (peak - final) / final,
        "settling_time_2pc": settle,
    }


def rightmost_pole(plant, modes, design, wall):
    """[1/s] Real part of the rightmost pole of the linear loop against a wall ``wall`` [N/m]."""
    num, den = admittance_polys(plant, modes, design)
    return float(np.max(np.roots(np.polyadd(den, wall * num)).real))


def sampled_numbers(plant, design, runtime):
    """The sampled loop's walls (:func:`synth.criteria.sampled_loop.check_sampled`): its stable range, intervals and
    summary."""
    rep = check_sampled(plant, design, runtime)
    swr = rep.stable_wall_range
    return {
        "stable_wall_range": None if swr is None else [float(swr[0]), float(swr[1])],
        "stable_walls": intervals(rep.stable_walls),
        "unstable_walls": intervals(rep.unstable_walls),
        "summary": rep.summary(),
    }


def design_numbers(problem, plant, design):
    """A design's gains, sections, objective ``J``, (3.55) ratio, crossings, continuous unstable walls and its
    sampled loop at the runtime."""
    cert = certify(plant, design, w_min=problem.grid.w_min, w_max=problem.grid.w_max)
    sc = cert.scenarios[0]
    return {
        "alpha": design.alpha,
        "kp": design.kp,
        "kd": design.kd,
        "sections": [[float(n[0]), float(d[0])] for n, d in design.sections],
        "J": objective_value(plant, design, band_of(problem)),
        "max_ratio": cert.ratio.max_ratio,
        "max_ratio_at": cert.ratio.at_frequency,
        "ratio_limit_high": cert.ratio.limit_high,
        "stable": sc.stable,
        "crossings": crossing_list(sc.crossings),
        "unstable_walls_continuous": intervals(sc.unstable_walls),
        "sampled_1ms": sampled_numbers(plant, design, problem.runtime),
    }
