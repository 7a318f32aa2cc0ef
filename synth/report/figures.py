"""The figures of the report: Bode, Nyquist, the (3.55) ratio, the step response, the sampled loop's walls.

Each function returns PNG bytes (:func:`synth.plots.png` at 100 dpi). ``designs``
is a sequence of ``(label, Design, line style)``; frequencies in rad/s, walls in
N/m, admittances in m/N.

Terms: *seed*, *(3.55)*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import numpy as np
import scipy.signal as sg

from synth.criteria.certify import crossings
from synth.model.bound_curve import bound_curve
from synth.model.discretise import sos_response
from synth.model.loop import admittance_polys, frequency_data
from synth.plots import png, pyplot

__all__ = ["block_bode", "bode", "nyquist", "ratio", "step", "wall_marks", "walls", "walls_figure"]

_DPI = 100


def bode(plant, designs, w) -> bytes:
    """Magnitude and phase of ``T`` of each design against ``G_d``, one column per base scenario."""
    plt = pyplot()
    n = len(plant.modes)
    fig, axes = plt.subplots(2, n, figsize=(min(5.5 * n, 16), 6), sharex=True, squeeze=False, constrained_layout=True)
    for j in range(n):
        ax_m, ax_p = axes[0][j], axes[1][j]
        gd = None
        for label, d, style in designs:
            fd = frequency_data(plant, d, w)
            gd = fd.Gd
            ax_m.loglog(w, np.abs(fd.T[j]), style, lw=1, label=f"T, {label}")
            ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(fd.T[j]))), style, lw=1, label=f"T, {label}")
        ax_m.loglog(w, np.abs(gd), "k-", lw=2, alpha=0.4, label="G_d")
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(gd))), "k-", lw=2, alpha=0.4, label="G_d")
        ax_m.set_title(f"scenario {j}", fontsize=9)
        ax_m.set_ylabel("|X/F_e| [m/N]")
        ax_p.set_ylabel("phase [deg]")
        ax_p.set_xlabel("frequency [rad/s]")
        for ax in (ax_m, ax_p):
            ax.grid(True, which="both", alpha=0.3)
        ax_m.legend(fontsize=7)
    return png(fig, dpi=_DPI)


def wall_marks(report) -> list[tuple[float, float]]:
    """``(k_e, -1/k_e)`` [N/m, m/N] at the edges of every wall interval the sampled loop loses (``report``: a
    :class:`synth.criteria.sampled_loop.SampledReport`)."""
    edges = sorted({float(k) for pair in report.unstable_walls for k in pair})
    return [(k, -1.0 / k) for k in edges]


def _decade_marks(w: np.ndarray) -> np.ndarray:
    """Indices of ``w`` nearest each power of ten inside it."""
    decades = 10.0 ** np.arange(np.ceil(np.log10(w[0])), np.floor(np.log10(w[-1])) + 1)
    return np.unique([int(np.argmin(np.abs(np.log(w / d)))) for d in decades])


def nyquist(plant, design, w, sampled) -> tuple[bytes, list]:
    """Nyquist of ``T`` per scenario with decade marks, arrows along increasing ``w``, the crossings and ``-1/k_e``
    of the walls ``sampled`` loses; returns the PNG and the crossings ``(scenario, Crossing)``."""
    fd = frequency_data(plant, design, w)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    found = []
    span = 0.0
    for j, modes in enumerate(plant.modes):
        t = fd.T[j]
        hf = t[w >= 0.5 * plant.first_mode]
        span = max(span, float(np.max(np.abs(hf))))
        (line,) = ax.plot(t.real, t.imag, lw=1, label=f"T(jw), scenario {j}")
        for i in np.linspace(0, w.size - 2, 7).astype(int)[1:-1]:  # the direction of increasing w
            ax.annotate(
                "",
                xy=(t[i + 1].real, t[i + 1].imag),
                xytext=(t[i].real, t[i].imag),
                arrowprops={"arrowstyle": "-|>", "color": line.get_color(), "lw": 1},
            )
        if j == 0:
            for i in _decade_marks(w):
                ax.plot([t[i].real], [t[i].imag], ".", color=line.get_color(), ms=6)
                ax.annotate(
                    f"{w[i]:.3g} rad/s",
                    (t[i].real, t[i].imag),
                    xytext=(4, -10),
                    textcoords="offset points",
                    fontsize=6,
                    color=line.get_color(),
                )
        for c in crossings(plant, modes, design, admittance_polys(plant, modes, design)):
            found.append((j, c))
            ax.plot([c.value], [0.0], "ko", ms=5)
            ax.annotate(
                f"{c.w:.4g} rad/s, k_e = {c.wall_stiffness:.4g} N/m",
                (c.value, 0.0),
                xytext=(5, 12),
                textcoords="offset points",
                fontsize=7,
            )
    marks = wall_marks(sampled)
    if marks:
        label = "-1/k_e, sampled loop lost: k_e = " + ", ".join(f"{k:.3g}" for k, _ in marks) + " N/m"
        ax.plot([m[1] for m in marks], [0.0] * len(marks), "rx", ms=8, mew=2, label=label)
        _wall_inset(ax, fd.T, marks)
    lim = 1.2 * max([span] + [abs(c.value) for _, c in found])
    ax.plot([-lim, 0.0], [0.0, 0.0], "r-", lw=2, alpha=0.5, label="negative real axis")
    ax.axvline(0.0, color="0.5", lw=0.5)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("Re T [m/N]")
    ax.set_ylabel("Im T [m/N]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(
        f"Nyquist of T from {0.5 * plant.first_mode:.3g} rad/s up: {len(found)} "
        "crossing(s) of the negative real axis; arrows: increasing w",
        fontsize=9,
    )
    return png(fig, dpi=_DPI), found


def _wall_inset(ax, T, marks) -> None:
    """A zoom on the origin of the Nyquist plot, where ``-1/k_e`` of stiff walls lie."""
    r = 2.0 * max(abs(x) for _, x in marks)
    ins = ax.inset_axes([0.6, 0.06, 0.36, 0.36])
    for t in T:
        ins.plot(t.real, t.imag, lw=1)
    ins.plot([-r, 0.0], [0.0, 0.0], "r-", lw=2, alpha=0.5)
    for k, x in marks:
        ins.plot([x], [0.0], "rx", ms=7, mew=2)
        ins.annotate(
            f"{k:.3g}", (x, 0.0), xytext=(0, 5), textcoords="offset points", fontsize=6, color="r", ha="center"
        )
    ins.set_xlim(-r, r)
    ins.set_ylim(-r, r)
    ins.tick_params(labelsize=6)
    ins.set_title("near the origin (k_e in N/m)", fontsize=6)
    ins.grid(True, alpha=0.3)


def block_bode(name: str, cont, disc, w, sample_time: float) -> bytes:
    """Bode of a continuous block ``cont`` (control.TransferFunction) against its sections ``disc`` run at
    ``sample_time``."""
    plt = pyplot()
    nyquist = np.pi / sample_time
    if w[-1] < nyquist:  # up to the Nyquist frequency, where H(z) and H(s) part
        w = np.geomspace(w[0], 0.999 * nyquist, w.size)
    wd = w[w < nyquist]
    hs = np.asarray(cont(1j * w)).ravel()
    hz = sos_response(disc, wd, sample_time)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
    ax_m.loglog(w, np.abs(hs), "-", lw=1.5, label=f"{name}(s)")
    ax_m.loglog(wd, np.abs(hz), "--", lw=1, label=f"{name}(z), z = exp(j w Ts)")
    ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(hs))), "-", lw=1.5, label=f"{name}(s)")
    ax_p.semilogx(wd, np.degrees(np.unwrap(np.angle(hz))), "--", lw=1, label=f"{name}(z)")
    for ax in (ax_m, ax_p):
        ax.axvline(nyquist, color="0.4", lw=0.8, ls=":", label=f"Nyquist pi/Ts = {nyquist:.4g} rad/s")
        ax.grid(True, which="both", alpha=0.3)
    ax_m.set_ylabel(f"|{name}|")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    ax_m.legend(fontsize=7)
    ax_m.set_title(f"{name}: continuous and sampled at Ts = {sample_time:g} s", fontsize=9)
    return png(fig, dpi=_DPI)


def ratio(plant, designs, w, kp, kd) -> bytes:
    """The (3.55) ratio of each design over frequency, with the bound no filter can beat at the gains ``kp``, ``kd``."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for label, d, style in designs:
        ax.loglog(w, frequency_data(plant, d, w).worst_ratio, style, lw=1, label=label)
    ax.loglog(w, bound_curve(plant, w, kp, kd), "k--", lw=1, label="gamma |delta/c|: no filter can go below")
    ax.axhline(1.0, color="r", lw=0.8, label="1 (robust below)")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("(3.55) ratio g/d")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("robust phase condition (3.55): ratio of the uncertainty radius to the admissible radius", fontsize=9)
    return png(fig, dpi=_DPI)


def step(plant, designs) -> tuple[bytes, list]:
    """Step responses of ``G_d`` and of ``T`` of each design (scenario 0); returns the PNG and the table rows."""
    wn = np.sqrt(plant.kd / plant.md)
    zeta = plant.bd / (2 * np.sqrt(plant.kd * plant.md))
    t_end = 10.0 / (max(zeta, 0.05) * wn)
    t = np.linspace(0.0, t_end, 2001)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    _, y_gd = sg.step((np.array([1.0]), np.array([plant.md, plant.bd, plant.kd])), T=t)
    ax.plot(t, y_gd, "k-", lw=2, alpha=0.5, label="G_d")
    rows = [("G_d", f"{y_gd[-1]:.4g}", f"{100 * (np.max(y_gd) - y_gd[-1]) / y_gd[-1]:.3g} %", "0")]
    for label, d, style in designs:
        _, y = sg.step(admittance_polys(plant, plant.modes[0], d), T=t)
        ax.plot(t, y, style, lw=1, label=f"T, {label}")
        rows.append(
            (
                label,
                f"{y[-1]:.4g}",
                f"{100 * (np.max(y) - y[-1]) / y[-1]:.3g} %",
                f"{np.max(np.abs(y - y_gd)) / abs(y_gd[-1]):.3g}",
            )
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("X for a unit step of F_e [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("step response of the contact admittance (scenario 0)", fontsize=9)
    return png(fig, dpi=_DPI), rows


def walls_figure(reports, wall_range):
    """The matplotlib figure of the walls each ``(label, SampledReport)`` holds (green) and loses (red), log axis
    over ``wall_range`` [N/m]."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 0.8 + 0.6 * len(reports)), constrained_layout=True)
    for i, (_label, rep) in enumerate(reports):
        for a, b in rep.stable_walls:
            ax.barh(i, b - a, left=a, color="tab:green", height=0.5)
        for a, b in rep.unstable_walls:
            ax.barh(i, b - a, left=a, color="tab:red", height=0.5)
    ax.set_xscale("log")
    ax.set_yticks(range(len(reports)), [r[0] for r in reports], fontsize=8)
    ax.set_xlim(wall_range[0], wall_range[1])
    ax.set_xlabel("wall stiffness k_e [N/m]  (green stable, red unstable)")
    ax.grid(True, which="both", axis="x", alpha=0.3)
    rep0 = reports[0][1]
    ax.set_title(
        f"sampled loop at Ts = {rep0.sample_time:g} s, {rep0.delay_samples} sample delay, H(z) by {rep0.method}",
        fontsize=9,
    )
    return fig


def walls(reports, wall_range) -> bytes:
    """:func:`walls_figure` as PNG bytes."""
    return png(walls_figure(reports, wall_range), dpi=_DPI)
