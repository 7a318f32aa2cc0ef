"""``identify``: from a measurement to the base's modes, their intervals and gamma (docs/theory.md section 12).

Stages: read (:mod:`.read`), H1 over the hits (:mod:`.estimate`), poles and constants
(:mod:`.fit`), conversion to ``{mass, damping, stiffness}`` (:mod:`.convert`), intervals and
gamma (:mod:`.uncertainty`). Frequencies in rad/s, masses in kg, damping in N s/m,
stiffness in N/m.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synth.errors import ProblemError
from synth.identify.convert import base_mode, to_receptance, window_corrected
from synth.identify.estimate import h1
from synth.identify.fit import ORDERS, PoleFit, fit_constants, fit_poles
from synth.identify.measurement import FrfData
from synth.identify.read import read_measurement
from synth.identify.uncertainty import COHERENCE_GOOD, ModeRanges, box_of, gamma_of, mode_ranges, relative_residual

__all__ = ["GOOD_FRACTION", "Identification", "identify", "default_band"]

#: the band is refused when fewer than this fraction of its lines have a good coherence
GOOD_FRACTION = 0.5


@dataclass(frozen=True)
class Identification:
    """What :func:`identify` found.

    ``modes``: ``(mass, damping, stiffness)`` per mode; ``poles`` complex [rad/s] (window
    corrected); ``constants`` the modal constants ``A_i`` [1/kg]; ``ranges`` per mode; ``box``
    the ``base.ranges`` entries; ``gamma`` the uncertainty factor; ``residual`` the relative
    fit residual on the good lines; ``data`` the FRF as measured; ``fitted`` the fit on
    ``data.w[in_band]``.
    """

    source: str
    data: FrfData
    band: tuple[float, float]
    poles: np.ndarray
    constants: np.ndarray
    modes: tuple[tuple[float, float, float], ...]
    ranges: tuple[ModeRanges, ...]
    box: tuple[dict, ...]
    fixed: str
    gamma: float
    residual: float
    in_band: np.ndarray
    fitted: np.ndarray
    good: np.ndarray
    pole_fit: PoleFit = field(repr=False)

    @property
    def natural_frequencies(self) -> np.ndarray:
        """[rad/s]"""
        return np.array([np.sqrt(k / m) for m, _, k in self.modes])

    @property
    def damping_ratios(self) -> np.ndarray:
        return np.array([b / (2.0 * np.sqrt(k * m)) for m, b, k in self.modes])

    def base_block(self) -> dict:
        """The ``base:`` block of a problem: ``ranges`` and ``uncertainty_factor``."""
        return {"ranges": [dict(r) for r in self.box], "uncertainty_factor": float(self.gamma)}


def _good(data: FrfData) -> np.ndarray:
    return np.ones(data.w.size, bool) if data.coherence is None else data.coherence >= COHERENCE_GOOD


#: hammer hits: the default band stops at this fraction of the highest line (sampling distorts the FRF above)
SAMPLED_TOP = 0.25


def default_band(data: FrfData) -> tuple[float, float]:
    """From the first to the last line with a good coherence (every line without a coherence) [rad/s].

    From hammer hits the band also stops at :data:`SAMPLED_TOP` of the highest line.
    """
    idx = np.nonzero(_good(data))[0]
    if idx.size < 2:
        idx = np.arange(data.w.size)
    top = float(data.w[idx[-1]]) if not data.hits else min(float(data.w[idx[-1]]), SAMPLED_TOP * float(data.w[-1]))
    return float(data.w[idx[0]]), top


def _checked_band(data: FrfData, band: tuple[float, float] | None, where: str) -> tuple[float, float]:
    lo, hi = default_band(data) if band is None else band
    inside = (data.w >= lo) & (data.w <= hi)
    if not (0 < lo < hi) or np.count_nonzero(inside) < 8:
        raise ProblemError(
            "--band",
            f"{lo:g}:{hi:g} rad/s holds {np.count_nonzero(inside)} of the measurement's lines "
            f"({data.w[0]:.4g}-{data.w[-1]:.4g} rad/s)",
            "give LO:HI [rad/s] with 0 < LO < HI around at least 8 lines",
        )
    good = _good(data)[inside]
    if np.mean(good) < GOOD_FRACTION:
        raise ProblemError(
            where,
            f"coherence is below {COHERENCE_GOOD} on {100 * (1 - np.mean(good)):.0f}% "
            f"of the band {lo:.4g}-{hi:.4g} rad/s",
            "measure with more hits, a better force signal or less noise, or narrow the band (--band LO:HI)",
        )
    _check_fft_lines(data.w[data.w <= hi], where)
    return float(lo), float(hi)


def _check_fft_lines(w: np.ndarray, where: str) -> None:
    """Refuse lines ``w`` [rad/s] (every line the fit is given) that are not an FFT's, ``w_k = k dw``.

    sdypy-EMA's LSCF maps the lines onto the unit circle as an FFT's and pads them from 0 with
    their own spacing: lines that are uneven, or that start between two multiples of their
    spacing, would be fitted as the wrong frequencies (on exact data from 0.5 Hz at 0.149 Hz
    lines, a 24 % residual and the modes 1.3 % off).
    """
    steps = np.diff(w)
    step = float(np.mean(steps))
    if np.max(np.abs(steps / step - 1.0)) > 1e-6:
        raise ProblemError(
            where,
            "has frequency lines that are not equally spaced up to the band's top",
            "give the FRF on equally spaced lines (as an FFT gives them)",
        )
    first = float(w[0]) / step
    if abs(first - round(first)) > 1e-2:
        raise ProblemError(
            where,
            f"has its first line at {w[0]:.6g} rad/s, {first:.4g} of its line spacings ({step:.6g} rad/s) above 0",
            "give the FRF on the lines an FFT gives, w_k = k dw, from a whole number of spacings above 0",
        )


def identify(
    measurement: str | Path | FrfData,
    *,
    kind: str | None = None,
    modes: int | None = None,
    band: tuple[float, float] | None = None,
    exponential: float | None = None,
    orders: int = ORDERS,
) -> Identification:
    """Identify the base's modes from a measurement at the robot's mount along the contact normal.

    Parameters
    ----------
    measurement : path or FrfData
        UFF 58 (FRF or force and response time histories) or CSV (:mod:`synth.identify.read`).
    kind : {"receptance", "mobility", "accelerance"}, optional
        What the FRF or response is, when the file does not say.
    modes : int, optional
        How many modes to keep (the most persistent); default every stable one.
    band : (float, float), optional
        The fitting band [rad/s]; default where the coherence is good.
    exponential : float, optional
        End value of an exponential window on the response (time histories only).
    orders : int
        LSCF runs model orders 2, 4, ..., 2 orders.

    Returns
    -------
    Identification

    Raises
    ------
    ProblemError
        Bad measurement (see :func:`synth.identify.read.read_measurement`), coherence below
        :data:`synth.identify.uncertainty.COHERENCE_GOOD` over the band, no stable pole, a
        negative modal mass.
    """
    where = str(measurement) if not isinstance(measurement, FrfData) else "measurement"
    data = measurement if isinstance(measurement, FrfData) else read_measurement(measurement, kind=kind)
    if not isinstance(data, FrfData):
        data = h1(data, exponential=exponential)
    keep = data.w > 0
    data = FrfData(
        data.w[keep],
        data.frf[keep],
        data.kind,
        None if data.coherence is None else data.coherence[keep],
        data.hits,
        data.window_decay,
    )
    lo, hi = _checked_band(data, band, where)
    fit, model = fit_poles(data.w, data.frf, data.kind, (lo, hi), modes=modes, orders=orders, where=where)
    poles = np.array([g.pole for g in fit.groups])
    constants, in_band, fitted = fit_constants(model, poles, data.w, (lo, hi))
    good = _good(data)
    lines = good[in_band]
    eps = relative_residual(data.frf[in_band][lines], fitted[lines])
    gamma = gamma_of(
        data.frf[in_band][lines], fitted[lines], to_receptance(data.w[in_band][lines], fitted[lines], data.kind)
    )
    found, ranges, corrected = _modes(fit, model, constants, data, (lo, hi), eps, where)
    box, fixed = box_of(ranges, found)
    found_modes = (tuple(found), tuple(ranges), tuple(box), fixed)
    return Identification(
        where, data, (lo, hi), corrected, constants, *found_modes, gamma, eps, in_band, fitted, good, fit
    )


def _modes(fit: PoleFit, model, constants: np.ndarray, data: FrfData, band, eps: float, where: str):
    """Each mode's ``(mass, damping, stiffness)``, its :class:`ModeRanges` and its window-corrected pole [rad/s].

    An exponential window's decay ``1/tau_w`` is added back to the real part of every pole
    (:func:`synth.identify.convert.window_corrected`): the natural frequency and the damping
    ratio are those of the unwindowed mode.
    """
    poles = np.array([g.pole for g in fit.groups])
    found, ranges, corrected = [], [], []
    for i, (g, a, p) in enumerate(zip(fit.groups, constants, poles)):
        true_pole = complex(p.real + data.window_decay, p.imag)
        w_n = abs(true_pole)
        zeta = window_corrected(abs(p), float(-p.real / abs(p)), data.window_decay)
        found.append(base_mode(float(a), w_n, zeta, where=where, index=i))
        shifted = [complex(q.real + data.window_decay, q.imag) for q in _group_poles(g)]
        masses = _masses_over_orders(model, poles, i, g, data.w, band)
        ranges.append(mode_ranges(np.abs(shifted), np.array([-q.real / abs(q) for q in shifted]), masses, zeta, eps))
        corrected.append(true_pole)
    return found, ranges, np.array(corrected)


def _masses_over_orders(
    model, poles: np.ndarray, i: int, group, w: np.ndarray, band: tuple[float, float]
) -> np.ndarray:
    """Mode ``i``'s modal mass [kg] by LSFD with each of its stable poles over the orders (the others held)."""
    out = []
    for p in {complex(q) for q in _group_poles(group)}:
        trial = poles.copy()
        trial[i] = p
        a = fit_constants(model, trial, w, band)[0][i]
        if a > 0:
            out.append(1.0 / a)
    return np.array(out) if out else np.array([1.0 / fit_constants(model, poles, w, band)[0][i]])


def _group_poles(group) -> list[complex]:
    """The complex poles behind a :class:`synth.identify.fit.ModeGroup` (one per stable order)."""
    return [complex(-z * w, w * np.sqrt(1 - z * z)) for w, z in zip(group.w, group.zeta)]
