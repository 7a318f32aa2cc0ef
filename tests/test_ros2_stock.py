"""The ROS 2 file of a ``law: admittance_controller`` design: loadable as designed, checked against the controller's
definition.

The definition's facts (:mod:`synth.export.ros2_definition`, written by hand from upstream)
are compared with the verbatim copy of upstream's ``admittance_controller_parameters.yaml``
in ``examples/ros2/``: two independent readings of the same file. The controller dicts
here are hand-made in the shape ``controller.json`` has for the stock law
(``law``, ``admittance``, ``discrete.sample_time``, ``discrete.delay_samples``).
"""

from __future__ import annotations

import copy
import json
import math
import random

import pytest
import yaml
from conftest import PROBLEMS, ROOT, run_cli, write_yaml

from synth.errors import DesignError
from synth.export import ros2_definition as definition
from synth.export.ros2 import check_robot_keys, controller_parameters, read_parameters, ros2_notes, ros2_parameters
from synth.problem.spec import read_yaml

EXAMPLES = ROOT / "examples" / "ros2"
THEIRS = EXAMPLES / "admittance_controller.yaml"

#: The lab rig's desired impedance (2 kg, 177.7 N s/m, 3947.8 N/m) as stock parameters, c = 0.05, 500 Hz.
M, K, D, C = 2.0, 3947.8, 177.7, 0.05
ZETA = D / (2.0 * math.sqrt(M * K))

ROBOT = {
    "joints": ["j1", "j2", "j3", "j4", "j5", "j6"],
    "command_interfaces": ["position"],
    "state_interfaces": ["position", "velocity"],
    "kinematics": {
        "plugin_name": "kinematics_interface_kdl/KinematicsInterfaceKDL",
        "plugin_package": "kinematics_interface",
        "base": "base_link",
        "tip": "tool0",
    },
    "ft_sensor": {"name": "fts", "frame": {"id": "tool0"}},
    "control": {"frame": {"id": "tool0"}},
    "fixed_world_frame": {"frame": {"id": "base_link"}},
    "gravity_compensation": {
        "frame": {"id": "tool0"},
        "CoG": {"pos": [0, 0, 0.05], "force": 9.81},
    },  # ints become doubles
}


def stock(**changes) -> dict:
    data = {
        "law": "admittance_controller",
        "status": "verified",
        "diagnosis": [],
        "problem": {
            "name": "lab-rig-stock",
            "scheme": "position",
            "runtime": {"sample_time": 0.002, "delay_samples": 1},
        },
        "discrete": {"sample_time": 0.002, "delay_samples": 1},
        "admittance": {"mass": M, "damping_ratio": ZETA, "stiffness": K, "damping": D, "filter_coefficient": C},
    }
    for key, value in changes.items():
        data[key] = value
    return data


def with_robot(robot=ROBOT) -> dict:
    data = stock()
    data["problem"]["ros2"] = copy.deepcopy(robot)
    return data


def params_of(text: str) -> dict:
    return controller_parameters(read_parameters(text))[1]


# ---- the definition's facts ----------------------------------------------------------------------------


def _upstream() -> dict[str, dict]:
    root = yaml.safe_load((EXAMPLES / "admittance_controller_parameters.yaml").read_text(encoding="utf-8"))[
        "admittance_controller"
    ]

    def walk(node, prefix):
        for key, value in node.items():
            if isinstance(value, dict) and "type" in value:
                yield prefix + key, value
            elif isinstance(value, dict):
                yield from walk(value, prefix + key + ".")

    return dict(walk(root, ""))


def test_the_table_is_the_upstream_definition():
    up = _upstream()
    ours = {
        p.name: p for p in definition.PARAMETERS if p.name != "update_rate"
    }  # update_rate is controller_interface's
    assert set(ours) == set(up)
    for name, d in up.items():
        p = ours[name]
        rules = d.get("validation") or {}
        assert p.type == d["type"], name
        assert p.required == ("default_value" not in d), name
        if "default_value" in d:
            assert p.default == (
                tuple(d["default_value"]) if isinstance(d["default_value"], list) else d["default_value"]
            ), name
        assert p.size == rules.get("fixed_size<>"), name
        assert p.bounds == (tuple(rules["element_bounds<>"]) if "element_bounds<>" in rules else None), name
        assert p.lower == (rules["gt_eq"][0] if "gt_eq" in rules else None), name
        assert set(rules) <= {"fixed_size<>", "element_bounds<>", "gt_eq"}, (
            f"{name}: a validator the checker does not know"
        )
    assert len(definition.ROBOT_KEYS) == 13 and not set(definition.ROBOT_KEYS) & set(definition.DESIGN_KEYS)


def test_the_checker_finds_each_kind_of_refusal():
    params = params_of(ros2_parameters(with_robot())[0])
    assert definition.check_parameters(params) == []
    bad = copy.deepcopy(params)
    del bad["kinematics"]["tip"]
    bad["admittance"]["mass"] = [1, 1, 1, 1, 1, 1]
    bad["admittance"]["stiffness"] = [1.0, 1.0, -1.0, 1.0, 1.0, 1.0]
    bad["admittance"]["joint_damping"] = -0.5
    bad["gravity_compensation"]["CoG"]["pos"] = [0.0, 0.0]
    bad["admittance"]["selected_axes"] = "z"
    bad["kinematics"]["plugin_name"] = ""
    bad["stifness"] = 3.0
    assert definition.check_parameters(bad) == [
        "kinematics.plugin_name is empty: give your robot's (the controller does not run without it)",
        "kinematics.tip is missing: admittance_controller has no default for it",
        "gravity_compensation.CoG.pos has 2 entries; admittance_controller needs exactly 3",
        "admittance.selected_axes = 'z' is not a list; admittance_controller declares it bool_array",
        "admittance.mass = [1, 1, 1, 1, 1, 1] is not of type double_array "
        "(a ROS 2 double needs a decimal point: 1.0, not 1)",
        "admittance.stiffness entry -1.0 is outside [0.0, 100000000.0]",
        "admittance.joint_damping = -0.5 is not >= 0.0",
        f"stifness is not a parameter of admittance_controller (ros2_controllers {definition.COMMIT[:7]})",
    ]


# ---- the file as designed ------------------------------------------------------------------------------


@pytest.mark.parametrize("axis, index", [("x", 0), ("y", 1), ("z", 2)])
def test_stock_file_with_the_robot_keys_loads_as_designed(axis, index):
    text, ok, reasons, rate, exact = ros2_parameters(with_robot(), axis=axis)
    assert (ok, reasons, rate, exact) == (True, (), 500, True)
    doc = read_parameters(text)
    params = params_of(text)
    assert definition.check_parameters(params) == [] and definition.check_file(doc) == []
    a = params["admittance"]
    assert a["selected_axes"] == [j == index for j in range(6)]
    assert (a["mass"][index], a["damping_ratio"][index], a["stiffness"][index]) == (M, ZETA, K)
    assert math.isclose(
        2 * a["damping_ratio"][index] * math.sqrt(a["mass"][index] * a["stiffness"][index]), D, rel_tol=1e-14
    )
    assert a["joint_damping"] == 0.0 and type(a["joint_damping"]) is float
    assert params["ft_sensor"]["filter_coefficient"] == C
    assert params["update_rate"] == doc["controller_manager"]["ros__parameters"]["update_rate"] == 500
    assert doc["controller_manager"]["ros__parameters"]["admittance_controller"] == {"type": definition.PLUGIN_TYPE}
    assert (
        params["gravity_compensation"]["CoG"]["pos"] == [0.0, 0.0, 0.05]
        and type(params["gravity_compensation"]["CoG"]["force"]) is float
    )
    assert params["joints"] == ROBOT["joints"]
    assert ros2_notes(with_robot(), text) == []
    assert "synth_controller" not in doc, "the stock law has no custom-controller block"


def test_without_robot_keys_every_key_is_there_the_robot_s_empty_and_named():
    data = stock()
    text = ros2_parameters(data)[0]
    params = params_of(text)
    for name in definition.REQUIRED:
        definition.lookup(params, name)  # every parameter without a default is written
    found = definition.issues(params)
    assert {i.name for i in found} == set(definition.ROBOT_KEYS) and {i.kind for i in found} == {"empty"}
    (note,) = ros2_notes(data, text)
    assert note.startswith(
        "ros2: fill your robot's keys in lab_rig_stock_ros2.yaml (written "
        "empty, so admittance_controller refuses to load): joints, "
    )
    assert all(name in note for name in definition.ROBOT_KEYS)
    assert "# Written empty, so admittance_controller refuses to load until you give them:" in text


def test_the_robot_keys_are_checked_before_they_are_written():
    assert check_robot_keys(ROBOT) == []
    bad = copy.deepcopy(ROBOT)
    bad["admittance"] = {"mass": [1.0] * 6}
    bad["kinematics"]["tipp"] = "tool0"
    bad["gravity_compensation"]["CoG"]["pos"] = [0.0, 0.0]
    bad["joints"] = "j1"
    assert check_robot_keys(bad) == [
        "ros2.joints = 'j1' is not a list; admittance_controller declares it string_array",
        "ros2.kinematics.tipp: is not a parameter of admittance_controller "
        f"(ros2_controllers {definition.COMMIT[:7]}); "
        "check its spelling (docs/ros2.md lists the robot's keys)",
        "ros2.gravity_compensation.CoG.pos has 2 entries; admittance_controller needs exactly 3",
        "ros2.admittance.mass: comes from the design, not the robot; remove it from ros2:",
    ]
    with pytest.raises(DesignError, match=r"^problem ros2.joints = 'j1' is not a list"):
        ros2_parameters(with_robot(bad))


def test_synth_run_refuses_bad_robot_keys_before_the_synthesis(tmp_path):
    raw = read_yaml((ROOT / "problems" / "seed-fig3-13.yaml"))
    raw["ros2"] = {"kinematics": {"plugin": "kdl"}}
    code, out, err = run_cli("run", write_yaml(tmp_path / "p.yaml", raw), "--out", tmp_path / "out")
    assert code == 2 and out == ""
    assert err.strip() == (
        f"synth: error: ros2.kinematics.plugin: is not a parameter of admittance_controller (ros2_controllers "
        f"{definition.COMMIT[:7]}); check its spelling (docs/ros2.md lists the robot's keys)"
    )
    assert not (tmp_path / "out").exists()


def test_a_rate_that_is_not_a_whole_number_of_hz_is_refused():
    data = stock(discrete={"sample_time": 0.003, "delay_samples": 1})
    with pytest.raises(
        DesignError,
        match=r"^discrete.sample_time 0.003 s is 333.333 Hz, not a whole "
        r"number of Hz, and ros2_control's update_rate is an "
        r"integer; export at a sample time of 1/N s, e.g. synth export "
        r"--sample-time 0.003125 \(320 Hz\) or 0.0025 \(400 Hz\), "
        r"which checks the design again at that rate$",
    ):
        ros2_parameters(data)
    assert ros2_parameters(stock(discrete={"sample_time": 1 / 3000, "delay_samples": 1}))[3] == 3000


@pytest.mark.parametrize(
    "change, message",
    [
        (
            {"mass": 5e-5},
            r"^the design's admittance.mass entry 5e-05 is outside "
            r"\[0.0001, 1000000.0\]; admittance_controller refuses it",
        ),
        ({"damping": 100.0}, r"^controller.json admittance.damping is not 2 damping_ratio sqrt\(mass stiffness\)"),
        ({"filter_coefficient": 0.0}, r"^controller.json admittance.filter_coefficient 0.0 is not in \(0, 1\]"),
    ],
)
def test_a_design_the_controller_would_not_run_as_written_is_refused(change, message):
    data = stock()
    data["admittance"] = {**data["admittance"], **change}
    if "mass" in change:
        data["admittance"]["damping"] = 2 * ZETA * math.sqrt(change["mass"] * K)
    with pytest.raises(DesignError, match=message):
        ros2_parameters(data)


def test_an_unverified_design_gets_a_file_the_controller_refuses():
    stamp = "NOT VERIFIED (unverified): sampled loop unstable for walls 2e3 to 6e3 N/m"
    data = with_robot()
    data["status"] = "unverified"
    text = ros2_parameters(data, axis="z", stamp=stamp)[0]
    assert text.startswith(
        "# ROS 2 parameters exported by synth for problem: lab-rig-stock (status unverified)\n# " + stamp + "\n"
    )
    params = params_of(text)
    assert definition.check_parameters(params) == ["admittance.mass entry 0.0 is outside [0.0001, 1000000.0]"] * 5
    assert params["admittance"]["mass"][2] == M, "the designed value is still there to read"


# ---- merged into the user's own file ---------------------------------------------------------------------


def test_merged_into_their_file_keeps_every_comment_and_their_robot_keys():
    theirs_text = THEIRS.read_text(encoding="utf-8")
    data = stock()
    text = ros2_parameters(data, theirs=THEIRS)[0]
    comments = [ln.split("#", 1)[1].strip() for ln in theirs_text.splitlines() if "#" in ln]
    merged_comments = {ln.split("#", 1)[1].strip() for ln in text.splitlines() if "#" in ln}
    assert [c for c in comments if c not in merged_comments] == []
    params = params_of(text)
    assert definition.check_parameters(params) == []
    ours = read_parameters(theirs_text)["admittance_controller"]["ros__parameters"]
    for key in (
        "joints",
        "command_interfaces",
        "state_interfaces",
        "chainable_command_interfaces",
        "kinematics",
        "control",
        "gravity_compensation",
    ):
        assert params[key] == ours[key], key
    a = params["admittance"]
    assert (a["mass"][2], a["damping_ratio"][2], a["stiffness"][2]) == (M, ZETA, K)
    assert a["mass"][:2] + a["mass"][3:] == ours["admittance"]["mass"][:2] + ours["admittance"]["mass"][3:], (
        "their other axes stay"
    )
    assert params["ft_sensor"]["filter_coefficient"] == C and a["joint_damping"] == 0.0
    assert ros2_notes(data, text, theirs=THEIRS) == [
        "ros2: controller_manager.update_rate is 500 Hz (1/Ts of the "
        "design), not 1000 Hz as in admittance_controller.yaml: "
        "every controller of that manager runs at the new rate"
    ]


def test_the_problem_s_keys_go_over_theirs_and_the_controller_is_found_by_its_type(tmp_path):
    text = THEIRS.read_text(encoding="utf-8").replace("admittance_controller:", "arm_admittance:")
    theirs = tmp_path / "controllers.yaml"
    theirs.write_text(text, encoding="utf-8")
    data = with_robot({"joints": ["a1", "a2"], "kinematics": {"tip": "flange"}})
    out = ros2_parameters(data, theirs=theirs)[0]
    doc = read_parameters(out)
    assert (
        "admittance_controller" not in doc
        and "admittance_controller" not in doc["controller_manager"]["ros__parameters"]
    )
    name, params = controller_parameters(doc)
    assert name == "arm_admittance" and params["joints"] == ["a1", "a2"] and params["kinematics"]["tip"] == "flange"
    assert params["kinematics"]["base"] == "base_link" and params["admittance"]["stiffness"][2] == K


@pytest.mark.parametrize(
    "content, message",
    [
        ("a: [1, 2\n", r"^--ros2-params .*bad.yaml: is not YAML \("),
        ("- 1\n- 2\n", r"^--ros2-params .*bad.yaml: is a list, not a mapping"),
        (
            "controller_manager:\n  ros__parameters:\n    a: {type: admittance_controller/AdmittanceController}\n"
            "    b: {type: admittance_controller/AdmittanceController}\n",
            r"the controller manager has 2 admittance controllers \(a, b\); give a file with one",
        ),
        (
            "admittance_controller:\n  ros__parameters:\n    gravity_compensation:\n      CoG:\n        force: 9\n",
            r"^--ros2-params .*bad.yaml: gravity_compensation.CoG.force = "
            r"9 is not of type double .*fix the robot's key",
        ),
    ],
)
def test_a_file_of_theirs_that_cannot_be_used_is_refused_in_one_line(tmp_path, content, message):
    bad = tmp_path / "bad.yaml"
    bad.write_text(content, encoding="utf-8")
    with pytest.raises(DesignError, match=message):
        ros2_parameters(stock(), theirs=bad)
    with pytest.raises(DesignError, match=r"cannot be read"):
        ros2_parameters(stock(), theirs=tmp_path / "missing.yaml")


def test_their_long_floats_read_back_exactly(tmp_path):
    rng = random.Random(7)
    values = [10 ** rng.uniform(-12, 12) for _ in range(200)]
    theirs = tmp_path / "t.yaml"
    theirs.write_text(
        "admittance_controller:\n  ros__parameters:\n    extra: [" + ", ".join(repr(v) for v in values) + "]\n",
        encoding="utf-8",
    )
    out = ros2_parameters(stock(), theirs=theirs)[0]
    assert params_of(out)["extra"] == values


def test_the_writer_takes_their_file_and_says_the_manager_rate_changed():
    text, ok, reasons, rate, exact = ros2_parameters(stock(), theirs=THEIRS)
    assert (ok, reasons, rate, exact) == (True, (), 500, True)
    assert definition.check_parameters(params_of(text)) == []
    assert any(
        n.startswith("ros2: controller_manager.update_rate is 500 Hz") for n in ros2_notes(stock(), text, theirs=THEIRS)
    )


@pytest.mark.slow
def test_a_stock_design_run_and_exported_into_their_file_is_a_set_verify_proves(tmp_path):
    out = tmp_path / "run"
    code, _, err = run_cli("run", PROBLEMS / "stock-lab-rig.yaml", "--out", out)
    assert code == 0, err
    (path,) = out.glob("*_ros2.yaml")
    assert definition.check_parameters(params_of(path.read_text(encoding="utf-8"))) != [], (
        "robot keys empty: it must not load"
    )
    merged = tmp_path / "merged"
    code, _, err = run_cli(
        "export", out / "controller.json", "--format", "json,c,ros2", "--ros2-params", THEIRS, "--out", merged
    )
    assert code == 0, err
    (path,) = merged.glob("*_ros2.yaml")
    params = params_of(path.read_text(encoding="utf-8"))
    assert definition.check_parameters(params) == []
    data = json.loads((merged / "controller.json").read_text(encoding="utf-8"))
    a = data["admittance"]
    assert (params["admittance"]["mass"][2], params["admittance"]["stiffness"][2]) == (a["mass"], a["stiffness"])
    assert params["ft_sensor"]["filter_coefficient"] == a["filter_coefficient"]
    code, _, err = run_cli("verify", merged / "controller.json")
    assert code == 0, err


# ---- the problem's ros2: section ----------------------------------------------------------------------------


def test_the_problem_s_ros2_section_is_kept_loosely_checked_and_absent_when_not_given():
    from conftest import seed_dict

    from synth.errors import ProblemError
    from synth.problem.spec import load_problem

    plain = load_problem(seed_dict())
    assert "ros2" not in plain.model_dump(mode="json") and plain.ros2_keys == {}, "a problem without it dumps as before"
    raw = seed_dict()
    raw["ros2"] = copy.deepcopy(ROBOT)
    p = load_problem(raw)
    assert p.ros2_keys == ROBOT and p.model_dump(mode="json")["ros2"] == ROBOT
    assert load_problem(p.model_dump(mode="json")) == p and hash(p) == hash(load_problem(raw)), "hashable, round trip"
    for bad, message in (
        ([1], r"^ros2: must be a mapping of the robot's admittance_controller parameters \(got \[1\]\)"),
        ({"joints": [{"a": 1}]}, r"^ros2.joints: \[\{'a': 1\}\] is not a ROS 2 parameter value; give a string"),
    ):
        raw["ros2"] = bad
        with pytest.raises(ProblemError, match=message):
            load_problem(raw)


def test_the_file_check_sees_the_manager_entry_and_its_rate():
    doc = read_parameters(ros2_parameters(with_robot())[0])
    assert definition.check_file(doc) == []
    bad = copy.deepcopy(doc)
    bad["controller_manager"]["ros__parameters"]["update_rate"] = 250
    assert definition.check_file(bad) == [
        "admittance_controller.update_rate 500 Hz is above the controller manager's 250 Hz"
    ]
    bad["controller_manager"]["ros__parameters"]["update_rate"] = 0
    del bad["controller_manager"]["ros__parameters"]["admittance_controller"]
    assert definition.check_file(bad) == [
        f"the controller manager has 0 entries of type {definition.PLUGIN_TYPE}, not one",
        "controller_manager.update_rate = 0 is not > 0.0",
    ]
    seed_like = {"synth_controller": {"ros__parameters": {"sample_time": 0.001}}}
    assert definition.check_file(seed_like)[-1] == "admittance_controller.ros__parameters is missing"


# ---- the file as ROS 2 itself types it ------------------------------------------------------------------------

_RCL_TRUE = {"Y", "y", "yes", "Yes", "YES", "true", "True", "TRUE", "on", "On", "ON"}
_RCL_FALSE = {"N", "n", "no", "No", "NO", "false", "False", "FALSE", "off", "Off", "OFF"}


def _rcl_scalar(node):
    """A scalar as rcl_yaml_param_parser types it (parse.c get_value): quoted is text; then bool, int, double, text."""
    text = node.value
    if node.style in ("'", '"'):
        return text
    if text in _RCL_TRUE or text in _RCL_FALSE:
        return text in _RCL_TRUE
    try:
        return int(text, 10)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _rcl_view(node):
    if isinstance(node, yaml.MappingNode):
        return {k.value: _rcl_view(v) for k, v in node.value}
    if isinstance(node, yaml.SequenceNode):
        return [_rcl_scalar(v) for v in node.value]
    return _rcl_scalar(node)


@pytest.mark.parametrize(
    "robot", [ROBOT, {"joints": ["y", "on", "1", "2.5"], **{k: v for k, v in ROBOT.items() if k != "joints"}}]
)
def test_ros2_reads_the_written_types(robot, tmp_path):
    """An independent reader of the file with rcl's typing rules, not the YAML library synth writes with."""
    for text in (ros2_parameters(with_robot(robot))[0], ros2_parameters(with_robot(robot), theirs=THEIRS)[0]):
        doc = _rcl_view(yaml.compose(text))
        params = doc["admittance_controller"]["ros__parameters"]
        assert definition.check_file(doc) == []
        assert doc["controller_manager"]["ros__parameters"]["update_rate"] == 500
        assert params["joints"] == robot["joints"], "names stay strings for ROS 2, in either file"


def test_a_stock_law_problem_with_a_rate_ros2_control_cannot_run_is_refused_before_the_synthesis():
    from types import SimpleNamespace

    from synth.export.ros2 import check_problem

    def problem(law, ts):
        return SimpleNamespace(law=law, runtime=SimpleNamespace(sample_time=ts), ros2_keys={})

    assert check_problem(problem("admittance_controller", 0.002)) == [] and check_problem(problem("seed", 0.003)) == []
    assert check_problem(problem("admittance_controller", 0.003)) == [
        "runtime.sample_time: 0.003 s is 333.333 Hz, not a whole number of Hz, which ros2_control's update_rate needs "
        "for law: admittance_controller; give 1/N s, e.g. 0.003125 (320 Hz) or 0.0025 (400 Hz)"
    ]
