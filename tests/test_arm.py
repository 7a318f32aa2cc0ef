"""The arm along the contact normal: closed form against Pinocchio, docs/theory.md §10, a problem's poses and their
masses, errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from synth.errors import ProblemError
from synth.model.arm import (
    Link,
    PlanarArm,
    PoseBox,
    SingularPoseError,
    UrdfArm,
    arm_masses,
    effective_mass,
    load_arm,
    pose_array,
    pose_masses,
)
from synth.problem.spec import Manipulator

#: the seed's Table 4.1 arm
SEED = PlanarArm((Link(6.97, 0.2262, 0.202, 0.0524), Link(2.76, 0.0098, 0.1625, 0.1288)))
THREE = PlanarArm((Link(3.0, 0.05, 0.4, 0.15), Link(2.0, 0.02, 0.3, 0.12), Link(0.8, 0.004, 0.15, 0.09)))


def planar_urdf(arm: PlanarArm, path) -> str:
    """A URDF of ``arm``: joints about Z, each link along its X axis, a massless tip frame."""
    parts = ['<robot name="planar">', '<link name="base"/>']
    parent = "base"
    offset = 0.0
    for i, link in enumerate(arm.links):
        # the transverse inertias only have to be physical; rotation about Z never sees them
        inertia = f'ixx="{link.inertia}" iyy="{link.inertia}" izz="{link.inertia}" ixy="0" ixz="0" iyz="0"'
        parts += [
            f'<link name="link{i}"><inertial><origin xyz="{link.com!r} 0 0"/><mass '
            f'value="{link.mass!r}"/><inertia {inertia}/></inertial></link>',
            (
                f'<joint name="q{i}" type="revolute"><parent link="{parent}"/><child link="link{i}"/>'
                f'<origin xyz="{offset!r} 0 0"/><axis xyz="0 0 1"/><limit '
                'lower="-6.3" upper="6.3" effort="100" velocity="10"/></joint>'
            ),
        ]
        parent, offset = f"link{i}", link.length
    parts += [
        '<link name="tool"/>',
        f'<joint name="tool_fixed" type="fixed"><parent link="{parent}"/><child '
        f'link="tool"/><origin xyz="{offset!r} 0 0"/></joint>',
        "</robot>",
    ]
    path.write_text("\n".join(parts))
    return str(path)


def random_poses(arm, count, seed):
    rng = np.random.default_rng(seed)
    poses = rng.uniform(-math.pi, math.pi, size=(count, arm.dof))
    # keep every elbow at least 0.3 rad from straight or folded
    poses[:, 1:] = np.sign(poses[:, 1:]) * rng.uniform(0.3, math.pi - 0.3, size=(count, arm.dof - 1))
    return poses


@pytest.mark.parametrize("arm", [SEED, THREE], ids=["table-4.1", "three-link"])
def test_closed_form_equals_pinocchio(arm, tmp_path):
    pytest.importorskip("pinocchio")
    urdf = UrdfArm(planar_urdf(arm, tmp_path / "arm.urdf"), "tool")
    assert urdf.dof == arm.dof
    rng = np.random.default_rng(7)
    for q in random_poses(arm, 25, seed=3):
        np.testing.assert_allclose(arm.mass_matrix(q), urdf.mass_matrix(q), rtol=1e-9, atol=1e-12)
        jac = urdf.jacobian(q)
        np.testing.assert_allclose(jac[:2], arm.jacobian(q), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(jac[2], 0.0, atol=1e-12)
        np.testing.assert_allclose(urdf.tip_position(q), [*arm.tip_position(q), 0.0], rtol=1e-9, atol=1e-12)
        angle = rng.uniform(0, 2 * math.pi)
        normal = [math.cos(angle), math.sin(angle)]
        for tangential in ("free", "held"):
            planar = effective_mass(arm, q, normal, tangential=tangential)
            assert planar == pytest.approx(effective_mass(urdf, q, normal + [0.0], tangential=tangential), rel=1e-9)
    # and against Λ formed here from Pinocchio's M and J, without synth.model.arm's algebra
    for q in random_poses(arm, 10, seed=4):
        jac, mass = urdf.jacobian(q)[:2], urdf.mass_matrix(q)
        lam = np.linalg.inv(jac @ np.linalg.solve(mass, jac.T))
        n = np.array([0.6, -0.8])
        assert effective_mass(arm, q, n, tangential="held") == pytest.approx(n @ lam @ n, rel=1e-9)
        assert effective_mass(arm, q, n) == pytest.approx(1 / (n @ np.linalg.inv(lam) @ n), rel=1e-9)


def test_two_links_equal_the_formulas_of_math_10():
    (m1, i1, l1, c1), (m2, i2, l2, c2) = ((k.mass, k.inertia, k.length, k.com) for k in SEED.links)
    for q1, q2 in random_poses(SEED, 20, seed=5):
        m11 = i1 + m1 * c1**2 + i2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * math.cos(q2))
        m12 = i2 + m2 * (c2**2 + l1 * c2 * math.cos(q2))
        m22 = i2 + m2 * c2**2
        s1, s12, k1, k12 = math.sin(q1), math.sin(q1 + q2), math.cos(q1), math.cos(q1 + q2)
        jac = [[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * k1 + l2 * k12, l2 * k12]]
        np.testing.assert_allclose(SEED.mass_matrix([q1, q2]), [[m11, m12], [m12, m22]], rtol=1e-12)
        np.testing.assert_allclose(SEED.jacobian([q1, q2]), jac, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(
            SEED.tip_position([q1, q2]), [l1 * k1 + l2 * k12, l1 * s1 + l2 * s12], rtol=1e-12, atol=1e-15
        )


def test_seed_arm_along_x_spans_a_factor_of_about_three():
    poses = [(0.0, math.pi / 2), (0.3, 1.2), (math.pi / 4, math.pi / 2), (1.2, 1.2), (1.64, 0.98)]
    free = effective_mass(SEED, poses, [1.0, 0.0])
    held = effective_mass(SEED, poses, [1.0, 0.0], tangential="held")
    assert free.shape == held.shape == (5,)
    assert free.min() == pytest.approx(2.1, abs=0.05)
    assert free.max() == pytest.approx(5.6, abs=0.1)
    assert held.max() == pytest.approx(9.3, abs=0.1)
    assert np.all(held >= free * (1 - 1e-12))
    assert (held / free).max() == pytest.approx(1.7, abs=0.05)


def test_held_is_at_least_free_and_equal_along_an_eigendirection():
    for q in random_poses(SEED, 20, seed=6):
        jac = SEED.jacobian(q)
        mobility = jac @ np.linalg.solve(SEED.mass_matrix(q), jac.T)
        values, vectors = np.linalg.eigh(mobility)
        n = vectors[:, 0]
        assert effective_mass(SEED, q, n, tangential="held") == pytest.approx(1 / values[0], rel=1e-10)
        assert effective_mass(SEED, q, n) == pytest.approx(1 / values[0], rel=1e-10)
        assert effective_mass(SEED, q, [1, 1], tangential="held") > effective_mass(SEED, q, [1, 1])


@pytest.mark.parametrize("tangential", ["free", "held"])
@pytest.mark.parametrize("q2", [0.0, 1e-3, math.pi])
def test_singular_pose_is_refused_naming_the_pose(tangential, q2):
    with pytest.raises(
        SingularPoseError, match=r"joints: pose \[0\.3, [0-9.e-]+\] rad .*singular.*; move the pose away"
    ):
        effective_mass(SEED, [0.3, q2], [1.0, 0.0], tangential=tangential)
    assert issubclass(SingularPoseError, ValueError)


def test_single_link_free_but_not_held():
    arm = PlanarArm((Link(1.0, 0.01, 0.5, 0.25),))
    # along the tangent of the circle the tip moves on: m c² + I over l²
    assert effective_mass(arm, [0.0], [0.0, 1.0]) == pytest.approx((1.0 * 0.25**2 + 0.01) / 0.25, rel=1e-12)
    with pytest.raises(SingularPoseError, match="cannot move its tip along the normal"):
        effective_mass(arm, [0.0], [1.0, 0.0])
    with pytest.raises(SingularPoseError, match="no tangential impedance can hold it; use tangential='free'"):
        effective_mass(arm, [0.0], [0.0, 1.0], tangential="held")


def test_poses_from_one_a_list_or_a_box():
    assert pose_array([0.3, 1.2]).shape == (1, 2)
    assert pose_array([[0.3, 1.2], [0.5, 1.0], [0.1, 2.0]]).shape == (3, 2)
    box = pose_array({"min": [0.0, 0.5], "max": [1.0, 1.5], "points": [3, 2]})
    np.testing.assert_array_equal(box, [[0, 0.5], [0, 1.5], [0.5, 0.5], [0.5, 1.5], [1, 0.5], [1, 1.5]])
    np.testing.assert_array_equal(PoseBox((0.0, 1.0), (0.0, 2.0), 1).poses(), [[0.0, 1.5]])
    masses = effective_mass(SEED, {"min": [0.0, 0.5], "max": [1.0, 1.5], "points": 4}, [1.0, 0.0])
    assert masses.shape == (16,)
    point = [np.linspace(0.0, 1.0, 4)[1], np.linspace(0.5, 1.5, 4)[1]]
    assert masses[5] == effective_mass(SEED, point, [1.0, 0.0])


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (
            lambda: effective_mass(SEED, [0.3], [1, 0]),
            r"joints: pose \[0\.3\] has shape \(1,\); give 2 finite joint angles",
        ),
        (lambda: effective_mass(SEED, [0.3, 1.2], [0, 0]), r"normal: \[0, 0\] is not a direction.*give 2 numbers"),
        (lambda: effective_mass(SEED, [0.3, 1.2], [1, 0, 0]), r"normal: .*give 2 numbers"),
        (
            lambda: effective_mass(SEED, [0.3, 1.2], [1, 0], tangential="stiff"),
            r"tangential: is 'stiff'; use 'free' or 'held'",
        ),
        (
            lambda: pose_array({"min": [0, 0], "max": [1]}),
            r"joints: box has keys \['max', 'min'\]; give exactly min, max and points",
        ),
        (lambda: pose_array({"min": [1, 0], "max": [0, 1], "points": 2}), r"joints: box min .* need min <= max"),
        (lambda: Link(-1.0, 0.1, 0.2, 0.1), r"link\.mass: is -1\.0; give a finite number > 0 kg"),
        (lambda: load_arm({"links": [{"mass": 1.0}]}), r"arm\.links: entry not understood"),
        (lambda: load_arm({"mass": 6.0}), r"arm: has keys \['mass'\]; give either links"),
        (lambda: UrdfArm("/nonexistent/robot.urdf", "tool"), r"arm\.urdf: file '/nonexistent/robot\.urdf' not found"),
    ],
)
def test_bad_input_says_what_and_how_to_fix(call, match):
    with pytest.raises(ProblemError, match=match):
        call()


def test_urdf_unknown_tip_lists_the_frames(tmp_path):
    pytest.importorskip("pinocchio")
    path = planar_urdf(SEED, tmp_path / "arm.urdf")
    with pytest.raises(ProblemError, match=r"arm\.tip: 'flange' is not a frame of arm\.urdf; use one of: .*tool"):
        UrdfArm(path, "flange")
    arm = load_arm({"urdf": "arm.urdf", "tip": "tool", "joints": [0.3, 1.2]}, base_dir=tmp_path)
    assert effective_mass(arm, [0.3, 1.2], [1, 0, 0]) == pytest.approx(
        effective_mass(SEED, [0.3, 1.2], [1, 0]), rel=1e-9
    )
    with pytest.raises(ProblemError, match=r"normal: \[0\.6, 0\.0, 0\.8\] points partly where the tip can never move"):
        effective_mass(arm, [0.3, 1.2], [0.6, 0, 0.8])


# ---- the problem's arm: design and check poses and their masses (arm_masses) ----------------------

SEED_LINKS = [
    {"mass": 6.97, "inertia": 0.2262, "length": 0.202, "com": 0.0524},
    {"mass": 2.76, "inertia": 0.0098, "length": 0.1625, "com": 0.1288},
]
#: around the contact pose of problems/rigs/table-4.1.yaml
RIG_BOX = {"min": [-1.4042, 0.9], "max": [-1.0042, 1.5], "points": 5}


def manipulator(joints, *, links=SEED_LINKS, **keys) -> Manipulator:
    """The ``manipulator`` of a problem with the seed's arm (or ``keys`` such as urdf) at ``joints``."""
    arm = {"links": links, "joints": joints} if links is not None else {"joints": joints}
    arm.update({k: keys.pop(k) for k in ("urdf", "tip") if k in keys})
    return Manipulator.model_validate({"arm": arm, **keys})


@pytest.mark.parametrize("tangential", ["free", "held"])
@pytest.mark.parametrize(
    "box",
    [
        RIG_BOX,
        # two points a joint: the heaviest pose (q1 near -1.22 at q2 = 1.1) lies between the grid's
        {"min": [-1.5, 1.1], "max": [-0.9, 1.3], "points": 2},
        # the lightest (about 2.105 kg near q1 = 0.35) inside a coarse grid
        {"min": [0.0, 1.0], "max": [0.8, 1.4], "points": 3},
    ],
    ids=["rig", "heaviest-between", "lightest-inside"],
)
def test_box_design_masses_bound_the_box(box, tangential):
    man = manipulator(box, tangential=tangential)
    got = arm_masses(man)
    lo, hi = got.masses.min(), got.masses.max()
    np.testing.assert_array_equal(got.poses[0], (np.array(box["min"]) + np.array(box["max"])) / 2)
    assert got.poses.shape[1] == 2 and 2 <= len(got.poses) <= 3
    np.testing.assert_allclose(got.masses, effective_mass(SEED, got.poses, [1, 0], tangential=tangential), rtol=1e-15)
    assert np.all((got.poses >= np.array(box["min"])) & (got.poses <= np.array(box["max"])))
    # the check grid is the product grid, and no mass on it is outside the design's
    np.testing.assert_array_equal(got.check_poses, PoseBox(tuple(box["min"]), tuple(box["max"]), box["points"]).poses())
    np.testing.assert_array_equal(
        got.check_masses, effective_mass(SEED, got.check_poses, [1, 0], tangential=tangential)
    )
    assert got.check_masses.min() >= lo * (1 - 1e-9) and got.check_masses.max() <= hi * (1 + 1e-9)
    # the refined extremes are the box's, between the grid's points too
    inside = np.random.default_rng(11).uniform(box["min"], box["max"], size=(400, 2))
    between = pose_masses(man, inside)
    assert between.min() >= lo * (1 - 1e-9) and between.max() <= hi * (1 + 1e-9)
    assert got.law_mass is None and got.tangential == tangential
    np.testing.assert_array_equal(got.normal, [1.0, 0.0])


def test_refinement_goes_beyond_the_grid():
    box = {"min": [-1.5, 1.1], "max": [-0.9, 1.3], "points": 2}
    got = arm_masses(manipulator(box))
    assert got.masses.max() > got.check_masses.max() * (1 + 1e-3)
    # at the heaviest pose the gradient along q1 (inside its range) vanishes, as at a maximum
    q1, q2 = got.poses[int(np.argmax(got.masses))]
    assert q2 == pytest.approx(1.1, abs=1e-12) and -1.5 < q1 < -0.9
    h = 1e-5
    slope = (effective_mass(SEED, [q1 + h, q2], [1, 0]) - effective_mass(SEED, [q1 - h, q2], [1, 0])) / (2 * h)
    assert abs(slope) < 1e-4 * got.masses.max()
    box = {"min": [0.0, 1.0], "max": [0.8, 1.4], "points": 3}
    got = arm_masses(manipulator(box))
    assert got.masses.min() < got.check_masses.min() * (1 - 1e-4)


def test_design_poses_are_not_repeated():
    # a box with both joints held is one pose: its centre, lightest and heaviest pose
    box = {"min": [0.3, 1.2], "max": [0.3, 1.2], "points": 3}
    got = arm_masses(manipulator(box))
    np.testing.assert_array_equal(got.poses, [[0.3, 1.2]])
    np.testing.assert_array_equal(got.check_poses, [[0.3, 1.2]])


def test_one_pose_or_a_list_are_the_design_and_check_poses():
    poses = [[-1.2042, 1.2], [0.3, 1.2], [1.2, 1.2]]
    for joints, want in (([0.3, 1.2], [[0.3, 1.2]]), (poses, poses)):
        got = arm_masses(manipulator(joints, law_mass=6.0, normal=[0.0, 2.0]))
        np.testing.assert_array_equal(got.poses, want)
        np.testing.assert_array_equal(got.check_poses, want)
        np.testing.assert_array_equal(got.masses, effective_mass(SEED, want, [0, 1]))
        np.testing.assert_array_equal(got.check_masses, got.masses)
        assert got.law_mass == 6.0 and got.tangential == "free"
        np.testing.assert_array_equal(got.normal, [0.0, 1.0])
    assert arm_masses(manipulator([-1.2042, 1.2])).masses[0] == pytest.approx(9.7556, abs=1e-4)
    with pytest.raises(ValueError, match="read-only"):
        got.masses[0] = 1.0


def test_arm_masses_are_deterministic():
    first, again = (
        arm_masses(manipulator(RIG_BOX, tangential="held")),
        arm_masses(manipulator(dict(RIG_BOX), tangential="held")),
    )
    for name in ("poses", "masses", "check_poses", "check_masses", "normal"):
        assert getattr(first, name).tobytes() == getattr(again, name).tobytes()


def test_urdf_route_gives_the_planar_masses(tmp_path):
    pytest.importorskip("pinocchio")
    path = planar_urdf(SEED, tmp_path / "arm.urdf")
    for tangential in ("free", "held"):
        planar = arm_masses(manipulator(RIG_BOX, tangential=tangential, normal=[1.0, 0.0]))
        urdf = arm_masses(
            manipulator(RIG_BOX, links=None, urdf=path, tip="tool", tangential=tangential, normal=[1.0, 0.0, 0.0])
        )
        np.testing.assert_array_equal(urdf.check_poses, planar.check_poses)
        np.testing.assert_allclose(urdf.check_masses, planar.check_masses, rtol=1e-9)
        np.testing.assert_allclose(urdf.masses, planar.masses, rtol=1e-9)
        np.testing.assert_allclose(urdf.poses, planar.poses, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(urdf.normal, [1.0, 0.0, 0.0])
    assert Manipulator.model_validate({"arm": {"urdf": path, "tip": "tool", "joints": [0.3, 1.2]}}).normal == (
        1.0,
        0.0,
        0.0,
    )


@pytest.mark.parametrize(
    ("joints", "pose"),
    [
        ([[0.3, 1.2], [0.5, 0.0], [0.1, 1.0]], r"\[0\.5, 0\.0\]"),
        ([[0.3, 1.2], [0.5, -3.1405]], r"\[0\.5, -3\.1405\]"),
        ({"min": [0.0, -0.5], "max": [0.5, 0.5], "points": 3}, r"\[0\.0, 0\.0\]"),
    ],
    ids=["straight", "folded", "box-grid"],
)
def test_singular_pose_of_the_problem_is_refused_naming_it(joints, pose):
    with pytest.raises(
        SingularPoseError,
        match=rf"^manipulator\.arm\.joints: pose {pose} rad is singular or nearly so .*; move the pose away",
    ):
        arm_masses(manipulator(joints))
    with pytest.raises(SingularPoseError, match=r"^manipulator\.arm\.joints: pose \[0\.2, 0\.001\] rad"):
        pose_masses(manipulator([0.3, 1.2]), [[0.3, 1.2], [0.2, 0.001]])


def test_problem_errors_the_physics_finds_name_the_problem_key(tmp_path):
    pytest.importorskip("pinocchio")
    path = planar_urdf(SEED, tmp_path / "arm.urdf")
    with pytest.raises(
        ProblemError, match=r"^manipulator\.arm\.joints: pose \[0\.3\] has shape \(1,\); give 2 finite joint angles"
    ):
        arm_masses(manipulator([0.3], links=None, urdf=path, tip="tool"))
    with pytest.raises(ProblemError, match=r"^manipulator\.arm\.tip: 'flange' is not a frame"):
        arm_masses(manipulator([0.3, 1.2], links=None, urdf=path, tip="flange"))
    with pytest.raises(
        ProblemError, match=r"^manipulator\.normal: \[0\.0, 0\.0, 1\.0\] points partly where the tip can never move"
    ):
        arm_masses(manipulator([0.3, 1.2], links=None, urdf=path, tip="tool", normal=[0, 0, 1]))
    with pytest.raises(ProblemError, match=r"^manipulator\.arm: is not given \(the problem gives a mass\)"):
        arm_masses(Manipulator(mass=5.0))


PROBLEMS = Path(__file__).resolve().parents[1] / "problems"


@pytest.mark.parametrize("scheme", ["position", "force"])
def test_shipped_rig_arm_problems(scheme):
    from synth import load_problem

    one = load_problem(PROBLEMS / f"rig-arm-{scheme}.yaml")
    by_mass = load_problem(PROBLEMS / f"rig-{scheme}.yaml")
    got = arm_masses(one.manipulator)
    # the arm at the rig's pose is the mass problem's 9.7556 kg, free or held
    assert got.masses.tolist() == [pytest.approx(by_mass.manipulator.mass, abs=5e-5)]
    assert pose_masses(one.manipulator.model_copy(update={"tangential": "free"}), got.poses)[0] == pytest.approx(
        got.masses[0], rel=1e-9
    )
    assert one.model_dump(exclude={"name", "manipulator"}) == by_mass.model_dump(exclude={"name", "manipulator"})
    tip = SEED.tip_position(got.poses[0])
    assert tip[0] > 0.2 and 0.5 < got.poses[0][1] < 2.5  # in front of the base, elbow bent
    box = load_problem(PROBLEMS / f"rig-arm-workspace-{scheme}.yaml")
    assert box.model_dump(exclude={"name", "manipulator"}) == by_mass.model_dump(exclude={"name", "manipulator"})
    got = arm_masses(box.manipulator)
    assert len(got.check_poses) == 25 and got.law_mass is None and got.tangential == "held"
    np.testing.assert_allclose([got.masses.min(), got.masses.max()], [7.28, 12.76], atol=5e-3)
    assert 1.5 <= got.masses.max() / got.masses.min() <= 2.0
    np.testing.assert_allclose(got.poses, [[-1.2042, 1.2], [-1.0042, 1.5], [-1.0042, 0.9]], atol=1e-9)
    free = pose_masses(box.manipulator.model_copy(update={"tangential": "free"}), got.check_poses)
    np.testing.assert_allclose([free.min(), free.max()], [5.11, 12.27], atol=5e-3)
