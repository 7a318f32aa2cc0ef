"""A URDF arm in the MuJoCo rig (synth.engine): MuJoCo's model against Pinocchio's, and against the planar route.

MuJoCo runs are kept to a few seconds of simulated time each.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pytest.importorskip("pinocchio")

from conftest import PROBLEMS  # noqa: E402
from test_arm import SEED, planar_urdf  # noqa: E402

from synth.engine.contact_test import _Rig, engine_run  # noqa: E402
from synth.engine.mujoco_rig import rig_mjcf  # noqa: E402
from synth.engine.rig import Rig, load_rig  # noqa: E402
from synth.errors import ProblemError  # noqa: E402
from synth.model.arm import UrdfArm, effective_mass  # noqa: E402
from synth.model.plant import plant_of  # noqa: E402
from synth.problem.spec import load_problem, read_yaml  # noqa: E402
from synth.seed.rig import hand_design  # noqa: E402

POSE = (-1.2042, 1.2)
BASE = ((11.97, 52.65, 23155.0),)

#: a spatial three-joint arm: yaw about Z, a shoulder about a rotated Y, an elbow about a
#: skew axis, full inertias with products, a heavy root link, a tool frame turned and offset
SPATIAL_URDF = (
    '<robot name="spatial3">\n'
    '  <link name="base"><inertial><origin xyz="0 0 0.02"/><mass value="2.0"/><inertia ixx="0.004" iyy="0.004" '
    'izz="0.006" ixy="0" ixz="0" iyz="0"/></inertial></link>\n'
    '  <link name="turret"><inertial><origin xyz="0.004 -0.003 0.05"/><mass value="1.5"/><inertia ixx="0.006" '
    'iyy="0.005" izz="0.004" ixy="0.0004" ixz="-0.0003" iyz="0.0002"/></inertial></link>\n'
    '  <link name="upper"><inertial><origin xyz="0.12 0.006 -0.004"/><mass value="7.0"/><inertia ixx="0.004" '
    'iyy="0.02" izz="0.021" ixy="0.001" ixz="0.0005" iyz="-0.0004"/></inertial></link>\n'
    '  <link name="fore"><inertial><origin xyz="0.1 0.01 0.0"/><mass value="2.8"/><inertia ixx="0.0015" '
    'iyy="0.006" izz="0.0062" ixy="-0.0003" ixz="0.0002" iyz="0.0001"/></inertial></link>\n'
    '  <link name="tool"/>\n'
    '  <joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/><origin xyz="0 0 0.05"/>'
    '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="100" velocity="10"/></joint>\n'
    '  <joint name="shoulder" type="revolute"><parent link="turret"/><child link="upper"/>'
    '<origin xyz="0.01 0 0.1" rpy="0.2 0 0.1"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="100" '
    'velocity="10"/></joint>\n'
    '  <joint name="elbow" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0.25 0 0" '
    'rpy="0 0 -0.1"/><axis xyz="0 0.6 0.8"/><limit lower="-3" upper="3" effort="100" velocity="10"/></joint>\n'
    '  <joint name="tool_fixed" type="fixed"><parent link="fore"/><child link="tool"/><origin xyz="0.2 0 0.01" '
    'rpy="0.3 -0.2 0.1"/></joint>\n'
    "</robot>\n"
)
SPATIAL_POSE = (-0.3, 0.6, 1.2)


@pytest.fixture
def spatial(tmp_path):
    path = tmp_path / "spatial.urdf"
    path.write_text(SPATIAL_URDF)
    return UrdfArm(path, "tool")


@pytest.fixture
def seed_urdf(tmp_path):
    return UrdfArm(planar_urdf(SEED, tmp_path / "arm.urdf"), "tool")


def _engine_mass(rig: Rig, tangential: str) -> float:
    r = _Rig(rig, 1e-4)
    r.settle_at(0.0, 0.0)  # the base at rest: the arm at the rig's pose
    return r.normal_mass(tangential)


@pytest.mark.parametrize("normal", [(1.0, 0.0, 0.0), (0.8, 0.0, -0.6), (0.3, -0.4, 0.5)])
def test_spatial_arm_mass_along_the_normal_in_mujoco_equals_pinocchio(spatial, normal):
    """MuJoCo's ``mj_fullM`` and ``mj_jacSite`` on the MJCF written from the URDF give Pinocchio's ``m_n`` at random
    poses."""
    rng = np.random.default_rng(3)
    for pose in [SPATIAL_POSE, *rng.uniform(-1.5, 1.5, size=(4, 3))]:
        if np.linalg.svd(spatial.jacobian(np.asarray(pose)), compute_uv=False)[-1] < 0.05:
            continue
        rig = Rig(spatial, tuple(pose), normal, BASE, 4e4)
        assert rig.tangents.shape == (2, 3)
        np.testing.assert_allclose(rig.tangents @ rig.normal3, 0.0, atol=1e-12)
        for tangential in ("free", "held"):
            assert _engine_mass(rig, tangential) == pytest.approx(
                effective_mass(spatial, pose, normal, tangential=tangential), rel=1e-9
            )


def test_spatial_mjcf_has_pinocchios_joints_and_tip(spatial):
    rig = Rig(spatial, SPATIAL_POSE, (1.0, 0.0, 0.0), BASE, 4e4)
    root = ET.fromstring(rig_mjcf(rig, timestep=1e-4))
    assert [j.get("type") for j in root.iter("joint")] == ["slide", "hinge", "hinge", "hinge"]
    model = mujoco.MjModel.from_xml_string(rig_mjcf(rig, timestep=1e-4))
    data = mujoco.MjData(model)
    for q in (np.array(SPATIAL_POSE), np.array([0.7, -0.4, 2.0])):
        data.qpos[:] = [0.0, *q]
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.site("tip").xpos, spatial.tip_position(q), atol=1e-12)
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        np.testing.assert_allclose(full[1:, 1:], spatial.mass_matrix(q), rtol=1e-9, atol=1e-12)
        # the plate carries the arm and the URDF's root link: the slide's inertia is base + every link
        assert full[0, 0] == pytest.approx(11.97 + 2.0 + 1.5 + 7.0 + 2.8, rel=1e-6)


def test_mjcf_written_from_pinocchio_equals_mujocos_own_urdf_parser(spatial):
    """An independent route: MuJoCo reads the URDF itself (fixed joints kept, inertias as written); its ``M(q)`` and
    tool frame equal the rig's arm."""
    text = SPATIAL_URDF.replace(
        '<robot name="spatial3">',
        '<robot name="spatial3"><mujoco><compiler discardvisual="true" '
        'fusestatic="false" balanceinertia="false"/></mujoco>',
    )
    own = mujoco.MjModel.from_xml_string(text)
    rig_model = mujoco.MjModel.from_xml_string(
        rig_mjcf(Rig(spatial, SPATIAL_POSE, (1.0, 0.0, 0.0), (), 4e4), timestep=1e-4)
    )
    a, b = mujoco.MjData(own), mujoco.MjData(rig_model)
    for q in (np.array(SPATIAL_POSE), np.array([0.7, -0.4, 2.0]), np.array([-2.1, 1.1, -0.5])):
        a.qpos[:], b.qpos[:] = q, q
        mujoco.mj_forward(own, a)
        mujoco.mj_forward(rig_model, b)
        ma, mb = np.zeros((3, 3)), np.zeros((3, 3))
        mujoco.mj_fullM(own, a, ma)
        mujoco.mj_fullM(rig_model, b, mb)
        np.testing.assert_allclose(mb, ma, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(b.site("tip").xpos, a.body("tool").xpos, atol=1e-12)


def test_table_4_1_urdf_runs_as_the_planar_rig(seed_urdf):
    """The same arm written as a URDF and given as links: the same MuJoCo run of the seed's force design."""
    problem = load_problem(PROBLEMS / "rig-force.yaml").model_copy(deep=True)
    exp = problem.experiment.model_copy(update={"step_time": 0.2, "duration": 0.8})
    design = hand_design(plant_of(problem), problem)
    planar = Rig(SEED, POSE, (1.0, 0.0), BASE, 4e4)
    urdf = Rig(seed_urdf, POSE, (1.0, 0.0, 0.0), BASE, 4e4)
    np.testing.assert_allclose(
        urdf.tangents, [[0.0, -1.0, 0.0]], atol=1e-12
    )  # the URDF's planar span, with the opposite sign
    a = engine_run(planar, problem, design, experiment=exp)
    b = engine_run(urdf, problem, design, experiment=exp)
    step = abs(a.summary["force_step"])
    for key in ("contact_force", "base_acceleration", "x_r"):
        np.testing.assert_allclose(
            b.series[key], a.series[key], rtol=0, atol=1e-9 * max(1.0, float(np.max(np.abs(a.series[key]))))
        )
    assert np.ptp(a.series["contact_force"][a.series["t"] > 0.2]) > 0.5 * step  # the step moves the trace


@pytest.mark.parametrize("base", [(), BASE], ids=["locked", "on-base"])
def test_static_push_along_a_tilted_normal_measures_the_wall_stiffness(spatial, base):
    """The wall along a 3-D normal, the two tangents held: a 20 N push reads 20 N on the tip's force sensor and
    ``k_e`` from the penetration."""
    from synth.engine.contact_test import static_push

    normal = (0.8, 0.0, -0.6)
    wall = 1e5
    rig = Rig(
        spatial,
        SPATIAL_POSE,
        normal,
        base,
        wall,
        2.0 * np.sqrt(wall * effective_mass(spatial, SPATIAL_POSE, normal, tangential="held")),
    )
    # on the base: its mode carries the arm's 13.3 kg and the root's 2 kg, and rings down at about 1 1/s
    push = static_push(rig, 20.0, duration=6.0 if base else 1.0)
    assert push["force"] == pytest.approx(20.0, rel=1e-3)
    assert push["stiffness"] == pytest.approx(wall, rel=1e-2)
    assert push["base"] == pytest.approx(-20.0 / BASE[0][2] if base else 0.0, rel=1e-2, abs=1e-12)


def test_urdf_rig_bad_input_names_the_field(seed_urdf, tmp_path):
    with pytest.raises(ProblemError, match=r"rig\.normal: .*3-D task space"):
        Rig(seed_urdf, POSE, (1.0, 0.0), BASE, 4e4)
    with pytest.raises(ProblemError, match=r"rig\.arm"):
        load_rig({"arm": {"tip": "tool"}, "pose": list(POSE)}, modes=BASE, wall_stiffness=4e4)
    rig = load_rig(
        {"arm": {"urdf": "arm.urdf", "tip": "tool"}, "pose": list(POSE)},
        modes=BASE,
        wall_stiffness=4e4,
        base_dir=tmp_path,
    )
    assert rig.normal == (1.0, 0.0, 0.0) and isinstance(rig.arm, UrdfArm)


@pytest.fixture(scope="module")
def spatial_design(tmp_path_factory):
    """``(problem, result)``: the position scheme of the rig on the spatial arm at ``SPATIAL_POSE``, designed by
    ``synth``."""

    from synth.synthesis.core import synthesize

    path = tmp_path_factory.mktemp("spatial") / "spatial.urdf"
    path.write_text(SPATIAL_URDF)
    raw = read_yaml((PROBLEMS / "rig-arm-position.yaml"))
    raw["manipulator"]["arm"] = {"urdf": str(path), "tip": "tool", "joints": list(SPATIAL_POSE)}
    raw["manipulator"]["normal"] = [1.0, 0.0, 0.0]
    raw["experiment"].update(step_time=0.5, duration=5.0)
    problem = load_problem(raw)
    result = synthesize(problem)
    assert result.status == "verified"
    return problem, result


@pytest.mark.slow
def test_spatial_arm_settles_with_a_synth_design(spatial_design):
    """Its ``synth`` design, the law fed MuJoCo's mass along the normal every sample, settles in MuJoCo."""
    from synth.engine.linear import multibody_decay_rate

    problem, result = spatial_design
    data = result.to_dict()
    spec = {**data["problem"]["manipulator"]["arm"], "normal": data["problem"]["manipulator"]["normal"]}
    rig = load_rig(spec, modes=BASE, wall_stiffness=problem.experiment.wall_stiffness)
    assert rig.pose == SPATIAL_POSE and rig.tangents.shape == (2, 3)
    assert multibody_decay_rate(rig, problem, result.design, rig.wall_stiffness) < -1.0
    run = engine_run(rig, problem, result.design, controller_data=data)
    assert run.summary["settled"], run.summary["force_p2p_last_s"]
    assert run.summary["contact_losses"] > 0  # the step is a real test: the tip leaves the wall and comes back
    assert run.summary["steady_force"] == pytest.approx(run.summary["expected_steady_force"], rel=1e-4)
    assert run.summary["engine"]["arm"] == {"urdf": spec["urdf"], "tip": "tool"}


@pytest.mark.slow
def test_cli_runs_a_urdf_problem_from_its_controller_file(spatial_design, tmp_path, capsys):
    import json

    from synth.cli import main

    _, result = spatial_design
    path = result.to_json(tmp_path / "controller.json")
    out = tmp_path / "out"
    assert (
        main(
            [
                "simulate",
                str(path),
                "--engine",
                "mujoco",
                "--duration",
                "0.6",
                "--pose=-0.3,0.62,1.2",
                "--out",
                str(out),
            ]
        )
        == 0
    ), capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["engine"]["pose"] == [-0.3, 0.62, 1.2] and summary["engine"]["normal"] == [1.0, 0.0, 0.0]
    assert len(summary["engine"]["tangents"]) == 2
    model = mujoco.MjModel.from_xml_path(str(out / "model.xml"))
    assert model.nv == 1 + 3 and model.nu == 3
    # two angles for a three-joint arm: refused naming the field, nothing written
    assert main(["simulate", str(path), "--engine", "mujoco", "--pose=-0.3,0.6", "--out", str(tmp_path / "bad")]) == 2
    assert "rig.pose" in capsys.readouterr().err and not (tmp_path / "bad").exists()
