"""The seed's figures 3.11-3.16 and 4.5-4.9, regenerated from this package's own code.

:func:`reproduce` writes one PNG per figure (its parameters in the title) and
``numbers.json`` with every number behind the figures and the seed's claims, so
that the claims can be tested on numbers rather than pixels. Frequencies are in
rad/s, walls in N/m, forces in N, times in s; every number in ``numbers.json``
is rounded to six significant digits (infinite values are ``null``).

The problems and the rig are :mod:`synth.seed.rig`'s, the chapter-3 figures
:mod:`synth.seed.figures`', the contact tests :mod:`synth.seed.contact_runs`'; the
numbers of a design are :func:`synth.seed.numbers.design_numbers`.

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from synth.atomic import write_bytes_atomic, write_text_atomic
from synth.model.plant import plant_of
from synth.problem.spec import load_problem
from synth.seed.contact_runs import force_rig_runs, position_rig_runs, rightmost_poles, seed_example_runs
from synth.seed.figures import designs_figure, fig3_11_12, fig3_13, fig3_14, fig3_15, fig3_16
from synth.seed.numbers import design_numbers, round_numbers
from synth.seed.rig import (
    HAND_Q,
    RIG,
    RIG_WALL,
    SEED_EXAMPLE,
    hand_design,
    rig_experiment,
    rig_numbers,
    rig_problem,
    seed_force_example,
)
from synth.simulate.shared import without_q
from synth.synthesis.core import synthesize

__all__ = [
    "FIGURES",
    "HAND_Q",
    "RIG",
    "RIG_WALL",
    "SEED_EXAMPLE",
    "hand_design",
    "reproduce",
    "rig_problem",
    "round_numbers",
]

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

#: progress steps :func:`reproduce` reports (its calls of ``tick``: figures, designs, contact runs)
_STEPS = 16


def _designs(cases, tick) -> tuple[dict, dict]:
    """Per ``(key, problem)``: synth's design and the numbers of no Q, the hand design and synth's design."""
    designs, best_of = {}, {}
    for key, prob in cases:
        pl = plant_of(prob)
        h = hand_design(pl, prob)
        res = synthesize(prob)
        best_of[key] = res.design
        designs[key] = {
            "problem": prob.name,
            "phase": prob.robustness.phase,
            "status": res.status,
            "no_q": design_numbers(prob, pl, without_q(h)),
            "hand": design_numbers(prob, pl, h),
            "optimised": design_numbers(prob, pl, res.design),
        }
        tick(f"designs: {key}")
    return designs, best_of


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
    done = [0]

    def tick(note):
        done[0] += 1
        if progress is not None:
            progress(done[0], _STEPS, note)

    files: dict = {}
    numbers: dict = {"units": "frequencies rad/s, walls N/m, forces N, accelerations m/s^2, times s, masses kg"}

    # chapter 3: the seed's example
    seed = load_problem(SEED_EXAMPLE)
    plant = plant_of(seed)
    hand = hand_design(plant, seed)
    w = np.geomspace(0.1, 1000.0, 4001)
    files["fig3_11.png"], files["fig3_12.png"], numbers["fig3_11"], numbers["fig3_12"] = fig3_11_12(plant, w)
    tick("figures 3.11-3.12")
    for name, draw in (
        ("fig3_13", lambda: fig3_13(plant, hand, w)),
        ("fig3_14", lambda: fig3_14(plant, hand)),
        ("fig3_15", lambda: fig3_15(plant, hand)),
    ):
        files[f"{name}.png"], numbers[name] = draw()
        tick(f"figure {name[3]}.{name[5:]}")

    # synth's designs beside the hand designs
    rig = {s: load_problem(rig_problem(s, rig_experiment(s))) for s in ("force", "position")}
    cases = (
        ("seed_example", seed),
        ("seed_example_force", load_problem(seed_force_example())),
        ("rig_force", rig["force"]),
        ("rig_position", rig["position"]),
    )
    numbers["designs"], best_of = _designs(cases, tick)
    files["fig3_16.png"], numbers["fig3_16"] = fig3_16(plant, hand, best_of["seed_example"])
    tick("figure 3.16")
    files["synth_designs.png"] = designs_figure(cases, best_of)
    tick("designs figure")

    # chapter 4: the contact tests
    contact: dict = {}
    for runs in (force_rig_runs(rig["force"], tick), position_rig_runs(rig["position"], tick)):
        files.update(runs[0])
        contact.update(runs[1])
    files["fig4_seed_example.png"], contact["seed_example"] = seed_example_runs(hand)
    tick("seed example contact tests")
    # the linear loop at the chosen walls: growth rate of the rightmost closed-loop pole [1/s]
    hands = {s: hand_design(plant_of(rig[s]), rig[s]) for s in rig}
    contact["rightmost_pole"] = rightmost_poles(
        (
            ("rig_force", rig["force"], hands["force"], RIG_WALL),
            ("rig_position", rig["position"], hands["position"], RIG_WALL),
            ("seed_example", seed, hand, 1e3),
        )
    )
    numbers["contact"] = contact
    numbers["rig"] = rig_numbers()
    numbers["figures"] = dict(FIGURES)

    for name, data in files.items():
        write_bytes_atomic(Path(out) / name, data)
    numbers = round_numbers(numbers)
    write_text_atomic(Path(out) / "numbers.json", json.dumps(numbers, indent=1, sort_keys=True, allow_nan=False) + "\n")
    return numbers
