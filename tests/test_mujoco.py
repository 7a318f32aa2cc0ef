"""The seed's rig in MuJoCo (synth.engine): the model, the wall, the loop against the one-DOF model.

MuJoCo runs are kept to a few seconds of simulated time each.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from conftest import PROBLEMS

from synth.engine.contact_test import engine_run, static_push
from synth.engine.mujoco_rig import TINY_MASS, rig_mjcf
from synth.engine.rig import Rig, load_rig
from synth.errors import ProblemError
from synth.model.arm import Link, PlanarArm, effective_mass
from synth.model.plant import plant_of
from synth.problem.spec import load_problem, read_yaml
from synth.seed.rig import hand_design
from synth.simulate.contact import simulate, without_q

TABLE_4_1 = PlanarArm((Link(6.97, 0.2262, 0.202, 0.0524), Link(2.76, 0.0098, 0.1625, 0.1288)))
POSE = (-1.2042, 1.2)
BASE = ((11.97, 52.65, 23155.0),)


def rig_problem(name="rig-position", **experiment):
    raw = load_problem(PROBLEMS / f"{name}.yaml").model_dump(mode="json")
    raw["experiment"] = {**raw["experiment"], **experiment}
    return load_problem(raw)


def test_problem_mass_is_the_arms_mass_along_the_normal_at_the_rig_pose():

    spec = read_yaml((PROBLEMS / "rigs" / "table-4.1.yaml"))["rig"]
    rig = load_rig(spec, modes=BASE, wall_stiffness=4e4)
    assert rig.arm == TABLE_4_1 and rig.pose == POSE
    for name in ("rig-position", "rig-force"):
        assert load_problem(PROBLEMS / f"{name}.yaml").manipulator.mass == pytest.approx(
            effective_mass(TABLE_4_1, POSE, (1.0, 0.0)), rel=1e-5
        )
    # at this pose the normal is a principal direction: free and held tangent agree
    assert rig.normal_mass("free") == pytest.approx(rig.normal_mass("held"), rel=1e-6)


def test_mjcf_carries_the_arm_the_base_modes_in_series_and_the_sensor():
    rig = Rig(TABLE_4_1, POSE, (1.0, 0.0), ((11.97, 52.65, 23155.0), (3.0, 10.0, 9.0e4)), 4e4)
    root = ET.fromstring(rig_mjcf(rig, timestep=1e-4))
    assert root.find("option").get("gravity") == "0 0 0"
    slides = root.findall(".//joint[@type='slide']")
    assert [(float(j.get("armature")), float(j.get("damping")), float(j.get("stiffness"))) for j in slides] == list(
        rig.modes
    )
    # in series: the second mode's body is inside the first's, the plate inside the second's
    first = root.find(".//body[@name='base_mode1']")
    assert first.find("body[@name='base_mode2']/body[@name='plate']") is not None
    model = mujoco.MjModel.from_xml_string(rig_mjcf(rig, timestep=1e-4))
    data = mujoco.MjData(model)
    data.qpos[2:] = POSE
    mujoco.mj_forward(model, data)
    # MuJoCo's joint-space inertia of the arm equals synth.model.arm's M(q); the base chain's is diag(m_i)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    np.testing.assert_allclose(full[2:, 2:], TABLE_4_1.mass_matrix(np.array(POSE)), rtol=1e-9)
    arm_mass = sum(link.mass for link in TABLE_4_1.links)
    np.testing.assert_allclose(full[:2, :2], np.diag([11.97, 3.0]) + arm_mass + 3 * TINY_MASS, rtol=1e-9, atol=1e-5)
    np.testing.assert_allclose(data.site("tip").xpos[:2], TABLE_4_1.tip_position(np.array(POSE)), atol=1e-12)
    assert model.sensor("tip_force").type == mujoco.mjtSensor.mjSENS_FORCE


@pytest.mark.parametrize("wall, base", [(4e4, BASE), (1e6, ())], ids=["4e4-on-base", "1e6-locked"])
def test_static_push_measures_the_wall_stiffness(wall, base):
    # critically damped wall so that the push comes to rest; the base mode (zeta 0.05) needs ~4 s
    rig = Rig(TABLE_4_1, POSE, (1.0, 0.0), base, wall, 2.0 * math.sqrt(wall * 9.76))
    push = static_push(rig, 20.0, duration=4.0 if base else 1.0)
    assert push["force"] == pytest.approx(20.0, rel=1e-3)
    assert push["stiffness"] == pytest.approx(wall, rel=1e-2)
    assert push["base"] == pytest.approx(-20.0 / BASE[0][2] if base else 0.0, rel=1e-2, abs=1e-12)


def test_rig_refuses_bad_input_naming_the_field():
    with pytest.raises(ProblemError, match=r"rig\.pose"):
        Rig(TABLE_4_1, (0.1,), (1.0, 0.0))
    with pytest.raises(ProblemError, match=r"rig\.normal"):
        Rig(TABLE_4_1, POSE, (0.0, 0.0))
    with pytest.raises(ProblemError, match="singular"):
        Rig(TABLE_4_1, (0.3, 0.0), (1.0, 0.0))
    with pytest.raises(ProblemError, match=r"rig\.modes"):
        Rig(TABLE_4_1, POSE, (1.0, 0.0), ((11.97, 52.65, -1.0),))
    with pytest.raises(ProblemError, match=r"rig\.colour"):
        load_rig(
            {"arm": {"links": [vars(link) for link in TABLE_4_1.links]}, "pose": list(POSE), "colour": 1},
            modes=(),
            wall_stiffness=1e3,
        )


def test_locked_base_soft_wall_matches_the_one_dof_model():
    """Base locked (MuJoCo: no base joint; one-DOF: a 1e6 kg base mode at the plate's natural frequency), a 2e3 N/m
    wall.

    Tolerance: the contact force traces agree within 2 % of the force step at every sample.
    """
    raw = rig_problem(wall_stiffness=2e3, step_time=0.3, duration=1.5).model_dump(mode="json")
    raw["base"]["scenarios"][0]["modes"] = [
        {"mass": 1e6, "damping": 52.65 / 11.97 * 1e6, "stiffness": 23155.0 / 11.97 * 1e6}
    ]
    problem = load_problem(raw)
    design = hand_design(plant_of(problem), problem)
    rig = Rig(TABLE_4_1, POSE, (1.0, 0.0), (), 2e3)
    run = engine_run(rig, problem, design)
    one = simulate(problem, design, sampled=True, runtime=True)
    a, b = run.series["contact_force"], one.series["contact_force"]
    assert a.shape == b.shape
    step = abs(one.summary["force_step"])
    assert np.max(np.abs(a - b)) < 0.02 * step
    assert run.summary["steady_force"] == pytest.approx(one.summary["steady_force"], rel=1e-3)
    # and the trace does move: the step is a real test of the dynamics
    assert np.ptp(a[run.series["t"] > 0.3]) > 0.5 * step


@pytest.fixture(scope="module")
def position_synth():
    from synth.synthesis.core import synthesize

    result = synthesize(rig_problem())
    assert result.status == "verified"
    return result


@pytest.mark.slow
def test_no_q_rig_design_vibrates_and_the_synth_design_settles(position_synth):
    design = position_synth.design
    problem = rig_problem(step_time=0.5, duration=4.0)
    rig = Rig(TABLE_4_1, POSE, (1.0, 0.0), BASE, problem.experiment.wall_stiffness)
    no_q = engine_run(rig, problem, without_q(hand_design(plant_of(problem), problem)), use_q=False)
    assert not no_q.summary["settled"] and no_q.summary["contact_losses"] > 0
    assert no_q.summary["force_p2p_last_s"] > 5 * abs(no_q.summary["force_step"])
    tuned = engine_run(rig, problem, design)
    assert tuned.summary["settled"], tuned.summary["force_p2p_last_s"]
    assert tuned.summary["steady_force"] == pytest.approx(tuned.summary["expected_steady_force"], rel=1e-3)


def test_half_the_predicted_wall_limit_settles_and_twice_it_does_not():
    from synth.engine.wall_limit import predicted_limit

    problem = rig_problem("rig-force", step_time=0.2, duration=2.2)
    design = hand_design(plant_of(problem), problem)
    limit = predicted_limit(problem, design, 1e2)
    assert 1e5 < limit < 1e6
    rig = Rig(TABLE_4_1, POSE, (1.0, 0.0), BASE, limit)
    assert engine_run(rig.with_wall(limit / 2), problem, design).summary["settled"]
    assert not engine_run(rig.with_wall(limit * 2), problem, design).summary["settled"]


@pytest.mark.slow
def test_cli_writes_the_model_beside_both_traces(position_synth, tmp_path, capsys):
    from synth.cli import main

    path = position_synth.to_json(tmp_path / "controller.json")
    args = [
        "simulate",
        str(path),
        "--engine",
        "mujoco",
        "--rig",
        str(PROBLEMS / "rigs" / "table-4.1.yaml"),
        "--duration",
        "1.1",
        "--out",
        str(tmp_path / "out"),
    ]
    assert main(args) == 0, capsys.readouterr().err
    for name in ("model.xml", "timeseries.csv", "contact.png", "summary.json", "compare.png"):
        assert (tmp_path / "out" / name).is_file()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["engine"]["name"] == "mujoco" and set(summary["one_dof"]) == {
        "settled",
        "force_p2p_last_s",
        "contact_losses",
        "steady_force",
    }
    assert summary["experiment"]["duration"] == 1.1
    mujoco.MjModel.from_xml_path(str(tmp_path / "out" / "model.xml"))
    # a pose the arm cannot take is refused before anything is written
    assert main([*args[:-1], str(tmp_path / "bad"), "--pose", "0.3,0"]) == 2
    assert "singular" in capsys.readouterr().err and not (tmp_path / "bad").exists()


@pytest.mark.slow
def test_cli_without_a_rig_says_how_to_give_one(position_synth, tmp_path, capsys):
    from synth.cli import main

    path = position_synth.to_json(tmp_path / "controller.json")
    assert main(["simulate", str(path), "--engine", "mujoco", "--out", str(tmp_path / "out")]) == 2
    assert "--rig" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("name, use_q", [("rig-position", True), ("rig-force", False)])
def test_linearised_rig_with_locked_base_is_the_one_dof_sampled_loop(name, use_q):
    """An independent route: MuJoCo's M(q) and J(q) at the pose, no base, against synth.criteria.sampled_loop."""
    from synth.engine.linear import multibody_decay_rate
    from synth.model.closed_loop import decay_rate
    from synth.model.law import discrete_law

    problem = rig_problem(name)
    plant = plant_of(problem)
    design = hand_design(plant, problem) if use_q else without_q(hand_design(plant, problem))
    law = discrete_law(plant, design, sample_time=1e-3, delay_samples=1)
    rig = Rig(TABLE_4_1, POSE, (1.0, 0.0), (), 1e3)
    for wall in (3e3, 3e4, 3e5):
        assert multibody_decay_rate(rig, problem, design, wall) == pytest.approx(
            decay_rate(plant, np.zeros((0, 3)), law, wall), rel=1e-3, abs=1e-3
        )


def test_where_the_base_carries_the_arm_the_engine_follows_the_linearised_rig():
    """Force scheme without Q against 4e4 N/m: the one-DOF sampled loop is unstable, the
    linearised rig (the arm's inertia on the base) is stable, and the MuJoCo run's oscillation dies away."""
    from synth.engine.linear import multibody_decay_rate
    from synth.model.closed_loop import decay_rate
    from synth.model.law import discrete_law

    problem = rig_problem("rig-force", step_time=0.2, duration=2.5)
    plant = plant_of(problem)
    design = without_q(hand_design(plant, problem))
    law = discrete_law(plant, design, sample_time=1e-3, delay_samples=1)
    assert decay_rate(plant, plant.modes[0], law, 4e4) > 0
    rig = Rig(TABLE_4_1, POSE, (1.0, 0.0), BASE, 4e4)
    assert multibody_decay_rate(rig, problem, design, 4e4) < -1.0
    from synth.engine.wall_limit import holds

    run = engine_run(rig, problem, design, use_q=False)
    assert holds(run.series, run.summary) and run.summary["contact_losses"] == 0


@pytest.mark.parametrize("pose", [(-1.2042, 1.2), (-1.0042, 1.5), (-1.4042, 0.9), (0.3, 1.2)])
def test_mass_the_law_gets_in_the_engine_is_the_arms_mass_along_the_normal(pose):
    """MuJoCo's own joint-space inertia and tip Jacobian give the closed form's ``m_n`` (free and held) at poses off
    the principal directions."""
    from synth.engine.contact_test import _Rig

    spec = {
        "arm": {
            "links": [
                {"mass": 6.97, "inertia": 0.2262, "length": 0.202, "com": 0.0524},
                {"mass": 2.76, "inertia": 0.0098, "length": 0.1625, "com": 0.1288},
            ]
        },
        "pose": list(pose),
        "normal": [1.0, 0.0],
    }
    r = _Rig(load_rig(spec, modes=BASE, wall_stiffness=4e4), 1e-4)
    r.settle_at(0.0, 0.0)
    for tangential in ("free", "held"):
        assert r.normal_mass(tangential) == pytest.approx(
            effective_mass(TABLE_4_1, pose, (1.0, 0.0), tangential=tangential), rel=1e-9
        )


@pytest.mark.slow
def test_a_workspace_design_whose_law_takes_the_mass_settles_in_the_engine_at_poses_across_the_box(tmp_path):
    """The workspace design of the rig, its law fed MuJoCo's mass along the normal every sample, settles at the
    lightest and heaviest corners."""
    from synth.synthesis.core import synthesize

    prob = load_problem(PROBLEMS / "rig-arm-workspace-position.yaml")
    res = synthesize(prob)
    data = res.to_dict()
    assert data["discrete"]["mass_input"]["mass_range"][0] < data["discrete"]["mass_input"]["mass_range"][1]
    spec = {"arm": data["problem"]["manipulator"]["arm"], "normal": [1.0, 0.0]}
    for pose in ((-1.0042, 1.5), (-1.0042, 0.9)):
        rig = load_rig({**spec, "pose": list(pose)}, modes=BASE, wall_stiffness=prob.experiment.wall_stiffness)
        run = engine_run(rig, prob, res.design, controller_data=data)
        assert run.summary["settled"], (pose, run.summary)
