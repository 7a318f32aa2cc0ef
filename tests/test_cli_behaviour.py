"""How the command line behaves around its results: closed pipes, usage, -q/-v, notes, refused inputs, bounded runs.

Each test is the reproducer of a defect found by using ``synth`` as a new user or an
attacker would, written so that it fails on the code that had the defect.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml
from conftest import PROBLEMS, ROOT, SEED, SEED_FORCE, assert_one_line_error, run_cli

from synth import ProblemError, load_problem
from synth.errors import DesignError
from synth.problem.spec import read_yaml
from synth.verify import read_controller

MAX_ERROR_LINE = 300  # synth.limits.MAX_ERROR_LINE (checked in test_every_error_line_is_capped)
MAX_SIM_STEPS = 40_000  # synth.limits.MAX_SIM_STEPS


def synth(*args, env=None, timeout=600) -> subprocess.CompletedProcess:
    """``python -m synth ARGS`` in a subprocess."""
    return subprocess.run(
        [sys.executable, "-m", "synth", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
        env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
    )


@pytest.fixture(scope="module")
def designs(tmp_path_factory):
    """Controller sets of the seed problem and of its force-scheme variant, written by ``synth run``."""
    out = tmp_path_factory.mktemp("designs")
    for name, problem in (("seed", SEED), ("force", SEED_FORCE)):
        code, _, err = run_cli("run", problem, "--out", out / name, "--starts", "1", "--quiet")
        assert code == 0, err
    return {"seed": out / "seed" / "controller.json", "force": out / "force" / "controller.json"}


@pytest.fixture
def state(tmp_path, monkeypatch):
    """A fresh memory of the notes already shown."""
    monkeypatch.setenv("SYNTH_STATE_DIR", str(tmp_path / "state"))
    return tmp_path / "state"


# ---- output: pipes, usage, -q/-v, notes ---------------------------------------------------------


def test_a_closed_output_pipe_ends_quietly(designs):
    """``synth verify FILE | head``: the reader is gone; no "internal error", the status ``ls | head`` gets."""
    for args in (("verify", designs["seed"]), ("verify", designs["seed"], "--json")):
        proc = subprocess.Popen(
            [sys.executable, "-m", "synth", *map(str, args)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            cwd=ROOT,
            env={**os.environ, "PYTHONPATH": str(ROOT)},
        )
        proc.stdout.close()  # the reader closes before a line is written
        err = proc.stderr.read().decode()
        assert proc.wait(timeout=300) == 141, err
        assert err == "", err


def test_bare_synth_prints_the_usage_and_the_commands():
    code, out, err = run_cli()
    assert code == 2 and out == ""
    assert err.startswith("usage: synth ") and "synth COMMAND --help" in err
    for name in ("run", "verify", "simulate", "export", "sweep", "tradeoff", "report", "reproduce"):
        assert f"\n  {name} " in err


def test_starts_zero_says_how_many_to_give():
    code, _, err = run_cli("run", SEED, "--starts", "0")
    assert code == 2
    assert_one_line_error(err, r"--starts: must be 1 to 16 \(got 0\); give 1 to 16 optimiser starts")
    assert "fewer" not in err


def test_short_options_q_and_v(designs):
    code, out, err = run_cli("verify", designs["seed"], "-q")
    assert code == 0 and out == "" and err == ""
    code, out, _ = run_cli("verify", designs["seed"], "-v")
    assert code == 0 and out.startswith("controller ")
    code, _, err = run_cli("verify", designs["seed"], "-q", "-v")
    assert code == 2 and "not allowed with" in err


def test_a_folder_synth_run_wrote_stands_for_its_controller_json(designs, tmp_path):
    """``synth verify results/NAME`` is ``synth verify results/NAME/controller.json``.

    A folder without a ``controller.json`` is refused.
    """
    folder = designs["seed"].parent
    code, out, err = run_cli("verify", folder, "--json")
    assert code == 0, err
    body = json.loads(out)
    assert body["controller"] == str(designs["seed"]) and body["status"] == "verified"
    assert body["export_set"]["whole"] and body["export_set"]["beside"]
    code, out, err = run_cli("simulate", folder, "--out", tmp_path / "sim", "--quiet")
    assert code == 0, err
    code, out, err = run_cli("verify", tmp_path)
    assert code == 2 and out == ""
    assert_one_line_error(err, r"is a folder, not a regular file; give the path of a controller\.json")


def test_a_note_is_said_once_and_quiet_silences_it(designs, state, tmp_path):
    """The ROS 2 note needs no action: said on the first run, not on the next; -v every time; -q never."""
    robot = ROOT / "examples" / "ros2" / "admittance_controller.yaml"

    def export(*extra):
        code, _, err = run_cli("export", designs["seed"], "--out", tmp_path / "x", "--ros2-params", robot, *extra)
        assert code == 0, err
        return [line for line in err.splitlines() if "has no admittance_controller parameters" in line]

    assert export("-q") == [], "--quiet prints no notes"
    first = export()
    assert (
        len(first) == 1
        and first[0].startswith("synth: note: ros2: ")
        and first[0].endswith("(shown once; -v shows every note on every run)")
    )
    assert export() == [], "said once"
    assert export("-v") != [] and export("-v") != []
    assert (state / "notes-shown.json").is_file()


def test_a_warning_that_asks_for_action_survives_quiet(designs, tmp_path):
    """The seed-force design holds the sampled loop to about 1.07e3 N/m: a 2000 N/m wall is warned of, also with -q."""
    code, out, err = run_cli(
        "simulate",
        designs["force"],
        "--sampled",
        "--wall-stiffness",
        "2000",
        "--duration",
        "1.2",
        "--out",
        tmp_path / "s",
        "-q",
    )
    assert code == 0 and out == ""
    assert_one_line_error(
        err.replace("synth: warning:", "synth: error:"),
        r"the wall 2000 N/m is outside the walls the controller file "
        r"states its sampled loop holds \(\[100, 10\d\d\] N/m\)",
    )


def test_the_wall_warning_follows_the_stated_ranges(designs):
    from synth.commands.simulate import wall_warning

    data = json.loads(designs["force"].read_text(encoding="utf-8"))
    ((lo, hi),) = [(iv["min"], iv["max"]) for iv in data["sampled"]["stable_walls"]]
    assert wall_warning(data, 0.5 * (lo + hi), sampled=True) is None
    assert "outside the walls" in wall_warning(data, 1.01 * hi, sampled=True)
    assert wall_warning(data, 1.01 * hi, sampled=False) is None  # the continuous loop holds every wall
    data["contact"]["unstable_walls"] = [{"min": 5e3, "max": 6e3}]
    assert "states contact is unstable" in wall_warning(data, 5.5e3, sampled=False)


def test_every_error_line_is_capped():
    from synth import limits
    from synth.errors import one_line

    assert (limits.MAX_ERROR_LINE, limits.MAX_SIM_STEPS) == (MAX_ERROR_LINE, MAX_SIM_STEPS)
    long = ProblemError("k" * 100_000, "is not a known key", "remove it")
    assert len(str(long)) == MAX_ERROR_LINE and str(long).endswith("is not a known key; remove it")
    assert one_line("short") == "short" and len(one_line("x\n" * 1000)) == MAX_ERROR_LINE


def test_a_long_value_gives_a_short_error_line(tmp_path):
    """A 100 000-character value where a number is needed, or as an option, was echoed whole: a 100 KB line."""
    path = tmp_path / "p.yaml"
    text = SEED.read_text(encoding="utf-8")
    assert "mass: 10.0" in text
    path.write_text(text.replace("mass: 10.0", "mass: " + "a" * 100_000, 1), encoding="utf-8")
    for args in (("run", path), ("run", SEED, "--backend", "b" * 100_000)):
        code, out, err = run_cli(*args)
        assert code == 2 and out == ""
        line = assert_one_line_error(err)
        assert len(line) <= MAX_ERROR_LINE, len(line)
    assert "(choose from 'ipopt', " in line, "the end of the line, where the choices are, is kept"


# ---- verify --problem: the controller's fixed parts ------------------------------------------------


def test_verify_refuses_a_problem_with_another_servo(designs):
    """The seed design (kp = 200 N/m) against the lab rig, whose servo is fixed at kp = 25 148 N/m."""
    code, out, err = run_cli("verify", designs["seed"], "--problem", PROBLEMS / "lab-rig.yaml")
    assert code == 2 and out == ""
    assert_one_line_error(
        err, r"--problem: does not fit the controller: servo\.kp is fixed at 25148 N/m, the design's kp is 200 N/m"
    )


@pytest.mark.parametrize(
    "change, message",
    [
        ({"runtime": {"sample_time": 2e-3}}, r"runtime\.sample_time is 0\.002 s, the controller runs at 0\.001 s"),
        ({"desired": {"mass": 2.0}}, r"the law differs: desired\.mass is 2 where the design's law has 1"),
        (
            {"manipulator": {"mass": 12.0}},
            r"the law differs: manipulator\.law_mass is 12 where the design's law has 10",
        ),
        (
            {"servo": {"alpha": {"min": 25.0, "max": 30.0}}},
            r"servo\.alpha is limited to \[25, 30\], the design's alpha is 20",
        ),
    ],
)
def test_verify_refuses_a_problem_whose_fixed_parts_differ(designs, tmp_path, change, message):
    raw = read_yaml(SEED)
    for key, value in change.items():
        raw[key] = {**(raw.get(key) or {}), **value}
    path = tmp_path / "other.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    code, _, err = run_cli("verify", designs["seed"], "--problem", path)
    assert code == 2
    assert_one_line_error(err, message)


def test_verify_takes_a_problem_that_fits(designs, tmp_path):
    """Other base models with the same servo, law and sample time are what --problem is for."""
    raw = read_yaml(SEED)
    raw["base"]["scenarios"][0]["modes"][0]["stiffness"] *= 1.2
    path = tmp_path / "stiffer-base.yaml"
    path.write_text(yaml.safe_dump(raw), encoding="utf-8")
    code, out, err = run_cli("verify", designs["seed"], "--problem", path)
    assert code in (0, 3), err
    assert "problem             seed-fig3-13" in out


# ---- simulate: q_active, progress, cost, options -------------------------------------------------


def test_q_active_is_one_while_q_runs(designs):
    from synth.problem.spec import Experiment
    from synth.simulate.contact import simulate

    problem, design, _ = read_controller(designs["seed"])
    short = Experiment(duration=1.5, step_time=0.5)
    assert np.all(simulate(problem, design, experiment=short).series["q_active"] == 1), "Q from the start"
    assert np.all(simulate(problem, design, experiment=short, use_q=False).series["q_active"] == 0)
    sampled = simulate(problem, design, experiment=short, sampled=True, q_on_time=1.0).series
    assert np.all(sampled["q_active"][sampled["t"] < 1.0 - 1e-9] == 0) and np.all(
        sampled["q_active"][sampled["t"] >= 1.0 + 1e-3] == 1
    )


def test_simulate_reports_its_progress(designs):
    from synth.problem.spec import Experiment
    from synth.simulate.contact import simulate

    problem, design, _ = read_controller(designs["seed"])
    for sampled in (False, True):
        times: list[float] = []
        simulate(
            problem, design, experiment=Experiment(duration=1.5, step_time=0.5), sampled=sampled, progress=times.append
        )
        assert times and max(times) >= 1.4 and min(times) >= 0.0


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_simulate_draws_a_bar_on_a_terminal(designs, tmp_path):
    from synth.cli import main

    tty, out = _Tty(), io.StringIO()
    with contextlib.redirect_stderr(tty), contextlib.redirect_stdout(out):
        assert main(["simulate", str(designs["seed"]), "--duration", "1.5", "--out", str(tmp_path / "s")]) == 0
    assert "simulate 1.5 s [" in tty.getvalue() and "\r\x1b[2K" in tty.getvalue()


def test_the_step_count_rule_predicts_the_integrator(designs):
    """The cost model behind the limit against the integrator itself (12 right-hand sides per DOP853 step).

    The rule is a cost estimate, so a factor of 2 either way is what it must get right.
    """
    from synth.problem.spec import Experiment
    from synth.simulate.contact import simulate
    from synth.simulate.shared import implied_steps, run_setup

    problem, design, _ = read_controller(designs["seed"])
    for wall in (1e5, 1e6):
        exp = Experiment(wall_stiffness=wall, duration=1.5, step_time=0.5)
        calls: list[float] = []
        simulate(problem, design, experiment=exp, progress=calls.append)
        steps = len(calls) / 12
        predicted, rate, field = implied_steps(
            run_setup(problem, design, use_q=True, q_on_time=None, scenario=0, experiment=exp, output_step=1e-3)
        )
        assert field == "wall_stiffness" and rate == pytest.approx(math.sqrt(wall / 10.0))
        assert 0.5 < predicted / steps < 2.0, (wall, predicted, steps)


@pytest.mark.parametrize("wall", ["1e10", "1e12"])
def test_a_wall_too_stiff_to_simulate_is_refused(designs, wall):
    code, out, err = run_cli("simulate", designs["seed"], "--wall-stiffness", wall, "--duration", "2")
    assert code == 2 and out == ""
    assert_one_line_error(
        err,
        rf"--wall-stiffness: {re.escape(f'{float(wall):g}')} N/m makes the 2 s contact test need about .* "
        rf"integrator steps .*more than the {MAX_SIM_STEPS} allowed; lower it, or shorten the run",
    )


def test_the_api_refuses_the_same_run(designs):
    from synth.problem.spec import Experiment
    from synth.simulate.contact import simulate

    problem, design, _ = read_controller(designs["seed"])
    with pytest.raises(ProblemError, match=r"^experiment\.wall_stiffness: 1e\+10 N/m makes"):
        simulate(problem, design, experiment=Experiment(wall_stiffness=1e10, duration=2.0))
    with pytest.raises(ProblemError, match=r"^experiment\.wall_damping: 1e\+07 N s/m makes"):
        simulate(problem, design, experiment=Experiment(wall_damping=1e7, duration=2.0))


@pytest.mark.parametrize("flag, value", [("--pose", "1,1"), ("--rig", PROBLEMS / "rigs" / "table-4.1.yaml")])
def test_engine_options_without_the_engine_are_refused(designs, flag, value):
    code, _, err = run_cli("simulate", designs["seed"], flag, value)
    assert code == 2
    assert_one_line_error(err, rf"{flag}: is used only by the MuJoCo engine and would be ignored; add --engine mujoco")


@pytest.mark.parametrize("pose, joint", [("1e300,1", 0), ("0.5,nan", 1), ("0.5,-inf", 1)])
def test_a_pose_beyond_any_angle_is_refused_as_such(pose, joint):
    from synth.engine.command import _pose

    with pytest.raises(ProblemError, match=rf"^--pose: joint {joint} is .* rad, not a finite angle within \+-100 rad"):
        _pose(pose)


# ---- files that are not regular files ---------------------------------------------------------------


@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_paths_that_are_not_regular_files_are_refused(designs, tmp_path, kind):
    path = tmp_path / "thing"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.mkdir()
    what = "a FIFO \\(named pipe\\)" if kind == "fifo" else "a folder"
    for args in (("run", path), ("verify", path), ("simulate", path), ("verify", designs["seed"], "--problem", path)):
        proc = synth(*args, timeout=120)  # a FIFO opened for reading would block forever
        assert proc.returncode == 2 and proc.stdout == ""
        assert_one_line_error(proc.stderr, rf"{path}: is {what}, not a regular file")


def test_a_urdf_that_is_a_fifo_is_refused(tmp_path):
    from synth.model.arm import UrdfArm

    os.mkfifo(tmp_path / "arm.urdf")
    with pytest.raises(ProblemError, match=r"^arm\.urdf: .*arm\.urdf' is a FIFO \(named pipe\), not a regular file"):
        UrdfArm(tmp_path / "arm.urdf", "tool")
    raw = read_yaml((PROBLEMS / "rig-arm-position.yaml"))
    raw["manipulator"] = {"arm": {"urdf": "arm.urdf", "tip": "tool", "joints": [[0.1, 0.2]]}}
    with pytest.raises(ProblemError, match=r"'arm\.urdf' is a FIFO \(named pipe\), not a regular file"):
        load_problem(raw, base_dir=tmp_path)


# ---- optional dependencies ----------------------------------------------------------------------------

_TRIGGERS = {
    "pinocchio": ("arm", "from synth.model.arm import UrdfArm; UrdfArm('arm.urdf', 'tool')"),
    "matplotlib": ("plots", "from synth.plots import pyplot; pyplot()"),
    "mujoco": ("mujoco", "from synth.engine.linear import _linear_rig; _linear_rig(None)"),
    "cvxpy": ("cvxpy", "from synth.synthesis.backends.cvxpy_scp import _installed; _installed()"),
    "distributed": ("dask", "from synth.studies.sweep import _client; _client(1, None, print)"),
    "dask": ("dask", "from synth.studies.sweep import _client; _client(1, None, print)"),
}


@pytest.mark.parametrize("module", sorted(_TRIGGERS))
def test_a_missing_optional_library_names_its_extra(module):
    """Each optional import with the library absent (``sys.modules[name] = None`` blocks it): the one line naming the
    extra."""
    extra, code = _TRIGGERS[module]
    script = (
        "import sys\n"
        f"sys.modules[{module!r}] = None\n"
        "try:\n"
        f"    {code}\n"
        "except Exception as exc:\n"
        "    print(type(exc).__name__, exc)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 0, proc.stderr
    line = proc.stdout.strip()
    assert "\n" not in line and f"pip install 'synth-impedance[{extra}]'" in line, line
    if module not in ("distributed", "dask"):  # the sweep says it as a --workers error
        assert line == (
            f"MissingExtra {module} is not installed; install the extra that "
            f"provides it: pip install 'synth-impedance[{extra}]'"
        )


def test_the_cli_names_the_extra_of_a_missing_backend():
    script = (
        "import sys\nsys.modules['cvxpy'] = None\nfrom synth.cli import main\n"
        f"sys.exit(main(['run', {str(SEED)!r}, '--backend', 'cvxpy', '--out', {str(ROOT / '.never-written')!r}]))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    assert proc.returncode == 2 and proc.stdout == ""
    assert_one_line_error(
        proc.stderr,
        r"cvxpy is not installed; install the extra that provides it: pip install 'synth-impedance\[cvxpy\]'",
    )
    assert not (ROOT / ".never-written").exists()


def test_no_message_names_the_other_project():
    """``synth`` on PyPI is another project: every install hint names synth-impedance."""
    for path in (ROOT / "synth").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "install 'synth[" not in text and 'install "synth[' not in text, path


def test_design_error_for_a_problem_without_fixed_parts_is_not_raised_for_its_own(designs):
    """The stored problem always fits its controller (the check runs only when another is given)."""
    from synth.controller.file import load_controller

    cf = load_controller(designs["seed"])
    assert cf.design is not None
    with pytest.raises(DesignError, match=r"servo\.kp is fixed at 25148"):
        load_controller(designs["seed"], problem=PROBLEMS / "lab-rig.yaml")


# ---- the sampled check at its edges -------------------------------------------------------------------


def test_a_single_wall_is_held_or_not_never_both(designs):
    """``wall_range: [k, k]``: the summary said "stable against every wall" while the headline said "unstable already
    at k"."""
    from synth.criteria.sampled_loop import check_sampled
    from synth.model.closed_loop import decay_rate
    from synth.model.law import runtime_law
    from synth.model.plant import plant_of
    from synth.problem.spec import Runtime

    problem, design, _ = read_controller(designs["seed"])
    plant = plant_of(problem)
    law = runtime_law(plant, design, Runtime())
    for wall in (1e3, 3e4):  # the seed design's sampled loop holds walls to 2.5e4 N/m
        rep = check_sampled(plant, design, Runtime(wall_range=(wall, wall)))
        stable = decay_rate(plant, plant.modes[0], law, wall) < -rep.tolerance  # the eigenvalues themselves
        assert stable == (wall == 1e3)
        assert rep.holds_everywhere is stable and (rep.stable_wall_range is not None) is stable
        assert rep.stable_walls == (((wall, wall),) if stable else ()) and rep.unstable_walls == (
            () if stable else ((wall, wall),)
        )


def test_a_single_required_wall_is_designed_for():
    """``runtime.wall_stiffness: [1e3, 1e3]`` stopped the design with "min() arg is an empty sequence"."""
    from synth import synthesize

    raw = read_yaml(SEED)
    raw["runtime"] = {"wall_stiffness": [1.0e3, 1.0e3]}
    result = synthesize(load_problem(raw), starts=1)
    assert result.status == "verified" and result.sampled_report().required_holds


def test_a_decaying_loop_at_a_tiny_sample_time_is_not_called_unstable(designs):
    """At Ts = 1e-7 s every eigenvalue decays but |z| is within the tolerance of 1: not proven, not unstable."""
    from synth.criteria.sampled_loop import check_sampled
    from synth.model.plant import plant_of
    from synth.problem.spec import Runtime

    problem, design, _ = read_controller(designs["seed"])
    plant = plant_of(problem)
    rep = check_sampled(plant, design, Runtime(sample_time=1e-7, wall_range=(1e2, 1e3)))
    assert not rep.stable_walls and all(s.worst_sigma < 0 for s in rep.scenarios)
    assert (
        rep.undecided
        and "not proven stable against any wall in [100, 1000] N/m: every eigenvalue decays" in rep.summary()
    )
    assert "unstable against every wall" not in rep.summary()
    # the same loop at 10 us, where the tolerance (0.01 1/s) is far below the slowest decay (about 0.73 1/s): stable
    assert check_sampled(plant, design, Runtime(sample_time=1e-5, wall_range=(1e2, 1e3))).holds_everywhere
