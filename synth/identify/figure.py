"""``identify.png``: data against fit (magnitude and phase), the stabilisation chart, the coherence.

Frequencies in rad/s.
"""

from __future__ import annotations

import numpy as np

from synth.plots import png, pyplot

__all__ = ["identify_figure"]


def identify_figure(ident) -> bytes:
    """The figure of an :class:`synth.identify.pipeline.Identification` as PNG bytes."""
    plt = pyplot()
    d = ident.data
    fig, ax = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    wb = d.w[ident.in_band]
    ax[0, 0].loglog(d.w, np.abs(d.frf), color="0.6", lw=1, label="measured")
    ax[0, 0].loglog(wb, np.abs(ident.fitted), color="C0", lw=1.5, label="LSCF/LSFD fit")
    ax[0, 0].set_ylabel(f"|{d.kind}|")
    ax[0, 0].legend(fontsize=8)
    ax[1, 0].semilogx(d.w, np.degrees(np.angle(d.frf)), color="0.6", lw=1)
    ax[1, 0].semilogx(wb, np.degrees(np.angle(ident.fitted)), color="C0", lw=1.5)
    ax[1, 0].set_ylabel("phase [deg]")
    pf = ident.pole_fit
    free, held = ([], []), ([], [])
    for order, poles, stable in zip(pf.orders, pf.poles, pf.stable):
        w = np.abs(poles)
        up = (np.imag(poles) > 0) & (w >= ident.band[0]) & (w <= ident.band[1])
        for (ws, os), mask in ((free, up & ~stable), (held, up & stable)):
            ws.extend(w[mask])
            os.extend([order] * int(np.count_nonzero(mask)))
    ax[0, 1].plot(*free, ".", color="0.75", ms=3)
    ax[0, 1].plot(*held, "o", color="C2", ms=3, mfc="none")
    for w_n in ident.natural_frequencies:
        ax[0, 1].axvline(w_n, color="C3", lw=1)
    ax[0, 1].set_ylabel("model order (o stable, | picked)")
    ax[1, 1].semilogx(d.w, d.coherence if d.coherence is not None else np.ones_like(d.w), color="C1")
    ax[1, 1].axhline(0.9, color="k", lw=0.6, ls="--")
    ax[1, 1].set_ylabel("coherence")
    ax[1, 1].set_ylim(0, 1.05)
    for a in ax.ravel():
        a.axvspan(ident.band[0], ident.band[1], color="C0", alpha=0.06)
        a.grid(True, lw=0.3)
    ax[1, 0].set_xlabel("frequency [rad/s]")
    ax[1, 1].set_xlabel("frequency [rad/s]")
    text = ", ".join(f"{w:.4g} rad/s zeta {z:.3g}" for w, z in zip(ident.natural_frequencies, ident.damping_ratios))
    fig.suptitle(f"identified: {text}; gamma {ident.gamma:.3g}, residual {100 * ident.residual:.2g}%", fontsize=10)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.08, top=0.93, wspace=0.25, hspace=0.12)
    return png(fig, dpi=80)
