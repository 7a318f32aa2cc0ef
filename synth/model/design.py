"""A controller design: the servo gains and the filter Q as a cascade of sections (immutable).

Polynomials in descending powers of s; gains in N/m and N s/m.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from synth.model.plant import Plant, servo_gains
from synth.problem.kinds import Scheme
from synth.problem.section_kinds import FirstOrder, kinds_of_values, structure_value

__all__ = ["Design"]


class _Record(tuple):
    """An immutable mapping as a tuple of ``(key, value)`` pairs (picklable, unlike a mapping proxy)."""

    def get(self, key, default=None):
        return next((v for k, v in self if k == key), default)

    def __getitem__(self, key):
        if isinstance(key, str):
            for k, v in self:
                if k == key:
                    return v
            raise KeyError(key)
        return tuple.__getitem__(self, key)


def _frozen(value):
    """A deep, immutable copy of JSON-like ``value`` (mappings become :class:`_Record`, lists tuples)."""
    if isinstance(value, Mapping):
        return _Record((k, _frozen(v)) for k, v in value.items())
    if isinstance(value, (list, tuple)) and not isinstance(value, _Record):
        return tuple(_frozen(v) for v in value)
    return value


def _thawed(value):
    """A plain, mutable copy of a :func:`_frozen` value (mappings as dicts, sequences as lists)."""
    if isinstance(value, _Record):
        return {k: _thawed(v) for k, v in value}
    if isinstance(value, tuple):
        return [_thawed(v) for v in value]
    return value


@dataclass(frozen=True, init=False)
class Design:
    """A controller: servo gains and the filter Q as a cascade of sections (immutable).

    Parameters
    ----------
    scheme : {"position", "force"}
    kp, kd : float
        Servo ``G_s = kd s + kp`` [N/m, N s/m]; zero for the force scheme.
    sections : tuple of (num, den)
        Each section of Q as polynomial coefficients in descending powers of s,
        e.g. ``((tau1, 1.0), (tau2, 1.0))`` for a lag. Empty means ``Q = 1``.
    alpha : float or None
        The servo scale of eq. 3.57 when the servo is of that form.
    structure : str
        Name of the filter structure the sections came from.
    params : dict, optional
        ``{"sections": [...]}``: the sections' natural parameters as controller.json
        writes them (:meth:`synth.model.filters.FilterStructure.describe`); kept as
        an immutable copy in :attr:`described`.
    """

    scheme: str
    kp: float
    kd: float
    sections: tuple[tuple[tuple[float, ...], tuple[float, ...]], ...]
    alpha: float | None
    structure: str
    #: the sections' descriptions (read-only mappings), empty when none were given
    described: tuple = field(default=(), compare=False)

    def __init__(
        self,
        scheme: str,
        kp: float = 0.0,
        kd: float = 0.0,
        sections=(),
        alpha: float | None = None,
        structure: str = "lag",
        params: Mapping | None = None,
        *,
        described=None,
    ):
        if described is None:
            described = (params or {}).get("sections") or ()
        for name, value in (
            ("scheme", scheme),
            ("kp", kp),
            ("kd", kd),
            ("sections", tuple(sections)),
            ("alpha", alpha),
            ("structure", structure),
            ("described", _frozen(tuple(described))),
        ):
            object.__setattr__(self, name, value)

    def scaled_gains(self, factor: float) -> "Design":
        """The same design with servo gains ``factor kp``, ``factor kd`` (the law at another mass when it follows the
        mass)."""
        if factor == 1.0:
            return self
        return Design(
            self.scheme,
            self.kp * factor,
            self.kd * factor,
            self.sections,
            self.alpha,
            self.structure,
            described=self.described,
        )

    @property
    def params(self) -> dict:
        """``{"sections": [...]}`` (a fresh copy of :attr:`described`), or ``{}`` without descriptions."""
        return {"sections": _thawed(self.described)} if self.described else {}

    @staticmethod
    def lag(scheme: str, taus, *, kp: float = 0.0, kd: float = 0.0, alpha: float | None = None) -> "Design":
        """Design with Q a cascade of ``(tau1 s + 1)/(tau2 s + 1)`` for each ``(tau1, tau2)`` in ``taus``."""
        secs = tuple(((float(t1), 1.0), (float(t2), 1.0)) for t1, t2 in taus)
        return Design(scheme, float(kp), float(kd), secs, alpha, "lag")

    @staticmethod
    def of_structure(
        scheme: str, structure: str, values=(), *, kp: float = 0.0, kd: float = 0.0, alpha: float | None = None
    ) -> "Design":
        """Design with Q of ``structure`` from each section's natural ``values`` (one tuple per section).

        ``lag``/``lead_lag`` take ``(tau1, tau2)`` [s] per section (as :meth:`lag`);
        ``notch`` ``(w, zeta_num, zeta_den)``; ``rational`` ``(w_num, zeta_num, w_den,
        zeta_den)`` or ``(tau1, tau2)``; ``none`` no values. Sections other than
        first-order ones carry their description (:attr:`params`).
        """
        kinds = kinds_of_values(structure, tuple(tuple(v) for v in values))
        secs = tuple(k.natural(v) for k, v in zip(kinds, values))
        described = (
            ()
            if all(k is FirstOrder for k in kinds)
            else tuple({"type": k.name, **{key: float(x) for key, x in zip(k.keys, v)}} for k, v in zip(kinds, values))
        )
        return Design(scheme, float(kp), float(kd), secs, alpha, structure_value(structure), described=described)

    @staticmethod
    def from_alpha(plant: Plant, alpha: float, taus=(), structure: str = "lag") -> "Design":
        """Position-scheme design with the servo of eq. 3.57 at scale ``alpha`` and Q of ``structure`` (see
        :meth:`of_structure`)."""
        kp, kd = servo_gains(plant, alpha)
        return Design.of_structure(Scheme.POSITION, structure, taus, kp=kp, kd=kd, alpha=float(alpha))
