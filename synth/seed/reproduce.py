"""The seed's figures 3.11-3.16 and 4.5-4.9, regenerated from this package's own code.

:func:`reproduce` writes one PNG per figure (its parameters in the title) and
``numbers.json`` with every number behind the figures and the seed's claims, so
that the claims can be tested on numbers rather than pixels. Frequencies are in
rad/s, walls in N/m, forces in N, times in s; every number in ``numbers.json``
is rounded to six significant digits (infinite values are ``null``).

The seed's example (chapter 3) is :data:`SEED_EXAMPLE`: a 10 kg arm, desired
impedance ``1 s^2 + 1.4 s + 1``, one base mode ``1/(15 s^2 + 300 s + 37500)``
(50 rad/s, damping ratio 0.2), the position scheme at ``alpha = 20`` and the
hand-designed lag ``Q = (0.01 s + 1)/(0.1 s + 1)``.

The seed's lab rig (section 4.2) is not fully specified: Table 4.1 gives the
base mass 11.97 kg and the text a first mode near 7 Hz. The choice made here
(the same as ``problems/lab-rig.yaml``) is :data:`RIG`: an effective arm mass of
6 kg along the contact normal (with it the experiment's ``k_s = 25148`` is
``alpha (m/m_d) k_d`` at ``alpha`` = 26.5, near the seed's "about 25"), a base
damping ratio of 0.05 (a lightly damped steel structure) and a linear wall of
4e4 N/m, stiff enough that both of the seed's rig controllers lose contact
stability without Q (their no-Q loops are unstable above about 2.1e4 and
2.2e4 N/m), soft enough that both sampled loops with the hand Q hold it at 1 ms.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np

from synth.atomic import write_bytes_atomic, write_text_atomic

__all__ = ["reproduce", "hand_design", "SEED_EXAMPLE", "RIG", "RIG_WALL", "HAND_Q", "FIGURES", "rig_problem", "round_numbers"]

#: the seed's hand-designed lag ``Q = (tau1 s + 1)/(tau2 s + 1)`` [s]
HAND_Q = (0.01, 0.1)

#: the seed's chapter-3 example (the problem of ``problems/seed-fig3-13.yaml``)
SEED_EXAMPLE = {
    "name": "seed-fig3-13",
    "scheme": "position",
    "manipulator": {"mass": 10.0},
    "desired": {"mass": 1.0, "damping": 1.4, "stiffness": 1.0},
    "base": {"scenarios": [{"modes": [{"mass": 15.0, "damping": 300.0, "stiffness": 37500.0}]}], "uncertainty_factor": 1.0},
    "servo": {"alpha": {"min": 20.0, "max": 100.0}},
    "filter": {"structure": "lag", "sections": 1, "tau": {"min": 0.001, "max": 10.0}},
    "grid": {"w_min": 0.1, "w_max": 1000.0, "points": 2000},
    "objective": {"band": [0.1, 10.0]},
}

_RIG_MODE_HZ = 7.0
_RIG_BASE_MASS = 11.97
_RIG_ZETA = 0.05
_RIG_K = _RIG_BASE_MASS * (2 * math.pi * _RIG_MODE_HZ) ** 2

#: the rig as chosen here (see the module docstring); masses kg, damping N s/m, stiffness N/m
RIG = {
    "arm_mass": 6.0,
    "base_mass": _RIG_BASE_MASS,
    "base_mode_hz": _RIG_MODE_HZ,
    "base_damping_ratio": _RIG_ZETA,
    "base_stiffness": round(_RIG_K, 1),
    "base_damping": round(2 * _RIG_ZETA * math.sqrt(_RIG_K * _RIG_BASE_MASS), 2),
    "force_desired": {"mass": 50.0, "damping": 439.8, "stiffness": 1974.0},
    "position_desired": {"mass": 25.0, "damping": 439.82, "stiffness": 3947.8},
    "position_servo": {"kp": 25148.0, "kd": 560.3},
}

#: [N/m] the rig's wall in the contact tests of figures 4.5-4.9
RIG_WALL = 4.0e4

#: file name -> what the figure is the analogue of
FIGURES = {
    "fig3_11.png": "Figure 3.11: |K| and |BA| for several alpha",
    "fig3_12.png": "Figure 3.12: |B A G_b| for several alpha",
    "fig3_13.png": "Figure 3.13: the uncertainty bound with and without Q at alpha = 20",
    "fig3_14.png": "Figure 3.14: A and AQ, magnitude and phase, 1-120 rad/s",
    "fig3_15.png": "Figure 3.15: Nyquist of T without and with Q, high-frequency part",
    "fig3_16.png": "Figure 3.16: step responses of G_d and of T with Q",
    "fig4_5.png": "Figure 4.5: force-based rig, no Q",
    "fig4_6.png": "Figure 4.6: force-based rig, Q switched on at 1 s",
    "fig4_7.png": "Figure 4.7: force-based rig, Q from the start, step at 1 s",
    "fig4_8.png": "Figure 4.8: position-based rig, step at 1 s, Q switched on at 6.2 s",
    "fig4_9.png": "Figure 4.9: position-based rig, Q from the start, step at 1 s",
    "fig4_seed_example.png": "Figures 4.5-4.9 on the chapter-3 example: no Q, Q switched on, Q from the start",
    "synth_designs.png": "synth's optimised designs beside the hand designs: (3.55) ratio and |T/G_d - 1|",
}

_ALPHAS = (0.5, 1.0, 5.0, 20.0, 100.0)


def rig_problem(scheme: str, experiment: dict | None = None) -> dict:
    """The problem dictionary of the seed's rig under ``scheme`` ("force" or "position").

    Position: the experiment's servo ``560.3 s + 25148`` and ``m_d = 25``; force:
    ``m_d = 50, b_d = 439.8, k_d = 1974``. Both with the base of :data:`RIG`,
    ``robustness.phase: known`` (the (3.55) bound rules out every Q on the rig,
    so the criterion is the exact no-crossing test) and ``experiment``.
    """
    out = {
        "name": f"lab-rig-{scheme}",
        "scheme": scheme,
        "manipulator": {"mass": RIG["arm_mass"]},
        "desired": dict(RIG[f"{scheme}_desired"]),
        "base": {"scenarios": [{"modes": [{"mass": RIG["base_mass"], "damping": RIG["base_damping"], "stiffness": RIG["base_stiffness"]}]}]},
        "filter": {"structure": "lag", "sections": 1, "tau": {"min": 0.001, "max": 10.0}},
        "grid": {"w_min": 0.1, "w_max": 1000.0, "points": 2000},
        "objective": {"band": [0.1, 12.0]},
        "robustness": {"phase": "known"},
    }
    if scheme == "position":
        out["servo"] = dict(RIG["position_servo"])
    if experiment is not None:
        out["experiment"] = dict(experiment)
    return out


def round_numbers(value, digits: int = 6):
    """``value`` with every float rounded to ``digits`` significant digits (non-finite to None)."""
    if isinstance(value, dict):
        return {str(k): round_numbers(v, digits) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [round_numbers(v, digits) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if not math.isfinite(x):
            return None
        return float(f"{x:.{digits}g}")
    return value


# ---- small helpers ----------------------------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _wrap(text: str, width: int = 110) -> str:
    import textwrap

    return textwrap.fill(text, width)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    _plt().close(fig)
    return buf.getvalue()


def _intervals(pairs):
    return [[float(a), float(b)] for a, b in pairs]


def _crossing_list(cross):
    return [{"w": c.w, "T": c.value, "wall_stiffness": c.wall_stiffness} for c in cross]


def _first_above(w, ratio):
    """First frequency where ``ratio`` rises through 1, by linear interpolation (None if never)."""
    idx = np.nonzero((ratio[:-1] < 1.0) & (ratio[1:] >= 1.0))[0]
    if idx.size == 0:
        return None
    i = idx[0]
    return float(w[i] + (1.0 - ratio[i]) * (w[i + 1] - w[i]) / (ratio[i + 1] - ratio[i]))


def hand_design(plant, problem):
    """The seed's hand design for ``problem``: ``Q = (0.01 s + 1)/(0.1 s + 1)`` with the servo at its lowest setting.

    Position scheme: ``alpha`` at its minimum, or the given ``kp`` [N/m] and
    ``kd`` [N s/m] at theirs; force scheme: the filter alone.
    """
    from synth.model.loop import Design

    if plant.scheme == "force":
        return Design.lag("force", [HAND_Q])
    if problem.servo.alpha is not None:
        return Design.from_alpha(plant, problem.servo.alpha.min, [HAND_Q])
    return Design.lag("position", [HAND_Q], kp=problem.servo.kp.min, kd=problem.servo.kd.min)


def _no_q(design):
    from synth.model.loop import Design

    return Design(design.scheme, design.kp, design.kd, (), design.alpha, "none")


def _step_metrics(t, y):
    final = float(y[-1])
    peak = float(np.max(y))
    outside = np.nonzero(np.abs(y - final) > 0.02 * abs(final))[0]
    settle = float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else (0.0 if not outside.size else float("inf"))
    return {"final": final, "peak": peak, "overshoot_percent": 100.0 * (peak - final) / final, "settling_time_2pc": settle}


def _rightmost_pole(plant, modes, design, wall):
    from synth.model.loop import admittance_polys

    num, den = admittance_polys(plant, modes, design)
    return float(np.max(np.roots(np.polyadd(den, wall * num)).real))


def _sampled(plant, design, runtime):
    from synth.criteria.sampled import check_sampled

    rep = check_sampled(plant, design, runtime)
    swr = rep.stable_wall_range
    return {
        "stable_wall_range": None if swr is None else [float(swr[0]), float(swr[1])],
        "stable_walls": _intervals(rep.stable_walls),
        "unstable_walls": _intervals(rep.unstable_walls),
        "summary": rep.summary(),
    }


def _design_numbers(problem, plant, design):
    from synth.criteria.certify import certify
    from synth.synthesis.core import band_of, objective_value

    cert = certify(plant, design, w_min=problem.grid.w_min, w_max=problem.grid.w_max)
    sc = cert.scenarios[0]
    return {
        "alpha": design.alpha,
        "kp": design.kp,
        "kd": design.kd,
        "sections": [[float(n[0]), float(d[0])] for n, d in design.sections],
        "J": objective_value(plant, design, band_of(problem)),
        "max_ratio": cert.ratio.max_ratio,
        "max_ratio_at": cert.ratio.at_frequency,
        "ratio_limit_high": cert.ratio.limit_high,
        "stable": sc.stable,
        "crossings": _crossing_list(sc.crossings),
        "unstable_walls_continuous": _intervals(sc.unstable_walls),
        "sampled_1ms": _sampled(plant, design, problem.runtime),
    }


# ---- chapter 3 ----------------------------------------------------------------------------------

def _fig3_11_12(plant, w):
    """|K|, |BA| and |B A G_b| for the alphas of :data:`_ALPHAS`."""
    from synth.model.cplx import jw
    from synth.model.loop import Design, combine, terms

    t = terms(plant, plant.modes[0], jw(w))
    k = t.k.to_complex()
    gb = t.gb.to_complex()
    one = jw(w) * 0.0 + 1.0
    ba, peaks, cross = {}, {}, {}
    for a in _ALPHAS:
        d = Design.from_alpha(plant, a)
        _, delta = combine("position", t, one, d.kp, d.kd)
        val = delta.to_complex() / gb            # delta = B A Q G_b with Q = 1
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
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.loglog(w, np.abs(k), "k-", lw=2, label="|K| (force-based bound factor)")
    for a in _ALPHAS:
        ax.loglog(w, np.abs(ba[a]), lw=1, label=f"|BA|, alpha = {a:g}")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("magnitude")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(_wrap(f"Fig. 3.11: |K| and |BA|; K = {plant.bd:g} s + {plant.kd:g}, m_d = {plant.md:g}, m = {plant.m:g}, G_s = alpha (m/m_d) K", 90), fontsize=9)
    png11 = _png(fig)
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    for a in _ALPHAS:
        ax.loglog(w, np.abs(ba[a] * gb), lw=1, label=f"alpha = {a:g}")
    ax.axvline(plant.first_mode, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("|B A G_b|")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    mb, bb, kb = plant.modes[0][0]
    ax.set_title(_wrap(f"Fig. 3.12: |B A G_b|; K = {plant.bd:g} s + {plant.kd:g}, m_d = {plant.md:g}, m = {plant.m:g}, G_b = 1/({mb:g} s^2 + {bb:g} s + {kb:g})", 90), fontsize=9)
    png12 = _png(fig)
    k_ba_alpha1 = float(np.max(np.abs(ba[1.0] / k - 1.0)))
    numbers11 = {"alphas": list(_ALPHAS), "crossover": {f"{a:g}": cross[a] for a in _ALPHAS}, "alpha1_max_rel_diff_BA_K": k_ba_alpha1}
    numbers12 = {
        "peaks": {f"{a:g}": peaks[a] for a in _ALPHAS},
        "base_natural_frequency": float(math.sqrt(kb / mb)),
        "base_damping_ratio": float(bb / (2 * math.sqrt(kb * mb))),
        "peak_increases_with_alpha": bool(all(peaks[x]["peak"] < peaks[y]["peak"] for x, y in zip(_ALPHAS[:-1], _ALPHAS[1:]))),
    }
    return png11, png12, numbers11, numbers12


def _fig3_13(plant, hand, w):
    from synth.criteria.bounds import bound_curve
    from synth.model.loop import frequency_data

    plain = _no_q(hand)
    fq = frequency_data(plant, hand, w)
    f0 = frequency_data(plant, plain, w)
    bound = bound_curve(plant, w, hand.kp, hand.kd)
    d0, dq = np.abs(f0.delta[0]), np.abs(fq.delta[0])
    r0, rq = f0.worst_ratio, fq.worst_ratio
    plt = _plt()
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
    ax1.set_title(_wrap(f"Fig. 3.13: alpha = {hand.alpha:g}, Q = ({HAND_Q[0]:g} s + 1)/({HAND_Q[1]:g} s + 1), K = {plant.bd:g} s + {plant.kd:g}, m = {plant.m:g}, G_b = 1/(15 s^2 + 300 s + 37500)", 100), fontsize=8)
    i0, iq, ib = int(np.argmax(d0)), int(np.argmax(dq)), int(np.argmax(bound))
    j0, jq = int(np.argmax(r0)), int(np.argmax(rq))
    return _png(fig), {
        "delta_peak_no_q": float(d0[i0]), "delta_peak_no_q_at": float(w[i0]),
        "delta_peak_q": float(dq[iq]), "delta_peak_q_at": float(w[iq]),
        "delta_reduction_factor": float(d0[i0] / dq[iq]),
        "ratio_peak_no_q_grid": float(r0[j0]), "ratio_peak_no_q_at": float(w[j0]),
        "ratio_peak_q_grid": float(rq[jq]), "ratio_peak_q_at": float(w[jq]),
        "bound_peak": float(bound[ib]), "bound_peak_at": float(w[ib]),
        "ratio_q_first_above_1": _first_above(w, rq),
    }


def _fig3_14(plant, hand):
    from synth.model.cplx import jw
    from synth.model.loop import filter_response

    w = np.linspace(1.0, 120.0, 1191)
    s = 1j * w
    a = (plant.md * s**2 + plant.bd * s + plant.kd) / (plant.m * s**2)
    q = filter_response(hand.sections, jw(w)).to_complex()
    aq = a * q
    pa, paq = np.degrees(np.angle(a)), np.degrees(np.angle(aq))
    ta, taq = np.degrees(np.angle(1 - a)), np.degrees(np.angle(1 - aq))
    plt = _plt()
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
    ax1.set_title(_wrap(f"Fig. 3.14: A = m_d/m + K/(m s^2) and AQ; K = {plant.bd:g} s + {plant.kd:g}, m_d = {plant.md:g}, m = {plant.m:g}, tau1 = {HAND_Q[0]:g}, tau2 = {HAND_Q[1]:g}", 100), fontsize=8)
    at = {}
    for wv in (10.0, 50.0, 120.0):
        i = int(np.argmin(np.abs(w - wv)))
        at[f"{wv:g}"] = {"abs_A": float(abs(a[i])), "abs_AQ": float(abs(aq[i])), "phase_A": float(pa[i]), "phase_AQ": float(paq[i]), "theta_A": float(ta[i]), "theta_AQ": float(taq[i])}
    return _png(fig), {
        "range": [1.0, 120.0],
        "magnitude_reduced_everywhere": bool(np.all(np.abs(aq) < np.abs(a))),
        "phase_reduced_everywhere": bool(np.all(paq < pa)),
        "at": at,
    }


def _fig3_15(plant, hand):
    from synth.criteria.certify import crossings, unstable_walls
    from synth.model.loop import frequency_data

    modes = plant.modes[0]
    out, curves = {}, {}
    w = np.geomspace(12.0, 1e4, 6000)
    for key, d in (("no_q", _no_q(hand)), ("q", hand)):
        cr = crossings(plant, modes, d)
        out[key] = {"crossings": _crossing_list(cr), "unstable_walls": _intervals(unstable_walls(plant, modes, d, cr))}
        curves[key] = (frequency_data(plant, d, w).T[0], cr)
    out["no_q"]["rightmost_pole_at_1e3"] = _rightmost_pole(plant, modes, _no_q(hand), 1e3)
    plt = _plt()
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
            ax.annotate(f"{c.w:.4g} rad/s\nk_e = {c.wall_stiffness:.4g} N/m", (c.value, 0.0), xytext=(-30, 25 if n % 2 == 0 else -40), textcoords="offset points", fontsize=7, arrowprops={"arrowstyle": "-", "lw": 0.5})
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_xlabel("Re T [m/N]")
        ax.set_ylabel("Im T [m/N]")
        ax.grid(True, alpha=0.3)
        ax.set_title(f"{title}: {len(cr)} crossing(s), w >= 12 rad/s", fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(_wrap(f"Fig. 3.15: Nyquist of T, alpha = {hand.alpha:g}, Q = ({HAND_Q[0]:g} s + 1)/({HAND_Q[1]:g} s + 1), K = {plant.bd:g} s + {plant.kd:g}, m = {plant.m:g}, G_b = 1/(15 s^2 + 300 s + 37500)"), fontsize=8)
    return _png(fig), out


def _fig3_16(plant, hand, best):
    import scipy.signal as sg

    from synth.model.loop import admittance_polys

    t = np.linspace(0.0, 15.0, 3001)
    gd = (np.array([1.0]), np.array([plant.md, plant.bd, plant.kd]))
    _, y_gd = sg.step(gd, T=t)
    ys = {"G_d": y_gd}
    for key, d in (("T_hand", hand), ("T_optimised", best)):
        _, y = sg.step(admittance_polys(plant, plant.modes[0], d), T=t)
        ys[key] = y
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.plot(t, ys["G_d"], "k-", lw=2, label="G_d")
    ax.plot(t, ys["T_hand"], "-.", label=f"T with Q = ({HAND_Q[0]:g} s + 1)/({HAND_Q[1]:g} s + 1)")
    t1, t2 = best.sections[0][0][0], best.sections[0][1][0]
    ax.plot(t, ys["T_optimised"], ":", label=f"T, synth's lag ({t1:.3g} s + 1)/({t2:.3g} s + 1)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("X for a unit step of F_e [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(_wrap(f"Fig. 3.16: step responses; alpha = {hand.alpha:g}, K = {plant.bd:g} s + {plant.kd:g}, m_d = {plant.md:g}, m = {plant.m:g}, G_b = 1/(15 s^2 + 300 s + 37500)", 100), fontsize=8)
    scale = abs(ys["G_d"][-1])
    return _png(fig), {
        key: {**_step_metrics(t, y), "max_deviation_from_G_d_rel": float(np.max(np.abs(y - ys["G_d"])) / scale)} for key, y in ys.items()
    }


# ---- chapter 4: the contact tests ---------------------------------------------------------------

def _window_p2p(series, t0, t1):
    t = series["t"]
    sel = (t >= t0) & (t < t1)
    f = series["contact_force"][sel]
    acc = series["base_acceleration"][sel]
    loss = np.count_nonzero(np.diff(series["in_contact"][sel].astype(int)) < 0)
    return {"force_p2p": float(np.ptp(f)) if f.size else 0.0, "acc_p2p": float(np.ptp(acc)) if acc.size else 0.0, "contact_losses": int(loss)}


def _contact_run(problem, design, *, use_q=True, q_on_time=None, windows=()):
    from synth.simulate.contact import simulate

    sim = simulate(problem, design, use_q=use_q, q_on_time=q_on_time)
    s = sim.summary
    keep = ("settled", "force_p2p_last_s", "contact_losses", "steady_force", "expected_steady_force", "initial_force", "time_out_of_contact")
    out = {k: s[k] for k in keep if k in s}
    out["windows"] = [{"from": a, "to": b, **_window_p2p(sim.series, a, b)} for a, b in windows]
    return sim, out


def _contact_figure(sims, title: str) -> bytes:
    plt = _plt()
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
            for tm, name in sim.marks:
                ax.axvline(tm, color="0.4", ls="--", lw=0.8)
                ax.annotate(name, (tm, 0.92), xycoords=("data", "axes fraction"), xytext=(3, 0), textcoords="offset points", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(_wrap(title, 120), fontsize=8)
    return _png(fig)


def _rig_experiment(scheme: str) -> dict:
    if scheme == "force":
        # touch the wall with a small set-point inside it; the step at 0.2 s is the disturbance that starts the test
        return {"wall_stiffness": RIG_WALL, "initial_penetration": 0.002, "step": 0.001, "step_time": 0.2, "duration": 5.0}
    # about 17 N at the start (the seed's "initially ... about 17 N"), the step further in at 1 s
    return {"wall_stiffness": RIG_WALL, "initial_penetration": 0.0054, "step": 0.004, "step_time": 1.0, "duration": 10.0}


def _rig_text(problem) -> str:
    d = problem.desired
    head = f"m_d = {d.mass:g}, b_d = {d.damping:g}, k_d = {d.stiffness:g}"
    if problem.scheme == "position":
        head += f", G_s = {problem.servo.kd.min:g} s + {problem.servo.kp.min:g}"
    return (
        f"{problem.scheme}-based, {head}; chosen rig: m = {RIG['arm_mass']:g} kg, base {RIG['base_mass']:g} kg at {RIG['base_mode_hz']:g} Hz, "
        f"zeta_b = {RIG['base_damping_ratio']:g}; wall {RIG_WALL:g} N/m; Q = ({HAND_Q[0]:g} s + 1)/({HAND_Q[1]:g} s + 1)"
    )


# ---- the whole set ------------------------------------------------------------------------------

def reproduce(out: str | Path = "results/seed", *, progress=None) -> dict:
    """Regenerate the seed's figures and ``numbers.json`` into ``out``.

    Parameters
    ----------
    out : str or Path
        Output folder (created when missing).
    progress : callable, optional
        Called as ``progress(done, total, note)`` after each step.

    Returns
    -------
    dict
        The content of ``numbers.json`` (also written, rounded, to ``out``).
    """
    from synth.model.loop import plant_of
    from synth.problem.spec import load_problem
    from synth.synthesis.core import synthesize

    out = Path(out)
    steps = 16
    done = [0]

    def tick(note):
        done[0] += 1
        if progress is not None:
            progress(done[0], steps, note)

    files = {}
    numbers: dict = {"units": "frequencies rad/s, walls N/m, forces N, accelerations m/s^2, times s, masses kg"}

    # chapter 3: the seed's example
    seed = load_problem(SEED_EXAMPLE)
    plant = plant_of(seed)
    hand = hand_design(plant, seed)
    w = np.geomspace(0.1, 1000.0, 4001)
    files["fig3_11.png"], files["fig3_12.png"], numbers["fig3_11"], numbers["fig3_12"] = _fig3_11_12(plant, w)
    tick("figures 3.11-3.12")
    files["fig3_13.png"], numbers["fig3_13"] = _fig3_13(plant, hand, w)
    tick("figure 3.13")
    files["fig3_14.png"], numbers["fig3_14"] = _fig3_14(plant, hand)
    tick("figure 3.14")
    files["fig3_15.png"], numbers["fig3_15"] = _fig3_15(plant, hand)
    tick("figure 3.15")

    # synth's designs beside the hand designs
    designs = {}
    seed_force = load_problem({**{k: v for k, v in SEED_EXAMPLE.items() if k != "servo"}, "name": "seed-force", "scheme": "force"})
    rig = {s: load_problem(rig_problem(s, _rig_experiment(s))) for s in ("force", "position")}
    cases = (("seed_example", seed), ("seed_example_force", seed_force), ("rig_force", rig["force"]), ("rig_position", rig["position"]))
    best_of = {}
    for key, prob in cases:
        pl = plant_of(prob)
        h = hand_design(pl, prob)
        res = synthesize(prob)
        best_of[key] = res.design
        designs[key] = {
            "problem": prob.name,
            "phase": prob.robustness.phase,
            "status": res.status,
            "no_q": _design_numbers(prob, pl, _no_q(h)),
            "hand": _design_numbers(prob, pl, h),
            "optimised": _design_numbers(prob, pl, res.design),
        }
        tick(f"designs: {key}")
    numbers["designs"] = designs
    files["fig3_16.png"], numbers["fig3_16"] = _fig3_16(plant, hand, best_of["seed_example"])
    tick("figure 3.16")
    files["synth_designs.png"] = _designs_figure(cases, best_of)
    tick("designs figure")

    # chapter 4: the contact tests
    contact = {}
    fp = rig["force"]
    fpl = plant_of(fp)
    fh = hand_design(fpl, fp)
    e = fp.experiment
    s5, contact["fig4_5"] = _contact_run(fp, fh, use_q=False, windows=((e.step_time, e.duration - 1.0), (e.duration - 1.0, e.duration)))
    files["fig4_5.png"] = _contact_figure([("no Q", s5)], "Fig. 4.5 analogue: " + _rig_text(fp))
    tick("figure 4.5")
    s6, contact["fig4_6"] = _contact_run(fp, fh, q_on_time=1.0, windows=((e.step_time, 1.0), (e.duration - 1.0, e.duration)))
    files["fig4_6.png"] = _contact_figure([("Q switched on at 1 s", s6)], "Fig. 4.6 analogue: " + _rig_text(fp))
    tick("figure 4.6")
    f7 = load_problem(rig_problem("force", {"wall_stiffness": RIG_WALL, "initial_penetration": 0.002, "step": 0.002, "step_time": 1.0, "duration": 5.0}))
    s7, contact["fig4_7"] = _contact_run(f7, fh, windows=((1.0, 2.0), (4.0, 5.0)))
    contact["fig4_7"]["min_x_after_step"] = float(np.min(s7.series["x"][s7.series["t"] >= 1.0]))
    contact["fig4_7"]["x_before_step"] = float(s7.series["x"][np.searchsorted(s7.series["t"], 1.0) - 1])
    contact["fig4_7"]["x_end"] = float(s7.series["x"][-1])
    contact["fig4_7"]["min_force_after_step"] = float(np.min(s7.series["contact_force"][s7.series["t"] >= 1.0]))
    files["fig4_7.png"] = _contact_figure([("Q from the start; set-point step at 1 s", s7)], "Fig. 4.7 analogue: " + _rig_text(f7))
    tick("figure 4.7")
    pp = rig["position"]
    ppl = plant_of(pp)
    ph = hand_design(ppl, pp)
    s8, contact["fig4_8"] = _contact_run(pp, ph, q_on_time=6.2, windows=((0.0, 1.0), (1.0, 6.2), (9.0, 10.0)))
    files["fig4_8.png"] = _contact_figure([("no Q until 6.2 s; step at 1 s", s8)], "Fig. 4.8 analogue: " + _rig_text(pp))
    tick("figure 4.8")
    s9, contact["fig4_9"] = _contact_run(pp, ph, windows=((1.0, 6.2), (9.0, 10.0)))
    files["fig4_9.png"] = _contact_figure([("Q from the start; step at 1 s", s9)], "Fig. 4.9 analogue: " + _rig_text(pp))
    tick("figure 4.9")
    se = load_problem({**SEED_EXAMPLE, "experiment": {"wall_stiffness": 1e3, "duration": 6.0}})
    runs = []
    contact["seed_example"] = {}
    for key, label, kw in (("no_q", "no Q", {"use_q": False}), ("q_on", "Q switched on at 3 s", {"q_on_time": 3.0}), ("q", "Q from the start", {})):
        sim, contact["seed_example"][key] = _contact_run(se, hand, windows=((1.0, 3.0), (5.0, 6.0)), **kw)
        runs.append((label, sim))
    files["fig4_seed_example.png"] = _contact_figure(
        runs, f"Seed example (alpha = 20, m = 10, K = 1.4 s + 1, G_b = 1/(15 s^2 + 300 s + 37500)) against a {1e3:g} N/m wall, step 0.01 m at 1 s; Q = (0.01 s + 1)/(0.1 s + 1)"
    )
    tick("seed example contact tests")
    # the linear loop at the chosen walls: growth rate of the rightmost closed-loop pole [1/s]
    poles = {}
    for key, prob, d in (("rig_force", fp, fh), ("rig_position", pp, ph)):
        pl = plant_of(prob)
        poles[key] = {"no_q": _rightmost_pole(pl, pl.modes[0], _no_q(d), RIG_WALL), "q": _rightmost_pole(pl, pl.modes[0], d, RIG_WALL)}
    poles["seed_example"] = {"no_q": _rightmost_pole(plant, plant.modes[0], _no_q(hand), 1e3), "q": _rightmost_pole(plant, plant.modes[0], hand, 1e3)}
    contact["rightmost_pole"] = poles
    numbers["contact"] = contact
    numbers["rig"] = _rig_numbers()
    numbers["figures"] = dict(FIGURES)

    for name, data in files.items():
        write_bytes_atomic(out / name, data)
    numbers = round_numbers(numbers)
    write_text_atomic(out / "numbers.json", json.dumps(numbers, indent=1, sort_keys=True, allow_nan=False) + "\n")
    return numbers


def _rig_numbers() -> dict:
    """The seed's stated parameters of section 4.2 and what they imply."""
    out = {"chosen": dict(RIG), "wall_stiffness": RIG_WALL}
    for key, d in (("force_desired", RIG["force_desired"]), ("position_desired", RIG["position_desired"]), ("position_desired_md20", {**RIG["position_desired"], "mass": 20.0})):
        wn = math.sqrt(d["stiffness"] / d["mass"])
        out[key] = {"natural_frequency_hz": wn / (2 * math.pi), "damping_ratio": d["damping"] / (2 * math.sqrt(d["stiffness"] * d["mass"]))}
    kp, kd = RIG["position_servo"]["kp"], RIG["position_servo"]["kd"]
    for md in (25.0, 20.0):
        scale = RIG["arm_mass"] / md
        out[f"alpha_md{md:g}"] = {"from_kp": kp / (scale * RIG["position_desired"]["stiffness"]), "from_kd": kd / (scale * RIG["position_desired"]["damping"])}
    out["servo_ratio_kp_over_kd"] = kp / kd
    out["desired_ratio_kd_over_bd"] = RIG["position_desired"]["stiffness"] / RIG["position_desired"]["damping"]
    out["base_natural_frequency_hz"] = math.sqrt(RIG["base_stiffness"] / RIG["base_mass"]) / (2 * math.pi)
    return out


def _designs_figure(cases, best_of) -> bytes:
    from synth.criteria.bounds import bound_curve
    from synth.model.loop import frequency_data, plant_of

    plt = _plt()
    w = np.geomspace(0.1, 1000.0, 3001)
    fig, axes = plt.subplots(len(cases), 2, figsize=(11, 3.0 * len(cases)), constrained_layout=True)
    for row, (key, prob) in enumerate(cases):
        pl = plant_of(prob)
        h = hand_design(pl, prob)
        ax_r, ax_t = axes[row]
        for label, d, style in (("no Q", _no_q(h), ":"), ("hand Q", h, "-."), ("synth", best_of[key], "-")):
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
    return _png(fig)
