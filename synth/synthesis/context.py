"""The data of one synthesis that every backend reads: problem, plant models, layout, objective.

Rebuilt when the base models change (a base range's worst model joins). It
carries no solver state: what a solve needs beyond it (constraint frequencies,
walls, circle points) is passed to the backend, and what the solve found comes
back in its :class:`synth.synthesis.backends.base.SolveResult`. Frequencies in
rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.model.design import Design
from synth.model.plant import Plant
from synth.problem.spec import Problem
from synth.synthesis.layout import Layout, design_from_x, layout_of
from synth.synthesis.objective import objective_value, objective_weights

__all__ = ["Context", "context_of"]


@dataclass(frozen=True)
class Context:
    """Everything a backend needs for one synthesis, and a memo of data derived from it alone."""

    problem: Problem
    plant: Plant
    layout: Layout
    w_obj: np.ndarray
    scale_obj: np.ndarray
    obj_kind: str
    #: values computed once from this context's data, some per design (``cache``): pure functions, never the state of a
    #: solve
    memo: dict = field(default_factory=dict, compare=False, repr=False)

    def cache(self, key, make):
        """``make()`` computed once per context and ``key``: the bound no filter beats, packed model factors,
        discretised walls, the sampled check of a design, the global search of the ``scipy`` backend."""
        if key not in self.memo:
            self.memo[key] = make()
        return self.memo[key]

    def design(self, x) -> Design:
        return design_from_x(self.problem, self.plant, self.layout, x)

    def objective_of_x(self, x) -> float:
        return objective_value(self.plant, self.design(x), self.w_obj, self.scale_obj, self.obj_kind)


def context_of(problem: Problem, plant: Plant) -> Context:
    """The context of ``problem`` with the base models of ``plant``."""
    w, scale, kind = objective_weights(problem, plant)
    return Context(problem, plant, layout_of(problem, plant), w, scale, kind)
