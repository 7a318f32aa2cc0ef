"""Evaluate any given design on a problem: objective, certificate, status.

A *design* (:class:`synth.model.loop.Design`: the servo gains and the filter ``Q``'s sections) may come
from anywhere, e.g. the seed's hand design (the *seed*: the research report this project implements).
:func:`analyze` scores it without optimising: ``J``, the deviation of the contact admittance from the
desired one over the problem's band, and its *certificate*, the exact check of the continuous loop
(stability, crossings of the negative real axis, the robust condition (3.55)), both over the base models
the status is decided on (the *judge*'s: with ``base.ranges`` a grid of the box of base parameters);
the status follows as for a synthesised design. Frequencies in rad/s.

Terms: *(3.55)*: defined once in :mod:`synth`.
"""

from __future__ import annotations

from synth.criteria.bounds import no_filter_bound
from synth.criteria.certify import certify
from synth.errors import DesignError
from synth.model.design import Design
from synth.model.plant import check_plant, plant_of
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
        Judged as :func:`synth.synthesize` judges its own design: the certificate and ``J``
        over the judge's base models (:func:`synth.verdict.certificate_plant`: with
        ``base.ranges`` a grid of the box, across a mass range its ends and points between),
        the status by :func:`synth.verdict.assess`.
    """
    problem = load_problem(problem)
    if design.scheme != problem.scheme:
        raise DesignError(
            f"design is for the {design.scheme} scheme but the problem is "
            f"{problem.scheme}-based; use a design of the problem's scheme"
        )
    plant = plant_of(problem)
    box = check_plant(problem, plant)
    judge = plant if box is None else box
    cert = certify(judge, design, w_min=problem.grid.w_min, w_max=problem.grid.w_max)
    j = objective_value(judge, design, band_of(problem))
    return Result.from_design(problem, design, j, cert, no_filter_bound(problem, plant), iterations=0)
