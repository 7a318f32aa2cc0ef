"""Parametrisations of the filter ``Q(s)``, in log coordinates.

Every structure maps a parameter vector ``x`` (natural logarithms of time
constants in s) to a cascade of sections ``(num, den)`` (descending powers of
s). Positive time constants make each section stable, minimum-phase and
biproper with ``Q(0) = 1`` by construction. The same code serves NumPy arrays
(a scan over many candidates at once) and CasADi expressions (the optimiser).
"""

from __future__ import annotations

import math

import numpy as np

from synth.problem import FilterSpec

__all__ = ["FilterStructure", "structure_of"]


def _exp(v):
    if isinstance(v, (float, int, np.ndarray, np.generic)):
        return np.exp(v)
    import casadi as ca

    return ca.exp(v)


class FilterStructure:
    """A cascade of first-order sections ``(tau1 s + 1)/(tau2 s + 1)``.

    Parameters
    ----------
    spec : FilterSpec
        ``structure`` is ``lag`` (``tau1 <= tau2`` in every section), ``lead_lag``
        (no order between them) or ``none`` (``Q = 1``, nothing to choose);
        ``sections`` the number of sections; ``tau`` the bounds of every time constant [s].
    """

    def __init__(self, spec: FilterSpec):
        self.name = spec.structure
        self.n_sections = 0 if spec.structure == "none" else spec.sections
        self.tau_min = spec.tau.min
        self.tau_max = spec.tau.max

    @property
    def n_params(self) -> int:
        """Number of parameters (two log time constants per section)."""
        return 2 * self.n_sections

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the parameters (log of seconds)."""
        n = self.n_params
        return np.full(n, math.log(self.tau_min)), np.full(n, math.log(self.tau_max))

    def linear_constraints(self) -> np.ndarray:
        """Rows ``a`` with ``a @ x <= 0``: ``tau1 <= tau2`` for a lag, and sections ordered by ``tau2``."""
        rows = []
        n = self.n_params
        for i in range(self.n_sections):
            if self.name == "lag":
                r = np.zeros(n)
                r[2 * i], r[2 * i + 1] = 1.0, -1.0
                rows.append(r)
            if i + 1 < self.n_sections:
                r = np.zeros(n)
                r[2 * i + 1], r[2 * i + 3] = 1.0, -1.0
                rows.append(r)
        return np.array(rows).reshape(len(rows), n)

    def sections(self, x):
        """The cascade ``((tau1, 1), (tau2, 1))`` per section for parameters ``x``."""
        return tuple(((_exp(x[2 * i]), 1.0), (_exp(x[2 * i + 1]), 1.0)) for i in range(self.n_sections))

    def describe(self, x) -> list[dict]:
        """Time constants of each section as ``{"tau1": ..., "tau2": ...}`` [s]."""
        return [{"tau1": float(np.exp(x[2 * i])), "tau2": float(np.exp(x[2 * i + 1]))} for i in range(self.n_sections)]


def structure_of(spec: FilterSpec) -> FilterStructure:
    """The filter structure a problem's ``filter`` block asks for."""
    return FilterStructure(spec)
