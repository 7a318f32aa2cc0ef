"""The seed's chapter-4 contact tests (figures 4.5-4.9) on the rig as chosen here, and on the chapter-3 example.

Each run is :func:`synth.simulate.contact.simulate` with the continuous controller; the
numbers are the summary's and the peak-to-peak contact force [N] and base acceleration
[m/s^2] over the stated windows [s]. The rig is :mod:`synth.seed.rig`'s, against the
wall :data:`synth.seed.rig.RIG_WALL` [N/m].

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import numpy as np

from synth.model.plant import plant_of
from synth.plots import contact_panels
from synth.problem.spec import Problem, load_problem
from synth.seed.numbers import rightmost_pole
from synth.seed.rig import RIG_WALL, SEED_EXAMPLE, hand_design, rig_problem, rig_text
from synth.simulate.contact import simulate
from synth.simulate.shared import without_q

__all__ = [
    "SEED_EXAMPLE_EXPERIMENT",
    "contact_run",
    "force_rig_runs",
    "position_rig_runs",
    "rightmost_poles",
    "seed_example_runs",
    "window_p2p",
]

#: the chapter-3 example's contact test: a 1e3 N/m wall (inside its no-Q unstable band), 6 s
SEED_EXAMPLE_EXPERIMENT = {"wall_stiffness": 1e3, "duration": 6.0}


def _quiet(note: str) -> None:
    """No progress report."""


def window_p2p(series, t0, t1):
    """Peak-to-peak contact force [N] and base acceleration [m/s^2], and the contact losses, over ``[t0, t1)`` [s]."""
    t = series["t"]
    sel = (t >= t0) & (t < t1)
    f = series["contact_force"][sel]
    acc = series["base_acceleration"][sel]
    loss = np.count_nonzero(np.diff(series["in_contact"][sel].astype(int)) < 0)
    return {
        "force_p2p": float(np.ptp(f)) if f.size else 0.0,
        "acc_p2p": float(np.ptp(acc)) if acc.size else 0.0,
        "contact_losses": int(loss),
    }


def contact_run(problem, design, *, use_q=True, q_on_time=None, windows=()):
    """The simulation and its numbers: the summary's main keys and :func:`window_p2p` over each window."""
    sim = simulate(problem, design, use_q=use_q, q_on_time=q_on_time)
    s = sim.summary
    keep = (
        "settled",
        "force_p2p_last_s",
        "contact_losses",
        "steady_force",
        "expected_steady_force",
        "initial_force",
        "time_out_of_contact",
    )
    out = {k: s[k] for k in keep if k in s}
    out["windows"] = [{"from": a, "to": b, **window_p2p(sim.series, a, b)} for a, b in windows]
    return sim, out


def force_rig_runs(fp: Problem, tick=_quiet) -> tuple[dict, dict]:
    """Figures 4.5 (no Q), 4.6 (Q switched on at 1 s) and 4.7 (Q from the start, a 2 mm step at 1 s) on the
    force-based rig ``fp``; ``tick(note)`` after each."""
    files, numbers = {}, {}
    fh = hand_design(plant_of(fp), fp)
    e = fp.experiment
    s5, numbers["fig4_5"] = contact_run(
        fp, fh, use_q=False, windows=((e.step_time, e.duration - 1.0), (e.duration - 1.0, e.duration))
    )
    files["fig4_5.png"] = contact_panels([("no Q", s5)], "Fig. 4.5 analogue: " + rig_text(fp))
    tick("figure 4.5")
    s6, numbers["fig4_6"] = contact_run(
        fp, fh, q_on_time=1.0, windows=((e.step_time, 1.0), (e.duration - 1.0, e.duration))
    )
    files["fig4_6.png"] = contact_panels([("Q switched on at 1 s", s6)], "Fig. 4.6 analogue: " + rig_text(fp))
    tick("figure 4.6")
    f7 = load_problem(
        rig_problem(
            "force",
            {
                "wall_stiffness": RIG_WALL,
                "initial_penetration": 0.002,
                "step": 0.002,
                "step_time": 1.0,
                "duration": 5.0,
            },
        )
    )
    s7, n7 = contact_run(f7, fh, windows=((1.0, 2.0), (4.0, 5.0)))
    t, x = s7.series["t"], s7.series["x"]
    n7["min_x_after_step"] = float(np.min(x[t >= 1.0]))
    n7["x_before_step"] = float(x[np.searchsorted(t, 1.0) - 1])
    n7["x_end"] = float(x[-1])
    n7["min_force_after_step"] = float(np.min(s7.series["contact_force"][t >= 1.0]))
    numbers["fig4_7"] = n7
    files["fig4_7.png"] = contact_panels(
        [("Q from the start; set-point step at 1 s", s7)], "Fig. 4.7 analogue: " + rig_text(f7)
    )
    tick("figure 4.7")
    return files, numbers


def position_rig_runs(pp: Problem, tick=_quiet) -> tuple[dict, dict]:
    """Figures 4.8 (no Q until 6.2 s, the step at 1 s) and 4.9 (Q from the start) on the position-based rig ``pp``;
    ``tick(note)`` after each."""
    files, numbers = {}, {}
    ph = hand_design(plant_of(pp), pp)
    s8, numbers["fig4_8"] = contact_run(pp, ph, q_on_time=6.2, windows=((0.0, 1.0), (1.0, 6.2), (9.0, 10.0)))
    files["fig4_8.png"] = contact_panels([("no Q until 6.2 s; step at 1 s", s8)], "Fig. 4.8 analogue: " + rig_text(pp))
    tick("figure 4.8")
    s9, numbers["fig4_9"] = contact_run(pp, ph, windows=((1.0, 6.2), (9.0, 10.0)))
    files["fig4_9.png"] = contact_panels([("Q from the start; step at 1 s", s9)], "Fig. 4.9 analogue: " + rig_text(pp))
    tick("figure 4.9")
    return files, numbers


def seed_example_runs(hand) -> tuple[bytes, dict]:
    """The chapter-3 example with its hand design ``hand`` against a 1e3 N/m wall: no Q, Q switched on at 3 s, Q from
    the start."""
    se = load_problem({**SEED_EXAMPLE, "experiment": dict(SEED_EXAMPLE_EXPERIMENT)})
    runs, numbers = [], {}
    for key, label, kw in (
        ("no_q", "no Q", {"use_q": False}),
        ("q_on", "Q switched on at 3 s", {"q_on_time": 3.0}),
        ("q", "Q from the start", {}),
    ):
        sim, numbers[key] = contact_run(se, hand, windows=((1.0, 3.0), (5.0, 6.0)), **kw)
        runs.append((label, sim))
    png = contact_panels(
        runs,
        "Seed example (alpha = 20, m = 10, K = 1.4 s + 1, G_b = 1/(15 s^2 + 300 s + 37500)) "
        f"against a {1e3:g} N/m wall, step 0.01 m at 1 s; Q = (0.01 s + 1)/(0.1 s + 1)",
    )
    return png, numbers


def rightmost_poles(cases) -> dict:
    """Per ``(key, problem, hand design, wall [N/m])``: the growth rate [1/s] of the linear loop's rightmost pole
    without and with Q."""
    poles = {}
    for key, prob, d, wall in cases:
        pl = plant_of(prob)
        poles[key] = {
            "no_q": rightmost_pole(pl, pl.modes[0], without_q(d), wall),
            "q": rightmost_pole(pl, pl.modes[0], d, wall),
        }
    return poles
