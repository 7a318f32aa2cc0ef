"""Discretisation of one continuous block: transfer function and second-order sections.

A block ``num/den`` (descending powers of s, ``deg num <= deg den``) is sampled at
``sample_time`` [s] by Tustin, optionally prewarped at ``prewarp`` [rad/s], or by a
zero-order hold:

- :func:`discretise`: the discrete transfer function (python-control's ``sample_system`` steps on SciPy's
  ``cont2discrete``);
- :func:`to_sos`: the same transfer function as second-order sections in SciPy's
  layout ``[b0 b1 b2 a0 a1 a2]`` (``a0 = 1``), built from the continuous poles and
  zeros: Tustin maps them with ``scipy.signal.bilinear_zpk`` (python-control's
  prewarp: sampling period ``2 tan(w0 Ts/2)/w0``) and pairs them with ``scipy.signal.zpk2sos``;
  the zero-order hold maps the poles
  to ``exp(p Ts)`` and takes the zeros of python-control's sampled state space.
  Expanding polynomials whose roots crowd around ``z = 1`` (small ``Ts``) loses
  digits, factoring them back loses more; the sections never pass through the
  expanded form, and their product equals the transfer function to rounding;
- :func:`sos_state_space`: the cascade of the sections, each in direct form II
  transposed, with exactly the states the runtime and the exported C code keep.

Which prewarp a design's force path uses is :func:`synth.model.law.prewarp_rule`.
SciPy and python-control are imported inside the functions that use them (heavy imports).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from synth.errors import DesignError
from synth.problem.kinds import Method

__all__ = ["discretise", "tustin_gain", "to_sos", "sos_state_space", "sos_response"]


def discretise(
    num, den, sample_time: float, *, method: str = "tustin", prewarp: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Discretise ``num/den`` at ``sample_time`` [s] as python-control's ``sample_system`` does.

    The steps of python-control's ``TransferFunction.sample`` on SciPy's
    ``cont2discrete``, without importing python-control (which imports matplotlib):
    leading zero coefficients dropped, the prewarped period ``2 tan(w0 Ts/2)/w0``.

    Parameters
    ----------
    method : {"tustin", "zoh"}
    prewarp : float, optional
        Frequency [rad/s] at which Tustin matches the continuous response exactly.

    Returns
    -------
    (numz, denz) : ndarray
        Coefficients in descending powers of z, ``denz[0] == 1``.
    """
    from scipy.signal import BadCoefficients, cont2discrete  # heavy library: imported where it is used

    num, den = _transfer_function(num, den)
    if num.size > den.size:
        raise DesignError(
            f"block of numerator degree {num.size - 1} above its denominator degree {den.size - 1} is improper; it "
            "cannot be discretised"
        )
    period = sample_time
    if method == Method.TUSTIN and prewarp is not None:
        period = 2 * np.tan(prewarp * sample_time / 2) / prewarp
    if str(method) not in (Method.TUSTIN, Method.ZOH):
        raise DesignError(f"unknown discretisation method {method!r}; use tustin or zoh")
    with warnings.catch_warnings():  # SciPy warns of a numerator it rounds to zero: python-control's steps keep it
        warnings.simplefilter("ignore", BadCoefficients)
        numd, dend, _ = cont2discrete((num, den), period, method=str(method))
    numd = np.atleast_2d(numd)[0]
    nz, dz = _transfer_function(numd, dend)
    nz = np.concatenate([np.zeros(dz.size - nz.size), nz]) if nz.size < dz.size else nz
    return nz / dz[0], dz / dz[0]


def _transfer_function(num, den) -> tuple[np.ndarray, np.ndarray]:
    """``(num, den)`` as python-control keeps a transfer function: leading zeros dropped (all zeros: ``[0]``), a zero
    numerator over ``[1]``.
    """

    def trimmed(p):
        p = np.array(p, dtype=float).ravel()
        first = np.flatnonzero(p)
        return p[first[0] :] if first.size else np.zeros(1)

    num = trimmed(num)
    return num, (trimmed(den) if num.any() else np.ones(1))


def tustin_gain(sample_time: float, prewarp: float | None) -> float:
    """``k`` [1/s] of the Tustin map ``s = k (z - 1)/(z + 1)``: ``2/Ts``, or ``w0/tan(w0 Ts/2)`` prewarped at ``w0``
    [rad/s].
    """
    if prewarp is None:
        return 2.0 / sample_time
    return prewarp / math.tan(prewarp * sample_time / 2.0)


def _factors(roots: np.ndarray) -> list[np.ndarray]:
    """Real polynomial factors (monic, degree 2 where possible, at most one of degree 1) with the given roots."""
    roots = _pair_conjugates(roots)
    real = np.sort(roots[np.abs(roots.imag) == 0].real)
    upper = roots[roots.imag > 0]
    out = [np.array([1.0, -2.0 * r.real, abs(r) ** 2]) for r in upper]
    for i in range(0, real.size - 1, 2):
        out.append(np.array([1.0, -(real[i] + real[i + 1]), real[i] * real[i + 1]]))
    if real.size % 2:
        out.append(np.array([1.0, -real[-1]]))
    return out


def _continuous_cascade(num, den):
    """``num/den`` as python-control state space: a series of proper sections of degree <= 2.

    The companion form of the whole polynomial is badly conditioned once the roots
    spread over decades; the cascade keeps every block small.
    """
    import control  # heavy optional library
    from scipy.signal import tf2zpk  # heavy library: imported where it is used

    z, p, k = tf2zpk(num, den)
    dens = _factors(np.asarray(p, dtype=complex))
    nums = _factors(np.asarray(z, dtype=complex))
    sections = [[d, np.array([1.0])] for d in sorted(dens, key=len, reverse=True)]
    for f in sorted(nums, key=len, reverse=True):
        slot = next(s for s in sections if len(s[0]) - len(s[1]) >= len(f) - 1)
        slot[1] = np.polymul(slot[1], f)
    sys = None
    for d, n in sections:
        part = control.ss(control.tf(n, d))
        sys = part if sys is None else control.series(sys, part)
    return sys * float(np.real(k))


def _zoh_zpk(num, den, sample_time):
    """Zeros, poles and gain of the zero-order-hold equivalent of ``num/den`` (python-control ``sample_system``)."""
    import control  # heavy optional library
    from scipy.signal import tf2zpk  # heavy library: imported where it is used

    sys_d = control.sample_system(_continuous_cascade(num, den), sample_time, method="zoh")
    poles = np.exp(np.asarray(tf2zpk(num, den)[1], dtype=complex) * sample_time)
    zeros = np.asarray(sys_d.zeros(), dtype=complex)
    zeros = zeros[np.isfinite(zeros) & (np.abs(zeros) < 1e12)]
    # the gain: match the sampled system at the point of the unit circle farthest from every root
    cand = np.exp(1j * np.linspace(0.0, np.pi, 33))
    roots = np.concatenate([poles, zeros])
    z0 = cand[int(np.argmax([np.min(np.abs(c - roots)) for c in cand]))]
    value = complex(np.asarray(sys_d(z0)).ravel()[0])
    shape = np.prod(z0 - zeros) / np.prod(z0 - poles)
    return zeros, poles, float(np.real(value / shape))


def _pair_conjugates(r: np.ndarray) -> np.ndarray:
    """Make complex roots exact conjugate pairs (rounding in the mappings may break the symmetry).

    A root whose imaginary part is below ``1e-10`` of its modulus is taken as real.
    """
    r = np.asarray(r, dtype=complex)
    small = np.abs(r.imag) <= 1e-10 * np.maximum(np.abs(r), np.finfo(float).tiny)
    real = r[small].real
    upper = np.sort_complex(r[~small & (r.imag > 0)])
    lower = np.sort_complex(np.conj(r[~small & (r.imag < 0)]))
    if upper.size != lower.size or (upper.size and np.max(np.abs(upper - lower)) > 1e-8 * np.max(np.abs(upper))):
        raise DesignError("the sampled block has complex roots without conjugates; it is not a real transfer function")
    mid = 0.5 * (upper + lower)
    return np.concatenate([real.astype(complex), mid, np.conj(mid)])


def to_sos(num, den, sample_time: float, *, method: str = "tustin", prewarp: float | None = None) -> np.ndarray:
    """Second-order sections ``[b0 b1 b2 1 a1 a2]`` of the discretised ``num/den``.

    Parameters
    ----------
    num, den : array_like
        Continuous block, descending powers of s, ``deg num <= deg den``.
    sample_time : float
        [s].
    method : {"tustin", "zoh"}
    prewarp : float, optional
        Tustin only: frequency [rad/s] at which the discrete response equals the continuous one.

    Returns
    -------
    ndarray, shape (n_sections, 6)
        Sections whose product is the transfer function :func:`discretise` returns.
    """
    from scipy.signal import bilinear_zpk, tf2zpk, zpk2sos  # heavy library: imported where it is used

    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    den = np.trim_zeros(np.asarray(den, dtype=float), "f")
    if num.size == 0:
        return np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    if num.size > den.size:
        raise DesignError(
            f"block of numerator degree {num.size - 1} above its denominator degree {den.size - 1} is improper; it "
            "cannot be discretised"
        )
    if den.size == 1:
        return np.array([[num[0] / den[0], 0.0, 0.0, 1.0, 0.0, 0.0]])
    if method == Method.TUSTIN:
        z, p, k = tf2zpk(num, den)
        period = sample_time if prewarp is None else 2.0 * math.tan(prewarp * sample_time / 2.0) / prewarp
        zz, pz, kz = bilinear_zpk(z, p, k, 1.0 / period)
        delay = 0
    else:
        zz, pz, kz = _zoh_zpk(num, den, sample_time)
        delay = pz.size - zz.size  # a strictly proper block: z**-delay
        zz = np.concatenate([zz, np.zeros(delay)])
    sos = zpk2sos(
        _pair_conjugates(np.asarray(zz, dtype=complex)),
        _pair_conjugates(np.asarray(pz, dtype=complex)),
        float(np.real(kz)),
    )
    for _ in range(delay):  # zpk2sos read the padding as zeros at the origin; shift one numerator per extra pole
        rows = [i for i in range(sos.shape[0]) if sos[i, 2] == 0.0]
        if not rows:
            raise DesignError("cannot place the one-sample delay of the sampled block in its sections")
        i = rows[-1]
        sos[i, :3] = (0.0, sos[i, 0], sos[i, 1])
    return sos


def _section_order(row) -> int:
    return 2 if (row[2] != 0.0 or row[5] != 0.0) else (1 if (row[1] != 0.0 or row[4] != 0.0) else 0)


def sos_state_space(sos) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State space ``(A, B, C, D)`` of sections in cascade, each in direct form II transposed.

    Per section, input ``x``, output ``y``, states ``w``::

        y = b0 x + w0;  w0' = b1 x - a1 y + w1;  w1' = b2 x - a2 y

    (``w1`` is dropped for a first-order section, both states for a gain). The states
    are ordered section by section, as in :class:`synth.export.runtime.Controller`.
    """
    sos = np.atleast_2d(np.asarray(sos, dtype=float))
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.ones((1, 1))
    for row in sos:
        b0, b1, b2, _, a1, a2 = row
        n = _section_order(row)
        a = np.array([[-a1, 1.0], [-a2, 0.0]])[:n, :n]
        b = np.array([[b1 - a1 * b0], [b2 - a2 * b0]])[:n]
        c = np.array([[1.0, 0.0]])[:, :n]
        d = np.array([[b0]])
        # cascade: this section's input is the previous output y = C x + D u
        A = np.block([[A, np.zeros((A.shape[0], n))], [b @ C, a]])
        B = np.vstack([B, b @ D])
        C = np.hstack([d @ C, c])
        D = d @ D
    return A, B, C, D


def sos_response(sos, w, sample_time: float) -> np.ndarray:
    """Frequency response of sections at ``w`` [rad/s], ``z = exp(j w Ts)`` (``scipy.signal.sosfreqz``)."""
    import scipy.signal as sig

    w = np.asarray(w, dtype=float)
    return sig.sosfreqz(np.atleast_2d(np.asarray(sos, dtype=float)), worN=np.atleast_1d(w * sample_time))[1].reshape(
        w.shape
    )
