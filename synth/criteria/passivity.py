"""Passivity of the contact (``environment: passive``), in the form the optimiser uses.

The contact is stable with any passive environment when the admittance ``T``
is passive: ``Im T(jw) <= 0`` for every ``w > 0``. The measure

    ``(Im T + margin |T|) / |T|``

is positive where ``T`` is not passive with that relative margin. The scan and
the exchange use it with no margin; the optimiser keeps it below zero with
:data:`PASSIVE_MARGIN`. The exact test (signs of a polynomial between its roots,
no grid) is :func:`synth.criteria.certify.passivity`. Frequencies are in rad/s,
``T`` in m/N.
"""

from __future__ import annotations

import numpy as np

from synth.model.cplx import Cplx

__all__ = ["PASSIVE_MARGIN", "passivity_measure"]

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
