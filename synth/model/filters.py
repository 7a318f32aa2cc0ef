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

from synth.problem.kinds import Structure
from synth.problem.spec import FilterSpec

__all__ = ["Section", "FirstOrder", "Notch", "SecondOrder", "SECTIONS", "FilterStructure", "structure_of", "structure_kinds"]


def _exp(v):
    if isinstance(v, (float, int, np.ndarray, np.generic)):
        return np.exp(v)
    import casadi as ca  # heavy optional library: only for CasADi expressions

    return ca.exp(v)


def _first(ltau):
    return (_exp(ltau), 1.0)


def _second(lw, lz):
    # s^2/w^2 + 2 zeta s/w + 1
    return (_exp(-2.0 * lw), 2.0 * _exp(lz - lw), 1.0)


def _natural_second(w: float, zeta: float) -> tuple[float, float, float]:
    """``s^2/w^2 + 2 zeta s/w + 1`` from ``w`` [rad/s] and ``zeta``."""
    return (1.0 / w**2, 2.0 * zeta / w, 1.0)


class Section:
    """One kind of filter section: its NLP variables (logarithms), bounds, order conditions and description.

    ``group`` names the kind in :attr:`FilterStructure.groups`; ``width`` is its
    number of variables; ``type`` and ``keys`` are the description written to
    controller.json (``keys[i]`` the natural value ``exp(x[i])``); ``rank`` is
    the variable the sections of one kind are ordered by (``ascending``: by
    ``tau2`` up, else by frequency down); ``ordered`` the pair of variables with
    ``x[a] <= x[b]`` inside a section (None: no condition).
    """

    group: str = ""
    type: str = ""
    keys: tuple[str, ...] = ()
    rank: int = 0
    ascending: bool = True
    ordered: tuple[int, int] | None = None

    @classmethod
    def width(cls) -> int:
        """Number of NLP variables of the section."""
        return len(cls.keys)

    @staticmethod
    def bounds(lt, lw, lz) -> list[tuple[float, float]]:
        """Bounds of the variables from those of log time constants ``lt``, log frequencies ``lw`` and log damping ratios ``lz``."""
        raise NotImplementedError

    @staticmethod
    def polys(x, off: int) -> tuple:
        """The section's ``(num, den)`` from the variables ``x[off : off + width]`` (NumPy or CasADi)."""
        raise NotImplementedError

    @staticmethod
    def natural_polys(values) -> tuple:
        """The section's ``(num, den)`` from its natural values (in the order of :attr:`keys`)."""
        raise NotImplementedError

    @classmethod
    def describe(cls, x, off: int) -> dict:
        """``{"type": ..., key: value}``: the natural values (time constants [s], frequencies [rad/s], damping ratios)."""
        return {"type": cls.type, **{k: float(np.exp(x[off + i])) for i, k in enumerate(cls.keys)}}


class FirstOrder(Section):
    """``(tau1 s + 1)/(tau2 s + 1)``, variables ``(log tau1, log tau2)``."""

    group, type, keys, rank = "first", "first_order", ("tau1", "tau2"), 1

    @staticmethod
    def bounds(lt, lw, lz):
        return [lt, lt]

    @staticmethod
    def polys(x, off):
        return (_first(x[off]), _first(x[off + 1]))

    @staticmethod
    def natural_polys(values):
        tau1, tau2 = (float(v) for v in values)
        return ((tau1, 1.0), (tau2, 1.0))


class Notch(Section):
    """``(s^2/w^2 + 2 zn s/w + 1)/(s^2/w^2 + 2 zd s/w + 1)``, ``zn <= zd``; variables ``(log w, log zn, log zd)``."""

    group, type, keys, rank, ascending, ordered = "notch", "notch", ("w", "zeta_num", "zeta_den"), 0, False, (1, 2)

    @staticmethod
    def bounds(lt, lw, lz):
        return [lw, lz, lz]

    @staticmethod
    def polys(x, off):
        return (_second(x[off], x[off + 1]), _second(x[off], x[off + 2]))

    @staticmethod
    def natural_polys(values):
        w, zn, zd = (float(v) for v in values)
        return (_natural_second(w, zn), _natural_second(w, zd))


class SecondOrder(Section):
    """``(s^2/wn^2 + 2 zn s/wn + 1)/(s^2/wd^2 + 2 zd s/wd + 1)``; variables ``(log wn, log zn, log wd, log zd)``."""

    group, type, keys, rank, ascending = "second", "second_order", ("w_num", "zeta_num", "w_den", "zeta_den"), 2, False

    @staticmethod
    def bounds(lt, lw, lz):
        return [lw, lz, lw, lz]

    @staticmethod
    def polys(x, off):
        return (_second(x[off], x[off + 1]), _second(x[off + 2], x[off + 3]))

    @staticmethod
    def natural_polys(values):
        wn, zn, wd, zd = (float(v) for v in values)
        return (_natural_second(wn, zn), _natural_second(wd, zd))


#: the section kinds by :attr:`Section.group`
SECTIONS: dict[str, type[Section]] = {k.group: k for k in (FirstOrder, Notch, SecondOrder)}


def structure_kinds(structure: Structure | str, values: tuple = ()) -> tuple[type[Section], ...]:
    """The section kinds of hand-given natural ``values`` (one tuple per section) of ``structure``.

    ``lag``, ``lead_lag``: ``(tau1, tau2)``; ``notch``: ``(w, zeta_num, zeta_den)``;
    ``rational``: ``(w_num, zeta_num, w_den, zeta_den)`` or ``(tau1, tau2)``; ``none``: no values.

    Raises
    ------
    ValueError
        When a tuple does not fit the structure, naming what it expects.
    """
    structure = Structure(structure)
    allowed = {
        Structure.LAG: (FirstOrder,), Structure.LEAD_LAG: (FirstOrder,), Structure.NOTCH: (Notch,),
        Structure.RATIONAL: (SecondOrder, FirstOrder), Structure.NONE: (),
    }[structure]
    out = []
    for i, v in enumerate(values):
        kind = next((k for k in allowed if k.width() == len(v)), None)
        if kind is None:
            expects = " or ".join("(" + ", ".join(k.keys) + ")" for k in allowed) or "no sections"
            raise ValueError(f"section {i} of a {structure} filter has {len(v)} values; a {structure} filter takes {expects}")
        out.append(kind)
    return tuple(out)


def _kinds(spec: FilterSpec) -> tuple[type[Section], ...]:
    """The cascade of section kinds a ``filter`` block asks for."""
    if spec.structure is Structure.NONE:
        return ()
    if spec.structure in (Structure.LAG, Structure.LEAD_LAG):
        return (FirstOrder,) * spec.sections
    if spec.structure is Structure.NOTCH:
        return (Notch,) * spec.sections
    return (SecondOrder,) * (spec.order // 2) + (FirstOrder,) * (spec.order % 2)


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
        self.groups: tuple[str, ...] = tuple(k.group for k in _kinds(spec))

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
    def kinds(self) -> tuple[type[Section], ...]:
        """The :class:`Section` kind of each section, in cascade order."""
        return tuple(SECTIONS[g] for g in self.groups)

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
        return len(self.groups)

    def _offsets(self):
        off = 0
        for kind in self.kinds:
            yield kind, off
            off += kind.width()

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the parameters (logarithms)."""
        lt = (math.log(self.tau[0]), math.log(self.tau[1]))
        lw = (-lt[1], -lt[0])  # natural frequencies within [1/tau_max, 1/tau_min]
        lz = (math.log(self.zeta[0]), math.log(self.zeta[1]))
        parts = [p for kind in self.kinds for p in kind.bounds(lt, lw, lz)]
        return np.array([p[0] for p in parts]), np.array([p[1] for p in parts])

    def _ordered(self, kind: type[Section]) -> tuple[int, int] | None:
        """The pair ``x[a] <= x[b]`` inside a section of ``kind``: a lag's ``tau1 <= tau2``, a notch's ``zn <= zd``."""
        if kind is FirstOrder:
            return (0, 1) if self.name == Structure.LAG else None
        return kind.ordered

    def linear_constraints(self) -> np.ndarray:
        """Rows ``a`` with ``a @ x <= 0``: the structure's order conditions and a symmetry-breaking order of sections."""
        n = self.n_params
        rows = []
        prev = None
        for kind, off in self._offsets():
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
        for kind, off in self._offsets():
            pair = self._ordered(kind)
            if pair is not None:
                x[:, off + pair[0] : off + pair[1] + 1] = np.sort(x[:, off + pair[0] : off + pair[1] + 1], axis=1)
        for kind in set(self.kinds):
            offs = [off for k, off in self._offsets() if k is kind]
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
        return tuple(kind.polys(x, off) for kind, off in self._offsets())

    def describe(self, x) -> list[dict]:
        """Human-readable parameters of each section (time constants [s], frequencies [rad/s], damping ratios)."""
        return [kind.describe(x, off) for kind, off in self._offsets()]

    def numeric_sections(self, x) -> tuple:
        """Sections as tuples of floats."""
        return tuple((tuple(float(v) for v in n), tuple(float(v) for v in d)) for n, d in self.sections(np.asarray(x, dtype=float)))


def structure_of(spec: FilterSpec) -> FilterStructure:
    """The filter structure a problem's ``filter`` block asks for."""
    return FilterStructure(spec)
