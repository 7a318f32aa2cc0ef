"""``synth sweep`` under hostile use: bounded size and workers, one line on SIGINT, no lost point, a resume that
re-verifies.

Every cluster here is real: a ``LocalCluster`` of worker processes, or one of two-thread
workers used as an existing scheduler by its address. A point that kills its worker is a
point function that calls ``os._exit`` in the worker process (pickled by value, so the
workers need not import this file).
"""

from __future__ import annotations

import csv
import functools
import glob
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT, SEED, run_cli

from synth import limits
from synth.errors import ProblemError
from synth.studies.sweep import cores, parse_axis, point_dir, run_point, sweep, worker_count

pytest.importorskip("distributed")

#: four points: alpha 15, 20 and 25 hold, alpha 30 is ruled out by the bound (tau max 1 s)
ALPHAS = "servo.alpha=15:30:4"
TAU = "filter.tau.max=log:1:1:1"


def csv_rows(path):
    """sweep.csv's rows without the ``seconds`` column (the only one that changes from run to run)."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    col = rows[0].index("seconds")
    return [r[:col] + r[col + 1 :] for r in rows]


def _register_by_value():
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])


def killing_point(data, *, trace, kill_alpha, **settings):
    """The real point, except at ``kill_alpha``: there the worker process dies (each attempt noted in ``trace``)."""
    if data["servo"]["alpha"] == kill_alpha:
        with open(trace, "a", encoding="utf-8") as fh:
            fh.write(f"{os.getpid()}\n")
        os._exit(17)
    return run_point(data, **settings)


def timed_point(data, *, trace, **settings):
    """The real point, its process id, start and end [s, monotonic clock] appended to ``trace``."""
    t0 = time.monotonic()
    outcome = run_point(data, **settings)
    with open(trace, "a", encoding="utf-8") as fh:
        fh.write(f"{os.getpid()} {t0!r} {time.monotonic()!r}\n")
    return outcome


def _limited_run(args, seconds=90):
    """``python -m synth ARGS`` with 1.5 GB of address space at most and a time limit: (exit status, stderr)."""

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (3 << 29, 3 << 29))

    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "synth", *map(str, args)],
            capture_output=True,
            text=True,
            timeout=seconds,
            preexec_fn=limit,
            env=env,
        )
    except subprocess.TimeoutExpired:
        return None, "timed out"
    return proc.returncode, proc.stderr


# ---- bounded -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("sets", "match"),
    [
        (
            ["servo.alpha.min=20:30:1000000000"],
            r"--set servo\.alpha\.min: N = 1000000000 is more than the 10000 points a sweep may have",
        ),
        (
            ["servo.alpha=10:20:100", "filter.tau.max=1:10:100", "runtime.sample_time=1e-3:2e-3:100"],
            r"--set: 100 x 100 x 100 = 1000000 points is more than the 10000",
        ),
    ],
)
def test_sweep_size_is_refused_before_its_points_exist(sets, match, tmp_path):
    import re

    out = tmp_path / "out"
    args = ["sweep", SEED, *[x for s in sets for x in ("--set", s)], "--out", out]
    code, stderr = _limited_run(args)
    assert code == 2, stderr[-2000:]
    assert stderr.startswith("synth: error: --set") and stderr.count("\n") == 1
    assert re.search(match, stderr), stderr
    assert not out.exists()
    assert limits.MAX_SWEEP_POINTS == 10_000


def test_too_many_keys_refused():
    from synth.studies.sweep import check_size

    axes = tuple(parse_axis("servo.alpha=1:2:1") for _ in range(limits.MAX_SWEEP_AXES + 1))
    with pytest.raises(ProblemError, match=r"--set: 9 keys is more than the 8 a sweep may have"):
        check_size(axes)


def test_worker_count_capped_at_points_and_cores():
    assert worker_count(1, 5) == (1, "")
    n = cores()
    assert worker_count(1000, 10**6) == (n, f"--workers 1000 capped to {n} ({n} cores)")
    if n >= 2:
        assert worker_count(1000, 1) == (1, "--workers 1000 capped to 1 (1 point)")


@pytest.mark.slow
def test_workers_1000_capped_with_a_note(tmp_path):
    code, stdout, stderr = run_cli(
        "sweep", SEED, "--set", "servo.alpha=15:15:1", "--out", tmp_path / "o", "--workers", "1000", "--json"
    )
    assert code == 0, stderr
    assert stderr == "synth: warning: --workers 1000 capped to 1 (1 point)\n"
    assert json.loads(stdout)["verified"] == 1


@pytest.mark.slow
def test_sigint_gives_one_line_not_a_traceback_per_worker(tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [
        sys.executable,
        "-m",
        "synth",
        "sweep",
        str(SEED),
        "--set",
        "servo.alpha=10:25:40",
        "--out",
        str(out),
        "--workers",
        "8",
        "--quiet",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True, env=env
    )
    deadline = time.monotonic() + 180
    try:
        while (
            not glob.glob(str(out / "point-*" / "point.json")) and proc.poll() is None and time.monotonic() < deadline
        ):
            time.sleep(0.05)
        time.sleep(0.5)  # the workers busy with the next points
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the sweep and every worker process
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, stderr[-3000:]
    assert "Traceback" not in stderr
    lines = stderr.splitlines()
    assert lines[-1].startswith("synth: interrupted; the points done are in") and len(lines) == 2, stderr[-3000:]
    assert lines[0].startswith("synth: warning: --workers 8 capped to")


# ---- no point lost -------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_point_that_kills_its_worker_is_run_once_more_then_a_row_with_its_error(tmp_path, monkeypatch):
    _register_by_value()
    trace = tmp_path / "deaths.txt"
    monkeypatch.setattr(
        "synth.studies.sweep.run_point", functools.partial(killing_point, trace=str(trace), kill_alpha=20.0)
    )
    out = tmp_path / "out"
    code, stdout, stderr = run_cli(
        "sweep", SEED, "--set", "servo.alpha=15:25:3", "--set", TAU, "--out", out, "--workers", "2", "--json"
    )
    assert code == 3, stderr
    assert stderr.startswith(
        "synth: error: 1 of 3 points have no result (the first: its worker died 2 times running it (KilledWorker"
    )
    assert len(trace.read_text().split()) == 2  # run, then run once more
    rows = csv_rows(out / "sweep.csv")
    assert [r[:3] for r in rows[1:]] == [
        ["15.0", "1.0", "verified"],
        ["20.0", "1.0", "error"],
        ["25.0", "1.0", "verified"],
    ]
    assert rows[2][3:6] == ["", "", ""] and rows[2][6].startswith("its worker died 2 times")
    assert all(r[3] and not r[6] for r in (rows[1], rows[3]))
    assert json.loads(stdout)["error"] == 1
    assert not (point_dir(out, 1, 3) / "point.json").exists()  # a lost point is run again on resume


@pytest.mark.slow
def test_a_worker_killed_in_a_task_of_several_points_costs_the_killing_point_only(tmp_path, monkeypatch):
    from synth.studies.sweep import _batches

    _register_by_value()
    trace = tmp_path / "deaths.txt"
    # one task a worker among the points left: 5 points on 2 workers are the tasks [0, 1], [2], [3], [4]
    monkeypatch.setattr("synth.studies.sweep.TASKS_PER_WORKER", 1)
    assert [len(b) for b in _batches(list(range(5)), 2)] == [2, 1, 1, 1]
    monkeypatch.setattr(
        "synth.studies.sweep.run_point", functools.partial(killing_point, trace=str(trace), kill_alpha=15.0)
    )
    out = tmp_path / "out"
    code, stdout, stderr = run_cli(
        "sweep", SEED, "--set", "servo.alpha=12:24:5", "--set", TAU, "--out", out, "--workers", "2", "--json"
    )
    assert code == 3, stderr
    assert len(trace.read_text().split()) == 1 + limits.POINT_RETRIES  # the point that kills, run alone once more
    rows = csv_rows(out / "sweep.csv")
    assert [r[2] for r in rows[1:]] == ["verified", "error", "verified", "verified", "verified"]
    assert rows[2][6].startswith("its worker died 2 times running it (KilledWorker")
    # alpha 12 died with its task's worker the first time: run again, it has its result and its files
    assert rows[1][3] and not rows[1][6]
    assert json.loads((point_dir(out, 0, 5) / "point.json").read_text())["status"] == "verified"
    assert json.loads(stdout)["error"] == 1


@pytest.mark.slow
def test_existing_scheduler_with_two_thread_workers_runs_one_point_at_a_time(tmp_path):
    import logging

    from distributed import LocalCluster

    _register_by_value()
    trace = tmp_path / "spans.txt"
    notes = []
    axes = (parse_axis("servo.alpha=12:24:5"), parse_axis(TAU))
    with LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, dashboard_address=None, silence_logs=logging.CRITICAL
    ) as cluster:
        res = sweep(
            SEED,
            axes,
            tmp_path / "out",
            scheduler=cluster.scheduler_address,
            note=notes.append,
            point=functools.partial(timed_point, trace=str(trace)),
        )
    assert [r.status for r in res.rows] == ["verified"] * 5
    assert all(r.objective is not None and r.error == "" for r in res.rows)
    assert (
        len(notes) == 1
        and "have more than one thread; each runs one point at a time" in notes[0]
        and "--nthreads 1" in notes[0]
    )
    spans = sorted((float(a), float(b)) for _, a, b in (line.split() for line in trace.read_text().splitlines()))
    assert len(spans) == 5
    assert all(prev[1] <= nxt[0] for prev, nxt in zip(spans, spans[1:])), (
        spans
    )  # never two points at once in the one process


@pytest.mark.slow
def test_existing_scheduler_a_killed_worker_costs_its_point_only(tmp_path):
    import logging

    from distributed import LocalCluster

    _register_by_value()
    trace = tmp_path / "deaths.txt"
    axes = (parse_axis("servo.alpha=15:25:3"), parse_axis(TAU))
    # the scheduler's own retries (distributed.scheduler.allowed-failures; 3 by default, 1 here to keep the test short)
    # come before the sweep's one
    with LocalCluster(
        n_workers=1,
        threads_per_worker=2,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.CRITICAL,
        scheduler_kwargs={"allowed_failures": 1},
    ) as cluster:
        res = sweep(
            SEED,
            axes,
            tmp_path / "out",
            scheduler=cluster.scheduler_address,
            point=functools.partial(killing_point, trace=str(trace), kill_alpha=25.0),
        )
    assert [r.status for r in res.rows] == ["verified", "verified", "error"]
    assert res.rows[2].error.startswith("its worker died 2 times running it (KilledWorker")
    assert len(trace.read_text().split()) == (1 + 1) * (1 + limits.POINT_RETRIES)


# ---- resume re-verifies --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    out = tmp_path_factory.mktemp("resume") / "done"
    code, _, stderr = run_cli("sweep", SEED, "--set", ALPHAS, "--set", TAU, "--out", out, "--workers", "2", "--quiet")
    assert code == 0, stderr
    return out


def _edit(path: Path, **changes):
    data = json.loads(path.read_text())
    data.update(changes)
    path.write_text(json.dumps(data))


@pytest.mark.slow
def test_resume_reverifies_each_point_before_using_it(done, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(done, out)
    reference = csv_rows(done / "sweep.csv")
    p = [point_dir(out, i, 4) for i in range(4)]
    # 0: an edited figure, its digest kept
    _edit(
        p[0] / "point.json",
        objective=json.loads((p[0] / "point.json").read_text())["objective"] * 10,
        status="verified",
    )
    # 1: point 2's files moved in, its point.json made to name point 1
    mine = json.loads((p[1] / "point.json").read_text())
    shutil.copy(p[2] / "controller.json", p[1] / "controller.json")
    shutil.copy(p[2] / "point.json", p[1] / "point.json")
    _edit(p[1] / "point.json", digest=mine["digest"], values=mine["values"])
    # 3 (infeasible): corrupt, the digest still there
    _edit(p[3] / "point.json", seconds="abc", values=["x"])
    code, stdout, stderr = run_cli(
        "sweep", SEED, "--set", ALPHAS, "--set", TAU, "--out", out, "--workers", "2", "--json"
    )
    assert code == 0, stderr
    assert json.loads(stdout)["skipped"] == 1  # point 2 alone was proven again
    assert csv_rows(out / "sweep.csv") == reference
    for i in (0, 1, 3):  # run again and written again, as the first time
        again, first = (json.loads((folder / "point.json").read_text()) for folder in (p[i], point_dir(done, i, 4)))
        assert {k: v for k, v in again.items() if k != "seconds"} == {k: v for k, v in first.items() if k != "seconds"}
        assert (p[i] / "controller.json").read_bytes() == (point_dir(done, i, 4) / "controller.json").read_bytes()


@pytest.mark.parametrize("tamper", ["claim", "controller", "swapped", "garbage", "huge", "link"])
def test_recheck_refuses_a_tampered_point(done, tamper, tmp_path):
    """:func:`recheck` on a worker: an untouched point is kept, each tampered one is not (and nothing raises)."""
    from synth.problem.spec import read_yaml
    from synth.studies.sweep import _digest, _stored, point_problem, recheck

    axes = (parse_axis(ALPHAS), parse_axis(TAU))
    values = (15.0, 1.0)
    data = point_problem(read_yaml(SEED), axes, values)
    digest = _digest(data, 3, "ipopt")
    folder = tmp_path / "p"
    shutil.copytree(point_dir(done, 0, 4), folder)

    runs = []
    kept, fresh = recheck(data, digest, values, _stored(folder, digest), runs.append)
    assert kept is not None and kept["kept"] and kept["status"] == "verified" and fresh is None
    if tamper == "claim":  # the controller.json's kp edited, the point.json's hash of it updated
        import hashlib

        content = json.loads((folder / "controller.json").read_text())
        content["servo"]["kp"] *= 10
        (folder / "controller.json").write_text(json.dumps(content, indent=2))
        _edit(
            folder / "point.json",
            controller_sha256=hashlib.sha256((folder / "controller.json").read_bytes()).hexdigest(),
        )
    elif tamper == "controller":
        shutil.copy(point_dir(done, 1, 4) / "controller.json", folder / "controller.json")
    elif tamper == "swapped":
        shutil.copy(point_dir(done, 1, 4) / "point.json", folder / "point.json")
        _edit(folder / "point.json", digest=digest, values=list(values))
    elif tamper == "garbage":
        (folder / "point.json").write_bytes(b"{\x00\xff" + b"9" * 100)
    elif tamper == "huge":
        (folder / "point.json").write_text(
            json.dumps({**json.loads((folder / "point.json").read_text()), "pad": "x" * limits.MAX_POINT_BYTES})
        )
    elif tamper == "link":
        (folder / "point.json").rename(folder / "real.json")
        (folder / "point.json").symlink_to(folder / "real.json")
    stored = _stored(folder, digest)
    kept, fresh = (None, None) if stored is None else recheck(data, digest, values, stored, runs.append)
    assert kept is None and fresh is None
    assert runs == []  # a designed point is proven from its files, never run to check it
