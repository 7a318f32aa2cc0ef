"""The (3.55) ratio: robust stability whatever the base's phase (``robustness.phase: unknown``).

The ratio ``gamma |delta| / d(c)`` (:func:`synth.model.loop.phase_radius` gives ``d(c)``, the
distance from the origin to the set of ``-delta`` that puts ``T`` on the negative real axis)
must stay below 1 for every ``w > 0`` [rad/s]; the optimisers keep it below the design target
``robustness.max_ratio`` (rho). The exact check is
:func:`synth.criteria.certify.ratio_certificate` (dense grid, refined peaks, the tails from
leading coefficients). With the ratio below 1, ``T`` cannot reach the negative real axis, so
the no-crossing criterion is implied (:attr:`Ratio.subsumes`).

Its smooth form for the optimisers is :func:`ratio_smooth`: two rows per frequency, one per ray
of the bad set (docs/theory.md section 4).
"""

from __future__ import annotations

import numpy as np

from synth.criteria.criterion import Criterion, Evidence, NlpSlot
from synth.model.cplx import Cplx

__all__ = ["Ratio", "RATIO", "TARGET_SLACK", "ratio_smooth"]

#: slack of the exchange on the (3.55) target rho: a certificate within it is on target
TARGET_SLACK = 2e-3

_TINY = np.finfo(float).tiny
#: the start scan's floor on d(c) (the scan has always used this one)
_SCAN_FLOOR = 1e-300


def ratio_smooth(c: Cplx, g2, rho, *, fmin=np.minimum) -> list:
    """(3.55) as two rows ``<= 0`` that are smooth where the ratio's closed form is not (docs/theory.md section 4).

    For each ray of the bad set, ``(g^2 - rho^2 d^2)/(g^2 + rho^2 d^2)`` with
    ``d^2 = (Im c^2 + min(0, u)^2)/|1 - c|^2``, ``u`` in ``{Re c - 1, Re c - |c|^2}``;
    ``g^2 = gamma^2 |delta|^2`` and ``rho`` the target ``robustness.max_ratio``.
    ``c`` a :class:`Cplx` of NumPy arrays (``|1 - c|^2`` floored at the smallest
    normal float) or of CasADi expressions (with ``fmin=casadi.fmin``).
    """
    rows = []
    for u in (c.re - 1.0, c.re - c.abs2()):
        # |1 - c|^2 formed anew for each ray, as the IPOPT graph always had it: one shared node
        # changes the rounding of its exact derivatives (and the last digits of designs)
        d2 = (c.im * c.im + fmin(0.0, u) ** 2) / _floored((1.0 - c).abs2())
        rows.append((g2 - rho * rho * d2) / (g2 + rho * rho * d2))
    return rows


def _floored(v):
    """``v`` floored at the smallest normal float when it is a NumPy array (a CasADi expression as it is)."""
    return np.maximum(v, _TINY) if isinstance(v, np.ndarray) else v


class Ratio(Criterion):
    """(3.55) over every ``w > 0`` (``(3.55):`` lines of the diagnosis)."""

    key = "ratio"
    name = "(3.55)"
    text = "(3.55), base phase unknown"
    certificate_tag = "(3.55)"
    subsumes = ("no_crossing",)
    rows_per_slot = 2
    filter_bound = True
    sided = True

    def holds(self, ev: Evidence) -> bool:
        return ev.certificate.ratio.holds

    def on_target(self, ev: Evidence) -> bool:
        """The worst ratio within the target ``robustness.max_ratio`` plus :data:`TARGET_SLACK`."""
        return ev.certificate.ratio.max_ratio <= ev.problem.robustness.max_ratio + TARGET_SLACK

    def worst_model(self, ev: Evidence) -> int:
        """The model of largest ratio at the certificate's worst frequency."""
        from synth.model.loop import frequency_data

        fd = frequency_data(ev.plant, ev.design, np.array([ev.certificate.ratio.at_frequency]))
        return int(np.argmax(fd.ratio[:, 0]))

    def violation(self, problem, plant, design, w):
        from synth.model.loop import ratio

        return ratio(plant, design, w) - problem.robustness.max_ratio

    def first_frequencies(self, problem, grid):
        return [grid[-1]]  # the tail w -> inf, where the ratio settles to its limit

    def new_frequencies(self, ev: Evidence) -> list[float]:
        r = ev.certificate.ratio
        return [r.at_frequency] if r.max_ratio > ev.problem.robustness.max_ratio else []

    def nlp_rows(self, slot: NlpSlot) -> list:
        return ratio_smooth(slot.c, slot.gamma * slot.gamma * slot.delta.abs2(), slot.max_ratio, fmin=slot.ca.fmin)

    def constraint(self, problem, plant, design, w):
        return [self.violation(problem, plant, design, w)]

    def scan_violation(self, problem, pl, t, c, d):
        from synth.model.loop import phase_radius

        return pl.gamma * np.abs(d) / np.maximum(phase_radius(c), _SCAN_FLOOR) - problem.robustness.max_ratio

    def candidate_violation(self, problem, gamma, r):
        from synth.model.loop import phase_radius

        rad = phase_radius(r.c)
        g = gamma * np.abs(r.delta).max(axis=0)
        worst = g / np.maximum(rad, _TINY) if g.size else np.zeros((0, r.w.size))
        return worst / problem.robustness.max_ratio - 1.0

    def candidate_rows(self, problem, gamma, r):
        g2 = gamma**2 * np.abs(r.delta) ** 2  # (scen, S, nw)
        return ratio_smooth(Cplx(r.c.real, r.c.imag), g2, problem.robustness.max_ratio)

    def stock_violation(self, problem, fd):
        return fd.worst_ratio / problem.robustness.max_ratio - 1.0


#: the built-in instance
RATIO = Ratio()
