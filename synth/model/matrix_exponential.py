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


def _norms1(a: np.ndarray) -> np.ndarray:
    """The 1-norm (largest column sum) of each matrix of a stack ``(k, n, n)``."""
    return np.abs(a).sum(axis=-2).max(axis=-1)


def _ell(abs_a: np.ndarray, norm_a: np.ndarray, m: int) -> np.ndarray:
    """The extra squarings ``ell(A, m)`` of Al-Mohy and Higham (2009), eq. (5.1), for each matrix of a stack.

    ``|| |A|^(2m+1) ||_1`` exactly (the matrices are small), from the power of
    ``|A| / ||A||_1``, whose norm is at most 1, so that it cannot overflow.
    """
    c = math.factorial(m) ** 2 / (math.factorial(2 * m) * math.factorial(2 * m + 1))
    power = _norms1(np.linalg.matrix_power(abs_a / norm_a[:, None, None], 2 * m + 1))
    with np.errstate(divide="ignore"):
        log_alpha = math.log2(c) + np.log2(power) + 2 * m * np.log2(norm_a)
    ell = np.ceil((log_alpha - math.log2(_UNIT_ROUNDOFF)) / (2 * m))
    return np.where(power > 0.0, np.maximum(ell, 0.0), 0.0).astype(int)


def _pade(powers: list[np.ndarray], m: int) -> np.ndarray:
    """``r_m(A) = (V - U)^-1 (V + U)`` from ``powers = [I, A, A^2, A^4, A^6, A^8]`` (stacks; as far as ``m`` needs)."""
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


def _degrees_and_squarings(a: np.ndarray, powers: dict[int, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 5.1's Pade degree ``m`` and squarings ``s`` of each matrix of the stack ``a``; ``powers`` gains ``A^8``."""
    abs_a, norm_a = np.abs(a), _norms1(a)
    d4, d6 = _norms1(powers[4]) ** 0.25, _norms1(powers[6]) ** (1 / 6)
    degree, squarings = np.full(a.shape[0], 13), np.zeros(a.shape[0], dtype=int)
    todo = np.ones(a.shape[0], dtype=bool)

    def try_degree(m: int, eta: np.ndarray) -> None:
        take = todo & (eta <= _THETA[m])
        if take.any():
            take[take] = _ell(abs_a[take], norm_a[take], m) == 0
            degree[take], todo[take] = m, False

    for m in (3, 5):
        try_degree(m, np.maximum(d4, d6))
    powers[8] = powers[4] @ powers[4]
    d8 = _norms1(powers[8]) ** 0.125
    for m in (7, 9):
        try_degree(m, np.maximum(d6, d8))
    if todo.any():
        d10 = _norms1(powers[4][todo] @ powers[6][todo]) ** 0.1
        eta = np.minimum(np.maximum(d6[todo], d8[todo]), np.maximum(d8[todo], d10))
        with np.errstate(divide="ignore"):
            s = np.where(eta > 0, np.maximum(np.ceil(np.log2(eta / _THETA[13])), 0.0), 0.0).astype(int)
        scale = 2.0 ** -s.astype(float)
        squarings[todo] = s + _ell(abs_a[todo] * scale[:, None, None], norm_a[todo] * scale, 13)
    return degree, squarings


def _general(a: np.ndarray) -> np.ndarray:
    """``e^A`` of each matrix of a stack ``(k, n, n)``: Pade degree and squarings chosen per matrix, computed in groups."""
    eye = np.eye(a.shape[-1])
    powers = {1: a, 2: a @ a}
    powers[4] = powers[2] @ powers[2]
    powers[6] = powers[4] @ powers[2]
    degree, squarings = _degrees_and_squarings(a, powers)
    out = np.empty_like(a)
    for m, s in sorted(set(zip(degree.tolist(), squarings.tolist()))):
        idx = np.flatnonzero((degree == m) & (squarings == s))
        scale = 2.0**-s
        r = _pade([eye, *(powers[k][idx] * scale**k for k in (1, 2, 4, 6, 8))], m)
        for _ in range(s):
            r = r @ r
        out[idx] = r
    return out


def expm(a) -> np.ndarray:
    """The exponential ``e^A`` of a real square matrix ``A``, or of each matrix of a stack.

    Parameters
    ----------
    a : array_like, shape (..., n, n)
        Real matrix or stack of matrices (for a zero-order hold, ``Ts [[A, B], [0, 0]]``: unit-free).

    Returns
    -------
    numpy.ndarray, shape (..., n, n)
        ``e^A``, to the accuracy of ``scipy.linalg.expm`` (a few units in the last
        place of its norm on well-conditioned problems). Each matrix of a stack
        gets the same bits as on its own.
    """
    a = np.array(a, dtype=float)
    if a.ndim < 2 or a.shape[-1] != a.shape[-2]:
        raise ValueError(f"expm needs a square matrix or a stack of them, got shape {a.shape}")
    n = a.shape[-1]
    stack = a.reshape(-1, n, n)
    out = np.zeros_like(stack)
    diagonal = np.count_nonzero(stack, axis=(1, 2)) == np.count_nonzero(np.diagonal(stack, axis1=1, axis2=2), axis=1)
    for i in np.flatnonzero(diagonal):
        np.fill_diagonal(out[i], np.exp(np.diagonal(stack[i])))
    rest = np.flatnonzero(~diagonal)
    if rest.size:
        out[rest] = _general(stack[rest])
    return out.reshape(a.shape)
