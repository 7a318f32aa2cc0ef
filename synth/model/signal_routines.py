"""The ``scipy.signal`` routines a run needs, step for step, without importing ``scipy.signal``.

Importing ``scipy.signal`` costs more than a whole short run: 1.3-2 s on this
package's machines with SciPy 1.17, which parses the docstring of every public
function at import (and imports ``scipy.stats``). The discretisation of a block
(:mod:`synth.model.sections`) needs only

- :func:`cont2discrete_tf`: ``scipy.signal.cont2discrete((num, den), dt, method)`` for
  ``"tustin"`` and ``"zoh"``; :func:`zoh`: its zero-order hold of a state space;
- :func:`tf2zpk`, :func:`bilinear_zpk`: ``scipy.signal.tf2zpk`` and ``scipy.signal.bilinear_zpk``;
- :func:`zpk2sos`: ``scipy.signal.zpk2sos`` with its default digital pairing ``"nearest"``.

Each follows SciPy's own steps with the same NumPy calls, so the results are
SciPy's to the bit, but for one step: the zero-order hold's exponential is
:func:`synth.model.matrix_exponential.expm` (a run does not import ``scipy.linalg``),
which agrees with ``scipy.linalg.expm`` to 5e-13 relative (a few units in the last
place on well-conditioned blocks).
``tests/test_signal_routines.py`` compares them with ``scipy.signal`` on random blocks.
Nothing else of ``scipy.signal`` is written out: plots, simulation and reports
import it as usual.
"""

from __future__ import annotations

import numpy as np

from synth.errors import DesignError
from synth.model.matrix_exponential import expm

__all__ = ["bilinear_zpk", "cont2discrete_tf", "tf2zpk", "zoh", "zpk2sos"]


def _normalize(num, den) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.normalize`` of one numerator: leading zeros of ``den`` dropped, both divided by ``den[0]``, numerator entries within 1e-14 of zero dropped in front."""
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    num = np.atleast_1d(np.asarray(num, dtype=float)) / den[0]
    den = den / den[0]
    lead = next((i for i, c in enumerate(num) if abs(c) > 1e-14), num.size - 1)
    return num[lead:], den


def _tf2ss(num, den):
    """``scipy.signal.tf2ss``: the controller canonical form of ``num/den``."""
    num, den = _normalize(num, den)
    k = den.size
    if num.size > k:
        raise DesignError(f"block of numerator degree {num.size - 1} above its denominator degree {k - 1} is improper; it cannot be discretised")
    num = np.concatenate([np.zeros(k - num.size), num])[None, :]
    if k == 1:
        return np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), num.reshape(1, 1)
    a = np.r_[-np.array([den[1:]]), np.eye(k - 2, k - 1)]
    b = np.eye(k - 1, 1)
    c = num[:, 1:] - np.outer(num[:, 0], den[1:])
    return a, b, c, np.atleast_2d(num[:, 0]).reshape(1, 1)


def cont2discrete_tf(num, den, dt: float, method: str) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.cont2discrete((num, den), dt, method)`` for ``method`` ``"tustin"`` or ``"zoh"``.

    Parameters
    ----------
    num, den : array_like
        Continuous block, descending powers of s.
    dt : float
        Sampling period [s].

    Returns
    -------
    (numz, denz) : ndarray
        Numerator (1-D: SciPy's first row) and denominator, descending powers of z.
    """
    a, b, c, d = _tf2ss(num, den)
    n = a.shape[0]
    if method == "tustin":  # SciPy's generalised bilinear transform at alpha = 1/2
        alpha = 0.5
        ima = np.eye(n) - alpha * dt * a
        ad = np.linalg.solve(ima, np.eye(n) + (1.0 - alpha) * dt * a)
        bd = np.linalg.solve(ima, dt * b)
        cd = np.linalg.solve(ima.transpose(), c.transpose()).transpose()
        dd = d + alpha * np.dot(c, bd)
    elif method == "zoh":
        (ad, bd), cd, dd = zoh(a, b, dt), c, d
    else:
        raise DesignError(f"unknown discretisation method {method!r}; use tustin or zoh")
    # scipy.signal.ss2tf
    denz = np.poly(ad)
    return np.poly(ad - np.dot(bd, np.atleast_2d(cd[0, :]))) + (dd[0] - 1) * denz, denz


def zoh(a, b, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Ad, Bd)`` of ``scipy.signal.cont2discrete((A, B, C, D), dt, "zoh")``: the blocks of ``expm(dt [[A, B], [0, 0]])``.

    ``a`` ``(..., n, n)`` and ``b`` ``(..., n, m)`` may be stacks (broadcast against
    each other); each system gets the bits it gets on its own.
    """
    a, b = np.asarray(a), np.asarray(b)
    n, m = a.shape[-1], b.shape[-1]
    em = np.zeros(np.broadcast_shapes(a.shape[:-2], b.shape[:-2]) + (n + m, n + m))
    em[..., :n, :n], em[..., :n, n:] = a, b
    ms = expm(dt * em)[..., :n, :]
    return ms[..., :n], ms[..., n:]


def tf2zpk(num, den) -> tuple[np.ndarray, np.ndarray, float]:
    """``scipy.signal.tf2zpk``: zeros, poles and gain of ``num/den``."""
    b, a = _normalize(num, den)
    k = b[0]
    b = b / b[0]
    z = np.roots(b) if b.size >= 2 else np.array([], dtype=b.dtype)
    p = np.roots(a) if a.size >= 2 else np.array([], dtype=a.dtype)
    return z, p, k


def bilinear_zpk(z, p, k, fs: float):
    """``scipy.signal.bilinear_zpk``: zeros, poles and gain of the bilinear map at sampling rate ``fs`` [1/s]."""
    z, p = np.atleast_1d(np.asarray(z)), np.atleast_1d(np.asarray(p))
    degree = p.shape[0] - z.shape[0]
    if degree < 0:
        raise DesignError("improper block: fewer poles than zeros; it cannot be discretised")
    fs2 = 2.0 * fs
    z_z = np.concatenate(((fs2 + z) / (fs2 - z), -np.ones(degree)))
    p_z = (fs2 + p) / (fs2 - p)
    return z_z, p_z, k * np.real(np.prod(fs2 - z) / np.prod(fs2 - p))


def _poly(zeros) -> np.ndarray:
    """SciPy's ``_polyutils.poly``: the monic polynomial with these roots, real when they are conjugate."""
    zeros = np.atleast_1d(np.asarray(zeros))
    if zeros.shape[0] == 0:
        return np.asarray(1.0, dtype=np.real(zeros).dtype)
    a = np.ones((1,), dtype=zeros.dtype)
    one = np.ones_like(zeros[0])
    for zero in zeros:
        a = np.convolve(a, np.stack((one, -zero)), mode="full")
    if np.iscomplexobj(a):
        roots = np.asarray(zeros, dtype=np.complex128)
        if np.all(np.sort(np.imag(roots)) == np.sort(np.imag(np.conj(roots)))):
            a = np.asarray(np.real(a), copy=True)
    return a


def _section(z, p) -> np.ndarray:
    """SciPy's ``_single_zpksos`` at gain 1: one row ``[b0 b1 b2 a0 a1 a2]``."""
    sos = np.zeros(6)
    b, a = np.atleast_1d(_poly(np.asarray(z))), np.atleast_1d(_poly(np.asarray(p)))
    sos[3 - len(b) : 3] = b
    sos[6 - len(a) : 6] = a
    return sos


def _cplxreal(z):
    """SciPy's ``_cplxreal``: one of each conjugate pair (sorted, averaged) and the real roots."""
    z = np.atleast_1d(z)
    if z.size == 0:
        return z, z
    tol = 100 * np.finfo((1.0 * z).dtype).eps
    z = z[np.lexsort((abs(z.imag), z.real))]
    real = abs(z.imag) <= tol * abs(z)
    zr = z[real].real
    if len(zr) == len(z):
        return np.array([]), zr
    z = z[~real]
    zp, zn = z[z.imag > 0], z[z.imag < 0]
    if len(zp) != len(zn):
        raise DesignError("the sampled block has complex roots without conjugates; it is not a real transfer function")
    same_real = np.diff(zp.real) <= tol * abs(zp[:-1])
    diffs = np.diff(np.concatenate(([0], same_real, [0])))
    for start, stop in zip(np.nonzero(diffs > 0)[0], np.nonzero(diffs < 0)[0] + 1):
        for chunk in (zp[start:stop], zn[start:stop]):
            chunk[...] = chunk[np.lexsort([abs(chunk.imag)])]
    if any(abs(zp - zn.conj()) > tol * abs(zn)):
        raise DesignError("the sampled block has complex roots without conjugates; it is not a real transfer function")
    return (zp + zn.conj()) / 2, zr


def _nearest(fro, to, which: str) -> int:
    """SciPy's ``_nearest_real_complex_idx``: the index of the root of ``fro`` nearest ``to`` (``which``: real, complex or any)."""
    order = np.argsort(np.abs(fro - to))
    if which == "any":
        return int(order[0])
    mask = np.isreal(fro[order])
    return int(order[np.nonzero(~mask if which == "complex" else mask)[0][0]])


def _take(a, i):
    return a[i], np.delete(a, i)


def _pair(si, z, p, sos) -> tuple[np.ndarray, np.ndarray]:
    """One step of SciPy's "nearest" pairing: the pole nearest the unit circle and its zeros, as row ``si``."""
    p1, p = _take(p, int(np.argmin(np.abs(1 - np.abs(p)))))
    if np.isreal(p1) and np.isreal(p).sum() == 0:  # the last real pole
        z1, z = _take(z, _nearest(z, p1, "real"))
        sos[si] = _section([z1, 0], [p1, 0])
    elif len(p) + 1 == len(z) and not np.isreal(p1) and np.isreal(p).sum() == 1 and np.isreal(z).sum() == 1:
        z1, z = _take(z, _nearest(z, p1, "complex"))  # one real pole and zero left: a complex zero here
        sos[si] = _section([z1, z1.conj()], [p1, p1.conj()])
    else:
        if np.isreal(p1):
            reals = np.flatnonzero(np.isreal(p))
            p2, p = _take(p, int(reals[np.argmin(np.abs(1 - np.abs(p[reals])))]))
        else:
            p2 = p1.conj()
        if len(z) == 0:
            sos[si] = _section([], [p1, p2])
            return z, p
        z1, z = _take(z, _nearest(z, p1, "any"))
        if not np.isreal(z1):
            sos[si] = _section([z1, z1.conj()], [p1, p2])
        elif len(z) > 0:
            z2, z = _take(z, _nearest(z, p1, "real"))
            sos[si] = _section([z1, z2], [p1, p2])
        else:
            sos[si] = _section([z1], [p1, p2])
    return z, p


def zpk2sos(z, p, k) -> np.ndarray:
    """``scipy.signal.zpk2sos(z, p, k)`` (digital, pairing ``"nearest"``): rows ``[b0 b1 b2 1 a1 a2]``, the gain in the first."""
    z, p, k = np.asarray(z), np.asarray(p), np.asarray(k)
    if len(z) == len(p) == 0:
        return np.asarray([[k, 0.0, 0.0, 1.0, 0.0, 0.0]])
    p = np.concatenate((p, np.zeros(max(len(z) - len(p), 0))))
    z = np.concatenate((z, np.zeros(max(len(p) - len(z), 0))))
    n_sections = (max(len(p), len(z)) + 1) // 2
    if len(p) % 2 == 1:
        p, z = np.concatenate((p, [0.0])), np.concatenate((z, [0.0]))
    z, p = np.concatenate(_cplxreal(z)), np.concatenate(_cplxreal(p))
    if not np.isreal(k):
        raise DesignError("the gain of the sampled block is not real")
    sos = np.zeros((n_sections, 6))
    for si in range(n_sections - 1, -1, -1):  # the poles nearest the unit circle last
        z, p = _pair(si, z, p, sos)
    sos[0][:3] *= k.real
    return sos
