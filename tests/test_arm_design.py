"""Designs for an arm over its workspace, checked one pose at a time by the one-mass route.

The synthesis treats an arm's poses as mass models (docs/theory.md sections 9 and 10). Each
test re-checks the design at poses the design never saw (seeded random poses inside the
box, between the grid's) as a problem of one mass: the certificate and the sampled loop
of that mass alone, with the law as it runs there (gains scaled by the pose's mass when
the law follows the pose). A mass range is checked the same way at its ends.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from synth.criteria.certify import certify
from synth.criteria.sampled_loop import check_sampled
from synth.model.arm import arm_masses, pose_masses
from synth.model.plant import plant_of
from synth.problem.spec import load_problem, read_yaml
from synth.synthesis.core import synthesize
from synth.verdict import continuous_holds

ROOT = Path(__file__).resolve().parents[1]
LINKS = [
    {"mass": 6.97, "inertia": 0.2262, "length": 0.202, "com": 0.0524},
    {"mass": 2.76, "inertia": 0.0098, "length": 0.1625, "com": 0.1288},
]
BOX = {"min": [-1.4, 1.0], "max": [-1.0, 1.4], "points": 4}


def _rig(scheme: str, manipulator: dict, walls=None) -> dict:
    data = read_yaml((ROOT / "problems" / f"rig-{scheme}.yaml"))
    data["manipulator"] = manipulator
    if walls is not None:
        data["runtime"]["wall_stiffness"] = list(walls)
    data["name"] = f"arm-{scheme}"
    return data


@pytest.fixture(scope="module")
def position_pose_law():
    prob = load_problem(_rig("position", {"arm": {"links": LINKS, "joints": BOX}}, walls=(1e2, 4e4)))
    return prob, synthesize(prob)


@pytest.fixture(scope="module")
def force_fixed_law():
    prob = load_problem(_rig("force", {"arm": {"links": LINKS, "joints": BOX}, "law_mass": 8.0}))
    return prob, synthesize(prob)


def _one_mass(problem, mass: float, law: float):
    data = problem.model_dump(mode="python")
    data["manipulator"] = {"mass": mass, "law_mass": law}
    return load_problem(data)


def _holds_at(problem, design, mass: float, law: float, gain_scale: float) -> bool:
    """The design's law at one pose, judged as a one-mass problem: the continuous criterion and the sampled loop."""
    one = _one_mass(problem, mass, law)
    pl = plant_of(one)
    assert not pl.mass_models and pl.mp == mass and pl.m == law
    d = design.scaled_gains(gain_scale)
    cert = certify(pl, d, w_min=one.grid.w_min / 10, w_max=one.grid.w_max * 10, points_per_decade=600)
    sampled = check_sampled(pl, d, one.runtime)
    return continuous_holds(one, cert) and sampled.required_holds is not False


def _random_poses(problem, n: int) -> np.ndarray:
    rng = np.random.default_rng(20261216)
    lo, hi = np.array(BOX["min"]), np.array(BOX["max"])
    return lo + (hi - lo) * rng.random((n, lo.size))


@pytest.mark.slow
def test_workspace_design_holds_between_the_grid_poses_law_follows_the_pose(position_pose_law):
    prob, res = position_pose_law
    assert res.status == "verified", res.diagnosis
    m_ref = plant_of(prob).m
    poses = _random_poses(prob, 6)
    masses = pose_masses(prob.manipulator, poses)
    am = arm_masses(prob.manipulator)
    assert masses.min() >= am.masses.min() * (1 - 1e-9) and masses.max() <= am.masses.max() * (1 + 1e-9)
    for q, m in zip(poses, masses):
        assert _holds_at(prob, res.design, float(m), float(m), float(m) / m_ref), q


@pytest.mark.slow
def test_workspace_design_holds_between_the_grid_poses_fixed_law(force_fixed_law):
    prob, res = force_fixed_law
    assert res.status == "verified", res.diagnosis
    poses = _random_poses(prob, 6)
    for q, m in zip(poses, pose_masses(prob.manipulator, poses)):
        assert _holds_at(prob, res.design, float(m), 8.0, 1.0), q


@pytest.mark.slow
def test_the_workspace_changes_the_design(position_pose_law):
    """The design for the centre pose alone fails somewhere in the box: the poses are not decoration."""
    prob, res = position_pose_law
    data = prob.model_dump(mode="python")
    centre = [float(v) for v in (np.array(BOX["min"]) + np.array(BOX["max"])) / 2]
    data["manipulator"] = {"arm": {"links": LINKS, "joints": centre}}
    one = synthesize(load_problem(data))
    assert one.status == "verified"
    am = arm_masses(prob.manipulator)
    m_ref = float(pose_masses(prob.manipulator, np.array([centre]))[0])
    fails = [m for m in am.masses if not _holds_at(prob, one.design, float(m), float(m), float(m) / m_ref)]
    assert fails, "the centre's design held at every extreme pose"


def test_controller_file_records_the_masses_and_worst_poses(position_pose_law):
    prob, res = position_pose_law
    sec = res.to_dict()["manipulator"]
    am = arm_masses(prob.manipulator)
    masses = [e["mass"] for e in sec["effective_mass"]]
    assert sec["law_mass"] == "pose" and len(masses) >= len(am.check_masses)
    assert min(masses) == pytest.approx(float(am.masses.min()), rel=1e-12) and max(masses) == pytest.approx(
        float(am.masses.max()), rel=1e-12
    )
    poses = [e["pose"] for e in sec["effective_mass"]]
    for key in ("stability", "ratio", "sampled"):
        assert sec["worst_pose"][key] in poses


@pytest.mark.slow
def test_mass_range_holds_the_continuous_criterion_at_its_ends():
    """``mass: {min, max}``: the certificate holds with the plant at either end, the law at the geometric mean."""
    data = read_yaml((ROOT / "problems" / "seed-fig3-13.yaml"))
    data["manipulator"] = {"mass": {"min": 7.0, "max": 14.0}}
    prob = load_problem(data)
    res = synthesize(prob)
    assert res.status == "verified", res.diagnosis
    law = math.sqrt(7.0 * 14.0)
    for m in (7.0, 9.0, law, 12.0, 14.0):
        assert _holds_at(prob, res.design, m, law, 1.0), m
