"""The complete ROS 2 example file: every key admittance_controller needs, and a design merged into it.

``examples/ros2/admittance_controller.yaml`` is a robot's own parameter file (placeholders
for the names of a UR-type arm). It is checked against the controller's definition
(:mod:`synth.export.ros2_definition`), and used as ``--ros2-params``: the merged file keeps
its comments and passes the check.
"""

from __future__ import annotations

import copy

import pytest
from conftest import ROOT, run_cli

from synth.export import ros2_definition as definition
from synth.export.ros2 import controller_parameters, read_parameters, ros2_notes, ros2_parameters

EXAMPLES = ROOT / "examples" / "ros2"
EXAMPLE = EXAMPLES / "admittance_controller.yaml"


@pytest.fixture(scope="module")
def example() -> dict:
    return read_parameters(EXAMPLE.read_text(encoding="utf-8"))


def test_example_gives_every_required_key_with_its_type(example):
    cm = example["controller_manager"]["ros__parameters"]
    assert type(cm["update_rate"]) is int
    assert cm["admittance_controller"]["type"] == definition.PLUGIN_TYPE
    name, params = controller_parameters(example)
    assert name == "admittance_controller"
    assert definition.check_parameters(params) == []


def test_the_check_finds_what_is_missing_or_mistyped(example):
    params = copy.deepcopy(example["admittance_controller"]["ros__parameters"])
    del params["kinematics"]["tip"]
    params["admittance"]["mass"] = [1, 1, 1, 1, 1, 1]
    params["gravity_compensation"]["CoG"]["pos"] = [0.0, 0.0]
    assert definition.check_parameters(params) == [
        "kinematics.tip is missing: admittance_controller has no default for it",
        "gravity_compensation.CoG.pos has 2 entries; admittance_controller needs exactly 3",
        "admittance.mass = [1, 1, 1, 1, 1, 1] is not of type double_array "
        "(a ROS 2 double needs a decimal point: 1.0, not 1)",
    ]


def test_a_stock_design_merged_into_the_example_loads_and_keeps_it(tmp_path, example):
    data = {
        "law": "admittance_controller",
        "status": "verified",
        "diagnosis": [],
        "problem": {"name": "arm", "scheme": "position", "runtime": {"sample_time": 1e-3, "delay_samples": 1}},
        "discrete": {"sample_time": 1e-3, "delay_samples": 1},
        "admittance": {"mass": 3.5, "damping_ratio": 0.9, "stiffness": 2.0e4, "filter_coefficient": 0.2},
    }
    text, ok, _, rate, exact = ros2_parameters(data, axis="x", theirs=EXAMPLE)
    assert ok and (rate, exact) == (1000, True)
    assert ros2_notes(data, text, theirs=EXAMPLE) == [], (
        "the example has every robot key and the manager already runs at 1000 Hz"
    )
    doc = read_parameters(text)
    params = doc["admittance_controller"]["ros__parameters"]
    assert definition.check_parameters(params) == []
    a = params["admittance"]
    assert a["selected_axes"] == [True, False, False, False, False, False]
    assert (a["mass"][0], a["damping_ratio"][0], a["stiffness"][0], a["joint_damping"]) == (3.5, 0.9, 2.0e4, 0.0)
    assert params["ft_sensor"]["filter_coefficient"] == 0.2
    ours = example["admittance_controller"]["ros__parameters"]
    assert {k: v for k, v in params.items() if k not in ("admittance", "ft_sensor")} == {
        k: v for k, v in ours.items() if k not in ("admittance", "ft_sensor")
    }
    assert doc["controller_manager"] == example["controller_manager"]
    for line in EXAMPLE.read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith("#"):
            assert line.strip() in text, f"comment lost: {line!r}"


def test_export_takes_ros2_params_and_a_seed_design_says_they_were_not_used(seed_result, tmp_path):
    src = seed_result.to_json(tmp_path / "in" / "controller.json")
    code, out, err = run_cli(
        "export", src, "--format", "ros2", "--ros2-params", EXAMPLE, "--out", tmp_path / "out", "-v"
    )
    assert code == 0, err
    assert err.strip() == (
        "synth: note: ros2: seed_fig3_13_ros2.yaml has no admittance_controller parameters: the stock controller "
        "does not run this seed-law design; run it with the C/C++ controller (synth export --format c or cpp), or "
        "design for the stock controller with law: admittance_controller (the robot's keys were not used)"
    )
    doc = read_parameters((tmp_path / "out" / "seed_fig3_13_ros2.yaml").read_text(encoding="utf-8"))
    assert set(doc) == {"synth_controller"}
