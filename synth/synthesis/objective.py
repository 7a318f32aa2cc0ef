"""The objective ``J`` of the synthesis and the frequencies it is taken on.

``J = sum_i weight_i |T/G_d - 1|^2(w_i)`` (``band_l2``, ``step``) or
``max_i |T/G_d - 1|(w_i)`` (``band_max``), worst over base models (docs/theory.md
section 5). Frequencies are in rad/s.
"""

from __future__ import annotations

import math

import numpy as np

from synth.model.cplx import jw
from synth.model.design import Design
from synth.model.loop import base_response, combine, fidelity_error, filter_response, model_designs, terms
from synth.model.plant import Plant, plant_of
from synth.model.stock_law import StockDesign, stock_c_delta
from synth.problem.spec import Problem

__all__ = ["grid_of", "band_of", "objective_weights", "objective_value", "error_profile", "score"]


def grid_of(problem: Problem) -> np.ndarray:
    """The design grid [rad/s]: ``points`` log-spaced frequencies from ``w_min`` to ``w_max``."""
    g = problem.grid
    return np.logspace(math.log10(g.w_min), math.log10(g.w_max), g.points)


def band_of(problem: Problem) -> np.ndarray:
    """Grid frequencies inside the objective band [rad/s] (at least the two nearest the band)."""
    w = grid_of(problem)
    lo, hi = problem.objective.band
    inside = w[(w >= lo * (1 - 1e-12)) & (w <= hi * (1 + 1e-12))]
    if inside.size < 2:
        inside = np.sort(w[np.argsort(np.abs(np.log(w) - 0.5 * math.log(lo * hi)))[:2]])
    return inside


def objective_weights(problem: Problem, plant: Plant) -> tuple[np.ndarray, np.ndarray, str]:
    """Frequencies [rad/s], weights and kind (``sum`` or ``max``) of the objective.

    ``J = sum_i weight_i |T/G_d - 1|^2(w_i)`` (kind ``sum``) or ``max_i |T/G_d - 1|``
    (kind ``max``), worst over base models.
    """
    band = band_of(problem)
    kind = problem.objective.type
    if kind == "band_l2":
        return band, np.full(band.size, 1.0 / band.size), "sum"
    if kind == "band_max":
        return band, np.ones(band.size), "max"
    # step: ISE = (1/pi) int |T - G_d|^2 / w^2 dw = (1/pi) int |G_d|^2 |e|^2 / w^2 dw (trapezoid in w)
    gd2 = 1.0 / np.abs(plant.md * (1j * band) ** 2 + plant.bd * 1j * band + plant.kd) ** 2
    dw = np.diff(band)
    trap = np.zeros(band.size)
    trap[:-1] += dw / 2
    trap[1:] += dw / 2
    return band, trap * gd2 / band**2 / math.pi, "sum"


def objective_value(
    plant: Plant, design: Design, w: np.ndarray, weights: np.ndarray | None = None, kind: str = "sum"
) -> float:
    """``J`` of ``design`` at frequencies ``w`` [rad/s], worst over base models.

    With no ``weights`` this is the default objective, the mean of
    ``|T/G_d - 1|^2`` over ``w`` (docs/theory.md section 5).
    """
    w = np.asarray(w, dtype=float)
    weights = np.full(w.size, 1.0 / w.size) if weights is None else weights
    s = jw(w)
    q = filter_response(design.sections, s)
    worst = 0.0
    for p, modes, dm in model_designs(plant, design):
        t = terms(p, modes, s, general=isinstance(dm, StockDesign) or None)  # the stock law's A uses the plant's mass
        if isinstance(dm, StockDesign):
            c, d = stock_c_delta(dm, p.mp, base_response(modes, s), s)
        else:
            c, d = combine(plant.scheme, t, q, dm.kp, dm.kd)
        e2 = fidelity_error(t, c, d).abs2()
        worst = max(worst, float(np.sqrt(np.max(e2))) if kind == "max" else float(np.dot(weights, e2)))
    return worst


def error_profile(plant: Plant, design: Design, w: np.ndarray) -> np.ndarray:
    """``|T/G_d - 1|^2`` of ``design`` at each of ``w`` [rad/s], worst over base models."""
    w = np.asarray(w, dtype=float)
    s = jw(w)
    q = filter_response(design.sections, s)
    out = np.zeros(w.size)
    for p, modes, dm in model_designs(plant, design):
        t = terms(p, modes, s)
        c, d = combine(plant.scheme, t, q, dm.kp, dm.kd)
        out = np.maximum(out, fidelity_error(t, c, d).abs2())
    return out


def score(problem: Problem, design: Design, plant: Plant | None = None) -> float:
    """``J`` of ``design`` for the problem's objective (``objective.type``)."""
    plant = plant or plant_of(problem)
    return objective_value(plant, design, *objective_weights(problem, plant))
