"""Filter section kinds and filter structures: one class per kind, in one registry.

Terms
-----
section
    One factor ``num(s)/den(s)`` of the filter ``Q(s)``, a cascade (product) of sections.
    Polynomials are in descending powers of s; every section is stable, minimum-phase and
    proper with ``num(0) = den(0)``, so ``Q(0) = 1``.
section kind
    A :class:`SectionKind` subclass: what one section is. Its ``name`` is the section's
    ``type`` in ``controller.json`` and its key in :data:`KINDS`; its ``keys`` are its
    natural parameters (time constants [s], natural frequencies [rad/s], damping ratios),
    written to the file under those names; ``quantities`` says which range of the problem's
    ``filter`` block bounds each one. The optimiser's variables of a section are the
    logarithms of its parameters, in the order of ``keys``.
structure
    The problem's ``filter.structure``: the rule that turns ``sections`` or ``order`` into a
    cascade of kinds (:class:`Repeat`: ``sections`` sections of one kind; :class:`Rational`;
    :class:`Unfiltered`), in :data:`STRUCTURES`.

A kind's expressions are written once, generically: :meth:`SectionKind.coefficients` takes
the logarithms and the exponential to use (NumPy's for numbers, CasADi's for the optimiser's
expressions), so the optimiser, the scan and the certificate evaluate the same formula.
Sampling needs nothing of a kind: the sampled law discretises the whole force path from its
poles and zeros (:mod:`synth.model.law`), whatever sections ``Q`` is made of.

Adding a kind is one class and one :func:`register` call (docs/sections.md); an unknown kind
or structure is refused with one line by the problem reader, the file reader and the writer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from synth.errors import ProblemError
from synth.problem.kinds import Structure

__all__ = [
    "SectionKind",
    "DenominatorMap",
    "FirstOrder",
    "Notch",
    "SecondOrder",
    "KINDS",
    "kind_named",
    "Repeat",
    "Rational",
    "Unfiltered",
    "STRUCTURES",
    "structure_named",
    "structure_value",
    "kinds_of_values",
    "register",
    "unregister",
    "QUANTITIES",
]

#: the quantities a parameter may be: each takes its range from the problem's ``filter`` block
#: (``time``: ``tau`` [s]; ``frequency``: ``[1/tau.max, 1/tau.min]`` [rad/s]; ``damping``: ``damping``)
QUANTITIES = ("time", "frequency", "damping")


@dataclass(frozen=True)
class DenominatorMap:
    """A section's denominator as free coefficients ``d`` for the cvxpy backend's exact block.

    The denominator is ``1 + sum_k d_k s^powers[k]`` (plus a term shared with the
    numerator, through ``coupling``). The section's variables ``idx`` (indices within the
    section) are ``L @ log d + coupling @ x + const``; ``coupling[r]`` lists
    ``(index within the section, factor)`` pairs.
    """

    idx: tuple[int, ...]
    powers: tuple[int, ...]
    L: tuple[tuple[float, ...], ...]
    coupling: tuple[tuple[tuple[int, float], ...], ...]
    const: tuple[float, ...]


class SectionKind:
    """One kind of filter section: parameters, bounds, expression, file keys (module docstring).

    A subclass sets the class attributes and :meth:`coefficients`; the rest has defaults.

    Attributes
    ----------
    name : str
        The section's ``type`` in ``controller.json``; the kind's key in :data:`KINDS`.
    keys : tuple of str
        Natural parameters, in the order of the optimiser's variables (their logarithms).
    quantities : tuple of str
        For each key, one of :data:`QUANTITIES`: the range of the ``filter`` block bounding it.
    rank : int
        The variable consecutive sections of this kind are ordered by (breaks the symmetry
        of the cascade); ``ascending`` orders it up, else down.
    ordered : (int, int) or None
        A pair ``(a, b)`` with ``x[a] <= x[b]`` inside a section, applied where the
        structure asks for it (a lag's ``tau1 <= tau2``, a notch's ``zeta_num <= zeta_den``).
    denominator : DenominatorMap or None
        The cvxpy backend's exact block; None: that backend refuses the kind.
    """

    name: ClassVar[str] = ""
    keys: ClassVar[tuple[str, ...]] = ()
    quantities: ClassVar[tuple[str, ...]] = ()
    rank: ClassVar[int] = 0
    ascending: ClassVar[bool] = True
    ordered: ClassVar[tuple[int, int] | None] = None
    denominator: ClassVar[DenominatorMap | None] = None

    @classmethod
    def width(cls) -> int:
        """Number of optimiser variables of a section (one per key)."""
        return len(cls.keys)

    @classmethod
    def bounds(cls, ranges: dict[str, tuple[float, float]]) -> list[tuple[float, float]]:
        """Bounds of the variables (logarithms), from ``ranges``: quantity -> (lower, upper) logarithm."""
        return [ranges[q] for q in cls.quantities]

    @staticmethod
    def coefficients(v, exp) -> tuple:
        """``(num, den)`` from the logarithms ``v`` (one per key), with ``exp`` the exponential for their type.

        ``v`` holds NumPy numbers or arrays (many candidates at once) or CasADi
        expressions; use only arithmetic and ``exp`` on them.
        """
        raise NotImplementedError

    @classmethod
    def natural(cls, values) -> tuple:
        """``(num, den)`` from the natural values (in the order of :attr:`keys`), as the file reader rebuilds it.

        The default takes their logarithms through :meth:`coefficients`; a file then keeps
        the coefficients beside the values wherever that does not give them back to the bit.
        """
        num, den = cls.coefficients([math.log(float(x)) for x in values], np.exp)
        return (tuple(float(c) for c in num), tuple(float(c) for c in den))

    @classmethod
    def describe(cls, x, off: int) -> dict:
        """``{"type": name, key: value}``: the section's natural values from the variables ``x[off:]``, as written."""
        return {"type": cls.name, **{k: float(np.exp(x[off + i])) for i, k in enumerate(cls.keys)}}

    @classmethod
    def signature(cls) -> str:
        """``name (key, key, ...)``, for messages."""
        return f"{cls.name} ({', '.join(cls.keys)})"


def _second(lw, lz, exp):
    """``s^2/w^2 + 2 zeta s/w + 1`` from ``log w`` and ``log zeta``."""
    return (exp(-2.0 * lw), 2.0 * exp(lz - lw), 1.0)


def _natural_second(w: float, zeta: float) -> tuple[float, float, float]:
    """``s^2/w^2 + 2 zeta s/w + 1`` from ``w`` [rad/s] and ``zeta``."""
    return (1.0 / w**2, 2.0 * zeta / w, 1.0)


class FirstOrder(SectionKind):
    """``(tau1 s + 1)/(tau2 s + 1)``; variables ``(log tau1, log tau2)``, ordered ``tau1 <= tau2`` in a lag."""

    name, keys, quantities, rank, ordered = "first_order", ("tau1", "tau2"), ("time", "time"), 1, (0, 1)
    denominator = DenominatorMap((1,), (1,), ((1.0,),), ((),), (0.0,))  # d = tau2

    @staticmethod
    def coefficients(v, exp):
        return ((exp(v[0]), 1.0), (exp(v[1]), 1.0))

    @classmethod
    def natural(cls, values):
        tau1, tau2 = (float(v) for v in values)
        return ((tau1, 1.0), (tau2, 1.0))


class Notch(SectionKind):
    """``(s^2/w^2 + 2 zn s/w + 1)/(s^2/w^2 + 2 zd s/w + 1)``, ``zn <= zd``; variables ``(log w, log zn, log zd)``."""

    name, keys, quantities = "notch", ("w", "zeta_num", "zeta_den"), ("frequency", "damping", "damping")
    rank, ascending, ordered = 0, False, (1, 2)
    # the s^2 coefficient 1/w^2 is shared with the numerator: d = 2 zd/w, log zd = log d + log w - log 2
    denominator = DenominatorMap((2,), (1,), ((1.0,),), (((0, 1.0),),), (-math.log(2.0),))

    @staticmethod
    def coefficients(v, exp):
        return (_second(v[0], v[1], exp), _second(v[0], v[2], exp))

    @classmethod
    def natural(cls, values):
        w, zn, zd = (float(v) for v in values)
        return (_natural_second(w, zn), _natural_second(w, zd))


class SecondOrder(SectionKind):
    """``(s^2/wn^2 + 2 zn s/wn + 1)/(s^2/wd^2 + 2 zd s/wd + 1)``; variables ``(log wn, log zn, log wd, log zd)``."""

    name, keys = "second_order", ("w_num", "zeta_num", "w_den", "zeta_den")
    quantities, rank, ascending = ("frequency", "damping", "frequency", "damping"), 2, False
    # (a2 s^2 + a1 s + 1), a2 = 1/w^2, a1 = 2 zeta/w
    denominator = DenominatorMap((2, 3), (2, 1), ((-0.5, 0.0), (-0.5, 1.0)), ((), ()), (0.0, -math.log(2.0)))

    @staticmethod
    def coefficients(v, exp):
        return (_second(v[0], v[1], exp), _second(v[2], v[3], exp))

    @classmethod
    def natural(cls, values):
        wn, zn, wd, zd = (float(v) for v in values)
        return (_natural_second(wn, zn), _natural_second(wd, zd))


#: the section kinds by :attr:`SectionKind.name` (the ``type`` of a section in controller.json)
KINDS: dict[str, type[SectionKind]] = {k.name: k for k in (FirstOrder, Notch, SecondOrder)}


def _listed(names) -> str:
    quoted = [repr(str(n)) for n in names]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


def kind_named(name: Any) -> type[SectionKind] | None:
    """The kind called ``name`` (a section's ``type``), None when there is none (any value, not only text)."""
    return KINDS.get(name) if isinstance(name, str) else None


# ---- structures ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Repeat:
    """``sections`` sections of ``kind``; ``ordered``: each keeps its kind's order condition."""

    kind: type[SectionKind]
    ordered: bool = True

    def cascade(self, sections: int, order: int) -> tuple[type[SectionKind], ...]:
        """The kinds of the cascade, in order."""
        return (self.kind,) * sections

    @property
    def allowed(self) -> tuple[type[SectionKind], ...]:
        """The kinds a hand-given section of this structure may be."""
        return (self.kind,)

    def size(self, sections: int, order: int) -> int:
        """Sections in cascade (the cost measure of the problem limits)."""
        return sections


@dataclass(frozen=True)
class Rational:
    """Numerator and denominator of degree ``order``: ``order // 2`` second-order sections, a first-order one if odd."""

    ordered: bool = False

    def cascade(self, sections: int, order: int) -> tuple[type[SectionKind], ...]:
        return (SecondOrder,) * (order // 2) + (FirstOrder,) * (order % 2)

    @property
    def allowed(self) -> tuple[type[SectionKind], ...]:
        return (SecondOrder, FirstOrder)

    def size(self, sections: int, order: int) -> int:
        return (order + 1) // 2


@dataclass(frozen=True)
class Unfiltered:
    """``Q = 1``: no sections."""

    ordered: bool = False

    def cascade(self, sections: int, order: int) -> tuple[type[SectionKind], ...]:
        return ()

    @property
    def allowed(self) -> tuple[type[SectionKind], ...]:
        return ()

    def size(self, sections: int, order: int) -> int:
        return 1


#: the problem's ``filter.structure`` names -> their rule
STRUCTURES: dict[str, Repeat | Rational | Unfiltered] = {
    Structure.LAG: Repeat(FirstOrder, ordered=True),
    Structure.LEAD_LAG: Repeat(FirstOrder, ordered=False),
    Structure.NOTCH: Repeat(Notch, ordered=True),
    Structure.RATIONAL: Rational(),
    Structure.NONE: Unfiltered(),
}


_BUILT_IN = frozenset(s.value for s in Structure)


def structure_value(value: Any) -> str:
    """``value`` as a structure name (the :class:`~synth.problem.kinds.Structure` member for a built-in one).

    Raises
    ------
    synth.errors.ProblemError
        When ``value`` names no structure (the problem reader places it at ``filter.structure``).
    """
    if isinstance(value, str) and value in STRUCTURES:
        return Structure(value) if value in _BUILT_IN else str(value)
    raise ProblemError("", f"Input should be {_listed(STRUCTURES)} (got {value!r})", "use one of the listed values")


def structure_named(name: Any) -> Repeat | Rational | Unfiltered:
    """The rule of the structure ``name``; a :class:`ValueError` (one line, how to fix) when there is none."""
    if isinstance(name, str) and name in STRUCTURES:
        return STRUCTURES[name]
    raise ValueError(f"unknown filter structure {name!r}; use {_listed(STRUCTURES)}")


def kinds_of_values(structure: str, values: tuple = ()) -> tuple[type[SectionKind], ...]:
    """The kinds of hand-given natural ``values`` (one tuple per section) of ``structure``, each told by its length.

    Raises
    ------
    ValueError
        When a tuple does not fit the structure, naming what it expects.
    """
    allowed = structure_named(structure).allowed
    out = []
    for i, v in enumerate(values):
        kind = next((k for k in allowed if k.width() == len(v)), None)
        if kind is None:
            expects = " or ".join("(" + ", ".join(k.keys) + ")" for k in allowed) or "no sections"
            raise ValueError(
                f"section {i} of a {structure} filter has {len(v)} values; a {structure} filter takes {expects}"
            )
        out.append(kind)
    return tuple(out)


# ---- registering a kind -------------------------------------------------------------------------


def _check_kind(kind: type[SectionKind]) -> None:
    """Refuse a kind whose attributes do not fit together, or whose two formulas disagree."""
    where = f"section kind {getattr(kind, '__name__', kind)!r}"
    if not (isinstance(kind, type) and issubclass(kind, SectionKind)):
        raise TypeError(f"{where} is not a SectionKind subclass; derive it from SectionKind")
    if not kind.name or not kind.name.isidentifier():
        raise ValueError(f"{where} has name {kind.name!r}; give it a name of letters, digits and underscores")
    if not kind.keys or len(kind.quantities) != len(kind.keys) or any(q not in QUANTITIES for q in kind.quantities):
        raise ValueError(
            f"{where}: give one quantity of {', '.join(QUANTITIES)} per key "
            f"(keys {kind.keys}, quantities {kind.quantities})"
        )
    if {"type", "num", "den"} & set(kind.keys):
        raise ValueError(f"{where}: 'type', 'num' and 'den' are the file's own keys of a section; rename it")
    v = [0.3 * (i + 1) - 1.0 for i in range(kind.width())]
    num, den = (np.asarray(p, dtype=float) for p in kind.coefficients(v, np.exp))
    back = [np.asarray(p, dtype=float) for p in kind.natural([math.exp(x) for x in v])]
    if num.size > den.size or not math.isclose(float(num[-1]), float(den[-1]), rel_tol=1e-12):
        raise ValueError(f"{where}: a section must be proper with num(0) = den(0) (Q(0) = 1); got num {num}, den {den}")
    agree = len(back) == 2 and all(
        a.shape == b.shape and np.allclose(a, b, rtol=1e-12, atol=0.0) for a, b in zip((num, den), back)
    )
    if not agree:
        raise ValueError(f"{where}: natural() does not give the coefficients coefficients() gives; make them agree")
    width = kind.width()
    inside = [kind.rank, *(kind.ordered or ())]
    if any(not 0 <= i < width for i in inside):
        raise ValueError(f"{where}: rank {kind.rank} and ordered {kind.ordered} must index its {width} variables")
    if kind.denominator is not None:
        _check_denominator(kind, v, den, where)


def _check_denominator(kind: type[SectionKind], v: list[float], den: np.ndarray, where: str) -> None:
    """Refuse a :class:`DenominatorMap` that does not give the denominator's coefficients at the variables ``v``."""
    m = kind.denominator
    assert m is not None  # called only for a kind with a denominator map
    n = len(m.idx)
    shapes = len(m.powers) == n and len(m.L) == n and len(m.coupling) == n and len(m.const) == n
    if not shapes or any(len(row) != n for row in m.L) or any(not 0 <= i < kind.width() for i in m.idx):
        raise ValueError(f"{where}: its denominator map needs one power, L row (of {n}), coupling and const per index")
    rhs = [v[j] - m.const[r] - sum(f * v[i] for i, f in m.coupling[r]) for r, j in enumerate(m.idx)]
    d = np.exp(np.linalg.solve(np.array(m.L, dtype=float), np.array(rhs)))
    got = [float(den[den.size - 1 - p]) if p < den.size else 0.0 for p in m.powers]
    if not np.allclose(got, d, rtol=1e-12, atol=0.0):
        raise ValueError(f"{where}: its denominator map gives coefficients {d}, the denominator {got}; fix the map")


def register(kind: type[SectionKind], *, structure: str | None = None) -> type[SectionKind]:
    """Add ``kind`` to :data:`KINDS` and, with ``structure``, the structure ``sections`` sections of it.

    A problem then names it by ``filter.structure: <structure>``; every reader knows it. Returns
    ``kind`` (so this works as a class decorator through :func:`functools.partial`).

    Raises
    ------
    ValueError
        When the name or structure is taken, or the kind's attributes or formulas do not fit.
    """
    _check_kind(kind)
    if kind.name in KINDS:
        raise ValueError(f"a section kind is already called {kind.name!r}; give the new kind another name")
    if structure is not None and (not structure.isidentifier() or structure in STRUCTURES):
        raise ValueError(f"filter structure {structure!r} is taken or not a name; give another structure name")
    KINDS[kind.name] = kind
    if structure is not None:
        STRUCTURES[structure] = Repeat(kind, ordered=True)
    return kind


def unregister(kind: type[SectionKind]) -> None:
    """Remove ``kind`` and the structures made of it only (a built-in kind cannot be removed)."""
    if kind in (FirstOrder, Notch, SecondOrder):
        raise ValueError(f"{kind.name} is a built-in section kind; it cannot be removed")
    if KINDS.get(kind.name) is kind:
        del KINDS[kind.name]
    for name in [n for n, rule in STRUCTURES.items() if isinstance(rule, Repeat) and rule.kind is kind]:
        del STRUCTURES[name]
