"""The data of one synthesis that every backend reads, and its one door to the judge.

A :class:`Context` holds the problem, the plant models, the layout and the
objective, and the criteria the problem requires and the optimisers impose,
computed once (:mod:`synth.criteria.registry`). The synthesis asks it, not the
criteria modules, whether a design holds: :meth:`Context.certificate`,
:meth:`Context.continuous_holds`, :meth:`Context.on_target`,
:meth:`Context.sampled_check`, :meth:`Context.holds` and
:meth:`Context.violation`.

Rebuilt when the base models change (a base range's worst model joins). It
carries no solver state: what a solve needs beyond it (constraint frequencies,
walls, circle points) is passed to the backend, and what the solve found comes
back in its :class:`synth.synthesis.backends.base.SolveResult`. Frequencies in
rad/s, walls in N/m.

Terms: *certificate*, *(3.55)*: defined once in :mod:`synth`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synth.criteria.certify import Certificate, certify
from synth.criteria.criterion import Criterion, Evidence
from synth.criteria.registry import imposed_criteria, required_criteria
from synth.criteria.sampled_loop import SampledReport, check_required_walls
from synth.model.design import Design
from synth.model.plant import Plant
from synth.problem.spec import Problem
from synth.synthesis.layout import Layout, design_from_x, layout_of
from synth.synthesis.objective import objective_value, objective_weights
from synth.verdict import continuous_holds

__all__ = ["Context", "context_of"]


@dataclass(frozen=True)
class Context:
    """Everything a backend needs for one synthesis, and a memo of data derived from it alone.

    ``required``: the criteria the problem requires (:func:`synth.criteria.registry.required_criteria`);
    ``imposed``: those the optimisers impose per frequency (:func:`synth.criteria.registry.imposed_criteria`).
    """

    problem: Problem
    plant: Plant
    layout: Layout
    w_obj: np.ndarray
    scale_obj: np.ndarray
    obj_kind: str
    required: tuple[Criterion, ...]
    imposed: tuple[Criterion, ...]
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

    def certificate(self, design: Design, plant: Plant | None = None) -> Certificate:
        """The certificate of ``design`` over this context's models (or ``plant``'s), reaching past the grid's band."""
        g = self.problem.grid
        return certify(self.plant if plant is None else plant, design, w_min=g.w_min, w_max=g.w_max)

    def continuous_holds(self, design: Design, cert: Certificate) -> bool:
        """Whether ``cert`` proves every continuous criterion the problem requires."""
        return continuous_holds(self.problem, cert, design, criteria=self.required)

    def evidence(self, cert: Certificate, design: Design | None = None, plant: Plant | None = None) -> Evidence:
        """What the criteria judge: ``cert`` (of ``design`` on ``plant``) under the required criteria."""
        return Evidence(self.problem, design, cert, plant=plant, criteria=self.required)

    def on_target(self, cert: Certificate) -> bool:
        """Whether every required criterion meets the optimiser's target ((3.55): the ratio within rho plus slack)."""
        ev = self.evidence(cert)
        return all(crit.on_target(ev) for crit in self.required)

    def sampled_check(self, design: Design) -> SampledReport:
        """The sampled certificate on the required walls only (what the status needs), once per design."""
        key = ("sampled-check", float(design.kp), float(design.kd), design.sections)
        return self.cache(key, lambda: check_required_walls(self.plant, design, self.problem.runtime))

    def holds(self, design: Design, cert: Certificate) -> bool:
        """The problem's criterion, and with ``runtime.wall_stiffness`` the sampled loop over that range."""
        if not self.continuous_holds(design, cert):
            return False
        return self.problem.runtime.wall_stiffness is None or bool(self.sampled_check(design).required_holds)

    def violation(self, design: Design, w: np.ndarray) -> np.ndarray:
        """The imposed criteria's violation on ``w`` [rad/s] (positive fails), the largest of them
        (:meth:`synth.criteria.criterion.Criterion.violation`)."""
        out = np.full(w.size, -np.inf)
        for crit in self.imposed:
            out = np.maximum(out, crit.violation(self.problem, self.plant, design, w))
        return out


def context_of(problem: Problem, plant: Plant) -> Context:
    """The context of ``problem`` with the base models of ``plant``."""
    w, scale, kind = objective_weights(problem, plant)
    return Context(
        problem, plant, layout_of(problem, plant), w, scale, kind, required_criteria(problem), imposed_criteria(problem)
    )
