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
"""

from __future__ import annotations

import numpy as np

from synth.model.cplx import Cplx

__all__ = ["CROSSING_MARGIN", "crossing_point", "crossing_measure", "crossing_violation"]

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
