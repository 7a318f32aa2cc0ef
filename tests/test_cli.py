"""``synth run`` end to end: exit status 2 with a one-line message and nothing
written for every bad input, 3 with a diagnosis for the ruled-out problem, 0 and a
complete ``controller.json`` for the seed.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import (
    BAD_INPUTS,
    RULED_OUT,
    SEED,
    SEED_FORCE,
    RefPlant,
    assert_close,
    assert_one_line_error,
    bad_input_text,
    read_json,
    ref_closed_form,
    ref_q,
    run_cli,
)

from synth import load_problem

PREFIX = "synth: error: "


def nothing_written(folder: Path) -> bool:
    return not folder.exists() or not any(folder.rglob("*"))


@pytest.mark.parametrize("case", BAD_INPUTS, ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_exit_2_one_line_nothing_written(case, tmp_path):
    _, _, where, fix = case
    path = tmp_path / "problem.yaml"
    path.write_text(bad_input_text(case), encoding="utf-8")
    out = tmp_path / "out"
    code, stdout, stderr = run_cli("run", path, "--out", out)
    assert code == 2, (code, stderr)
    line = assert_one_line_error(stderr)
    msg = line.removeprefix(PREFIX)
    assert re.search(where, msg), f"{where!r} not in {msg!r}"
    assert re.search(fix, msg), f"{fix!r} not in {msg!r}"
    assert stdout == ""
    assert nothing_written(out)


@pytest.mark.parametrize(
    "case", [c for c in BAD_INPUTS if c[0] in ("unknown-key", "band-below-grid", "not-yaml")], ids=lambda c: c[0]
)
def test_bad_input_default_out_writes_nothing(case, tmp_path, monkeypatch):
    path = tmp_path / "problem.yaml"
    path.write_text(bad_input_text(case), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    code, _, stderr = run_cli("run", "problem.yaml")
    assert code == 2
    assert_one_line_error(stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["problem.yaml"]


def test_missing_problem_file(tmp_path):
    code, _, stderr = run_cli("run", tmp_path / "absent.yaml", "--out", tmp_path / "out")
    assert code == 2
    assert_one_line_error(stderr, r"absent\.yaml: no such file", r"check the path")
    assert nothing_written(tmp_path / "out")


@pytest.mark.parametrize(
    "argv", [["run"], ["frobnicate"], ["run", "a.yaml", "--starts", "many"]]
)  # a bare synth: the usage (test_cli_behaviour)
def test_usage_errors_exit_2_one_line(argv):
    code, _, stderr = run_cli(*argv)
    assert code == 2
    assert_one_line_error(stderr)


def test_bad_input_in_a_real_process(tmp_path):
    path = tmp_path / "problem.yaml"
    case = next(c for c in BAD_INPUTS if c[0] == "negative-mode-stiffness")
    path.write_text(bad_input_text(case), encoding="utf-8")
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    runs = [[sys.executable, "-m", "synth"]]
    script = Path(sys.executable).with_name("synth")
    if script.exists():
        runs.append([str(script)])
    for cmd in runs:
        proc = subprocess.run(
            [*cmd, "run", str(path), "--out", str(out)],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env=env,
            timeout=120,
        )
        assert proc.returncode == 2, proc.stderr
        assert_one_line_error(
            proc.stderr, r"base\.scenarios\[0\]\.modes\[0\]\.stiffness: .*greater than 0", r"use a value in that range"
        )
        assert proc.stdout == ""
        assert nothing_written(out)


# ---- the ruled-out problem ------------------------------------------------------------------------


def bound_peak(problem, alpha: float, w: np.ndarray) -> float:
    """max over w of gamma |B G_b| (the position scheme's delta/c), from docs/theory.md directly."""
    ref = RefPlant.of(problem)
    s = 1j * w
    gs = alpha * ref.m / ref.md * (ref.bd * s + ref.kd)
    b = 1.0 / (1.0 / gs + 1.0 / (ref.m * s**2))
    worst = max(
        np.max(np.abs(b * sum(1.0 / (mb * s**2 + bb * s + kb) for mb, bb, kb in modes))) for modes in ref.scenarios
    )
    return ref.gamma * float(worst)


def test_ruled_out_problem_exit_3_with_band_and_alpha(tmp_path):
    out = tmp_path / "out"
    code, stdout, stderr = run_cli("run", RULED_OUT, "--out", out)
    assert code == 3, stderr
    assert "Traceback" not in stderr
    data = read_json(out / "controller.json")
    assert data["status"] == "infeasible"
    assert data["diagnosis"] and all(line in stdout for line in data["diagnosis"])
    diag = " ".join(data["diagnosis"])
    m = re.search(r"\(3\.55\).*\[([0-9.e+-]+), ([0-9.e+-]+)\] rad/s", diag)
    assert m, diag
    lo, hi = float(m.group(1)), float(m.group(2))
    problem = load_problem(RULED_OUT)
    mode = problem.base.scenarios[0].modes[0]
    assert lo < mode.natural_frequency < hi < 2 * lo
    assert re.search(r"alpha = 20\b", diag), diag
    below = float(re.search(r"alpha <= ([0-9.e+-]+)", diag).group(1))
    assert 0 < below < problem.servo.alpha.min
    # the claims, re-checked from the equations: the bound is >= 1 inside the band at the
    # smallest allowed alpha, drops below 1 at the stated alpha and not much above it
    w_band = np.geomspace(lo, hi, 2001)
    assert bound_peak(problem, 20.0, w_band) >= 1.0
    assert bound_peak(problem, 20.0, np.geomspace(0.1, lo * 0.95, 4001)) < 1.0
    assert bound_peak(problem, 20.0, np.geomspace(hi * 1.05, 1e6, 4001)) < 1.0
    w = np.geomspace(1e-2, 1e6, 80001)
    assert bound_peak(problem, below, w) < 1.0
    assert bound_peak(problem, below * 1.01, w) >= 1.0


# ---- the seed, end to end ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def seed_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("seed-cli") / "out"
    code, stdout, stderr = run_cli("run", SEED, "--out", out)
    return code, stdout, stderr, out


def test_seed_run_exit_0(seed_run):
    code, stdout, stderr, out = seed_run
    assert code == 0, stderr
    assert "Traceback" not in stderr
    assert re.search(
        r"^status\s+verified: continuous criteria \(stability, no crossing, \(3\.55\), "
        r"realisable blocks\); sampled loop at 1 ms holds walls 1e2-2\.5e4 N/m "
        r"\(required 1e2-1e3 N/m, up to experiment\.wall_stiffness by default: held\)$",
        stdout,
        re.M,
    )
    assert re.search(r"^J\s+\S+", stdout, re.M) and re.search(r"^worst \(3\.55\) ratio\s+0\.9\d*", stdout, re.M)
    assert re.search(r"^time\s+[0-9.]+ s$", stdout, re.M)
    assert f"wrote {out / 'controller.json'}" in stdout


def test_seed_controller_json(seed_run):
    *_, out = seed_run
    data = read_json(out / "controller.json")
    for key in ("status", "problem", "servo", "filter", "prefilter", "objective", "robustness", "nyquist"):
        assert key in data, key
    assert data["status"] == "verified"
    problem = load_problem(SEED)
    assert load_problem(data["problem"]) == problem
    sv = data["servo"]
    assert {"alpha", "kp", "kd"} <= set(sv)
    m, md = problem.manipulator.mass, problem.desired.mass
    assert_close(
        [sv["kp"], sv["kd"]],
        [sv["alpha"] * m / md * problem.desired.stiffness, sv["alpha"] * m / md * problem.desired.damping],
        rtol=1e-12,
        what="servo of eq. 3.57",
    )
    assert problem.servo.alpha.min * (1 - 1e-12) <= sv["alpha"] <= problem.servo.alpha.max * (1 + 1e-12)
    f = data["filter"]
    assert {"num", "den", "sections"} <= set(f)
    assert len(f["sections"]) == problem.filter.sections
    num, den = np.array([1.0]), np.array([1.0])
    for sec in f["sections"]:
        assert problem.filter.tau.min * (1 - 1e-9) <= sec["tau1"] <= sec["tau2"] <= problem.filter.tau.max * (1 + 1e-9)
        num, den = np.polymul(num, [sec["tau1"], 1.0]), np.polymul(den, [sec["tau2"], 1.0])
    assert_close(f["num"], num, rtol=1e-12, what="Q numerator")
    assert_close(f["den"], den, rtol=1e-12, what="Q denominator")
    # prefilter G_f = (1 + G_s G_m)/(G_s G_m) G_d / Q - 1/G_s
    w = np.logspace(-2, 4, 61)
    s = 1j * w
    gs = sv["kd"] * s + sv["kp"]
    gm = 1.0 / (m * s**2)
    gd = 1.0 / (md * s**2 + problem.desired.damping * s + problem.desired.stiffness)
    q = np.polyval(f["num"], s) / np.polyval(f["den"], s)
    gf = np.polyval(data["prefilter"]["num"], s) / np.polyval(data["prefilter"]["den"], s)
    assert_close(gf, (1 + gs * gm) / (gs * gm) * gd / q - 1 / gs, rtol=1e-9, what="prefilter G_f")
    # objective: value and band, value recomputed from the reference model
    obj = data["objective"]
    assert obj["band"] == [0.1, 10.0]
    grid = np.logspace(math.log10(problem.grid.w_min), math.log10(problem.grid.w_max), problem.grid.points)
    band = grid[(grid >= 0.1 * (1 - 1e-12)) & (grid <= 10.0 * (1 + 1e-12))]
    ref = RefPlant.of(problem)
    from conftest import design_from_json

    design = design_from_json(data)
    _, _, t = ref_closed_form(ref, ref.scenarios[0], design, band)
    gdb = 1.0 / (md * (1j * band) ** 2 + problem.desired.damping * 1j * band + problem.desired.stiffness)
    assert_close(obj["value"], np.mean(np.abs(t / gdb - 1.0) ** 2), rtol=1e-9, what="J")
    rob = data["robustness"]
    assert 0 < rob["max_ratio"] < 1.0 and 0.1 <= rob["at_frequency"] <= 1e4 and rob["method"]
    assert data["nyquist"] == []


def test_seed_run_in_a_real_process_is_byte_identical(seed_run, tmp_path):
    """The console entry point in a fresh process: exit 0 and the same bytes as in-process."""
    *_, out = seed_run
    out2 = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "synth", "run", str(SEED), "--out", str(out2)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert (out2 / "controller.json").read_bytes() == (out / "controller.json").read_bytes()


def test_default_out_dir_is_results_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, stdout, stderr = run_cli("run", SEED_FORCE)
    assert code == 0, stderr
    data = read_json(tmp_path / "results" / "seed-force" / "controller.json")
    assert data["status"] == "verified" and data["servo"] is None
    assert data["prefilter"]["num"] and data["prefilter"]["den"]
    # force scheme: the feed-forward (m/m_d)/Q - 1
    s = 1j * np.logspace(-1, 3, 21)
    q = ref_q([((sec["tau1"], 1.0), (sec["tau2"], 1.0)) for sec in data["filter"]["sections"]], s)
    ff = np.polyval(data["prefilter"]["num"], s) / np.polyval(data["prefilter"]["den"], s)
    assert_close(ff, 10.0 / 1.0 / q - 1.0, rtol=1e-9, what="force feed-forward")


def test_unwritable_out_dir_exit_2_one_line(tmp_path):
    blocker = tmp_path / "file.txt"
    blocker.write_text("not a folder", encoding="utf-8")
    code, stdout, stderr = run_cli("run", SEED_FORCE, "--out", blocker / "out")
    assert code == 2
    assert_one_line_error(
        stderr, r"file\.txt/out/controller\.json: cannot be written", r"choose a writable --out folder"
    )
    assert blocker.read_text(encoding="utf-8") == "not a folder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]


@pytest.mark.parametrize("pose", ["-1.2042,1.2", "0.3,-0.6,1.2"])
def test_a_pose_with_a_leading_minus_sign_is_the_value_of_pose(pose):
    from synth.cli import _values_joined, build_parser

    args = build_parser().parse_args(
        _values_joined(["simulate", "c.json", "--engine", "mujoco", "--pose", pose, "--duration", "1"])
    )
    assert args.pose == pose and args.duration == 1.0
