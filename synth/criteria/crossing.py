"""No crossing of the negative real axis (docs/theory.md section 3), in the form the optimiser uses.

``T`` of a base model reaches the negative real axis only where
``v = (c + delta)/(1 + delta)`` is a positive real number, i.e. where ``v`` lies in
the closed first quadrant. The measure

    ``min(Re v, Im v + margin |v|) / |v|``

is positive there (with ``margin`` > 0: within ``margin |v|`` below the real
axis too) and non-positive where the crossing cannot happen. The scan and the
exchange use it with no margin; the optimiser keeps it below zero with
:data:`CROSSING_MARGIN`. The exact test (roots of a polynomial, no grid) is
:func:`synth.criteria.certify.crossings`. Frequencies are in rad/s.

:class:`NoCrossing` is the criterion (always required; imposed by the optimisers when the
(3.55) ratio, which implies it, is not).
"""

from __future__ import annotations

import numpy as np

from synth.criteria.criterion import Criterion, Evidence, NlpSlot, model_responses
from synth.model.cplx import Cplx

__all__ = ["CROSSING_MARGIN", "crossing_point", "crossing_measure", "crossing_violation", "NoCrossing", "NO_CROSSING"]

#: with ``phase: known`` the optimiser keeps ``Im v <= -CROSSING_MARGIN |v|`` where ``Re v > 0``
CROSSING_MARGIN = 1e-3

_TINY = np.finfo(float).tiny


def crossing_point(c, delta):
    """``v = (c + delta)/(1 + delta)`` (complex NumPy arrays or :class:`Cplx`)."""
    return (c + delta) / (1.0 + delta)


def crossing_measure(v, margin=0.0, *, fmin=np.minimum, sqrt=np.sqrt):
    """``min(Re v, Im v + margin |v|)/|v|``: positive where ``T`` may reach the negative real axis.

    Parameters
    ----------
    v : complex ndarray or Cplx
        :func:`crossing_point`. A :class:`Cplx` (e.g. of CasADi expressions) takes
        ``|v|`` as ``sqrt(Re v^2 + Im v^2)`` with the given ``fmin`` and ``sqrt``
        (``casadi.fmin``, ``casadi.sqrt`` for the optimiser's smooth form); a NumPy
        array takes ``|v|`` from :func:`numpy.abs`, floored at the smallest normal float.
    margin : float or expression
        Relative margin below the real axis (dimensionless); 0 for the bare measure.
    """
    if isinstance(v, Cplx):
        re, im, mag = v.re, v.im, sqrt(v.abs2())
    else:
        re, im, mag = v.real, v.imag, np.maximum(np.abs(v), _TINY)
    if not (isinstance(margin, (int, float)) and margin == 0.0):
        im = im + margin * mag
    return fmin(re, im) / mag


def crossing_violation(c, delta, margin=0.0):
    """:func:`crossing_measure` of ``(c, delta)`` (complex NumPy arrays): ``<= 0`` holds."""
    return crossing_measure(crossing_point(c, delta), margin)


class NoCrossing(Criterion):
    """``T(jw)`` never on the negative real axis, so contact is stable against every wall (``no-crossing:`` lines)."""

    key = "no_crossing"
    name = "no crossing"
    text = "no crossing of the negative real axis, base phase known ((3.55) reported, not required)"
    certificate_tag = "no-crossing"
    rows_per_slot = 1

    def holds(self, ev: Evidence) -> bool:
        return ev.certificate.no_crossing

    def worst_model(self, ev: Evidence) -> int | None:
        """The first model where ``T`` is unstable or crosses the negative real axis."""
        bad = [i for i, sc in enumerate(ev.certificate.scenarios) if not sc.stable or sc.crossings]
        return bad[0] if bad else None

    def violation(self, problem, plant, design, w):
        out = np.full(w.size, -np.inf)
        for _, _, c, d in model_responses(plant, design, w):
            out = np.maximum(out, crossing_violation(c.to_complex(), d.to_complex()))
        return out

    def new_frequencies(self, ev: Evidence) -> list[float]:
        return [cr.w for sc in ev.certificate.scenarios for cr in sc.crossings]

    def nlp_rows(self, slot: NlpSlot) -> list:
        # v = (c + delta)/(1 + delta) stays off the first quadrant, by a margin |v| below its edge
        v = crossing_point(slot.c, slot.delta)
        return [crossing_measure(v, slot.crossing_margin, fmin=slot.ca.fmin, sqrt=slot.ca.sqrt)]

    def constraint(self, problem, plant, design, w):
        models = model_responses(plant, design, w)
        return [crossing_measure(crossing_point(c, d).to_complex(), CROSSING_MARGIN) for _, _, c, d in models]

    def scan_violation(self, problem, pl, t, c, d):
        return crossing_violation(c, d)

    def candidate_violation(self, problem, gamma, r):
        return crossing_measure(crossing_point(r.c[None], r.delta), CROSSING_MARGIN).max(axis=0)

    def candidate_rows(self, problem, gamma, r):
        return [crossing_measure(crossing_point(r.c[None], r.delta), CROSSING_MARGIN)]  # (scen, S, nw)

    def stock_violation(self, problem, fd):
        return np.max(crossing_violation(fd.c, fd.delta, CROSSING_MARGIN), axis=0)


#: the built-in instance
NO_CROSSING = NoCrossing()
