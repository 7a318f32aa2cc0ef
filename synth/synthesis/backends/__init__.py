"""Local solvers for the synthesis NLP. Each backend module has ``solve(ctx, x0, slots) -> ndarray``.

``ctx`` is the :class:`synth.synthesis.core.Context`, ``x0`` a start in the layout's
log coordinates and ``slots`` the frequencies [rad/s] where the robustness
constraint must hold; ``solve`` returns the new point. The exchange loop of
:mod:`synth.synthesis.core` calls it again with more frequencies until the
certificate holds.

- ``ipopt``: IPOPT through CasADi, exact derivatives (default); with
  ``runtime.wall_stiffness`` the sampled loop is a constraint of the same NLP
  (:mod:`synth.synthesis.backends._sampled`).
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

__all__ = ["BACKENDS", "MODULES", "load"]

BACKENDS = ("ipopt", "scipy", "cvxpy", "sampled")

#: backend name -> module implementing it
MODULES = {
    "ipopt": "synth.synthesis.backends.ipopt",
    "scipy": "synth.synthesis.backends.scipy_de",
    "cvxpy": "synth.synthesis.backends.cvxpy_scp",
    "sampled": "synth.synthesis.backends.sampled_scipy",
}


def load(name: str):
    """The module of backend ``name`` (one of :data:`BACKENDS`, or ``sampled``).

    Raises
    ------
    synth.errors.ProblemError
        (a ``ValueError``) for an unknown name, listing the known ones.
    """
    try:
        module = MODULES[name]
    except (KeyError, TypeError):
        from synth.errors import ProblemError

        raise ProblemError("backend", f"is not a known backend (got {name!r})", f"use one of {', '.join(BACKENDS)}") from None
    return importlib.import_module(module)
