"""Sided slots: on which side of the positive real axis ``c(jw)`` must pass where it crosses it.

(3.55) fails wherever ``c`` is a positive real number (``d(c) = 0``), and holds on
either side of that axis. A criterion frequency therefore cannot tell a solve on
which side ``c`` belongs: a crossing between two of them stays hidden, and the
next solve only moves it off the new one. Where a design's ``c`` (its first
model's) crosses the axis, :func:`axis_excursions` names what would remove the
crossing, as :class:`synth.synthesis.backends.base.SidedSlots`:

- two crossings with ``c`` in the right half plane between them (a loop over or
  under the axis): three frequencies inside the loop, each with ``u = j sign(Im c)``,
  so that ``c`` is pushed across the axis there and the loop closes;
- one crossing on its own: nothing. Keeping ``c`` left of the origin there
  (``u = 1``) made the solves infeasible where the crossing is the way ``c`` reaches
  its high-frequency limit, and sent the exchange from their end points to designs
  far worse than it found without.

Frequencies are in rad/s.

Terms:

- *slot*: one row of the compiled NLP that imposes the criterion at one frequency [rad/s] (or the
  sampled loop at one wall [N/m]) passed in as a parameter; unused slots are left open;
- *seed*, *(3.55)*, *exchange*, *criterion*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math

import numpy as np

from synth.criteria.certify import Certificate, c_axis_frequencies
from synth.model.design import Design
from synth.model.loop import c_polys, first_model_c
from synth.synthesis.backends.base import SidedSlots
from synth.synthesis.context import Context

__all__ = ["axis_excursions", "merge_sided", "NO_SIDES"]

#: no sided slots
NO_SIDES = SidedSlots(np.zeros(0), np.zeros(0, dtype=complex))

#: where inside a loop (fractions of its log-frequency span) its sided slots go
_INSIDE = (0.25, 0.5, 0.75)


def axis_excursions(ctx: Context, design: Design, cert: Certificate) -> SidedSlots:
    """The sided slots that would remove the positive-real-axis crossings of ``design``'s ``c`` (see the module
    docstring).

    The crossings are the sign changes of ``Im c`` with ``Re c > 0`` on the
    certificate's dense grid, joined by the exact frequencies where ``c`` is real
    (:func:`synth.criteria.certify.c_axis_frequencies`) and their neighbours, so that
    a loop narrower than the grid is found too.
    """
    lo, hi = cert.ratio.checked_range
    w = np.logspace(math.log10(lo), math.log10(hi), cert.ratio.points)
    wc = c_axis_frequencies(ctx.plant, c_polys(ctx.plant, design))
    wc = wc[(wc > lo) & (wc < hi)]
    w = np.unique(np.r_[w, wc * (1.0 - 1e-7), wc, wc * (1.0 + 1e-7)])
    c = first_model_c(ctx.plant, design, w)
    # points where Im c rounds to zero carry no side: the sign changes are those between the others
    keep = c.imag != 0.0
    w, c = w[keep], c[keep]
    above, right = c.imag > 0, c.real > 0
    cross = np.flatnonzero((above[:-1] != above[1:]) & right[:-1] & right[1:])
    ws: list[float] = []
    us: list[complex] = []
    i = 0
    while i < cross.size:
        a = cross[i]
        if i + 1 < cross.size and np.all(right[a : cross[i + 1] + 2]):
            # a loop: the points from a + 1 to b lie on its side of the axis; push them across
            b = cross[i + 1]
            la, lb = math.log(w[a + 1]), math.log(w[b])
            ws += [math.exp(la + t * (lb - la)) for t in _INSIDE]
            us += [1j if above[a + 1] else -1j] * len(_INSIDE)
            i += 2
        else:
            i += 1  # a lone crossing (see the module docstring)
    if not ws:
        return NO_SIDES
    # a loop narrower than the grid has one point inside: its three slots are one (ws rises)
    w_out = np.array(ws)
    first = np.r_[True, np.diff(w_out) > 0]
    return SidedSlots(w_out[first], np.array(us)[first])


def merge_sided(old: SidedSlots, new: SidedSlots, limit: int) -> SidedSlots:
    """``old`` and ``new`` sided slots (a frequency of both keeps its new direction), the last ``limit`` of them."""
    keep = ~np.isin(old.w, new.w)
    w = np.r_[old.w[keep], new.w][-limit:]
    u = np.r_[old.u[keep], new.u][-limit:]
    return SidedSlots(w, u)
