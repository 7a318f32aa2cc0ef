"""The matrix exponential on NumPy alone: a run does not import ``scipy.linalg``.

Every run takes exponentials of small matrices (order 3-12): the zero-order
hold of the plant against each wall for the sampled loop's check
(:mod:`synth.criteria.sampled`) and the discretisation of the exported blocks
(:mod:`synth.model.signal_routines`). Importing ``scipy.linalg`` for them costs
about 0.3 s of a 1.5 s run with SciPy 1.17 (its array-API layer reads every
NumPy attribute, which imports ``numpy.f2py`` and ``numpy.testing``), more than
all the exponentials of the run together.

:func:`expm` is the scaling and squaring algorithm of Al-Mohy and Higham,
"A new scaling and squaring algorithm for the matrix exponential", SIAM J.
Matrix Anal. Appl. 31(3), 2009, Algorithm 5.1 — the algorithm behind
``scipy.linalg.expm`` — with the 1-norms of the powers computed exactly (the
matrices here are small). ``tests/test_matrix_exponential.py`` holds it to
SciPy's result and to closed forms.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["expm"]

#: theta_m of Al-Mohy and Higham (2009), Table 3.1 (13: their choice for the scaling)
_THETA = {3: 1.495585217958292e-2, 5: 2.539398330063230e-1, 7: 9.504178996162932e-1, 9: 2.097847961257068e0, 13: 4.25}

#: the coefficients b_0 ... b_m of the diagonal Pade approximant of degree m
_PADE = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0, 3960.0, 90.0, 1.0),
    13: (
        64764752532480000.0,
        32382376266240000.0,
        7771770303897600.0,
        1187353796428800.0,
        129060195264000.0,
        10559470521600.0,
        670442572800.0,
        33522128640.0,
        1323241920.0,
        40840800.0,
        960960.0,
        16380.0,
        182.0,
        1.0,
    ),
}

_UNIT_ROUNDOFF = 2.0**-53


def _norm1(a: np.ndarray) -> float:
    return float(np.abs(a).sum(axis=0).max())


def _log2_norm_of_power(abs_a: np.ndarray, norm_a: float, k: int) -> float:
    """``log2 || |A|^k ||_1`` for the non-negative ``|A|`` of 1-norm ``norm_a``, from the power of ``|A| / norm_a`` (norm 1: it cannot overflow)."""
    power = _norm1(np.linalg.matrix_power(abs_a / norm_a, k))
    return math.log2(power) + k * math.log2(norm_a) if power > 0.0 else -math.inf


def _ell(abs_a: np.ndarray, norm_a: float, m: int) -> int:
    """The extra squarings ``ell(A, m)`` of Al-Mohy and Higham (2009), eq. (5.1), for the backward error of degree ``m``."""
    c = math.factorial(m) ** 2 / (math.factorial(2 * m) * math.factorial(2 * m + 1))
    log_alpha = math.log2(c) + _log2_norm_of_power(abs_a, norm_a, 2 * m + 1) - math.log2(norm_a)
    if log_alpha == -math.inf:
        return 0
    return max(math.ceil((log_alpha - math.log2(_UNIT_ROUNDOFF)) / (2 * m)), 0)


def _pade(powers: list[np.ndarray], m: int) -> np.ndarray:
    """``r_m(A) = (V - U)^-1 (V + U)`` from ``powers = [I, A, A^2, A^4, A^6, A^8]`` (as far as ``m`` needs)."""
    b = _PADE[m]
    eye, a = powers[0], powers[1]
    if m == 13:
        a2, a4, a6 = powers[2], powers[3], powers[4]
        u = a @ (a6 @ (b[13] * a6 + b[11] * a4 + b[9] * a2) + b[7] * a6 + b[5] * a4 + b[3] * a2 + b[1] * eye)
        v = a6 @ (b[12] * a6 + b[10] * a4 + b[8] * a2) + b[6] * a6 + b[4] * a4 + b[2] * a2 + b[0] * eye
    else:
        odd, v = b[1] * eye, b[0] * eye
        for j, p in enumerate(powers[2 : 2 + m // 2], start=1):  # A^2, A^4, ...
            odd, v = odd + b[2 * j + 1] * p, v + b[2 * j] * p
        u = a @ odd
    return np.linalg.solve(v - u, v + u)


def expm(a) -> np.ndarray:
    """The exponential ``e^A`` of a real square matrix ``A``.

    Parameters
    ----------
    a : array_like, shape (n, n)
        Real matrix (for a zero-order hold, ``Ts [[A, B], [0, 0]]``: unit-free).

    Returns
    -------
    numpy.ndarray, shape (n, n)
        ``e^A``, to the accuracy of ``scipy.linalg.expm`` (a few units in the last
        place of its norm on well-conditioned problems).
    """
    a = np.array(a, dtype=float)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise ValueError(f"expm needs a square matrix, got shape {a.shape}")
    n = a.shape[0]
    if n == 0:
        return a.copy()
    abs_a = np.abs(a)
    norm_a = float(abs_a.sum(axis=0).max())
    if np.count_nonzero(a) == np.count_nonzero(a.diagonal()):  # diagonal (or zero)
        return np.diag(np.exp(a.diagonal()))
    eye = np.eye(n)
    a2 = a @ a
    a4 = a2 @ a2
    a6 = a4 @ a2
    d4, d6 = _norm1(a4) ** 0.25, _norm1(a6) ** (1 / 6)
    eta = max(d4, d6)
    for m in (3, 5):
        if eta <= _THETA[m] and _ell(abs_a, norm_a, m) == 0:
            return _pade([eye, a, a2, a4], m)
    a8 = a4 @ a4
    d8 = _norm1(a8) ** 0.125
    eta = max(d6, d8)
    for m in (7, 9):
        if eta <= _THETA[m] and _ell(abs_a, norm_a, m) == 0:
            return _pade([eye, a, a2, a4, a6, a8], m)
    d10 = _norm1(a4 @ a6) ** 0.1
    eta = min(eta, max(d8, d10))
    s = max(math.ceil(math.log2(eta / _THETA[13])), 0) if eta > 0 else 0
    s += _ell(abs_a * 2.0**-s, norm_a * 2.0**-s, 13)
    scale = 2.0**-s
    r = _pade([eye, a * scale, a2 * scale**2, a4 * scale**4, a6 * scale**6], 13)
    for _ in range(s):
        r = r @ r
    return r
