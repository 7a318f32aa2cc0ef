"""The filter ``Q(s)`` of a problem's structure, in log coordinates: the optimiser's view of the cascade.

A structure (:data:`synth.problem.section_kinds.STRUCTURES`) turns the problem's ``filter``
block into a cascade of section kinds (:mod:`synth.problem.section_kinds`, where each kind
and its formulas live). :class:`FilterStructure` lays their variables end to end: a
parameter vector ``x`` holds, section after section, the natural logarithms of each
section's parameters (time constants [s], natural frequencies [rad/s], damping ratios), and
gives their bounds, the order conditions (within a section where the structure keeps them,
e.g. a lag's ``tau1 <= tau2``, and between consecutive sections of one kind, which breaks
the symmetry of the cascade) and the sections ``(num, den)``, polynomials in descending
powers of s. The built-in kinds' factors are ``tau s + 1`` and ``s^2/w^2 + 2 zeta s/w + 1``
with positive ``tau``, ``w`` and ``zeta``, so every structure is stable, minimum-phase and
biproper with ``Q(0) = 1`` by construction. The same code serves NumPy arrays (a scan over
many candidates at once) and CasADi expressions (the optimiser).

Built-in structures:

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

from synth.problem.section_kinds import SectionKind, structure_named
from synth.problem.spec import FilterSpec

__all__ = ["FilterStructure", "structure_of"]


def _exp(v):
    """``exp`` of a number, NumPy array or CasADi expression (each by its own library)."""
    if isinstance(v, (float, int, np.ndarray, np.generic)):
        return np.exp(v)
    import casadi as ca  # heavy optional library: only for CasADi expressions

    return ca.exp(v)


class FilterStructure:
    """A filter structure: parameter count, bounds, ordering constraints and sections.

    ``kinds`` is the cascade's :class:`~synth.problem.section_kinds.SectionKind` of each
    section; ``ordered`` whether each section keeps its kind's order condition.

    Parameters
    ----------
    spec : FilterSpec
        The problem's ``filter`` block.
    """

    def __init__(self, spec: FilterSpec):
        rule = structure_named(spec.structure)
        self.name = spec.structure
        self.tau = (spec.tau.min, spec.tau.max)
        self.zeta = (spec.damping.min, spec.damping.max)
        self.kinds: tuple[type[SectionKind], ...] = rule.cascade(spec.sections, spec.order)
        self.ordered: bool = rule.ordered

    @classmethod
    def from_key(cls, key: tuple) -> "FilterStructure":
        """A structure with the given :attr:`key` (bounds are not part of it)."""
        obj = cls.__new__(cls)
        obj.name, obj.kinds, obj.ordered = key
        obj.tau = obj.zeta = (1.0, 1.0)
        return obj

    @property
    def key(self) -> tuple:
        """Hashable description of the structure (what the optimiser is built for): name, kinds, ordered."""
        return (self.name, self.kinds, self.ordered)

    @property
    def widths(self) -> tuple[int, ...]:
        """Number of variables of each section."""
        return tuple(k.width() for k in self.kinds)

    @property
    def n_params(self) -> int:
        """Number of parameters."""
        return sum(self.widths)

    @property
    def n_sections(self) -> int:
        return len(self.kinds)

    def offsets(self):
        """``(kind, offset)`` of each section: its variables are ``x[offset : offset + kind.width()]``."""
        off = 0
        for kind in self.kinds:
            yield kind, off
            off += kind.width()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the parameters (logarithms)."""
        lt = (math.log(self.tau[0]), math.log(self.tau[1]))
        lw = (-lt[1], -lt[0])  # natural frequencies within [1/tau_max, 1/tau_min]
        lz = (math.log(self.zeta[0]), math.log(self.zeta[1]))
        ranges = {"time": lt, "frequency": lw, "damping": lz}
        parts = [p for kind in self.kinds for p in kind.bounds(ranges)]
        return np.array([p[0] for p in parts]), np.array([p[1] for p in parts])

    def _ordered(self, kind: type[SectionKind]) -> tuple[int, int] | None:
        """The pair ``x[a] <= x[b]`` inside a section of ``kind`` where the structure keeps it (a lag's
        tau1 <= tau2).
        """
        return kind.ordered if self.ordered else None

    def linear_constraints(self) -> np.ndarray:
        """Rows ``a`` with ``a @ x <= 0``: the structure's order conditions and a symmetry-breaking order
        of sections.
        """
        n = self.n_params
        rows = []
        prev = None
        for kind, off in self.offsets():
            pair = self._ordered(kind)
            if pair is not None:
                rows.append(self._row(n, {off + pair[0]: 1.0, off + pair[1]: -1.0}))
            key = off + kind.rank
            if prev is not None and prev[0] is kind:
                sign = 1.0 if kind.ascending else -1.0  # order by tau2 up, or by frequency down
                rows.append(self._row(n, {prev[1]: sign, key: -sign}))
            prev = (kind, key)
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
        for kind, off in self.offsets():
            pair = self._ordered(kind)
            if pair is not None:
                x[:, off + pair[0] : off + pair[1] + 1] = np.sort(x[:, off + pair[0] : off + pair[1] + 1], axis=1)
        for kind in dict.fromkeys(self.kinds):  # first-seen order: deterministic
            offs = [off for k, off in self.offsets() if k is kind]
            if len(offs) < 2:
                continue
            w = kind.width()
            blocks = np.stack([x[:, o : o + w] for o in offs], axis=1)
            order = np.argsort(blocks[:, :, kind.rank] * (1.0 if kind.ascending else -1.0), axis=1, kind="stable")
            blocks = np.take_along_axis(blocks, order[:, :, None], axis=1)
            for i, o in enumerate(offs):
                x[:, o : o + w] = blocks[:, i]
        return x

    def sections(self, x):
        """The cascade of ``(num, den)`` sections for parameters ``x`` (NumPy or CasADi)."""
        return tuple(kind.coefficients([x[off + i] for i in range(kind.width())], _exp) for kind, off in self.offsets())

    def describe(self, x) -> list[dict]:
        """Human-readable parameters of each section (time constants [s], frequencies [rad/s], damping ratios)."""
        return [kind.describe(x, off) for kind, off in self.offsets()]

    def numeric_sections(self, x) -> tuple:
        """Sections as tuples of floats."""
        return tuple(
            (tuple(float(v) for v in n), tuple(float(v) for v in d))
            for n, d in self.sections(np.asarray(x, dtype=float))
        )


def structure_of(spec: FilterSpec) -> FilterStructure:
    """The filter structure a problem's ``filter`` block asks for."""
    return FilterStructure(spec)
