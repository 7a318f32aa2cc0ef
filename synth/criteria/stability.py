"""Stability of the contact admittance ``T`` in every base model (the certificate's roots of its denominator).

Always required: every other criterion speaks of a stable ``T``. The exact test is
:func:`synth.criteria.certify.is_stable` on the unreduced denominator of ``T``; the
optimisers impose nothing for it per frequency (the exchange re-solves from the
certificate's failures).
"""

from __future__ import annotations

from synth.criteria.criterion import Criterion, Evidence

__all__ = ["Stability", "STABILITY"]


class Stability(Criterion):
    """``T`` stable in every base model (``stability:`` lines of the diagnosis)."""

    key = "stability"
    name = "stability"
    certificate_tag = "stability"

    def holds(self, ev: Evidence) -> bool:
        return ev.certificate.stable


#: the built-in instance
STABILITY = Stability()
