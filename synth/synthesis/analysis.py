"""Evaluate any given design on a problem: objective, certificate, status."""

from __future__ import annotations

from synth.criteria.bounds import no_filter_bound
from synth.criteria.certify import certify
from synth.errors import DesignError
from synth.model.loop import Design, plant_of
from synth.problem.spec import Problem, load_problem
from synth.result import Result
from synth.synthesis.objective import band_of, objective_value

__all__ = ["analyze"]


def analyze(problem: Problem | dict | str, design: Design) -> Result:
    """Score and certify ``design`` on ``problem`` without optimising.

    Parameters
    ----------
    problem : Problem, dict or path
    design : Design
        E.g. ``Design.from_alpha(plant, 20.0, [(0.01, 0.1)])`` for the seed's hand design.

    Returns
    -------
    Result
        ``verified`` when stability, no crossing and (3.55) hold over all frequencies.
    """
    problem = load_problem(problem)
    if design.scheme != problem.scheme:
        raise DesignError(f"design is for the {design.scheme} scheme but the problem is {problem.scheme}-based; use a design of the problem's scheme")
    plant = plant_of(problem)
    cert = certify(plant, design, w_min=problem.grid.w_min, w_max=problem.grid.w_max)
    return Result.from_design(problem, design, objective_value(plant, design, band_of(problem)), cert, no_filter_bound(problem, plant), iterations=0)
