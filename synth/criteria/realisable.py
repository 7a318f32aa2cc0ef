"""Realisable controller blocks: ``Q`` stable and biproper; ``Q^-1``, ``G_f`` (or the force feed-forward), ``H`` stable.

Always required. The exact test is :func:`synth.criteria.certify.block_checks` (roots of each
block's denominator); the filter layout keeps the optimisers inside it, so nothing is imposed
per frequency.
"""

from __future__ import annotations

from synth.criteria.criterion import Criterion, Evidence

__all__ = ["Realisable", "REALISABLE"]


class Realisable(Criterion):
    """Every controller block stable and proper (``realisability:`` lines of the diagnosis)."""

    key = "realisable"
    name = "realisable blocks"
    certificate_tag = "realisability"

    def holds(self, ev: Evidence) -> bool:
        return ev.certificate.realisable


#: the built-in instance
REALISABLE = Realisable()
