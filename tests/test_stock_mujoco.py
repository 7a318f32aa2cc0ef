"""The stock law in MuJoCo: the arm settles against half the wall the sampled check claims as its upper edge, not
twice it."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("mujoco")

from synth.criteria.sampled_loop import check_sampled
from synth.engine.contact_test import engine_run
from synth.engine.rig import load_rig
from synth.model.plant import plant_of
from synth.problem.spec import Experiment, load_problem
from synth.synthesis.stock import naive_design

ARM = Path(__file__).resolve().parents[1] / "problems" / "stock-rig-arm.yaml"


@pytest.mark.slow
def test_mujoco_settles_at_half_the_claimed_upper_wall_not_at_twice_it():
    problem = load_problem(ARM)
    design = naive_design(
        problem
    )  # the desired impedance as it is: a stock setting the sampled check judges on its own
    top = check_sampled(plant_of(problem), design, problem.runtime).stable_wall_range[1]
    assert top < problem.runtime.wall_range[1]  # a real edge, not the end of the checked range
    m = problem.manipulator
    spec = {**m.arm.model_dump(mode="json"), "normal": list(m.normal)}
    spec["joints"] = spec["joints"][0]
    settled = {}
    for wall in (top / 2, 2 * top):
        rig = load_rig(spec, modes=plant_of(problem).modes[0], wall_stiffness=wall)
        exp = Experiment(wall_stiffness=wall, initial_penetration=0.0054, step=0.004, step_time=1.0, duration=8.0)
        settled[wall] = engine_run(rig, problem, design, experiment=exp).summary["settled"]
    assert settled[top / 2] and not settled[2 * top], settled
