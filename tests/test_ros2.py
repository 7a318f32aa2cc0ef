"""The ROS 2 file of a seed-law design: nothing the stock admittance_controller loads, the custom controller's
filters."""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest
import yaml
from conftest import assert_close, read_json

from synth.controller.file import discrete_for, discrete_section
from synth.errors import DesignError
from synth.export import ros2_definition as definition
from synth.export.ros2 import (
    controller_parameters,
    read_parameters,
    ros2_float,
    ros2_notes,
    ros2_parameters,
    write_ros2,
)
from synth.model.design import Design
from synth.model.discretise import sos_response


@pytest.fixture(scope="module")
def seed_data(tmp_path_factory, seed_result):
    return read_json(seed_result.to_json(tmp_path_factory.mktemp("ros2") / "controller.json"))


@pytest.fixture(scope="module")
def q_one_data(seed_data, seed_problem, seed_plant):
    """The seed file with Q = 1 (the design admittance_controller can express)."""
    data = copy.deepcopy(seed_data)
    design = Design.from_alpha(seed_plant, 20.0, [])
    data["filter"] = {"structure": "none", "num": [1.0], "den": [1.0], "sections": []}
    data["discrete"] = discrete_section(discrete_for(seed_problem, design))
    return data


def _params(text):
    doc = yaml.safe_load(text)
    return doc, doc["synth_controller"]["ros__parameters"]


def test_seed_law_file_cannot_load_as_the_stock_controller(tmp_path, seed_data):
    """The seed's design (Q != 1) gets no admittance_controller parameters: the stock controller refuses the file."""
    r = write_ros2(seed_data, tmp_path, ident="seed_fig3_13")
    assert r.path.name == "seed_fig3_13_ros2.yaml"
    text = r.path.read_text(encoding="utf-8")
    doc, syn = _params(text)
    assert set(doc) == {"synth_controller"}, "no admittance_controller and no controller_manager entry"
    assert definition.issues({})[0].kind == "missing" and {i.name for i in definition.issues({})} == set(
        definition.REQUIRED
    )
    with pytest.raises(DesignError, match=r"has no admittance_controller.ros__parameters"):
        controller_parameters(read_parameters(text))
    assert r.expressible is False and any("the filter Q(s) is not 1" in x for x in r.reasons)
    assert "# NOT FOR ros2_control's stock admittance_controller: this file has no admittance_controller" in text
    assert "synth export --format c or cpp" in text and "law: admittance_controller in the problem" in text
    assert syn["expressible_as_admittance"] is False and "the filter Q(s) is not 1" in syn["not_expressible_because"]
    assert "mass:" not in text and "stiffness:" not in text, "the desired impedance without Q is not written"
    # every double parameter in the file has a decimal point
    for line in text.splitlines():
        if re.match(r"\s*(a|b|kp|kd|sample_time|prewarp|force_filter_coefficient):", line):
            for tok in re.findall(r"[-+0-9.eE]+", line.split(":", 1)[1]):
                assert "." in tok, f"float without a decimal point in {line!r}"


def test_seed_law_note_is_said_once_and_only_when_robot_keys_were_given(seed_data, tmp_path):
    text = ros2_parameters(seed_data)[0]
    assert ros2_notes(seed_data, text) == [], "no ROS 2 intent: the file's header says it, the run does not repeat it"
    asked = copy.deepcopy(seed_data)
    asked["problem"]["ros2"] = {"joints": ["j1"]}
    (note,) = ros2_notes(asked, ros2_parameters(asked)[0])
    assert note == (
        "ros2: seed_fig3_13_ros2.yaml has no admittance_controller parameters: the stock controller does not run this "
        "seed-law design; run it with the C/C++ controller (synth export --format c or cpp), or design for the stock "
        "controller with law: admittance_controller (the robot's keys were not used)"
    )
    assert ros2_notes(seed_data, text, theirs=tmp_path / "theirs.yaml") == [note], "--ros2-params is not read for it"
    assert ros2_parameters(seed_data, theirs=tmp_path / "missing.yaml")[0] == text


def test_filters_are_transfer_function_chains_of_the_exported_blocks(seed_data, tmp_path):
    r = write_ros2(seed_data, tmp_path, ident="seed")
    _, syn = _params(r.path.read_text(encoding="utf-8"))
    disc = seed_data["discrete"]
    ts = syn["sample_time"]
    assert ts == disc["sample_time"] and syn["method"] == "tustin" and syn["prewarp"] == disc["prewarp"]
    assert (syn["kp"], syn["kd"], syn["velocity"]) == (disc["servo"]["kp"], disc["servo"]["kd"], "measured")
    w = np.array([0.3, 3.0, 50.0, 300.0])
    for chain in ("force_path", "filter", "prefilter"):
        filters = syn[chain]
        assert sorted(filters) == [f"filter{i}" for i in range(1, len(filters) + 1)]
        sos = []
        for i in range(1, len(filters) + 1):
            f = filters[f"filter{i}"]
            assert f["type"] == "filters/TransferFunctionFilterDouble" and f["name"] == f"{chain}_section_{i}"
            a, b = f["params"]["a"], f["params"]["b"]
            assert a[0] == 1.0 and len(a) == len(b) == 3 and all(type(v) is float for v in a + b)
            sos.append(b + a)
        assert sos == disc[chain]["sos"]  # exactly the numbers the runtimes run
        assert_close(sos_response(sos, w, ts), sos_response(disc[chain]["sos"], w, ts), rtol=0.0, what=chain)


def test_q_one_seed_design_is_not_the_stock_controller_either(q_one_data, tmp_path):
    """Q = 1 does not make the seed's law the stock update (its spring acts on the commanded, not the measured,
    position)."""
    r = write_ros2(q_one_data, tmp_path, ident="plain")
    doc, syn = _params(r.path.read_text(encoding="utf-8"))
    assert set(doc) == {"synth_controller"} and r.expressible is False
    assert len(r.reasons) == 1 and "law: admittance_controller" in r.reasons[0]
    assert syn["expressible_as_admittance"] is False


@pytest.mark.parametrize("axis, index", [("x", 0), ("y", 1), ("z", 2)])
def test_contact_axis(seed_data, axis, index):
    text, *_ = ros2_parameters(seed_data, axis=axis)
    assert _params(text)[1]["contact_axis"] == axis


def test_bad_axis_and_missing_discrete_are_refused(seed_data):
    with pytest.raises(DesignError, match=r"contact axis 'rx' is not one of x, y, z; give --axis x, y or z"):
        ros2_parameters(seed_data, axis="rx")
    data = copy.deepcopy(seed_data)
    data["discrete"] = None
    with pytest.raises(DesignError, match=r"has no discrete section"):
        ros2_parameters(data)


def test_an_odd_sample_time_is_the_custom_controller_s_own(seed_data, seed_problem, seed_result):
    data = copy.deepcopy(seed_data)
    data["discrete"] = discrete_section(discrete_for(seed_problem, seed_result.design, sample_time=3e-3))
    text, ok, reasons, rate, exact = ros2_parameters(data)
    assert rate == 333 and exact is False
    assert "update_rate" not in text, "the seed-law file sets no rate of ros2_control's"
    assert _params(text)[1]["sample_time"] == 3e-3


def test_zoh_file_has_no_prewarp(seed_data, seed_problem, seed_result):
    data = copy.deepcopy(seed_data)
    data["discrete"] = discrete_section(discrete_for(seed_problem, seed_result.design, method="zoh"))
    _, syn = _params(ros2_parameters(data)[0])
    assert syn["method"] == "zoh" and "prewarp" not in syn


def test_hostile_name_cannot_break_the_file(seed_data):
    data = copy.deepcopy(seed_data)
    name = 'x"; exit(1); //\nadmittance_controller: {ros__parameters: {update_rate: 1}}\n# \u2603'
    data["problem"]["name"] = name
    text, *_ = ros2_parameters(data)
    doc, syn = _params(text)
    assert syn["problem"] == name and set(doc) == {"synth_controller"}
    stock = copy.deepcopy(data)
    stock["law"] = "admittance_controller"
    stock["admittance"] = {"mass": 2.0, "damping_ratio": 0.7, "stiffness": 1000.0, "filter_coefficient": 1.0}
    stock["problem"]["ros2"] = {"joints": [name, "y", "on"]}
    params = controller_parameters(read_parameters(ros2_parameters(stock)[0]))[1]
    assert params["joints"] == [name, "y", "on"], "strings stay strings (ROS 2 reads a bare y or on as a boolean)"


@pytest.mark.parametrize(
    "x, text",
    [
        (1.0, "1.0"),
        (1e-05, "1.0e-05"),
        (2.5e-05, "2.5e-05"),
        (200.0, "200.0"),
        (1e16, "1.0e+16"),
        (-0.7, "-0.7"),
        (0.0, "0.0"),
    ],
)
def test_floats_have_a_decimal_point_and_read_back(x, text):
    assert ros2_float(x) == text
    assert yaml.safe_load(f"v: {text}")["v"] == x and type(yaml.safe_load(f"v: {text}")["v"]) is float


def test_non_finite_value_is_refused():
    with pytest.raises(DesignError, match=r"value nan is not finite; it cannot be a ROS 2 parameter"):
        ros2_float(float("nan"))
