"""Per-block discretisation of a design: transfer function, second-order sections, state space.

Blocks (polynomials in descending powers of s, continuous; of z, discrete):

- ``filter``: the filter ``Q``;
- ``prefilter``: ``G_f`` (position scheme) or the force feed-forward ``(m/m_d)/Q - 1``
  (force scheme), as :func:`synth.model.loop.prefilter_polys` gives them;
- ``force_path``: ``H`` of :mod:`synth.model.law`, the block that runs,
  ``F[k] = H(z) F_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]``;
- ``servo``: the gains ``kp`` [N/m] and ``kd`` [N s/m] on the measured relative
  position and the *measured* relative velocity: nothing to discretise.

Each block is discretised by Tustin (optionally prewarped; default: the first
base mode) or by a zero-order hold, with python-control and SciPy:

- ``num``/``den``: :func:`synth.model.law.discretise` (python-control ``sample_system``),
  so the force path's are exactly those of :func:`synth.model.law.discrete_law`, and so
  are its sections (``DiscreteLaw.sos``, computed by :func:`to_sos`);
- ``sos``: the same discrete transfer function as second-order sections in SciPy's
  layout ``[b0 b1 b2 a0 a1 a2]`` (``a0 = 1``), built from the continuous poles and
  zeros: Tustin maps them with ``scipy.signal.bilinear_zpk`` (python-control's
  prewarp: sampling period ``2 tan(w0 Ts/2)/w0``); the zero-order hold maps the poles
  to ``exp(p Ts)`` and takes the zeros of python-control's sampled state space.
  Expanding polynomials whose roots crowd around ``z = 1`` (small ``Ts``) loses
  digits, factoring them back loses more; the sections never pass through the
  expanded form, and their product equals ``num``/``den`` to rounding;
- ``state space`` ``(A, B, C, D)``: the cascade of the sections, each in direct
  form II transposed, with exactly the states :class:`synth.export.runtime.Controller`
  and the exported C code keep (one state for a first-order section, two otherwise).

Units: ``sample_time`` [s], ``prewarp`` [rad/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.errors import DesignError
from synth.model.law import DiscreteLaw, discrete_law, discretise, feedback_gains, force_path
from synth.model.loop import Design, Plant, filter_polys, prefilter_polys

__all__ = [
    "DiscreteBlock",
    "DiscreteController",
    "discretise_block",
    "discretise_design",
    "check_settings",
    "to_sos",
    "sos_state_space",
    "sos_response",
    "VELOCITY",
]

#: How the runtime obtains the relative velocity ``v_rel``: measured, no derivative filter.
VELOCITY = "measured"


@dataclass(frozen=True)
class DiscreteBlock:
    """One discretised block.

    Attributes
    ----------
    num, den : ndarray
        Discrete transfer function in descending powers of z, ``den[0] == 1``.
    sos : ndarray, shape (n_sections, 6)
        The same transfer function as sections ``[b0 b1 b2 1 a1 a2]``.
    A, B, C, D : ndarray
        State space of the sections in cascade, direct form II transposed each.
    continuous : (ndarray, ndarray)
        The continuous block ``(num, den)`` in descending powers of s.
    """

    num: np.ndarray
    den: np.ndarray
    sos: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    continuous: tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class DiscreteController:
    """The sampled controller of a design, block by block.

    ``law`` is :func:`synth.model.law.discrete_law` of the design with the same settings;
    ``force_path.num``/``force_path.den`` are ``law.num``/``law.den``, and
    ``force_path.sos`` is what :class:`synth.export.runtime.Controller` runs.
    """

    sample_time: float
    method: str
    prewarp: float | None
    delay_samples: int
    scheme: str
    kp: float
    kd: float
    filter: DiscreteBlock
    prefilter: DiscreteBlock
    force_path: DiscreteBlock
    law: DiscreteLaw
    velocity: str = VELOCITY
    force_filter: float | None = None
    output_limit: float | None = None
    rate_limit: float | None = None


def check_settings(sample_time: float, method: str, prewarp: float | None) -> None:
    """Raise :class:`DesignError` unless the discretisation settings can be used.

    ``sample_time`` [s] must be positive and finite; ``method`` ``tustin`` or ``zoh``;
    a Tustin ``prewarp`` [rad/s] positive and below the Nyquist frequency ``pi/sample_time``.
    """
    if not (isinstance(sample_time, (int, float)) and math.isfinite(sample_time) and sample_time > 0):
        raise DesignError(f"sample time {sample_time!r} s is not a positive number; give e.g. 0.001")
    if method not in ("tustin", "zoh"):
        raise DesignError(f"discretisation method {method!r} is unknown; use tustin or zoh")
    if method == "tustin" and prewarp is not None:
        nyquist = math.pi / sample_time
        if not (math.isfinite(prewarp) and 0 < prewarp < nyquist):
            raise DesignError(
                f"prewarp frequency {prewarp:g} rad/s is not between 0 and the Nyquist frequency "
                f"{nyquist:g} rad/s of the sample time {sample_time:g} s; give a lower prewarp (--prewarp or runtime.prewarp) or a shorter sample time"
            )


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
    import control
    import scipy.signal as sig

    z, p, k = sig.tf2zpk(num, den)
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
    import control
    import scipy.signal as sig

    sys_d = control.sample_system(_continuous_cascade(num, den), sample_time, method="zoh")
    poles = np.exp(np.asarray(sig.tf2zpk(num, den)[1], dtype=complex) * sample_time)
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
        Sections whose product is the transfer function :func:`synth.model.law.discretise` returns.
    """
    import scipy.signal as sig

    num = np.trim_zeros(np.asarray(num, dtype=float), "f")
    den = np.trim_zeros(np.asarray(den, dtype=float), "f")
    if num.size == 0:
        return np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    if num.size > den.size:
        raise DesignError(f"block of numerator degree {num.size - 1} above its denominator degree {den.size - 1} is improper; it cannot be discretised")
    if den.size == 1:
        return np.array([[num[0] / den[0], 0.0, 0.0, 1.0, 0.0, 0.0]])
    if method == "tustin":
        z, p, k = sig.tf2zpk(num, den)
        period = sample_time if prewarp is None else 2.0 * math.tan(prewarp * sample_time / 2.0) / prewarp
        zz, pz, kz = sig.bilinear_zpk(z, p, k, 1.0 / period)
        delay = 0
    else:
        zz, pz, kz = _zoh_zpk(num, den, sample_time)
        delay = pz.size - zz.size  # a strictly proper block: z**-delay
        zz = np.concatenate([zz, np.zeros(delay)])
    sos = sig.zpk2sos(_pair_conjugates(np.asarray(zz, dtype=complex)), _pair_conjugates(np.asarray(pz, dtype=complex)), float(np.real(kz)))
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
    return sig.sosfreqz(np.atleast_2d(np.asarray(sos, dtype=float)), worN=np.atleast_1d(w * sample_time))[1].reshape(w.shape)


def discretise_block(num, den, sample_time: float, *, method: str = "tustin", prewarp: float | None = None, sos=None) -> DiscreteBlock:
    """Discretise one continuous block ``num/den`` (descending powers of s).

    Parameters
    ----------
    sample_time : float
        [s].
    method : {"tustin", "zoh"}
    prewarp : float, optional
        Tustin only [rad/s]; None is plain Tustin.
    sos : array_like, optional
        Sections already computed by :func:`to_sos` for these settings (as
        :func:`synth.model.law.discrete_law` does for the force path); used as given.
    """
    check_settings(sample_time, method, prewarp)
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    p = prewarp if method == "tustin" else None
    nz, dz = discretise(num, den, sample_time, method=method, prewarp=p)
    sos = to_sos(num, den, sample_time, method=method, prewarp=p) if sos is None else np.asarray(sos, dtype=float)
    A, B, C, D = sos_state_space(sos)
    return DiscreteBlock(nz, dz, sos, A, B, C, D, (num, den))


def discretise_design(
    plant: Plant,
    design: Design,
    *,
    sample_time: float,
    method: str = "tustin",
    prewarp: float | None = None,
    delay_samples: int = 1,
    force_filter: float | None = None,
    output_limit: float | None = None,
    rate_limit: float | None = None,
) -> DiscreteController:
    """Discretise every block of ``design`` with the same settings.

    Parameters
    ----------
    plant, design
        The problem's plant and the controller.
    sample_time : float
        [s].
    method : {"tustin", "zoh"}
    prewarp : float, optional
        Tustin prewarp frequency [rad/s]; None means the first base mode
        (:attr:`synth.model.loop.Plant.first_mode`), as in :func:`synth.model.law.discrete_law`.
        Ignored for ZOH.
    delay_samples : int
        Samples of computation delay between measurement and command, recorded for the runtime.
    force_filter, output_limit, rate_limit : float, optional
        The runtime's force filter coefficient, command bound [N] and rate bound [N/s]
        (``problem.runtime``), recorded for the runtime; None: none.

    Raises
    ------
    DesignError
        For unusable settings, e.g. a prewarp at or above the Nyquist frequency.
    """
    if method == "tustin" and prewarp is None:
        prewarp = plant.first_mode
    if method != "tustin":
        prewarp = None
    check_settings(sample_time, method, prewarp)
    law = discrete_law(plant, design, sample_time=sample_time, delay_samples=delay_samples, method=method, prewarp=prewarp)
    kw = {"method": method, "prewarp": prewarp}
    hn, hd = force_path(plant, design)
    h = discretise_block(hn, hd, sample_time, sos=law.sos, **kw)
    if not (np.array_equal(h.num, law.num) and np.array_equal(h.den, law.den)):  # same route, same numbers
        raise DesignError("the discretised force path differs from synth.model.law.discrete_law; the two routes must agree")
    q = discretise_block(*filter_polys(design), sample_time, **kw)
    pf = discretise_block(*prefilter_polys(plant, design), sample_time, **kw)
    kp, kd = feedback_gains(plant, design)
    opt = lambda v: None if v is None else float(v)  # noqa: E731
    return DiscreteController(
        float(sample_time), method, opt(prewarp), int(delay_samples), design.scheme, kp, kd, q, pf, h, law,
        force_filter=opt(force_filter), output_limit=opt(output_limit), rate_limit=opt(rate_limit),
    )
