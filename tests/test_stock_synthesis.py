"""Stock admittance_controller designs: verified, and checked by models the design never saw.

Each design is judged again here: its sampled loop by an independent eigenvalue model of the
stock update (tests/test_stock_sampled.py) on a wall grid denser than the judge's, its
continuous loop by a block-diagram solve on a grid denser than the design grid.

Terms: the *stock* law is ros2_control's ``admittance_controller`` as shipped (``law: admittance_controller``); the
*judge* is the exact check that decides a design's status (here the sampled loop's eigenvalues on the required walls
[N/m], and the certificate of the continuous loop).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_stock_model import block_solve
from test_stock_sampled import independent_radius

from synth.controller.file import load_controller, write_controller
from synth.errors import DesignError
from synth.problem.spec import Experiment, load_problem
from synth.simulate.contact import simulate
from synth.synthesis.core import synthesize
from synth.synthesis.stock import naive_design

ROOT = Path(__file__).resolve().parents[1]

UNSEEN = {
    "name": "stock-unseen",
    "scheme": "position",
    "law": "admittance_controller",
    "manipulator": {"mass": 4.0},
    "desired": {"mass": 3.0, "damping": 150.0, "stiffness": 2500.0},
    "base": {
        "scenarios": [
            {"modes": [{"mass": 30.0, "damping": 150.0, "stiffness": 1.2e5}]},
            {"modes": [{"mass": 25.0, "damping": 100.0, "stiffness": 1.0e5}]},
        ]
    },
    "servo": {"kp": 15000.0, "kd": 300.0},
    "admittance": {
        "mass": {"min": 0.1, "max": 100.0},
        "stiffness": {"min": 100.0, "max": 1e5},
        "filter_coefficient": {"min": 0.01, "max": 1.0},
    },
    "grid": {"w_min": 0.1, "w_max": 1000.0, "points": 800},
    "objective": {"band": [0.1, 10.0]},
    "robustness": {"phase": "known"},
    "runtime": {"sample_time": 0.002, "delay_samples": 1, "wall_stiffness": [200.0, 5.0e4]},
}


def _independent_checks(problem, design):
    from synth.model.plant import plant_of

    plant = plant_of(problem)
    lo, hi = problem.runtime.wall_stiffness
    for p, modes in plant.models():
        for wall in np.geomspace(lo, hi, 61):
            for mb in modes:  # one-mode bases only in these problems
                assert independent_radius(design, p.mp, mb, wall, problem.runtime.delay_samples) < 1.0, wall
        # T from the blocks: no negative-real-axis crossing on a grid 5x denser than the design grid
        w = np.geomspace(problem.grid.w_min, problem.grid.w_max, 5 * problem.grid.points)
        t = block_solve(design, p.mp, modes, w)
        crossing = (np.sign(t.imag[:-1]) != np.sign(t.imag[1:])) & (t.real[:-1] < 0)
        assert not crossing.any(), w[:-1][crossing]


@pytest.mark.slow
@pytest.mark.parametrize("source", [ROOT / "problems" / "stock-lab-rig.yaml", UNSEEN], ids=["lab-rig", "unseen"])
def test_stock_design_is_verified_and_holds_in_independent_models(source, tmp_path):
    problem = load_problem(source)
    result = synthesize(problem)
    assert result.status == "verified", result.diagnosis
    d = result.design
    _independent_checks(problem, d)
    if source != UNSEEN:  # the naive setting does not hold the lab rig's walls
        mode = problem.base.scenarios[0].modes[0]
        base = np.array([mode.mass, mode.damping, mode.stiffness])
        naive = naive_design(problem)
        assert any(
            independent_radius(naive, 6.0, base, k) >= 1.0 for k in np.geomspace(*problem.runtime.wall_stiffness, 61)
        )
    # the contact test (one-DOF, sampled, the runtime's arithmetic): at half the claimed upper wall the force's
    # oscillation after the step dies away, at twice it does not (each second's peak-to-peak against the first's)
    top = result.sampled.stable_wall_range[1]
    if top < problem.runtime.wall_range[1] / 2:
        runs = {}
        for k in (top / 2, 2 * top):
            exp = Experiment(wall_stiffness=k, initial_penetration=0.005, step=0.002, step_time=0.5, duration=4.5)
            p2p = [w["p2p"] for w in simulate(problem, d, experiment=exp, sampled=True).summary["force_p2p_windows"]]
            runs[k] = p2p
        assert runs[top / 2][-1] < 0.2 * runs[top / 2][0], runs
        assert runs[2 * top][-1] > 0.5 * runs[2 * top][0], runs
    # controller.json keeps the parameters and reads back as the same design
    path = write_controller(result, tmp_path / "controller.json")
    back = load_controller(path)
    assert back.data["law"] == "admittance_controller"
    assert set(back.data["admittance"]) == {"mass", "damping_ratio", "stiffness", "damping", "filter_coefficient"}
    assert back.design == d
    assert back.data["admittance"]["damping"] == pytest.approx(
        2 * d.damping_ratio * np.sqrt(d.mass * d.stiffness), rel=1e-14
    )


def test_file_of_another_law_is_refused():
    problem = load_problem(ROOT / "problems" / "stock-lab-rig.yaml")
    data = {"law": "seed", "servo": {"kp": 1.0, "kd": 1.0}, "filter": {"num": [1.0], "den": [1.0]}}
    with pytest.raises(DesignError, match="law is 'seed' but the problem's law is 'admittance_controller'"):
        load_controller(
            {**data, "problem": problem.model_dump(mode="json"), "schema_version": "1.2", "status": "verified"}
        )
