"""Poles by LSCF over model orders with a stabilisation rule, modal constants by LSFD (sdypy-EMA).

Frequencies in rad/s (sdypy-EMA works in Hz; the conversion stays in this module).

The stabilisation rule, stated once:

1. LSCF (``sdypy.EMA.Model.get_poles('lscf')``) gives the poles of every model order
   ``2, 4, ..., 2 * ORDERS``.
2. A pole is *physical* when its damping ratio is in (0, ``ZETA_MAX``) and its natural
   frequency inside the band by more than ``EDGE`` (relative) of either end (LSCF puts spurious
   poles at the edges); it is *stable* at an order when the order before has a physical
   pole within ``FREQUENCY_TOLERANCE`` (relative) in natural frequency and within
   ``DAMPING_TOLERANCE`` (relative) in damping ratio.
3. Stable poles are grouped by natural frequency (a new group starts where the next pole is
   more than ``2 * FREQUENCY_TOLERANCE`` above the last); a group is a *mode* when it holds a
   stable pole at no fewer than ``PERSISTENCE`` of the orders (and at least 3).
4. The modes are ranked by how many orders hold them; ``modes=N`` keeps the N first, by
   default all. Each mode's pole is the group's pole nearest its median frequency and damping.

LSFD with real modal constants (``lsfd_proportional``) and lower and upper residuals then
gives each mode's constant ``A_i`` in ``A_i / (s^2 + 2 zeta_i w_i s + w_i^2)``, the same
constant whether the data are a receptance, a mobility or an accelerance (docs/theory.md 12).
"""

from __future__ import annotations

import contextlib
import io
import warnings
from dataclasses import dataclass

import numpy as np

from synth.errors import ProblemError

__all__ = [
    "ORDERS",
    "ZETA_MAX",
    "FREQUENCY_TOLERANCE",
    "DAMPING_TOLERANCE",
    "PERSISTENCE",
    "EDGE",
    "ModeGroup",
    "PoleFit",
    "fit_poles",
    "fit_constants",
]

ORDERS = 30
ZETA_MAX = 0.5
FREQUENCY_TOLERANCE = 0.01
DAMPING_TOLERANCE = 0.10
PERSISTENCE = 0.5
EDGE = 0.03


@dataclass(frozen=True)
class ModeGroup:
    """One mode's stable poles across model orders: natural frequencies [rad/s], damping ratios, orders."""

    w: np.ndarray
    zeta: np.ndarray
    orders: np.ndarray
    pole: complex

    @property
    def count(self) -> int:
        """Model orders that hold a stable pole of this mode."""
        return int(np.unique(self.orders).size)


@dataclass(frozen=True)
class PoleFit:
    """LSCF over model orders: every order's poles (for the chart) and the modes picked."""

    orders: np.ndarray
    poles: tuple[np.ndarray, ...]
    stable: tuple[np.ndarray, ...]
    groups: tuple[ModeGroup, ...]


def _w_zeta(poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    w = np.abs(poles)
    return w, -np.real(poles) / np.where(w > 0, w, 1.0)


def _stable_masks(poles: list[np.ndarray], band: tuple[float, float]) -> list[np.ndarray]:
    masks = []
    prev_w = prev_z = np.zeros(0)
    for p in poles:
        w, z = _w_zeta(p)
        phys = (np.imag(p) > 0) & (z > 0) & (z < ZETA_MAX) & (w >= band[0] * (1 + EDGE)) & (w <= band[1] * (1 - EDGE))
        ok = np.zeros(p.size, dtype=bool)
        for i in np.nonzero(phys)[0]:
            near = (np.abs(prev_w - w[i]) <= FREQUENCY_TOLERANCE * w[i]) & (
                np.abs(prev_z - z[i]) <= DAMPING_TOLERANCE * z[i]
            )
            ok[i] = bool(np.any(near))
        masks.append(ok)
        prev_w, prev_z = w[phys], z[phys]
    return masks


def _groups(poles: list[np.ndarray], masks: list[np.ndarray], orders: np.ndarray) -> list[ModeGroup]:
    rows = [(abs(p), o, p) for ps, m, o in zip(poles, masks, orders) for p in ps[m]]
    rows.sort(key=lambda r: (r[0], r[1]))
    groups, current = [], []
    for row in rows:
        if current and row[0] > current[-1][0] * (1 + 2 * FREQUENCY_TOLERANCE):
            groups.append(current)
            current = []
        current.append(row)
    if current:
        groups.append(current)
    out = []
    for g in groups:
        p = np.array([r[2] for r in g])
        w, z = _w_zeta(p)
        pick = int(np.argmin(np.abs(w / np.median(w) - 1) + np.abs(z / np.median(z) - 1)))
        out.append(ModeGroup(w, z, np.array([r[1] for r in g]), complex(p[pick])))
    return out


def _from_zero(freq: np.ndarray, frf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lines ``freq`` [Hz] of an FFT, ``f_k = k df``, with the missing ones from 0 added (FRF zero there).

    sdypy-EMA's LSCF pads them itself with ``np.arange(0, freq[0], df)``, whose count depends on
    rounding when ``freq[0]`` is a whole number of spacings: one line too many shifts every line by
    one (on exact data at 0.149123 Hz lines from 3 spacings, a 29 % residual). The count here is
    ``round(freq[0] / df)``; the values are those ``arange`` gives.
    """
    df = float(freq[1] - freq[0])
    missing = int(round(float(freq[0]) / df))
    if missing <= 0:
        return freq, frf
    pad = np.arange(missing) * df
    return np.concatenate([pad, freq]), np.concatenate([np.zeros(missing, dtype=complex), frf])


def _lscf(w: np.ndarray, frf: np.ndarray, kind: str, band: tuple[float, float], orders: int):
    from sdypy import EMA  # optional library (extra 'identify')

    hz = 2 * np.pi
    freq, frf = _from_zero(w / hz, frf)
    model = EMA.Model(
        frf=frf[None, :], freq=freq, lower=band[0] / hz, upper=band[1] / hz, pol_order_high=orders, frf_form=kind
    )
    with (
        warnings.catch_warnings(),
        contextlib.redirect_stdout(io.StringIO()),
        contextlib.redirect_stderr(io.StringIO()),
    ):
        warnings.simplefilter("ignore")
        model.get_poles(method="lscf", show_progress=False)
    return model


def fit_poles(
    w: np.ndarray,
    frf: np.ndarray,
    kind: str,
    band: tuple[float, float],
    *,
    modes: int | None = None,
    orders: int = ORDERS,
    where: str = "",
):
    """The modes of ``frf`` (of ``kind``) in ``band`` [rad/s] by the rule of the module docstring.

    Returns
    -------
    (PoleFit, sdypy.EMA.Model)
        The fit, and the model (its poles) that :func:`fit_constants` continues from.

    Raises
    ------
    ProblemError
        When no pole is stable, or fewer than ``modes`` are.
    """
    model = _lscf(w, frf, kind, band, orders)
    poles = [np.asarray(p, dtype=complex).ravel() for p in model.all_poles]
    order_list = np.arange(2, 2 * len(poles) + 1, 2)
    masks = _stable_masks(poles, band)
    need = max(3, int(np.ceil(PERSISTENCE * len(poles))))
    groups = sorted(
        (g for g in _groups(poles, masks, order_list) if g.count >= need),
        key=lambda g: (-g.count, float(np.median(g.w))),
    )
    fix = "widen the band (--band LO:HI [rad/s]) around the modes, or measure with more hits or less noise"
    if not groups:
        raise ProblemError(
            where,
            f"has no stable pole in the band {band[0]:.4g}-{band[1]:.4g} rad/s "
            f"(none holds over {need} of {len(poles)} model orders)",
            fix,
        )
    if modes is not None:
        if len(groups) < modes:
            raise ProblemError(
                where,
                f"has {len(groups)} stable mode(s) in the band {band[0]:.4g}-{band[1]:.4g} rad/s, "
                f"fewer than --modes {modes}",
                fix,
            )
        groups = groups[:modes]
    groups = sorted(groups, key=lambda g: abs(g.pole))
    fit = PoleFit(order_list, tuple(poles), tuple(masks), tuple(groups))
    return fit, model


def fit_constants(
    model, poles: np.ndarray, w: np.ndarray, band: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Real modal constants ``A_i`` of ``poles`` by LSFD over ``band`` [rad/s], and the fitted FRF on the band.

    Returns ``(constants, in_band, fitted)``: ``in_band`` a mask over ``w``, ``fitted`` the LSFD
    model (modes plus its lower and upper residuals, in the data's own kind) at ``w[in_band]``.
    """
    from sdypy.EMA.EMA import LSFD_proportional  # optional library (extra 'identify')

    hz = 2 * np.pi
    f = np.asarray(model.freq, dtype=float)
    lo, hi = (
        int(np.searchsorted(f, band[0] / hz * (1 - 1e-9))),
        int(np.searchsorted(f, band[1] / hz * (1 + 1e-9), side="right")),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a, rec, _, _ = LSFD_proportional(np.asarray(poles), model.frf, f, True, True, lo, hi, model.frf_form)
    in_band = (w >= f[lo] * hz * (1 - 1e-9)) & (w <= f[hi - 1] * hz * (1 + 1e-9))
    index = np.clip(np.rint(w[in_band] / hz / (f[1] - f[0])).astype(int), 0, f.size - 1)
    return np.real(a[0]), in_band, np.asarray(rec[0])[index]
