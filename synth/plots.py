"""Plotting shared by the applications (the contact test, the seed's figures, the report, the MuJoCo runs).

matplotlib with the non-interactive ``Agg`` backend, imported only when a figure is
drawn; every figure is returned as PNG bytes without the ``Software`` text chunk, so
the bytes depend on the pixels alone. The contact-test figures show the base
acceleration [m/s^2] above the contact force [N] over time [s], with the run's marks
(the set-point step, Q switched on) as dashed lines.

Terms: *seed*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import io
import textwrap

import numpy as np

from synth.extras import require

__all__ = ["compare_figure", "contact_figure", "contact_panels", "image_png", "mark_times", "png", "pyplot", "wrap"]


def pyplot():
    """``matplotlib.pyplot`` on the ``Agg`` backend."""
    matplotlib = require("matplotlib")  # heavy optional library

    matplotlib.use("Agg")
    plt = require("matplotlib.pyplot")

    return plt


def png(fig, *, dpi: int) -> bytes:
    """The figure as PNG bytes at ``dpi``; the figure is closed."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, metadata={"Software": None})
    pyplot().close(fig)
    return buf.getvalue()


def image_png(pixels) -> bytes:
    """An image (rows, columns, RGB) as PNG bytes."""
    buf = io.BytesIO()
    pyplot().imsave(buf, np.asarray(pixels), format="png")
    return buf.getvalue()


def wrap(text: str, width: int = 110) -> str:
    """``text`` folded into lines of at most ``width`` characters (for titles)."""
    return textwrap.fill(text, width)


def mark_times(ax, marks, *, label_at: float | None = None, offset=(3, 0), fontsize: int = 7) -> None:
    """Dashed vertical lines at the marks ``(time [s], label)``; with ``label_at`` (axes fraction) each labelled
    there."""
    for tm, label in marks:
        ax.axvline(tm, color="0.4", ls="--", lw=0.8)
        if label_at is not None:
            ax.annotate(
                label,
                (tm, label_at),
                xycoords=("data", "axes fraction"),
                xytext=offset,
                textcoords="offset points",
                fontsize=fontsize,
            )


def contact_figure(sim) -> bytes:
    """``contact.png`` of a :class:`synth.simulate.shared.Simulation`: its title, its marks labelled on the top axes."""
    plt = pyplot()
    t = sim.series["t"]
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), constrained_layout=True)
    ax1.plot(t, sim.series["base_acceleration"], lw=0.8, color="tab:blue")
    ax1.set_ylabel("base acceleration [m/s$^2$]")
    ax2.plot(t, sim.series["contact_force"], lw=0.8, color="tab:red")
    ax2.set_ylabel("contact force [N]")
    ax2.set_xlabel("time [s]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    mark_times(ax1, sim.marks, label_at=1.0, offset=(3, -12), fontsize=8)
    mark_times(ax2, sim.marks)
    ax1.set_title(sim.title, fontsize=10)
    return png(fig, dpi=120)


def contact_panels(sims, title: str) -> bytes:
    """One pair of axes (base acceleration, contact force) per ``(label, Simulation)`` of ``sims``, under one title."""
    plt = pyplot()
    n = len(sims)
    fig, axes = plt.subplots(2 * n, 1, figsize=(8, 3.2 * n + 0.6), sharex=True, constrained_layout=True)
    axes = np.atleast_1d(axes)
    for i, (label, sim) in enumerate(sims):
        t = sim.series["t"]
        a1, a2 = axes[2 * i], axes[2 * i + 1]
        a1.plot(t, sim.series["base_acceleration"], lw=0.7, color="tab:blue")
        a1.set_ylabel("base acc. [m/s$^2$]", fontsize=8)
        a2.plot(t, sim.series["contact_force"], lw=0.7, color="tab:red")
        a2.set_ylabel("contact force [N]", fontsize=8)
        a1.set_title(label, fontsize=8)
        for ax in (a1, a2):
            ax.grid(True, alpha=0.3)
            mark_times(ax, sim.marks, label_at=0.92)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(wrap(title, 120), fontsize=8)
    return png(fig, dpi=110)


def compare_figure(engine, one_dof, title: str) -> bytes:
    """Base acceleration and contact force of two runs (``engine`` and ``one_dof``, :class:`Simulation`) on shared
    axes."""
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), constrained_layout=True)
    for sim, label, style in (
        (one_dof, "one-DOF model", {"color": "0.35", "lw": 1.6}),
        (engine, "MuJoCo rig", {"color": "tab:red", "lw": 0.8}),
    ):
        ax1.plot(sim.series["t"], sim.series["base_acceleration"], label=label, **style)
        ax2.plot(sim.series["t"], sim.series["contact_force"], label=label, **style)
    ax1.set_ylabel("base acceleration [m/s$^2$]")
    ax2.set_ylabel("contact force [N]")
    ax2.set_xlabel("time [s]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        mark_times(ax, engine.marks)
    ax2.legend(fontsize=8, loc="best")
    ax1.set_title(title, fontsize=9)
    return png(fig, dpi=120)
