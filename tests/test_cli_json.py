"""Every command through ``python -m synth``: results on stdout, warnings on stderr, ``--json`` with ``schema_version``.

Tests that run a synthesis are marked ``slow``. One ``synth run --json`` of the seed problem is shared by the module;
the other commands read its folder (or a copy of it). Pipes are not terminals, so no progress bar is drawn: whatever
reaches stderr here is a warning or an error. The seed design is of the seed's law, so an export given the robot's ROS 2
file (``--ros2-params``) warns that the stock admittance_controller does not run it.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, SEED, assert_one_line_error, read_json

from synth.commands.output import JSON_SCHEMA_VERSION

ROS2_WARNING = "synth: note: ros2: seed_fig3_13_ros2.yaml has no admittance_controller parameters"
ROBOT_FILE = ROOT / "examples" / "ros2" / "admittance_controller.yaml"


def synth(*args, cwd=None) -> tuple[int, str, str]:
    """``python -m synth ARGS`` in a subprocess: (exit status, stdout, stderr)."""
    proc = subprocess.run(
        [sys.executable, "-m", "synth", *map(str, args)],
        check=False,
        capture_output=True,
        text=True,
        cwd=cwd or ROOT,
        timeout=900,
    )
    return proc.returncode, proc.stdout, proc.stderr


def parsed(stdout: str, command: str) -> dict:
    """The one JSON object on stdout, with the schema version and the command's name."""
    obj = json.loads(stdout)
    assert isinstance(obj, dict)
    assert obj["schema_version"] == JSON_SCHEMA_VERSION and obj["command"] == command
    return obj


def warnings(stderr: str) -> list[str]:
    lines = stderr.splitlines()
    assert all(line.startswith(("synth: warning: ", "synth: note: ")) for line in lines), stderr
    return [line.removeprefix("synth: note: ").removeprefix("synth: warning: ") for line in lines]


@pytest.fixture(scope="module")
def seed_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli-json") / "seed"
    code, stdout, stderr = synth("run", SEED, "--out", out, "--json", "-v")
    assert code == 0, stderr
    return out, parsed(stdout, "run"), stderr


@pytest.fixture
def copy(seed_run, tmp_path):
    dst = tmp_path / "set"
    shutil.copytree(seed_run[0], dst)
    return dst


@pytest.mark.slow
def test_run_json_is_the_summary_and_warnings_go_to_stderr(seed_run):
    out, obj, stderr = seed_run
    assert obj["status"] == "verified" and obj["problem"] == "seed-fig3-13"
    assert obj["design"]["scheme"] == "position" and obj["objective"] > 0
    assert str(out / "controller.json") in obj["files"] and all(
        map(lambda p: (out / p.split("/")[-1]).exists(), obj["files"])
    )
    assert warnings(stderr) == obj["warnings"] and obj["notes"] == obj["warnings"]
    assert not any(line.startswith(ROS2_WARNING) for line in stderr.splitlines()), (
        "no ROS 2 keys given: the file's header says it"
    )


@pytest.mark.slow
def test_run_text_result_on_stdout_warning_on_stderr(tmp_path):
    code, stdout, stderr = synth("run", ROOT / "problems" / "seed-force.yaml", "--out", tmp_path / "f", "--starts", "1")
    assert code == 0, stderr
    assert (
        stdout.startswith("status ")
        and "wrote " in stdout
        and "warning" not in stdout
        and "NOT expressible" not in stdout
    )
    assert warnings(stderr) is not None


@pytest.mark.slow
def test_export_json_and_the_warning_on_stderr(copy, tmp_path):
    code, stdout, stderr = synth(
        "export",
        copy / "controller.json",
        "--format",
        "json,cpp,ros2",
        "--out",
        tmp_path / "x",
        "--json",
        "-v",
        "--ros2-params",
        ROBOT_FILE,
    )
    assert code == 0, stderr
    obj = parsed(stdout, "export")
    assert (
        obj["status"] == "verified" and obj["ros2"]["expressible"] is False and obj["discrete"]["sample_time"] == 1e-3
    )
    assert sorted(p.split("/")[-1] for p in obj["files"]) == sorted(p.name for p in (tmp_path / "x").iterdir())
    assert len(obj["files"]) == 6
    assert warnings(stderr) == obj["warnings"] and stderr.startswith(ROS2_WARNING)


@pytest.mark.slow
def test_export_text_keeps_the_note_off_stdout_and_quiet_silences_it(copy):
    code, stdout, stderr = synth("export", copy / "controller.json", "-v", "--ros2-params", ROBOT_FILE)
    assert code == 0 and "wrote " in stdout and "admittance_controller parameters" not in stdout
    assert stderr.startswith(ROS2_WARNING)
    code, stdout, stderr = synth("export", copy / "controller.json", "--quiet", "--ros2-params", ROBOT_FILE)
    assert code == 0 and stdout == "" and stderr == "", "--quiet silences the result and the notes that need no action"


@pytest.mark.slow
def test_verify_json(seed_run):
    out = seed_run[0]
    code, stdout, stderr = synth("verify", out / "controller.json", "--json")
    assert code == 0 and stderr == ""
    obj = parsed(stdout, "verify")
    assert obj["status"] == "verified" and obj["holds"] is True and obj["continuous"] is True
    assert obj["export_set"] == {"files": 3, "beside": True, "whole": True, "problems": []}
    assert obj["sampled"]["stable_walls"] and obj["proven"]


@pytest.mark.slow
def test_verify_json_of_a_set_that_is_not_whole(copy):
    (copy / "seed_fig3_13_controller.c").write_text("/* edited */\n", encoding="utf-8")
    code, stdout, _ = synth("verify", copy / "controller.json", "--json")
    obj = parsed(stdout, "verify")
    assert code == 3 and obj["holds"] is False and obj["export_set"]["whole"] is False
    assert obj["export_set"]["problems"] == [
        "export set: seed_fig3_13_controller.c is not the file written with controller.json (SHA-256 differs)",
        "export set: seed_fig3_13_controller.c is not the file the writer gives this design (differs from line 1); "
        "it would run something that was not verified; write the set again with synth export",
    ]


@pytest.mark.slow
def test_simulate_json(seed_run, tmp_path):
    code, stdout, stderr = synth("simulate", seed_run[0] / "controller.json", "--out", tmp_path / "sim", "--json")
    assert code == 0 and stderr == ""
    obj = parsed(stdout, "simulate")
    assert obj["summary"] == read_json(tmp_path / "sim" / "summary.json")
    assert sorted(p.split("/")[-1] for p in obj["files"]) == sorted(p.name for p in (tmp_path / "sim").iterdir())


@pytest.mark.slow
def test_report_json(seed_run, tmp_path):
    code, stdout, stderr = synth("report", seed_run[0] / "controller.json", "--out", tmp_path / "rep", "--json")
    assert code == 0 and stderr == ""
    obj = parsed(stdout, "report")
    assert {p.split("/")[-1] for p in obj["files"]} >= {"report.html", "report.md"}
    assert all((tmp_path / "rep" / p.split("/")[-1]).exists() for p in obj["files"])


@pytest.mark.slow
def test_tradeoff_json(tmp_path):
    code, stdout, stderr = synth(
        "tradeoff",
        SEED,
        "--wall-max",
        "1e3",
        "--sample-times",
        "1e-3",
        "--points",
        "1",
        "--out",
        tmp_path / "t",
        "--json",
    )
    assert code == 0, stderr
    obj = parsed(stdout, "tradeoff")
    assert obj["verified"] == 1 and len(obj["points"]) == 1
    point = obj["points"][0]
    assert (
        point["status"] == "verified"
        and point["sample_time"] == 1e-3
        and point["wall_max"] == 1e3
        and point["objective"] > 0
    )
    assert (
        point["controller"].startswith(str(tmp_path / "t"))
        and read_json(Path(point["controller"]))["status"] == "verified"
    )


@pytest.mark.slow
def test_sweep_json(tmp_path):
    code, stdout, stderr = synth(
        "sweep",
        SEED,
        "--set",
        "servo.alpha=20:20:1",
        "--workers",
        "1",
        "--starts",
        "1",
        "--out",
        tmp_path / "s",
        "--json",
    )
    assert code == 0, stderr
    obj = parsed(stdout, "sweep")
    assert (
        obj["points"] == 1
        and obj["verified"] == 1
        and all((tmp_path / "s" / p.split("/")[-1]).exists() for p in obj["files"])
    )


@pytest.mark.slow
def test_reproduce_json(tmp_path):
    code, stdout, stderr = synth("reproduce", "--out", tmp_path / "seed", "--json")
    assert code == 0 and stderr == ""
    obj = parsed(stdout, "reproduce")
    assert obj["files"] and all((tmp_path / "seed" / p.split("/")[-1]).exists() for p in obj["files"])


def test_every_command_takes_json_and_quiet():
    from synth.cli import COMMANDS, build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert (
        set(sub.choices)
        == set(COMMANDS)
        == {"run", "verify", "export", "simulate", "tradeoff", "report", "reproduce", "sweep", "identify", "examples"}
    )
    for name, parser in sub.choices.items():
        flags = {flag for action in parser._actions for flag in action.option_strings}
        assert {"--json", "--quiet"} <= flags, name


@pytest.mark.slow
def test_errors_under_json_are_one_line_on_stderr_and_nothing_on_stdout(seed_run, tmp_path):
    code, stdout, stderr = synth("run", tmp_path / "missing.yaml", "--json")
    assert code == 2 and stdout == ""
    assert_one_line_error(stderr, r"missing\.yaml")
    code, stdout, stderr = synth("reproduce", "--out", seed_run[0] / "controller.json", "--json")
    assert code == 2 and stdout == ""
    assert_one_line_error(stderr, r"cannot be written")
    # a design the settings no longer verify: exit 3, nothing written, the reason in one line
    data = read_json(seed_run[0] / "controller.json")
    data["problem"]["runtime"]["wall_stiffness"] = [1.0e2, 1.0e6]
    (tmp_path / "controller.json").write_text(json.dumps(data), encoding="utf-8")
    code, stdout, stderr = synth("export", tmp_path / "controller.json", "--out", tmp_path / "x", "--json")
    assert code == 3 and stdout == ""
    assert_one_line_error(stderr, r"the design is not verified .*no runtime file was written")
    assert not (tmp_path / "x").exists()
