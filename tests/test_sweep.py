"""``synth sweep``: grid keys, one row a point equal to the single run, resume after SIGKILL, bad keys."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from conftest import SEED, run_cli

from synth.errors import ProblemError
from synth.problem.spec import read_yaml
from synth.studies.sweep import _batches, grid, parse_axis, point_dir, point_problem, run_point

pytest.importorskip("distributed")

#: 8 points; alpha = 15, 20 and 25 hold, alpha = 30 is ruled out by the bound
SET = ("--set", "servo.alpha=15:30:4", "--set", "filter.tau.max=log:1:10:2")
N_POINTS = 8


def rows_without_seconds(path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    col = rows[0].index("seconds")
    return [r[:col] + r[col + 1 :] for r in rows]


@pytest.fixture(scope="module")
def full_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "full"
    code, stdout, stderr = run_cli("sweep", SEED, *SET, "--out", out, "--workers", "2", "--json")
    assert code == 0, stderr
    return out, json.loads(stdout)


def test_axes_linear_and_log():
    a = parse_axis("base.scenarios[0].modes[0].stiffness=log:1e3:1e5:3")
    assert a.path == ("base", "scenarios", 0, "modes", 0, "stiffness")
    np.testing.assert_allclose(a.values, [1e3, 1e4, 1e5], rtol=1e-15)
    assert parse_axis("servo.alpha=20:100:5").values == (20.0, 40.0, 60.0, 80.0, 100.0)
    assert parse_axis("runtime.sample_time=1e-3:1e-3:1").values == (1e-3,)
    axes = (parse_axis("servo.alpha=1:2:2"), parse_axis("filter.tau.max=3:5:3"))
    assert grid(axes) == [(1, 3), (1, 4), (1, 5), (2, 3), (2, 4), (2, 5)]
    data = point_problem(read_yaml(SEED), (a, parse_axis("runtime.sample_time=1e-4:1e-4:1")), (2e4, 1e-4))
    assert data["base"]["scenarios"][0]["modes"][0]["stiffness"] == 2e4
    assert data["runtime"] == {"sample_time": 1e-4}
    assert read_yaml(SEED)["base"]["scenarios"][0]["modes"][0]["stiffness"] == 37500.0


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("servo.alpha", r"--set: 'servo.alpha' has no KEY="),
        ("servo.alpha=1:2", r"--set servo.alpha: '1:2' is not LO:HI:N"),
        ("servo.alpha=log:0:2:3", r"needs finite LO, HI \(> 0 with log\)"),
        ("servo.alpha=1:2:0", r"N >= 1"),
        ("servo..alpha=1:2:2", r"'' is not a key name"),
    ],
)
def test_bad_axis_specs(spec, match):
    with pytest.raises(ProblemError, match=match):
        parse_axis(spec)


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("servo.alfa=1:2:2", r"servo\.alfa.*unknown key|alfa"),
        (
            "base.scenarios[3].modes[0].stiffness=1:2:2",
            r"base\.scenarios\[3\] does not exist \(base\.scenarios has 1 entries\)",
        ),
        ("name.first=1:2:2", r"name is a str, not a mapping"),
        ("filter.tau.max=log:1e-9:1:2", r"at filter\.tau\.max=1e-09: filter\.tau"),
        ("servo.alpha=1:2", r"is not LO:HI:N"),
    ],
)
def test_bad_keys_exit_2_one_line_nothing_written(spec, match, tmp_path):
    out = tmp_path / "out"
    code, _, stderr = run_cli("sweep", SEED, "--set", spec, "--out", out)
    assert code == 2
    assert stderr.startswith("synth: error: --set") and stderr.count("\n") == 1
    assert re.search(match, stderr), stderr
    assert not out.exists()


def test_a_failed_point_is_a_row_with_its_error():
    outcome = run_point({"name": "broken", "scheme": "position"})
    assert outcome["status"] == "error" and outcome["controller"] is None
    assert outcome["error"].startswith("ProblemError: ")


@pytest.mark.slow
def test_sweep_rows_equal_single_runs_bit_for_bit(full_sweep, tmp_path):
    out, summary = full_sweep
    assert summary["points"] == N_POINTS and summary["skipped"] == 0 and summary["error"] == 0
    assert summary["verified"] >= 2 and summary["infeasible"] >= 2
    rows = rows_without_seconds(out / "sweep.csv")
    assert rows[0] == ["servo.alpha", "filter.tau.max", "status", "J", "ratio", "wall_max", "error"]
    axes = (parse_axis(SET[1]), parse_axis(SET[3]))
    assert [tuple(float(v) for v in r[:2]) for r in rows[1:]] == grid(axes)
    base = read_yaml(SEED)
    for index in (0, 3, 6):  # alpha 15 (tau max 1 s), alpha 20 (10 s), alpha 30 (ruled out)
        values = grid(axes)[index]
        problem = tmp_path / f"point{index}.yaml"
        problem.write_text(yaml.safe_dump(point_problem(base, axes, values)))
        code, _, _ = run_cli("run", problem, "--out", tmp_path / f"run{index}", "--quiet")
        single = (tmp_path / f"run{index}" / "controller.json").read_bytes()
        swept = (point_dir(out, index, N_POINTS) / "controller.json").read_bytes()
        data = json.loads(single)
        # synth run also writes the runtime files of a verified design and lists them in a
        # manifest; the sweep writes the design file alone. Everything else is the same bytes.
        data.pop("manifest", None)
        assert json.dumps(data, indent=2) == json.dumps(json.loads(swept), indent=2)
        assert json.loads(swept).get("manifest") is None
        assert rows[index + 1][2] == data["status"] == ("verified" if code == 0 else "infeasible")
        if data["objective"] is not None:
            assert float(rows[index + 1][3]) == data["objective"]["value"]
            assert float(rows[index + 1][4]) == data["robustness"]["max_ratio"]
    assert (out / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_one_worker_writes_what_two_write(full_sweep, tmp_path):
    out = tmp_path / "one"
    code, stdout, stderr = run_cli("sweep", SEED, *SET, "--out", out, "--workers", "1", "--json")
    assert code == 0, stderr
    assert json.loads(stdout)["skipped"] == 0
    assert rows_without_seconds(out / "sweep.csv") == rows_without_seconds(full_sweep[0] / "sweep.csv")
    for index in range(N_POINTS):
        mine, theirs = point_dir(out, index, N_POINTS), point_dir(full_sweep[0], index, N_POINTS)
        assert (mine / "controller.json").read_bytes() == (theirs / "controller.json").read_bytes()


@pytest.mark.slow
def test_sweep_killed_half_way_resumes_to_the_same_csv(full_sweep, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "synth", "sweep", str(SEED), *SET, "--out", str(out), "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 240
    try:
        while not list(out.glob("point-*/point.json")) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, without warning
        proc.wait()
    done_before = sorted(p.parent.name for p in out.glob("point-*/point.json"))
    assert proc.returncode == -signal.SIGKILL
    assert 1 <= len(done_before) < N_POINTS
    stamps = {name: (out / name / "point.json").stat().st_mtime_ns for name in done_before}
    code, stdout, stderr = run_cli("sweep", SEED, *SET, "--out", out, "--workers", "1", "--json")
    assert code == 0, stderr
    assert json.loads(stdout)["skipped"] == len(done_before)
    assert {name: (out / name / "point.json").stat().st_mtime_ns for name in done_before} == stamps
    assert rows_without_seconds(out / "sweep.csv") == rows_without_seconds(full_sweep[0] / "sweep.csv")
    for index in range(N_POINTS):
        folder = point_dir(out, index, N_POINTS)
        assert (folder / "controller.json").read_bytes() == (
            point_dir(full_sweep[0], index, N_POINTS) / "controller.json"
        ).read_bytes()


@pytest.mark.slow
def test_sweep_on_an_existing_scheduler(full_sweep, tmp_path):
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        out = tmp_path / "remote"
        code, stdout, stderr = run_cli(
            "sweep",
            SEED,
            "--set",
            "servo.alpha=15:20:2",
            "--set",
            "filter.tau.max=log:1:10:1",
            "--out",
            out,
            "--scheduler",
            cluster.scheduler_address,
            "--json",
        )
    assert code == 0, stderr
    assert json.loads(stdout)["verified"] == 2
    rows = rows_without_seconds(out / "sweep.csv")
    reference = rows_without_seconds(full_sweep[0] / "sweep.csv")
    assert [r[1:] for r in rows[1:]] == [r[1:] for r in reference[1:] if r[0] in ("15.0", "20.0") and r[1] == "1.0"]


def test_unreachable_scheduler_exit_2(tmp_path):
    code, _, stderr = run_cli(
        "sweep", SEED, "--set", "servo.alpha=15:20:2", "--out", tmp_path / "x", "--scheduler", "tcp://127.0.0.1:9"
    )
    assert code == 2
    assert stderr.startswith("synth: error: --scheduler: cannot reach 'tcp://127.0.0.1:9'")


@pytest.mark.parametrize("keys", [1, 2, 3])
def test_plot_for_one_two_or_more_keys(keys, tmp_path):
    from synth.studies.sweep import Row, plot

    axes = tuple(
        parse_axis(spec)
        for spec in ("servo.alpha=10:20:3", "filter.tau.max=log:1:10:2", "runtime.sample_time=1e-3:2e-3:2")[:keys]
    )
    points = grid(axes)
    rows = [
        Row(v, "verified" if i % 3 else "infeasible", 1e-3 * (i + 1), 0.9, 1e4 * (i + 1), 0.5) if i != 1 else None
        for i, v in enumerate(points)
    ]
    path = plot(tmp_path / "sweep.png", axes, rows)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("keys", [1, 2])
def test_plot_of_a_sweep_with_no_verified_point(keys, tmp_path):
    from synth.studies.sweep import Row, plot

    axes = tuple(parse_axis(spec) for spec in ("servo.alpha=log:30:40:3", "filter.tau.max=log:1:10:2")[:keys])
    rows = [Row(v, "infeasible", None, None, None, 0.3) for v in grid(axes)]
    assert plot(tmp_path / "sweep.png", axes, rows).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("n, workers", [(1, 1), (7, 2), (100, 1), (200, 2), (1000, 2), (1000, 8)])
def test_batches_cover_every_point_once_in_order_and_shrink_to_single_points_at_the_end(n, workers):
    from synth.studies.sweep import TASK_POINTS, TASKS_PER_WORKER

    todo = list(range(3, 3 + n))
    batches = _batches(todo, workers)
    sizes = [len(b) for b in batches]
    assert [i for b in batches for i in b] == todo
    assert all(1 <= k <= TASK_POINTS for k in sizes)
    assert sizes == sorted(sizes, reverse=True)  # the tasks shrink towards the end
    # the last tasks of all the workers are single points, however many points there are
    assert sizes[-min(n, TASKS_PER_WORKER * workers) :] == [1] * min(n, TASKS_PER_WORKER * workers)
    if n >= 4 * TASK_POINTS * TASKS_PER_WORKER * workers:
        assert len(batches) < n / 2  # most points share their task with others
