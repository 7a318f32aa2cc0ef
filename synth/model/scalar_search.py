"""SciPy's bounded scalar minimisation, step for step, without importing ``scipy.optimize``.

The certificates refine a grid's worst point between its neighbours with
``scipy.optimize.minimize_scalar(f, bounds=(a, b), method="bounded")`` (Brent's
method: golden sections and parabolic steps). Importing ``scipy.optimize`` costs
a short run 0.3-0.7 s with SciPy 1.17 (it parses docstrings and imports the linear
programming and FFT modules at import), so :func:`minimize_bounded` follows
SciPy's ``_minimize_scalar_bounded`` operation for operation: the same points are
evaluated in the same order and the result is SciPy's to the bit
(``tests/test_scalar_search.py`` compares the two).
"""

from __future__ import annotations

from collections.abc import Callable
from math import sqrt

import numpy as np

__all__ = ["minimize_bounded"]

_SQRT_EPS = sqrt(2.2e-16)
_GOLDEN = 0.5 * (3.0 - sqrt(5.0))


def _parabola(xf, fx, nfc, fnfc, fulc, ffulc, e, rat, a, b, tol1, tol2, xm):
    """The parabolic step through the three best points, or None when a golden section is due; and the new ``e``."""
    r = (xf - nfc) * (fx - ffulc)
    q = (xf - fulc) * (fx - fnfc)
    p = (xf - fulc) * q - (xf - nfc) * r
    q = 2.0 * (q - r)
    if q > 0.0:
        p = -p
    q = np.abs(q)
    r, e = e, rat
    if (np.abs(p) < np.abs(0.5 * q * r)) and (p > q * (a - xf)) and (p < q * (b - xf)):
        rat = (p + 0.0) / q
        x = xf + rat
        if ((x - a) < tol2) or ((b - x) < tol2):
            si = np.sign(xm - xf) + ((xm - xf) == 0)
            rat = tol1 * si
        return rat, e
    return None, e


def minimize_bounded(func: Callable[[float], float], bounds: tuple[float, float], *, xatol: float = 1e-5, maxiter: int = 500) -> tuple[np.float64, np.float64]:
    """``(x, f(x))`` of ``scipy.optimize.minimize_scalar(func, bounds=bounds, method="bounded", options={"xatol": xatol})``.

    Parameters
    ----------
    func : callable
        Scalar function of one real.
    bounds : (float, float)
        Finite interval, ``bounds[0] <= bounds[1]``.
    xatol : float
        Absolute tolerance on ``x``.
    """
    a, b = bounds
    if not (np.isfinite(a) and np.isfinite(b)) or a > b:
        raise ValueError(f"bounds {bounds} must be finite and ordered")
    fulc = a + _GOLDEN * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    fx = func(xf)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = _SQRT_EPS * np.abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while np.abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        step = None
        if np.abs(e) > tol1:
            step, e = _parabola(xf, fx, nfc, fnfc, fulc, ffulc, e, rat, a, b, tol1, tol2, xm)
        if step is None:  # a golden section
            e = (a - xf) if xf >= xm else (b - xf)
            rat = _GOLDEN * e
        else:
            rat = step
        si = np.sign(rat) + (rat == 0)
        x = xf + si * np.maximum(np.abs(rat), tol1)
        fu = func(x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if (fu <= fnfc) or (nfc == xf):
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif (fu <= ffulc) or (fulc == xf) or (fulc == nfc):
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = _SQRT_EPS * np.abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxiter:
            break
    return np.float64(xf), np.float64(fx)
