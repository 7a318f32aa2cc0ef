"""The opt-in time limit of a synthesis: no effect when it is not spent, a bounded search when it is, a design
certified either way."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from conftest import PROBLEMS, SEED, read_json, run_cli

import synth
from synth.studies.sweep import _digest
from synth.synthesis import budget
from synth.synthesis.backends import ipopt
from synth.verdict import assess


def _bits(result) -> bytes:
    d = result.design
    return np.r_[d.kp, d.kd, np.ravel(d.sections), result.objective].tobytes()


@pytest.fixture
def solves(monkeypatch):
    """The (status, iterations) of every IPOPT solve while the test runs."""
    seen: list[tuple[str, int]] = []
    real = ipopt.IpoptBackend.solve

    def solve(self, *args, **kwargs):
        out = real(self, *args, **kwargs)
        seen.append((out.status, out.iterations))
        return out

    monkeypatch.setattr(ipopt.IpoptBackend, "solve", solve)
    return seen


@pytest.mark.parametrize("bad", [0, -1.0, float("nan"), float("inf"), "10", True])
def test_a_time_limit_must_be_a_positive_number_of_seconds(bad):
    with pytest.raises(ValueError, match=r"^time_limit: must be a positive number of seconds"):
        budget.check_seconds(bad)
    with pytest.raises(ValueError, match=r"time_limit"):
        synth.synthesize(synth.load_problem(SEED), time_limit=bad)


def test_a_nested_limit_never_outlasts_the_outer_one_and_reports_its_stop():
    assert not budget.expired() and budget.active() is None
    with budget.time_limit(1e-9) as outer:
        with budget.time_limit(3600.0) as inner:
            assert inner.deadline == outer.deadline
            assert budget.expired()
        assert outer.stopped and budget.active() is outer
    assert budget.active() is None and not budget.expired()


def test_a_limit_belongs_to_its_thread():
    seen = []
    with budget.time_limit(1e-9):
        assert budget.expired()
        t = threading.Thread(target=lambda: seen.append((budget.active(), budget.expired())))
        t.start()
        t.join()
    assert seen == [(None, False)]


def test_a_limit_not_spent_changes_nothing_bit_for_bit(solves, monkeypatch):
    built = []
    real = ipopt._build

    def build(shape, stoppable=False):
        out = real(shape, stoppable)
        built.append((stoppable, out[4] is not None))
        return out

    monkeypatch.setattr(ipopt, "_build", build)
    problem = synth.load_problem(SEED)
    free = synth.synthesize(problem)
    free_solves, free_built = list(solves), list(built)
    solves.clear()
    built.clear()
    limited = synth.synthesize(problem, time_limit=3600.0)
    assert free_built and all(b == (False, False) for b in free_built)
    assert built and all(b == (True, True) for b in built)  # the stoppable solver, with its callback
    assert _bits(limited) == _bits(free) and limited.status == free.status
    assert limited.stopped_at is None and limited.diagnosis == free.diagnosis
    assert solves == free_solves  # ... takes the same iterates


def test_a_spent_limit_stops_the_search_at_its_first_solve_and_the_design_is_still_judged(solves):
    problem = synth.load_problem(PROBLEMS / "seed-uncertain-base.yaml")
    result = synth.synthesize(problem, time_limit=1e-9)
    assert solves == [("User_Requested_Stop", 0)]  # IPOPT stopped by the callback; no other start, no other round
    assert result.stopped_at == 1e-9
    assert result.diagnosis[-1].startswith("search: stopped at its time limit of 1e-09 s")
    # the status is the verdict of the design, as the judge gives it from scratch
    again = assess(problem, result.design)
    assert result.status == again.status
    assert result.diagnosis[:-1] == again.diagnosis


def test_a_sweep_point_under_a_limit_is_another_point_and_one_without_keeps_its_digest():
    data = {"name": "x"}
    assert _digest(data, 3, "ipopt") == _digest(data, 3, "ipopt", None)
    assert _digest(data, 3, "ipopt", 10.0) not in (_digest(data, 3, "ipopt"), _digest(data, 3, "ipopt", 20.0))


@pytest.mark.parametrize("value", ["0", "-2", "nan"])
def test_cli_bad_time_limit_exit_2_one_line_nothing_written(tmp_path, value):
    out = tmp_path / "out"
    code, _, err = run_cli("run", SEED, "--out", out, "--time-limit", value)
    assert code == 2 and err.count("\n") == 1 and "--time-limit" in err and "Traceback" not in err
    assert not out.exists()


def test_cli_run_under_a_spent_limit_writes_a_file_that_verify_agrees_with(tmp_path):
    out = tmp_path / "out"
    code, _, _ = run_cli("run", SEED, "--out", out, "--time-limit", "1e-9", "--quiet")
    data = read_json(out / "controller.json")
    assert code == (0 if data["status"] == "verified" else 3)
    assert data["diagnosis"][-1].startswith("search: stopped at its time limit of 1e-09 s")
    code_v, _, _ = run_cli("verify", out / "controller.json", "--quiet")
    assert code_v == (0 if data["status"] == "verified" else 3)
