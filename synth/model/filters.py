"""Parametrisations of the filter ``Q(s)``, in log coordinates.

Every structure maps a parameter vector ``x`` (natural logarithms of time
constants [s], natural frequencies [rad/s] or damping ratios) to a cascade of
sections ``(num, den)``, polynomials in descending powers of s. Each factor is
``tau s + 1`` or ``s^2/w^2 + 2 zeta s/w + 1`` with positive ``tau``, ``w`` and
``zeta``, so every structure is stable, minimum-phase and biproper with
``Q(0) = 1`` by construction. The same code serves NumPy arrays (a scan over
many candidates at once) and CasADi expressions (the optimiser).

Structures:

- ``lag``: ``sections`` first-order sections ``(tau1 s + 1)/(tau2 s + 1)``, ``tau1 <= tau2``;
- ``lead_lag``: the same without the order between ``tau1`` and ``tau2``;
- ``notch``: ``sections`` second-order sections
  ``(s^2/w^2 + 2 zn s/w + 1)/(s^2/w^2 + 2 zd s/w + 1)``, ``zn <= zd``;
- ``rational``: numerator and denominator of degree ``order``, each a product of
  second-order factors (with ``zeta >= 1`` a factor has two real roots) and, for
  odd ``order``, one first-order factor;
- ``none``: ``Q = 1``.
"""

from __future__ import annotations

import math

import numpy as np

from synth.problem.spec import FilterSpec

__all__ = ["FilterStructure", "structure_of"]


def _exp(v):
    if isinstance(v, (float, int, np.ndarray, np.generic)):
        return np.exp(v)
    import casadi as ca

    return ca.exp(v)


def _first(ltau):
    return (_exp(ltau), 1.0)


def _second(lw, lz):
    # s^2/w^2 + 2 zeta s/w + 1
    return (_exp(-2.0 * lw), 2.0 * _exp(lz - lw), 1.0)


class FilterStructure:
    """A filter structure: parameter count, bounds, ordering constraints and sections.

    Parameters
    ----------
    spec : FilterSpec
        The problem's ``filter`` block.
    """

    def __init__(self, spec: FilterSpec):
        self.name = spec.structure
        self.tau = (spec.tau.min, spec.tau.max)
        self.zeta = (spec.damping.min, spec.damping.max)
        if self.name == "none":
            self.groups: tuple[str, ...] = ()
        elif self.name in ("lag", "lead_lag"):
            self.groups = ("first",) * spec.sections
        elif self.name == "notch":
            self.groups = ("notch",) * spec.sections
        else:
            self.groups = ("second",) * (spec.order // 2) + ("first",) * (spec.order % 2)

    @classmethod
    def from_key(cls, key: tuple) -> "FilterStructure":
        """A structure with the given :attr:`key` (bounds are not part of it)."""
        obj = cls.__new__(cls)
        obj.name, obj.groups = key
        obj.tau = obj.zeta = (1.0, 1.0)
        return obj

    @property
    def key(self) -> tuple:
        """Hashable description of the structure (what the optimiser is built for)."""
        return (self.name, self.groups)

    @property
    def widths(self) -> tuple[int, ...]:
        return tuple({"first": 2, "notch": 3, "second": 4}[g] for g in self.groups)

    @property
    def n_params(self) -> int:
        """Number of parameters."""
        return sum(self.widths)

    @property
    def n_sections(self) -> int:
        return len(self.groups)

    def _offsets(self):
        off = 0
        for g, w in zip(self.groups, self.widths):
            yield g, off
            off += w

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the parameters (logarithms)."""
        lt = (math.log(self.tau[0]), math.log(self.tau[1]))
        lw = (-lt[1], -lt[0])  # natural frequencies within [1/tau_max, 1/tau_min]
        lz = (math.log(self.zeta[0]), math.log(self.zeta[1]))
        lo, hi = [], []
        for g in self.groups:
            parts = {"first": [lt, lt], "notch": [lw, lz, lz], "second": [lw, lz, lw, lz]}[g]
            lo += [p[0] for p in parts]
            hi += [p[1] for p in parts]
        return np.array(lo), np.array(hi)

    def linear_constraints(self) -> np.ndarray:
        """Rows ``a`` with ``a @ x <= 0``: the structure's order conditions and a symmetry-breaking order of sections."""
        n = self.n_params
        rows = []
        prev = None
        for g, off in self._offsets():
            if g == "first" and self.name == "lag":
                rows.append(self._row(n, {off: 1.0, off + 1: -1.0}))
            if g == "notch":
                rows.append(self._row(n, {off + 1: 1.0, off + 2: -1.0}))
            key = off + (1 if g == "first" else 2 if g == "second" else 0)
            if prev is not None and prev[0] == g:
                sign = 1.0 if g == "first" else -1.0  # order by tau2 up, or by frequency down
                rows.append(self._row(n, {prev[1]: sign, key: -sign}))
            prev = (g, key)
        return np.array(rows).reshape(len(rows), n)

    @staticmethod
    def _row(n, entries):
        r = np.zeros(n)
        for i, v in entries.items():
            r[i] = v
        return r

    def project(self, x: np.ndarray) -> np.ndarray:
        """Move scan points ``x`` (rows) onto the order conditions by sorting within and across sections."""
        x = np.array(x, dtype=float, copy=True)
        for g, off in self._offsets():
            if g == "first" and self.name == "lag":
                x[:, off : off + 2] = np.sort(x[:, off : off + 2], axis=1)
            if g == "notch":
                x[:, off + 1 : off + 3] = np.sort(x[:, off + 1 : off + 3], axis=1)
        for g in set(self.groups):
            offs = [off for gg, off in self._offsets() if gg == g]
            if len(offs) < 2:
                continue
            w = {"first": 2, "notch": 3, "second": 4}[g]
            blocks = np.stack([x[:, o : o + w] for o in offs], axis=1)
            k = 1 if g == "first" else 2 if g == "second" else 0
            order = np.argsort(blocks[:, :, k] * (1.0 if g == "first" else -1.0), axis=1, kind="stable")
            blocks = np.take_along_axis(blocks, order[:, :, None], axis=1)
            for i, o in enumerate(offs):
                x[:, o : o + w] = blocks[:, i]
        return x

    def sections(self, x):
        """The cascade of ``(num, den)`` sections for parameters ``x`` (NumPy or CasADi)."""
        out = []
        for g, off in self._offsets():
            if g == "first":
                out.append((_first(x[off]), _first(x[off + 1])))
            elif g == "notch":
                out.append((_second(x[off], x[off + 1]), _second(x[off], x[off + 2])))
            else:
                out.append((_second(x[off], x[off + 1]), _second(x[off + 2], x[off + 3])))
        return tuple(out)

    def describe(self, x) -> list[dict]:
        """Human-readable parameters of each section (time constants [s], frequencies [rad/s], damping ratios)."""
        out = []
        e = lambda i: float(np.exp(x[i]))  # noqa: E731
        for g, off in self._offsets():
            if g == "first":
                out.append({"type": "first_order", "tau1": e(off), "tau2": e(off + 1)})
            elif g == "notch":
                out.append({"type": "notch", "w": e(off), "zeta_num": e(off + 1), "zeta_den": e(off + 2)})
            else:
                out.append({"type": "second_order", "w_num": e(off), "zeta_num": e(off + 1), "w_den": e(off + 2), "zeta_den": e(off + 3)})
        return out

    def numeric_sections(self, x) -> tuple:
        """Sections as tuples of floats."""
        return tuple((tuple(float(v) for v in n), tuple(float(v) for v in d)) for n, d in self.sections(np.asarray(x, dtype=float)))


def structure_of(spec: FilterSpec) -> FilterStructure:
    """The filter structure a problem's ``filter`` block asks for."""
    return FilterStructure(spec)
