"""The complete ROS 2 example: every required admittance_controller key, and the generated fragment merged in.

The required keys and their types come from the copy of ros2_controllers'
``admittance_controller_parameters.yaml`` in ``examples/ros2/`` (a parameter with no
``default_value`` must be given), read here, not listed by hand.
"""

from __future__ import annotations

import copy
import subprocess
import sys

import pytest
import yaml
from conftest import ROOT, run_cli

from synth.errors import DesignError
from synth.export.ros2 import merge_into

EXAMPLES = ROOT / "examples" / "ros2"
EXAMPLE = EXAMPLES / "admittance_controller.yaml"
TYPES = {"string": str, "double": float, "bool": bool, "int": int}


def _definitions() -> dict[str, dict]:
    """Dotted parameter name -> its definition in the upstream parameters file."""
    root = yaml.safe_load((EXAMPLES / "admittance_controller_parameters.yaml").read_text(encoding="utf-8"))["admittance_controller"]

    def walk(node, prefix):
        for key, value in node.items():
            if isinstance(value, dict) and "type" in value:
                yield prefix + key, value
            elif isinstance(value, dict):
                yield from walk(value, prefix + key + ".")

    return dict(walk(root, ""))


DEFINITIONS = _definitions()
REQUIRED = sorted(name for name, d in DEFINITIONS.items() if "default_value" not in d)


def _get(params: dict, dotted: str):
    node = params
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(dotted)
        node = node[part]
    return node


def _problems(params: dict, names, *, missing_ok: bool = False) -> list[str]:
    """What in ``params`` breaks the upstream definitions of ``names``: missing (unless ``missing_ok``), wrong type, failed validation."""
    out = []
    for name in names:
        d = DEFINITIONS[name]
        try:
            value = _get(params, name)
        except KeyError:
            out += [] if missing_ok else [f"{name} missing"]
            continue
        kind = d["type"]
        base = TYPES[kind.removesuffix("_array")]
        items = value if kind.endswith("_array") else [value]
        if kind.endswith("_array") and not isinstance(value, list):
            out.append(f"{name} is not a list")
            continue
        if not all(type(v) is base for v in items):  # a ROS 2 double needs a decimal point: 1 is an int
            out.append(f"{name} = {value!r} is not of type {kind}")
        rules = d.get("validation") or {}
        if "fixed_size<>" in rules and len(value) != rules["fixed_size<>"]:
            out.append(f"{name} has {len(value)} entries, not {rules['fixed_size<>']}")
        if "element_bounds<>" in rules:
            lo, hi = rules["element_bounds<>"]
            out += [f"{name} entry {v!r} outside [{lo}, {hi}]" for v in items if not lo <= v <= hi]
        if "gt_eq" in rules and not value >= rules["gt_eq"][0]:
            out.append(f"{name} = {value!r} < {rules['gt_eq'][0]}")
    return out


@pytest.fixture(scope="module")
def example() -> dict:
    return yaml.safe_load(EXAMPLE.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def fragment(tmp_path_factory, seed_result) -> dict:
    """The ROS 2 file of the seed design as ``synth export --format ros2`` writes it."""
    folder = tmp_path_factory.mktemp("ros2-example")
    src = seed_result.to_json(folder / "in" / "controller.json")
    code, _, err = run_cli("export", src, "--format", "ros2", "--out", folder / "out")
    assert code == 0, err
    (path,) = (folder / "out").glob("*_ros2.yaml")
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def test_the_upstream_definitions_are_read():
    assert {"joints", "command_interfaces", "state_interfaces", "kinematics.tip", "ft_sensor.frame.id",
            "gravity_compensation.CoG.pos", "admittance.stiffness"} <= set(REQUIRED)
    assert "ft_sensor.filter_coefficient" not in REQUIRED and "admittance.joint_damping" not in REQUIRED


def test_example_gives_every_required_key_with_its_type(example):
    cm = example["controller_manager"]["ros__parameters"]
    assert type(cm["update_rate"]) is int
    assert cm["admittance_controller"]["type"] == "admittance_controller/AdmittanceController"
    params = example["admittance_controller"]["ros__parameters"]
    assert _problems(params, REQUIRED) == []
    assert _problems(params, DEFINITIONS, missing_ok=True) == [], "the optional keys given are well-formed too"
    assert set(params) - {"update_rate"} <= {name.split(".")[0] for name in DEFINITIONS}, "no key admittance_controller does not know"


def test_the_check_finds_what_is_missing_or_mistyped(example):
    params = copy.deepcopy(example["admittance_controller"]["ros__parameters"])
    del params["kinematics"]["tip"]
    params["admittance"]["mass"] = [1, 1, 1, 1, 1, 1]
    params["gravity_compensation"]["CoG"]["pos"] = [0.0, 0.0]
    assert _problems(params, REQUIRED) == [
        "admittance.mass = [1, 1, 1, 1, 1, 1] is not of type double_array",
        "gravity_compensation.CoG.pos has 2 entries, not 3",
        "kinematics.tip missing",
    ]


def test_merging_a_real_fragment_gives_every_required_key_and_the_generated_values(example, fragment):
    before = copy.deepcopy(example)
    merged = merge_into(example, fragment)
    assert example == before, "the example is not changed"
    params = merged["admittance_controller"]["ros__parameters"]
    generated = fragment["admittance_controller"]["ros__parameters"]
    assert _problems(params, REQUIRED) == [] and _problems(params, DEFINITIONS, missing_ok=True) == []
    for key in ("selected_axes", "mass", "damping_ratio", "stiffness", "joint_damping"):
        assert params["admittance"][key] == generated["admittance"][key], key
    assert params["ft_sensor"]["filter_coefficient"] == generated["ft_sensor"]["filter_coefficient"]
    assert params["update_rate"] == merged["controller_manager"]["ros__parameters"]["update_rate"] == generated["update_rate"]
    # the example's own keys stay: names, frames, interfaces, the manager's entries
    ours = example["admittance_controller"]["ros__parameters"]
    for key in ("joints", "command_interfaces", "state_interfaces", "chainable_command_interfaces", "kinematics", "control", "gravity_compensation"):
        assert params[key] == ours[key], key
    assert params["ft_sensor"]["name"] == ours["ft_sensor"]["name"] and params["ft_sensor"]["frame"] == ours["ft_sensor"]["frame"]
    assert merged["controller_manager"]["ros__parameters"]["admittance_controller"] == {"type": "admittance_controller/AdmittanceController"}
    assert merged["synth_controller"] == fragment["synth_controller"], "the status and filter chains come along"
    assert merged["synth_controller"]["ros__parameters"]["expressible_as_admittance"] is False, "the seed has Q != 1: it says so"
    # written out and read back, the doubles stay doubles (a ROS 2 parameter file needs the decimal point)
    assert yaml.safe_load(yaml.safe_dump(merged, sort_keys=False)) == merged


def test_merge_under_another_controller_name(example, fragment):
    renamed = {("arm_admittance" if k == "admittance_controller" else k): v for k, v in example.items()}
    merged = merge_into(renamed, fragment, controller="arm_admittance")
    assert "admittance_controller" not in merged
    assert merged["arm_admittance"]["ros__parameters"]["admittance"]["mass"] == fragment["admittance_controller"]["ros__parameters"]["admittance"]["mass"]


@pytest.mark.parametrize("bad", [{}, {"admittance_controller": {"ros__parameters": {}}}, ["not", "a", "mapping"]])
def test_a_fragment_synth_did_not_write_is_refused(example, bad):
    with pytest.raises(DesignError, match=r"the fragment has no admittance_controller.ros__parameters.update_rate; give the <name>_ros2.yaml synth wrote"):
        merge_into(example, bad)


def test_the_documented_one_liner_writes_the_merged_file(tmp_path, example, fragment):
    line = next(t for t in EXAMPLE.read_text(encoding="utf-8").splitlines() if "python -c" in t)
    code = line.split('python -c "', 1)[1].rsplit('"', 1)[0]
    (tmp_path / "fragment.yaml").write_text(yaml.safe_dump(fragment), encoding="utf-8")
    run = subprocess.run([sys.executable, "-c", code, str(EXAMPLE), str(tmp_path / "fragment.yaml")], check=False, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert yaml.safe_load(run.stdout) == merge_into(example, fragment)
