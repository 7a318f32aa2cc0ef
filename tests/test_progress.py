"""Progress bars on a terminal only; ``--quiet`` and ``--json`` on the commands."""

from __future__ import annotations

import io
import json

import pytest
from conftest import SEED_FORCE, run_cli

from synth import load_problem, synthesize
from synth.progress import Progress, callback, enabled
from synth.verify import read_controller


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_bar_draws_on_a_terminal_and_clears_its_line():
    tty = _Tty()
    with Progress(4, "work", stream=tty) as p:
        for i in range(4):
            p.advance(note=f"step {i + 1}")
    text = tty.getvalue()
    assert "work [" in text and "4/4 step 4" in text
    assert text.endswith("\r\x1b[2K")  # the line is cleared on close
    assert "\n" not in text  # it never scrolls the terminal


def test_bar_draws_nothing_when_piped_or_quiet():
    pipe = io.StringIO()
    with Progress(3, "work", stream=pipe) as p:
        p.advance(3)
    assert pipe.getvalue() == "" and p.done == 3
    tty = _Tty()
    with Progress(3, "work", stream=tty, quiet=True) as p:
        p.advance(3)
    assert tty.getvalue() == ""
    assert enabled(_Tty()) and not enabled(io.StringIO()) and not enabled(_Tty(), quiet=True)


def test_line_counts_and_clamps():
    p = Progress(10, "x", stream=io.StringIO())
    p.advance(15)
    assert p.done == 10 and p.line().startswith("x [" + "#" * 24 + "] 10/10")
    report = callback(p)
    report(2, 8, "starts")
    assert (p.done, p.total, p.note) == (2, 8, "starts")
    assert p.line() == "x [######..................] 2/8 starts"
    assert callback(None) is None


@pytest.mark.slow
def test_synthesize_reports_every_start():
    calls = []
    result = synthesize(load_problem(SEED_FORCE), starts=2, progress=lambda d, t, n: calls.append((d, t)))
    assert result.status == "verified"
    assert calls and calls[-1][0] == calls[-1][1] and [d for d, _ in calls] == list(range(1, len(calls) + 1))


@pytest.fixture(scope="module")
def force_runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    return {
        "plain": run_cli("run", SEED_FORCE, "--out", out / "plain", "--starts", "1"),
        "quiet": run_cli("run", SEED_FORCE, "--out", out / "quiet", "--starts", "1", "--quiet"),
        "json": run_cli("run", SEED_FORCE, "--out", out / "json", "--starts", "1", "--json"),
        "out": out,
    }


@pytest.mark.slow
def test_piped_run_shows_no_bar(force_runs):
    code, stdout, stderr = force_runs["plain"]
    assert code == 0
    assert "\r" not in stdout + stderr and "\x1b" not in stdout + stderr
    assert "status" in stdout and "wrote" in stdout


@pytest.mark.slow
def test_quiet_run_prints_nothing_but_warnings(force_runs):
    code, stdout, stderr = force_runs["quiet"]
    assert code == 0 and stdout == ""
    assert stderr == "", "--quiet prints no notes (what the files say about themselves needs no action)"
    assert (force_runs["out"] / "quiet" / "controller.json").exists()


def test_quiet_still_reports_errors(tmp_path):
    code, stdout, stderr = run_cli("run", tmp_path / "missing.yaml", "--quiet")
    assert code == 2 and stdout == "" and stderr.startswith("synth: error:")


@pytest.mark.slow
def test_json_run_summary(force_runs):
    code, stdout, stderr = force_runs["json"]
    assert code == 0 and all(ln.startswith(("synth: warning: ", "synth: note: ")) for ln in stderr.splitlines())
    summary = json.loads(stdout)
    target = force_runs["out"] / "json" / "controller.json"
    assert summary["status"] == "verified" and str(target) in summary["files"]
    data = json.loads(target.read_text())
    assert summary["objective"] == pytest.approx(data["objective"]["value"])
    assert summary["margins"]["max_ratio"] == pytest.approx(data["robustness"]["max_ratio"])
    _, design, _ = read_controller(str(target))
    assert summary["design"]["filter_sections"][0]["den"] == pytest.approx(list(design.sections[0][1]))
