"""Local solvers for the synthesis NLP, each implementing :class:`synth.synthesis.backends.base.Backend`.

``solve(ctx, x0, slots, *, sampled, continues)`` takes the context
(:class:`synth.synthesis.context.Context`), a start in the layout's log
coordinates, the frequencies [rad/s] where the robustness constraint must hold
and, with ``runtime.wall_stiffness``, the walls and circle points of the sampled
constraint; it returns a :class:`synth.synthesis.backends.base.SolveResult`. The
exchange of :mod:`synth.synthesis.exchange` calls it again with more
frequencies (and walls) until the certificate holds.

- ``ipopt``: IPOPT through CasADi, exact derivatives (default); with
  ``runtime.wall_stiffness`` the sampled loop is a constraint of the same NLP
  (:mod:`synth.synthesis.backends._wall_rows`).
- ``scipy``: differential evolution over the whole box (once per synthesis),
  then an SLSQP polish with the constraint at the slots and the design grid.
- ``cvxpy``: sequential convex programming: each step a second-order cone
  program in one section's denominator (exact there) with the other variables
  linearised, and a convex inner approximation of (3.55) around the iterate.
- ``sampled``: SLSQP with the sampled contact loop's decay rate at walls chosen
  by exchange and finite-difference gradients; for comparison with ``ipopt``
  on ``runtime.wall_stiffness`` problems (``--backend sampled``).
"""

from __future__ import annotations

import importlib

from synth.errors import ProblemError
from synth.synthesis.backends.base import Backend

__all__ = ["BACKENDS", "CLASSES", "load"]

BACKENDS = ("ipopt", "scipy", "cvxpy", "sampled")

#: backend name -> (module, class) implementing it; the module is imported when the backend is loaded
#: (casadi and cvxpy only when it solves), so that a run imports the one backend it uses
CLASSES: dict[str, tuple[str, str]] = {
    "ipopt": ("synth.synthesis.backends.ipopt", "IpoptBackend"),
    "scipy": ("synth.synthesis.backends.scipy_de", "ScipyBackend"),
    "cvxpy": ("synth.synthesis.backends.cvxpy_scp", "CvxpyBackend"),
    "sampled": ("synth.synthesis.backends.sampled_scipy", "SampledBackend"),
}


def load(name: str) -> Backend:
    """A new instance of backend ``name`` (one of :data:`BACKENDS`).

    Raises
    ------
    synth.errors.ProblemError
        (a ``ValueError``) for an unknown name, listing the known ones.
    """
    try:
        module, cls = CLASSES[name]
    except (KeyError, TypeError):
        raise ProblemError(
            "backend", f"is not a known backend (got {name!r})", f"use one of {', '.join(BACKENDS)}"
        ) from None
    return getattr(importlib.import_module(module), cls)()
