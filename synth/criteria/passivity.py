"""Passivity of the contact (``environment: passive``), in the form the optimiser uses.

The contact is stable with any passive environment when the admittance ``T``
is passive: ``Im T(jw) <= 0`` for every ``w > 0``. The measure

    ``(Im T + margin |T|) / |T|``

is positive where ``T`` is not passive with that relative margin. The scan and
the exchange use it with no margin; the optimiser keeps it below zero with
:data:`PASSIVE_MARGIN`. The exact test (signs of a polynomial between its roots,
no grid) is :func:`synth.criteria.certify.passivity`. Frequencies are in rad/s,
``T`` in m/N.

:class:`Passivity` is the criterion, required with ``robustness.environment: passive``.
"""

from __future__ import annotations

import numpy as np

from synth.criteria.criterion import Criterion, Evidence, NlpSlot, model_responses
from synth.model.cplx import Cplx

__all__ = ["PASSIVE_MARGIN", "passivity_measure", "Passivity", "PASSIVITY"]

#: with ``environment: passive`` the optimiser keeps ``Im T <= -PASSIVE_MARGIN |T|``
PASSIVE_MARGIN = 1e-3

_TINY = np.finfo(float).tiny


def passivity_measure(t, margin=0.0, *, sqrt=np.sqrt):
    """``(Im T + margin |T|)/|T|``: positive where ``T`` is not passive with ``margin``.

    Parameters
    ----------
    t : complex ndarray or Cplx
        The admittance ``T(jw)`` (:func:`synth.model.loop.admittance`), or any
        positive multiple of it. A :class:`Cplx` (e.g. of CasADi expressions) takes
        ``|T|`` as ``sqrt(Re T^2 + Im T^2)`` with the given ``sqrt``; a NumPy array
        takes it from :func:`numpy.abs`, floored at the smallest normal float.
    margin : float
        Relative margin (dimensionless); 0 for the bare measure.
    """
    if isinstance(t, Cplx):
        # each |T| formed on its own, as the optimiser's graph has always had it: one shared node
        # changes the rounding of its exact derivatives (and so the last digits of designs)
        top = t.im if margin == 0.0 else t.im + margin * sqrt(t.abs2())
        return top / sqrt(t.abs2())
    im, mag = t.imag, np.maximum(np.abs(t), _TINY)
    if margin != 0.0:
        im = im + margin * mag
    return im / mag


def _admittance(p, s, c, d) -> np.ndarray:
    from synth.model.loop import admittance

    return admittance(p, s, c, d).to_complex()


class Passivity(Criterion):
    """``Im T(jw) <= 0`` for every ``w > 0`` in every base model (``passivity:`` lines of the diagnosis)."""

    key = "passivity"
    name = "passivity"
    text = "passivity Im T(jw) <= 0 for all w > 0, environment passive"
    certificate_tag = "passivity"
    rows_per_slot = 1

    def holds(self, ev: Evidence) -> bool:
        return ev.certificate.passive

    def violation(self, problem, plant, design, w):
        out = np.full(w.size, -np.inf)
        for p, s, c, d in model_responses(plant, design, w):
            out = np.maximum(out, passivity_measure(_admittance(p, s, c, d)))
        return out

    def new_frequencies(self, ev: Evidence) -> list[float]:
        import math

        out: list[float] = []
        # the exact test's violation intervals: their worst test point and the ends of finite ones
        for sc in ev.certificate.scenarios:
            pv = sc.passivity
            if pv is not None and not pv.passive:
                out.append(pv.at_frequency)
                out += [math.sqrt(a * b) for a, b in pv.violations if a > 0 and math.isfinite(b)]
        return out

    def nlp_rows(self, slot: NlpSlot) -> list:
        # T = (1 + delta)/(m s^2 (c + delta)); m s^2 < 0 on the jw axis
        t = (1.0 + slot.delta) / (slot.ms2 * (slot.c + slot.delta))
        return [passivity_measure(t, PASSIVE_MARGIN, sqrt=slot.ca.sqrt)]

    def constraint(self, problem, plant, design, w):
        models = model_responses(plant, design, w)
        return [passivity_measure(_admittance(p, s, c, d), PASSIVE_MARGIN) for p, s, c, d in models]

    def scan_violation(self, problem, pl, t, c, d):
        from synth.model.loop import admittance

        return passivity_measure(admittance(pl, t.s, c, d))

    def candidate_violation(self, problem, gamma, r):
        return passivity_measure(-_scaled(r), PASSIVE_MARGIN).max(axis=0)

    def candidate_rows(self, problem, gamma, r):
        return [passivity_measure(-_scaled(r), PASSIVE_MARGIN)]

    def stock_violation(self, problem, fd):
        return passivity_measure(fd.T, PASSIVE_MARGIN).max(axis=0)


def _scaled(r) -> np.ndarray:
    """``-m w^2 T = (P + beta)/(A + beta)`` of candidates (``r``: their responses), shape (n_scen, S, nw).

    With ``s = jw``, ``T = (1 + delta)/(m s^2 (c + delta)) = -(P + beta)/(m w^2 (A + beta))``,
    a positive multiple of ``(P + beta)/(A + beta)`` with the sign changed.
    """
    return (r.P[None] + r.beta) / (r.A[None, None, :] + r.beta)


#: the built-in instance
PASSIVITY = Passivity()
