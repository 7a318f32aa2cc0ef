"""A runtime that fails safe: limits, the force filter, the NaN/inf guard, the sign of ``f_e``.

The Python runtime and the exported C code are run on the same inputs, NaNs and
overflows among them, and must give the same commands and fault flags bit for bit;
each property is checked against a route that does not use the runtime's own code
(``scipy.signal.lfilter`` for the force filter, the static equilibrium of the law for
the sign). Forces in N, times in s.
"""

from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest
from conftest import SEED, read_json, run_cli, seed_dict, write_yaml

from synth.export.runtime import (
    FAULT_INPUT,
    FAULT_NUMERIC,
    LIMITED_OUTPUT,
    LIMITED_RATE,
    Controller,
)
from synth.model.design import Design
from synth.model.plant import plant_of
from synth.problem.spec import load_problem

GCC = shutil.which("gcc")
TS = 1e-3
TAUS = [(0.001, 0.0278854)]


@pytest.fixture(scope="module")
def plant():
    return plant_of(load_problem(SEED))


def _ctrl(plant, **kw) -> Controller:
    return Controller.from_design(plant, Design.from_alpha(plant, 20.0, TAUS), sample_time=TS, **kw)


def _inputs(n: int = 2400, seed: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    f_e = -5.0 + 20.0 * np.sin(0.004 * k) + 3.0 * rng.standard_normal(n)
    f_e[400:420] = -1e3  # an impact
    x_rel = 1e-3 * np.sin(0.01 * k)
    v_rel = 1e-2 * np.cos(0.01 * k)
    x_set = np.where(k < n // 3, 0.0, 5e-3)
    return np.column_stack([f_e, x_rel, v_rel, x_set])


def _run(ctrl: Controller, rows, reset_at: int | None = None):
    ctrl.reset()
    out, faults, limited = [], [], []
    for k, row in enumerate(rows):
        if k == reset_at:
            ctrl.reset()
        out.append(ctrl.step(*row))
        faults.append(ctrl.fault)
        limited.append(ctrl.limited)
    return np.array(out), np.array(faults), np.array(limited)


# ---- the NaN/inf guard ---------------------------------------------------------------------------------


@pytest.mark.parametrize("which", range(4), ids=["f_e", "x_rel", "v_rel", "x_set"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_a_bad_sample_holds_the_last_good_command_until_reset(plant, which, bad):
    rows = _inputs(600)
    rows[300, which] = bad
    ctrl = _ctrl(plant)
    out, faults, _ = _run(ctrl, rows[:300])
    last, state = out[-1], ctrl.state
    held = [ctrl.step(*row) for row in rows[300:]]
    assert held == [last] * 300, "every command after the bad sample is the last good one"
    assert ctrl.fault == FAULT_INPUT and ctrl.state == state and all(map(math.isfinite, ctrl.state))
    ctrl.reset()
    assert ctrl.fault == 0
    again, _, _ = _run(_ctrl(plant), rows[301:])
    assert [ctrl.step(*row) for row in rows[301:]] == list(again), "after reset it runs like a new controller"


def test_a_huge_finite_input_is_a_numeric_fault_not_an_inf(plant):
    ctrl = _ctrl(plant)
    good = ctrl.step(-1.0, 0.0, 0.0)
    assert ctrl.step(1e308, 0.0, 0.0) == good and ctrl.fault == FAULT_NUMERIC
    assert all(map(math.isfinite, ctrl.state))
    assert ctrl.step(-1.0, 0.0, 0.0) == good


# ---- output and rate limits ----------------------------------------------------------------------------


def test_limits_bound_the_command_and_change_nothing_when_not_reached(plant):
    limit, rate = 1.2e4, 2.0e6
    rows = _inputs()
    free, _, _ = _run(_ctrl(plant), rows)
    assert np.max(np.abs(free)) > 1e5, "the unlimited command of the impact is large"
    out, faults, limited = _run(_ctrl(plant, output_limit=limit, rate_limit=rate), rows)
    assert np.all(np.abs(out) <= limit) and not faults.any()
    steps = np.abs(np.diff(np.concatenate([[0.0], out])))
    assert np.all(steps <= rate * TS * (1 + 1e-12))
    assert (limited & LIMITED_OUTPUT).any() and (limited & LIMITED_RATE).any()
    # where neither limit acted, the command is the unlimited law's (the filter states never see the limits)
    quiet = limited == 0
    assert quiet.sum() > 1000
    assert np.array_equal(out[quiet], free[quiet])


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_limits_that_cannot_be_used_are_refused(plant, value):
    from synth.errors import DesignError

    for key in ("output_limit", "rate_limit", "force_filter"):
        with pytest.raises(DesignError, match=rf"{key} = .* is not a positive finite number"):
            _ctrl(plant, **{key: value})


# ---- the force filter ------------------------------------------------------------------------------------


def test_force_filter_is_exponential_smoothing_before_h(plant):
    import scipy.signal as sg

    c = 0.05
    rows = _inputs()
    smoothed = sg.lfilter([c], [1.0, c - 1.0], rows[:, 0])  # f[k] = (1 - c) f[k-1] + c F_e[k], from rest
    want, _, _ = _run(_ctrl(plant), np.column_stack([smoothed, rows[:, 1:]]))
    got, _, _ = _run(_ctrl(plant, force_filter=c), rows)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * np.max(np.abs(want)))
    plain, _, _ = _run(_ctrl(plant, force_filter=1.0), rows)
    free, _, _ = _run(_ctrl(plant), rows)
    np.testing.assert_allclose(
        plain, free, rtol=0.0, atol=1e-12 * np.max(np.abs(free)), err_msg="c = 1 passes the force through (to rounding)"
    )


# ---- the sign of f_e -------------------------------------------------------------------------------------


def test_a_push_of_the_expected_sign_makes_the_arm_yield_as_the_law_says(plant):
    """A wall pushing the tool back is ``f_e < 0``: the law's equilibrium is ``x = x_set + f_e / k_d``.

    With ``f_e = -1 N`` held and the arm at ``x_rel = x_set - 1/k_d`` (yielded toward
    the robot by the desired compliance), the command settles to ``+1 N = -f_e``: the
    actuator balances the push, ``m s^2 X = F + F_e = 0``. Pushed the other way round
    the balance would need the arm to move into the wall.
    """
    ctrl = _ctrl(plant)
    kd_desired = load_problem(SEED).desired.stiffness
    x_set = 0.002
    for _ in range(60000):  # G_d decays as exp(-0.7 t): 60 s
        u = ctrl.step(-1.0, x_set - 1.0 / kd_desired, 0.0, x_set)
    assert u == pytest.approx(1.0, rel=1e-7)
    ctrl.reset()
    for _ in range(60000):  # G_d decays as exp(-0.7 t): 60 s
        u = ctrl.step(-1.0, x_set, 0.0, x_set)
    assert u < -1.0, "held at the set-point, a push makes the command pull back (yield), not push harder"


# ---- C equals Python, faults and limits included ---------------------------------------------------------

DRIVER = r"""
#include <stdio.h>
#include "{p}.h"

int main(int argc, char **argv)
{{
    {p} c;
    double f, x, v, s, u;
    long k = 0;
    FILE *in;
    if (argc != 2) return 2;
    in = fopen(argv[1], "r");
    if (!in) return 2;
    {p}_init(&c);
    while (fscanf(in, "%lf %lf %lf %lf", &f, &x, &v, &s) == 4) {{
        if (k == 1700) {p}_reset(&c);
        u = {p}_step(&c, f, x, v, s);
        printf("%.17g %d %d\n", u, c.fault, c.limited);
        ++k;
    }}
    fclose(in);
    return 0;
}}
"""


@pytest.mark.skipif(GCC is None, reason="gcc is not installed")
@pytest.mark.parametrize(
    "kw", [{}, {"output_limit": 40.0, "rate_limit": 2.0e4, "force_filter": 0.05}], ids=["plain", "limits-and-filter"]
)
def test_c_equals_python_bit_for_bit_with_faults_and_limits(plant, tmp_path, kw):
    from synth.export.c_code import write_c

    ctrl = _ctrl(plant, **kw)
    rows = _inputs()
    rows[900, 0] = math.nan
    rows[1200, 0] = 1e308
    h, c = write_c(ctrl, tmp_path, problem_name="safety", status="verified", settings="test")
    (tmp_path / "driver.c").write_text(DRIVER.format(p=h.stem), encoding="utf-8")
    exe = tmp_path / "driver"
    build = subprocess.run(
        [
            GCC,
            "-std=c99",
            "-pedantic",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-O2",
            "-o",
            str(exe),
            str(c),
            str(tmp_path / "driver.c"),
        ],
        capture_output=True,
        text=True,
    )
    assert build.returncode == 0, build.stderr
    data = tmp_path / "in.txt"
    data.write_text("\n".join(" ".join(repr(float(v)) for v in row) for row in rows) + "\n", encoding="utf-8")
    run = subprocess.run([str(exe), str(data)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    got = np.array([[float(t) for t in line.split()] for line in run.stdout.splitlines()])
    out, faults, limited = _run(ctrl, rows, reset_at=1700)
    assert got.shape == (len(rows), 3)
    assert np.array_equal(got[:, 0], out), "C and Python commands differ"
    assert np.array_equal(got[:, 1], faults) and np.array_equal(got[:, 2], limited)
    assert faults[900] == FAULT_INPUT and np.all(out[900:1700] == out[899]) and faults[1700] == 0


# ---- the exports carry the limits and the filter; simulate applies them ----------------------------------


@pytest.fixture(scope="module")
def limited_set(tmp_path_factory):
    d = seed_dict()
    d["name"] = "limited"
    d["runtime"] = {"output_limit": 40.0, "rate_limit": 2.0e4, "force_filter": {"coefficient": 1.0}}
    tmp = tmp_path_factory.mktemp("limited")
    code, out, err = run_cli("run", write_yaml(tmp / "p.yaml", d), "--out", tmp / "out")
    assert code == 0, out + err
    return tmp / "out", out


def test_exports_carry_the_limits_and_the_filter(limited_set):
    import yaml

    folder, stdout = limited_set
    data = read_json(folder / "controller.json")
    disc = data["discrete"]
    assert disc["output_limit"] == 40.0 and disc["rate_limit"] == 2.0e4 and disc["force_filter"] == {"coefficient": 1.0}
    ctrl = Controller.from_json(folder / "controller.json")
    assert (ctrl.output_limit, ctrl.rate_limit, ctrl.force_filter) == (40.0, 2.0e4, 1.0)
    header = (folder / "limited_controller.h").read_text(encoding="utf-8")
    assert (
        "#define LIMITED_CONTROLLER_OUTPUT_LIMIT 40.0" in header
        and "#define LIMITED_CONTROLLER_RATE_STEP 20.0" in header
    )
    prose = " ".join(line.lstrip(" *") for line in header.splitlines())  # the comment as one text, however wrapped
    assert (
        "pushes back, so f_e is negative" in prose
        and "push the tool back toward the robot by hand; f_e on the contact axis must read negative" in prose
    )
    ros = yaml.safe_load((folder / "limited_ros2.yaml").read_text(encoding="utf-8"))
    syn = ros["synth_controller"]["ros__parameters"]
    assert syn["force_filter_coefficient"] == 1.0 and syn["output_limit"] == 40.0 and "admittance_controller" not in ros
    assert (
        "the sampled check is linear: it assumes the command never reaches "
        "the runtime's output_limit 40 N and rate_limit 20000 N/s"
    ) in run_cli("verify", folder / "controller.json")[1]
    assert "if the output and rate limits are not reached" in stdout


def test_filter_coefficient_is_written_into_every_export(tmp_path):
    """The smoothing coefficient reaches controller.json, the C header and the ROS 2 file.

    The continuous criteria judge the idealised law and the sampled loop the smoothing
    exactly (docs/search.md), so the design is verified when that loop, filter and all,
    holds the required walls; its runtime files are written as verified.
    """
    import yaml

    from synth import synthesize

    d = seed_dict()
    d["name"] = "filtered"
    d["grid"]["points"] = 400
    d["runtime"] = {"force_filter": {"coefficient": 0.5}, "wall_range": [1.0e2, 1.0e3]}
    result = synthesize(load_problem(d))
    assert result.status == "verified", result.diagnosis
    assert result.sampled.required_holds and result.sampled.required == (1.0e2, 1.0e3)
    result.to_json(tmp_path / "in" / "controller.json")
    code, _, err = run_cli("export", tmp_path / "in" / "controller.json", "--out", tmp_path / "out")
    assert code == 0, err
    data = read_json(tmp_path / "out" / "controller.json")
    assert data["discrete"]["force_filter"] == {"coefficient": 0.5}
    ros = yaml.safe_load((tmp_path / "out" / "filtered_ros2.yaml").read_text(encoding="utf-8"))
    assert (
        ros["synth_controller"]["ros__parameters"]["force_filter_coefficient"] == 0.5
        and "admittance_controller" not in ros
    )
    header = (tmp_path / "out" / "filtered_controller.h").read_text(encoding="utf-8")
    assert "c = 0.5" in header and "NOT VERIFIED" not in header


def test_simulate_applies_the_limits(plant):
    from synth.problem.spec import Experiment
    from synth.simulate.contact import simulate

    d = seed_dict()
    d["runtime"] = {"output_limit": 5.0, "rate_limit": 500.0}
    problem = load_problem(d)
    design = Design.from_alpha(plant, 20.0, TAUS)
    exp = Experiment(duration=1.5, step_time=0.5, step=0.05)
    free = simulate(load_problem(seed_dict()), design, sampled=True, experiment=exp)
    assert np.max(np.abs(free.series["command"])) > 10.0
    for runtime in (False, True):
        sim = simulate(problem, design, sampled=True, runtime=runtime, experiment=exp)
        cmd = sim.series["command"]
        assert np.max(np.abs(cmd)) <= 5.0
        assert np.max(np.abs(np.diff(cmd))) <= 500.0 * TS * (1 + 1e-9)
        assert sim.summary["limits"] == {"output_limit": 5.0, "rate_limit": 500.0}
