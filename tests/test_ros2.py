"""The ROS 2 parameter file: admittance_controller keys and types, honesty about what it cannot express, the filters."""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import pytest
import yaml
from conftest import assert_close, read_json

from synth.controller.file import discrete_for, discrete_section
from synth.errors import DesignError
from synth.export.ros2 import ros2_float, ros2_parameters, write_ros2
from synth.model.discretise import sos_response
from synth.model.loop import Design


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
    return doc, doc["admittance_controller"]["ros__parameters"], doc["synth_controller"]["ros__parameters"]


def _check_types(adm):
    assert isinstance(adm["update_rate"], int) and not isinstance(adm["update_rate"], bool)
    a = adm["admittance"]
    assert set(a) == {"selected_axes", "mass", "damping_ratio", "stiffness", "joint_damping"}
    assert type(a["joint_damping"]) is float and a["joint_damping"] == 0.0
    assert type(adm["ft_sensor"]["filter_coefficient"]) is float
    assert len(a["selected_axes"]) == 6 and all(isinstance(v, bool) for v in a["selected_axes"])
    for key in ("mass", "damping_ratio", "stiffness"):
        assert len(a[key]) == 6 and all(type(v) is float for v in a[key]), key


def test_seed_file_loads_with_the_expected_keys_and_types(tmp_path, seed_data, seed_problem):
    r = write_ros2(seed_data, tmp_path, ident="seed_fig3_13")
    assert r.path.name == "seed_fig3_13_ros2.yaml"
    text = r.path.read_text(encoding="utf-8")
    doc, adm, syn = _params(text)
    assert set(doc) == {"admittance_controller", "synth_controller"}
    _check_types(adm)
    d = seed_problem.desired
    a = adm["admittance"]
    assert adm["update_rate"] == 1000
    assert a["selected_axes"] == [False, False, True, False, False, False]
    assert a["mass"][2] == d.mass and a["stiffness"][2] == d.stiffness
    assert_close(a["damping_ratio"][2], d.damping / (2 * math.sqrt(d.mass * d.stiffness)), rtol=1e-15, what="damping ratio")
    assert a["damping_ratio"][2] == pytest.approx(0.7)
    assert adm["ft_sensor"]["filter_coefficient"] == 1.0, "no runtime.force_filter: the wrench passes unsmoothed, as the design assumes"
    assert "# no joint damping: the design's impedance holds all the damping it assumes" in text
    # every double parameter in the file has a decimal point
    for line in text.splitlines():
        if re.match(r"\s*(mass|damping_ratio|stiffness|a|b|kp|kd|sample_time|prewarp|joint_damping|filter_coefficient):", line):
            for tok in re.findall(r"[-+0-9.eE]+", line.split(":", 1)[1]):
                assert "." in tok, f"float without a decimal point in {line!r}"


def test_q_not_one_is_said_plainly(seed_data, tmp_path):
    r = write_ros2(seed_data, tmp_path, ident="seed")
    text = r.path.read_text(encoding="utf-8")
    _, _, syn = _params(text)
    assert r.expressible is False and r.reasons
    assert "# NOT EXPRESSIBLE as ros2_control's admittance_controller:" in text
    assert syn["expressible_as_admittance"] is False
    assert "the filter Q(s) is not 1" in syn["not_expressible_because"]


def test_filters_are_transfer_function_chains_of_the_exported_blocks(seed_data, tmp_path):
    r = write_ros2(seed_data, tmp_path, ident="seed")
    _, _, syn = _params(r.path.read_text(encoding="utf-8"))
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


def test_q_one_is_expressible(q_one_data, tmp_path):
    r = write_ros2(q_one_data, tmp_path, ident="plain")
    text = r.path.read_text(encoding="utf-8")
    _, adm, syn = _params(text)
    _check_types(adm)
    assert r.expressible is True and r.reasons == ()
    assert "NOT EXPRESSIBLE" not in text and syn["expressible_as_admittance"] is True
    assert syn["not_expressible_because"] == ""


@pytest.mark.parametrize("axis, index", [("x", 0), ("y", 1), ("z", 2)])
def test_contact_axis(seed_data, axis, index):
    text, *_ = ros2_parameters(seed_data, axis=axis)
    _, adm, syn = _params(text)
    assert adm["admittance"]["selected_axes"] == [i == index for i in range(6)]
    assert syn["contact_axis"] == axis


def test_bad_axis_and_missing_discrete_are_refused(seed_data):
    with pytest.raises(DesignError, match=r"contact axis 'rx' is not one of x, y, z; give --axis x, y or z"):
        ros2_parameters(seed_data, axis="rx")
    data = copy.deepcopy(seed_data)
    data["discrete"] = None
    with pytest.raises(DesignError, match=r"has no discrete section"):
        ros2_parameters(data)


def test_update_rate_of_an_odd_sample_time_is_rounded_and_said(seed_data, seed_problem, seed_result):
    data = copy.deepcopy(seed_data)
    data["discrete"] = discrete_section(discrete_for(seed_problem, seed_result.design, sample_time=3e-3))
    text, ok, reasons, rate, exact = ros2_parameters(data)
    assert rate == 333 and exact is False
    assert "rounded to 333" in text
    assert _params(text)[1]["update_rate"] == 333


def test_zoh_file_has_no_prewarp(seed_data, seed_problem, seed_result):
    data = copy.deepcopy(seed_data)
    data["discrete"] = discrete_section(discrete_for(seed_problem, seed_result.design, method="zoh"))
    _, _, syn = _params(ros2_parameters(data)[0])
    assert syn["method"] == "zoh" and "prewarp" not in syn


def test_hostile_name_cannot_break_the_file(seed_data):
    data = copy.deepcopy(seed_data)
    name = 'x"; exit(1); //\nadmittance_controller: {ros__parameters: {update_rate: 1}}\n# \u2603'
    data["problem"]["name"] = name
    text, *_ = ros2_parameters(data)
    doc, adm, syn = _params(text)
    assert syn["problem"] == name and adm["update_rate"] == 1000
    assert set(doc) == {"admittance_controller", "synth_controller"}


@pytest.mark.parametrize("x, text", [(1.0, "1.0"), (1e-05, "1.0e-05"), (2.5e-05, "2.5e-05"), (200.0, "200.0"), (1e16, "1.0e+16"), (-0.7, "-0.7"), (0.0, "0.0")])
def test_floats_have_a_decimal_point_and_read_back(x, text):
    assert ros2_float(x) == text
    assert yaml.safe_load(f"v: {text}")["v"] == x and type(yaml.safe_load(f"v: {text}")["v"]) is float


def test_non_finite_value_is_refused():
    with pytest.raises(DesignError, match=r"value nan is not finite; it cannot be a ROS 2 parameter"):
        ros2_float(float("nan"))
