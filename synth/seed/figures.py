"""The seed's chapter-3 figures (3.11-3.16) and synth's designs beside the hand designs, each with the numbers behind
it.

Each function returns the PNG bytes and a dictionary of the figure's numbers (for
``numbers.json``). The example is :data:`synth.seed.rig.SEED_EXAMPLE`; frequencies in
rad/s, walls in N/m, times in s.

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal as sg

from synth.criteria.certify import crossings, unstable_walls
from synth.model.bound_curve import bound_curve
from synth.model.cplx import jw
from synth.model.design import Design
from synth.model.loop import admittance_polys, combine, filter_response, frequency_data, terms
from synth.model.plant import plant_of
from synth.plots import png, pyplot, wrap
from synth.seed.numbers import crossing_list, first_above, intervals, rightmost_pole, step_metrics
from synth.seed.rig import HAND_Q, hand_design
from synth.simulate.shared import without_q

__all__ = ["ALPHAS", "designs_figure", "fig3_11_12", "fig3_13", "fig3_14", "fig3_15", "fig3_16"]

#: the servo ratios of figures 3.11 and 3.12
ALPHAS = (0.5, 1.0, 5.0, 20.0, 100.0)


def fig3_11_12(plant, w):
    """|K|, |BA| and |B A G_b| for the alphas of :data:`ALPHAS`."""
    t = terms(plant, plant.modes[0], jw(w))
    k = t.k.to_complex()
    gb = t.gb.to_complex()
    one = jw(w) * 0.0 + 1.0
    ba, peaks, cross = {}, {}, {}
    for a in ALPHAS:
        d = Design.from_alpha(plant, a)
        _, delta = combine("position", t, one, d.kp, d.kd)
        val = delta.to_complex() / gb  # delta = B A Q G_b with Q = 1
        ba[a] = val
        bag = np.abs(val * gb)
        i = int(np.argmax(bag))
        peaks[a] = {"peak": float(bag[i]), "at": float(w[i])}
        r = np.abs(val) / np.abs(k)
        sign = np.sign(r - 1.0)
        j = np.nonzero(sign[:-1] * sign[1:] < 0)[0]
        measured = float(np.sqrt(w[j[0]] * w[j[0] + 1])) if (j.size and a != 1.0) else None
        cross[a] = {
            "predicted": float(math.sqrt(2 * plant.kd / plant.md * a / (a + 1))),
            "measured": measured,
            "ba_over_k_above": float(r[-1]),
        }
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.loglog(w, np.abs(k), "k-", lw=2, label="|K| (force-based bound factor)")
    for a in ALPHAS:
        ax.loglog(w, np.abs(ba[a]), lw=1, label=f"|BA|, alpha = {a:g}")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("magnitude")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(
        wrap(
            f"Fig. 3.11: |K| and |BA|; K = {plant.bd:g} s + {plant.kd:g}, m_d = "
            f"{plant.md:g}, m = {plant.m:g}, G_s = alpha (m/m_d) K",
            90,
        ),
        fontsize=9,
    )
    png11 = png(fig, dpi=110)
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for a in ALPHAS:
        ax.loglog(w, np.abs(ba[a] * gb), lw=1, label=f"alpha = {a:g}")
    ax.axvline(plant.first_mode, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("|B A G_b|")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    mb, bb, kb = plant.modes[0][0]
    ax.set_title(
        wrap(
            f"Fig. 3.12: |B A G_b|; K = {plant.bd:g} s + {plant.kd:g}, m_d = "
            f"{plant.md:g}, m = {plant.m:g}, G_b = 1/({mb:g} s^2 + {bb:g} s + {kb:g})",
            90,
        ),
        fontsize=9,
    )
    png12 = png(fig, dpi=110)
    k_ba_alpha1 = float(np.max(np.abs(ba[1.0] / k - 1.0)))
    numbers11 = {
        "alphas": list(ALPHAS),
        "crossover": {f"{a:g}": cross[a] for a in ALPHAS},
        "alpha1_max_rel_diff_BA_K": k_ba_alpha1,
    }
    numbers12 = {
        "peaks": {f"{a:g}": peaks[a] for a in ALPHAS},
        "base_natural_frequency": float(math.sqrt(kb / mb)),
        "base_damping_ratio": float(bb / (2 * math.sqrt(kb * mb))),
        "peak_increases_with_alpha": bool(
            all(peaks[x]["peak"] < peaks[y]["peak"] for x, y in zip(ALPHAS[:-1], ALPHAS[1:]))
        ),
    }
    return png11, png12, numbers11, numbers12


def fig3_13(plant, hand, w):
    """The uncertainty bound |delta| and the (3.55) ratio without and with the hand Q, with the bound no Q can beat."""
    plain = without_q(hand)
    fq = frequency_data(plant, hand, w)
    f0 = frequency_data(plant, plain, w)
    bound = bound_curve(plant, w, hand.kp, hand.kd)
    d0, dq = np.abs(f0.delta[0]), np.abs(fq.delta[0])
    r0, rq = f0.worst_ratio, fq.worst_ratio
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True, constrained_layout=True)
    ax1.loglog(w, d0, label="|delta| = |B A G_b|, no Q")
    ax1.loglog(w, dq, label="|delta| = |B A Q G_b|, with Q")
    ax1.set_ylabel("uncertainty bound |delta|")
    ax2.loglog(w, r0, label="(3.55) ratio g/d, no Q")
    ax2.loglog(w, rq, label="(3.55) ratio g/d, with Q")
    ax2.loglog(w, bound, "k--", lw=1, label="|delta/c| = |B G_b|: no Q can go below")
    ax2.axhline(1.0, color="r", lw=0.8)
    ax2.set_ylabel("ratio (< 1 robust)")
    ax2.set_xlabel("frequency [rad/s]")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    ax1.set_title(
        wrap(
            f"Fig. 3.13: alpha = {hand.alpha:g}, Q = ({HAND_Q[0]:g} s + 1)/({HAND_Q[1]:g} s + 1), K = "
            f"{plant.bd:g} s + {plant.kd:g}, m = {plant.m:g}, G_b = 1/(15 s^2 + 300 s + 37500)",
            100,
        ),
        fontsize=8,
    )
    i0, iq, ib = int(np.argmax(d0)), int(np.argmax(dq)), int(np.argmax(bound))
    j0, jq = int(np.argmax(r0)), int(np.argmax(rq))
    return png(fig, dpi=110), {
        "delta_peak_no_q": float(d0[i0]),
        "delta_peak_no_q_at": float(w[i0]),
        "delta_peak_q": float(dq[iq]),
        "delta_peak_q_at": float(w[iq]),
        "delta_reduction_factor": float(d0[i0] / dq[iq]),
        "ratio_peak_no_q_grid": float(r0[j0]),
        "ratio_peak_no_q_at": float(w[j0]),
        "ratio_peak_q_grid": float(rq[jq]),
        "ratio_peak_q_at": float(w[jq]),
        "bound_peak": float(bound[ib]),
        "bound_peak_at": float(w[ib]),
        "ratio_q_first_above_1": first_above(w, rq),
    }


def fig3_14(plant, hand):
    """``A = m_d/m + K/(m s^2)`` and ``AQ``: magnitude and phase over 1-120 rad/s."""
    w = np.linspace(1.0, 120.0, 1191)
    s = 1j * w
    a = (plant.md * s**2 + plant.bd * s + plant.kd) / (plant.m * s**2)
    q = filter_response(hand.sections, jw(w)).to_complex()
    aq = a * q
    pa, paq = np.degrees(np.angle(a)), np.degrees(np.angle(aq))
    ta, taq = np.degrees(np.angle(1 - a)), np.degrees(np.angle(1 - aq))
    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, constrained_layout=True)
    ax1.semilogy(w, np.abs(a), label="|A|")
    ax1.semilogy(w, np.abs(aq), label="|AQ|")
    ax1.set_ylabel("magnitude")
    ax2.plot(w, pa, label="angle A")
    ax2.plot(w, paq, label="angle AQ")
    ax2.plot(w, taq, ":", label="theta = angle(1 - AQ)")
    ax2.set_ylabel("phase [deg]")
    ax2.set_xlabel("frequency [rad/s]")
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    ax1.set_title(
        wrap(
            f"Fig. 3.14: A = m_d/m + K/(m s^2) and AQ; K = {plant.bd:g} s + {plant.kd:g}, m_d = "
            f"{plant.md:g}, m = {plant.m:g}, tau1 = {HAND_Q[0]:g}, tau2 = {HAND_Q[1]:g}",
            100,
        ),
        fontsize=8,
    )
    at = {}
    for wv in (10.0, 50.0, 120.0):
        i = int(np.argmin(np.abs(w - wv)))
        at[f"{wv:g}"] = {
            "abs_A": float(abs(a[i])),
            "abs_AQ": float(abs(aq[i])),
            "phase_A": float(pa[i]),
            "phase_AQ": float(paq[i]),
            "theta_A": float(ta[i]),
            "theta_AQ": float(taq[i]),
        }
    return png(fig, dpi=110), {
        "range": [1.0, 120.0],
        "magnitude_reduced_everywhere": bool(np.all(np.abs(aq) < np.abs(a))),
        "phase_reduced_everywhere": bool(np.all(paq < pa)),
        "at": at,
    }


def fig3_15(plant, hand):
    """Nyquist of ``T`` without and with the hand Q from 12 rad/s up: the crossings and the walls they lose."""
    modes = plant.modes[0]
    out, curves = {}, {}
    w = np.geomspace(12.0, 1e4, 6000)
    for key, d in (("no_q", without_q(hand)), ("q", hand)):
        t_polys = admittance_polys(plant, modes, d)
        cr = crossings(plant, modes, d, t_polys)
        out[key] = {"crossings": crossing_list(cr), "unstable_walls": intervals(unstable_walls(cr, t_polys))}
        curves[key] = (frequency_data(plant, d, w).T[0], cr)
    out["no_q"]["rightmost_pole_at_1e3"] = rightmost_pole(plant, modes, without_q(hand), 1e3)
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.8), constrained_layout=True)
    vals = [abs(c.value) for c in curves["no_q"][1]]
    lim = 1.6 * max(vals) if vals else 1.15 * float(np.max(np.abs(curves["no_q"][0])))
    for ax, (key, title) in zip(axes, (("no_q", "(a) without Q"), ("q", "(b) with Q"))):
        t, cr = curves[key]
        ax.plot(t.real, t.imag, lw=1, label="T(jw), w > 0")
        ax.plot(t.real, -t.imag, lw=0.6, color="0.6", label="w < 0")
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.plot([-lim, 0.0], [0.0, 0.0], "r-", lw=2, label="negative real axis")
        for n, c in enumerate(cr):
            ax.plot([c.value], [0.0], "ko", ms=5)
            ax.annotate(
                f"{c.w:.4g} rad/s\nk_e = {c.wall_stiffness:.4g} N/m",
                (c.value, 0.0),
                xytext=(-30, 25 if n % 2 == 0 else -40),
                textcoords="offset points",
                fontsize=7,
                arrowprops={"arrowstyle": "-", "lw": 0.5},
            )
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_xlabel("Re T [m/N]")
        ax.set_ylabel("Im T [m/N]")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{title}: {len(cr)} crossing(s), w >= 12 rad/s", fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(
        wrap(
            f"Fig. 3.15: Nyquist of T, alpha = {hand.alpha:g}, Q = ({HAND_Q[0]:g} s + 1)/({HAND_Q[1]:g} s + 1), "
            f"K = {plant.bd:g} s + {plant.kd:g}, m = {plant.m:g}, G_b = 1/(15 s^2 + 300 s + 37500)"
        ),
        fontsize=8,
    )
    return png(fig, dpi=110), out


def fig3_16(plant, hand, best):
    """Step responses of ``G_d``, of ``T`` with the hand Q and with synth's lag ``best``."""
    t = np.linspace(0.0, 15.0, 3001)
    gd = (np.array([1.0]), np.array([plant.md, plant.bd, plant.kd]))
    _, y_gd = sg.step(gd, T=t)
    ys = {"G_d": y_gd}
    for key, d in (("T_hand", hand), ("T_optimised", best)):
        _, y = sg.step(admittance_polys(plant, plant.modes[0], d), T=t)
        ys[key] = y
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.plot(t, ys["G_d"], "k-", lw=2, label="G_d")
    ax.plot(t, ys["T_hand"], "-.", label=f"T with Q = ({HAND_Q[0]:g} s + 1)/({HAND_Q[1]:g} s + 1)")
    t1, t2 = best.sections[0][0][0], best.sections[0][1][0]
    ax.plot(t, ys["T_optimised"], ":", label=f"T, synth's lag ({t1:.3g} s + 1)/({t2:.3g} s + 1)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("X for a unit step of F_e [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(
        wrap(
            f"Fig. 3.16: step responses; alpha = {hand.alpha:g}, K = {plant.bd:g} s + {plant.kd:g}, "
            f"m_d = {plant.md:g}, m = {plant.m:g}, G_b = 1/(15 s^2 + 300 s + 37500)",
            100,
        ),
        fontsize=8,
    )
    scale = abs(ys["G_d"][-1])
    return png(fig, dpi=110), {
        key: {**step_metrics(t, y), "max_deviation_from_G_d_rel": float(np.max(np.abs(y - ys["G_d"])) / scale)}
        for key, y in ys.items()
    }


def designs_figure(cases, best_of) -> bytes:
    """Per problem of ``cases`` (``(key, Problem)``): the (3.55) ratio and ``|T/G_d - 1|`` of no Q, the hand Q and
    ``best_of[key]``."""
    plt = pyplot()
    w = np.geomspace(0.1, 1000.0, 3001)
    fig, axes = plt.subplots(len(cases), 2, figsize=(11, 3.0 * len(cases)), constrained_layout=True)
    for row, (key, prob) in enumerate(cases):
        pl = plant_of(prob)
        h = hand_design(pl, prob)
        ax_r, ax_t = axes[row]
        for label, d, style in (("no Q", without_q(h), ":"), ("hand Q", h, "-."), ("synth", best_of[key], "-")):
            fd = frequency_data(pl, d, w)
            ax_r.loglog(w, fd.worst_ratio, style, label=label)
            ax_t.loglog(w, np.abs(fd.T[0] / fd.Gd - 1.0), style, label=label)
        ax_r.loglog(w, bound_curve(pl, w, h.kp, h.kd), "k--", lw=0.8, label="bound no Q beats")
        ax_r.axhline(1.0, color="r", lw=0.8)
        ax_r.set_ylabel("(3.55) ratio")
        ax_t.set_ylabel("|T/G_d - 1|")
        lo, hi = prob.objective.band
        ax_t.axvspan(lo, hi, color="0.9")
        for ax in (ax_r, ax_t):
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
            ax.set_title(f"{prob.name} ({prob.scheme}, phase {prob.robustness.phase})", fontsize=8)
    axes[-1][0].set_xlabel("frequency [rad/s]")
    axes[-1][1].set_xlabel("frequency [rad/s]")
    return png(fig, dpi=110)
