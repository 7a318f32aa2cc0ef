"""Hostile inputs: each is refused in one line (exit 2) naming where, or fails as one line (exit 3), never a traceback.

Every case here crashed ``synth`` with a traceback, was silently misread, or
ran out of time or memory before these checks.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml
from conftest import SEED, assert_one_line_error, run_cli, seed_dict, write_yaml

SEED_TEXT = SEED.read_text(encoding="utf-8")


def _refused(tmp_path, text_or_data, *patterns):
    path = tmp_path / "p.yaml"
    if isinstance(text_or_data, str):
        path.write_text(text_or_data, encoding="utf-8")
    else:
        write_yaml(path, text_or_data)
    code, _, err = run_cli("run", path, "--out", tmp_path / "out", "--quiet")
    assert code == 2, err
    assert not (tmp_path / "out").exists()
    return assert_one_line_error(err, *patterns)


@pytest.mark.parametrize(
    "token, what",
    [
        ("1:30", "base-60"),
        ("0x10", "hexadecimal"),
        ("010", "leading zero"),
        ("0o10", "octal"),
        ("0b11", "binary"),
        ("1_000", "separators"),
    ],
)
def test_yaml_1_1_numbers_refused_naming_the_key(tmp_path, token, what):
    _refused(tmp_path, SEED_TEXT.replace("mass: 10.0", f"mass: {token}"), r"^synth: error: manipulator\.mass: ", what)


def test_duplicate_key_refused(tmp_path):
    _refused(
        tmp_path,
        SEED_TEXT + "manipulator: {mass: 5.0}\n",
        r"manipulator: duplicate key \(line \d+\), first given at line \d+",
    )
    nested = SEED_TEXT.replace("manipulator: {mass: 10.0}", "manipulator: {mass: 10.0, mass: 5.0}")
    _refused(tmp_path, nested, r"manipulator\.mass: duplicate key")


def test_yaml_1_2_numbers_still_read(tmp_path):
    from synth import load_problem

    path = tmp_path / "p.yaml"
    path.write_text(
        SEED_TEXT.replace("mass: 10.0", "mass: 1e1").replace("points: 2000", "points: +2000"), encoding="utf-8"
    )
    p = load_problem(path)
    assert p.manipulator.mass == 10.0 and p.grid.points == 2000


def test_huge_integer_in_problem_file(tmp_path):
    _refused(
        tmp_path, SEED_TEXT.replace("mass: 10.0", "mass: 1" + "0" * 400), r"manipulator\.mass: integer of 401 digits"
    )


def test_huge_integer_in_problem_dict():
    from synth import load_problem
    from synth.errors import ProblemError

    data = seed_dict()
    data["manipulator"]["mass"] = 10**400
    with pytest.raises(ProblemError, match=r"manipulator\.mass: .*digits"):
        load_problem(data)


def test_deep_nesting_refused(tmp_path):
    _refused(tmp_path, SEED_TEXT + "x: " + "[" * 1200 + "]" * 1200 + "\n", "nested more than 32 levels")


def test_large_file_refused_before_parsing(tmp_path):
    text = SEED_TEXT + "junk: [" + ", ".join(["1.0"] * 300_000) + "]\n"
    _refused(tmp_path, text, r"is larger than 1048576 bytes")


def test_alias_expansion_bounded(tmp_path):
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 8)]
    _refused(tmp_path, SEED_TEXT + "\n".join(lines) + "\n", "expands to more than")


@pytest.mark.parametrize(
    "change, where",
    [
        (lambda d: d.update(runtime={"sample_time": 1.0e-300}), r"runtime\.sample_time: 1e-300 .*outside"),
        (lambda d: d.update(grid={"w_min": 1e-300, "w_max": 1e300, "points": 2000}), r"grid\.w_min: 1e-300 .*outside"),
        (
            lambda d: d.update(grid={"w_min": 1e-5, "w_max": 1e8, "points": 2000}),
            r"grid\.w_max: is more than 10 decades",
        ),
        (lambda d: d["filter"].update(tau={"min": 1e-300, "max": 1e300}), r"filter\.tau.min: .*outside"),
        (lambda d: d["manipulator"].update(mass=1e-300), r"manipulator\.mass: 1e-300 is outside"),
        (
            lambda d: d["base"]["scenarios"][0].update(
                modes=[{"mass": 15.0, "damping": 300.0, "stiffness": 37500.0 * (1 + 0.1 * i)} for i in range(50)]
            ),
            r"base\.scenarios\[0\]\.modes: .*at most 8",
        ),
        (lambda d: d["base"].update(scenarios=d["base"]["scenarios"] * 300), r"base\.scenarios: .*at most 32"),
        (
            lambda d: d["base"].update(scenarios=[{"modes": [d["base"]["scenarios"][0]["modes"][0]] * 8}] * 9),
            r"base\.scenarios: have 72 modes",
        ),
        (lambda d: d["grid"].update(points=200_000), r"grid\.points: .*less than or equal to 20000"),
        (
            lambda d: d["grid"].update(points=20_000) or d["base"].update(scenarios=d["base"]["scenarios"] * 9),
            r"grid\.points: 20000 points times 9 base modes",
        ),
        (
            lambda d: d["filter"].update(sections=6) or d["grid"].update(points=5000),
            r"grid\.points: .*6\^2.*at most 4444 points",
        ),
        (
            lambda d: d.update(runtime={"wall_stiffness": [1e2, 1e4]}) or d["grid"].update(points=20_000),
            r"grid\.points: .*more than 16000 \(the limit with runtime\.wall_stiffness\)",
        ),
        (lambda d: d.update(experiment={"duration": 1e9}), r"experiment\.duration: 1e\+09 s is outside"),
    ],
)
def test_sizes_and_magnitudes_refused(tmp_path, change, where):
    data = seed_dict()
    change(data)
    _refused(tmp_path, data, where)


def _ranges(n_modes: int, free_per_mode: int) -> dict:
    data = seed_dict()
    del data["base"]["scenarios"]
    keys = ("mass", "damping", "stiffness")
    nominal = {"mass": 15.0, "damping": 300.0, "stiffness": 37500.0}
    data["base"]["ranges"] = [
        {
            k: ({"min": nominal[k] * 0.9, "max": nominal[k] * 1.1} if j < free_per_mode else nominal[k])
            for j, k in enumerate(keys)
        }
        for _ in range(n_modes)
    ]
    return data


def test_box_of_ranges_bounded(tmp_path):
    from synth import load_problem

    _refused(tmp_path, _ranges(5, 3), r"base\.ranges: has 15 uncertain parameters")  # was 32 768 models
    _refused(tmp_path, _ranges(3, 2), r"base\.ranges: has 6 uncertain parameters")
    _refused(tmp_path, _ranges(4, 1), r"base\.ranges: 4 modes with 4 uncertain parameters make 2500 mode models")
    assert load_problem(_ranges(2, 2)).base.free_parameters == 4  # 2 x 5^4 = 1250: the largest box allowed


def test_largest_sizes_accepted():
    from synth import load_problem

    data = seed_dict()
    data["grid"]["points"] = 20_000
    data["base"]["scenarios"] = [{"modes": [data["base"]["scenarios"][0]["modes"][0]] * 8}]
    assert load_problem(data).base.design_modes == 8


# ---- command-line options ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def controller(tmp_path_factory):
    d = tmp_path_factory.mktemp("ctl")
    data = seed_dict()
    data["grid"]["points"] = 200
    data["runtime"] = {"wall_range": [1.0e3, 2.0e3]}
    src = write_yaml(d / "p.yaml", data)
    code, _, err = run_cli("run", src, "--out", d, "--quiet")
    assert code == 0, err
    return d / "controller.json"


@pytest.mark.parametrize(
    "argv, where",
    [
        (["--q-on", "nan"], r"--q-on: must be a finite number \(got nan\)"),
        (["--q-on", "-1"], r"--q-on: is negative"),
        (["--q-on", "50"], r"--q-on: is after the end of the run"),
        (["--wall-stiffness", "inf"], r"--wall-stiffness: must be a finite number"),
        (["--duration", "1e9"], r"--duration: 1e\+09 s is outside the allowed \[0, 200\] s"),
        (["--out", ""], r"--out: is empty"),
    ],
)
def test_simulate_options_checked(controller, tmp_path, argv, where):
    code, _, err = run_cli("simulate", controller, *argv, *([] if "--out" in argv else ["--out", tmp_path / "sim"]))
    assert code == 2, err
    assert_one_line_error(err, where)
    assert not (tmp_path / "sim").exists()


def test_sampled_simulation_samples_bounded(controller, tmp_path, monkeypatch):
    from synth.problem import limits

    monkeypatch.setattr(limits, "MAX_SIM_SAMPLES", 10_000)
    code, _, err = run_cli("simulate", controller, "--sampled", "--duration", "20", "--out", tmp_path / "sim")
    assert code == 2
    assert_one_line_error(
        err, r"--duration: 20 s at runtime\.sample_time 0\.001 s is 2e\+04 controller samples, more than 10000"
    )


@pytest.mark.parametrize(
    "argv, where",
    [
        (["--sample-times", "inf"], r"--sample-times: must be sample times in"),
        (["--sample-times", "1e-300"], r"--sample-times: must be sample times in"),
        (["--wall-max", "1e3:inf"], r"--wall-max: must be LO:HI"),
        (["--wall-max", "nan"], r"--wall-max: must be LO:HI"),
        (["--points", "1000000"], r"--points: must be 1 to 8"),
        (["--out", " "], r"--out: is empty"),
    ],
)
def test_tradeoff_options_checked(tmp_path, argv, where):
    base = ["tradeoff", SEED, "--wall-max", "1e3:1e4"]
    code, _, err = run_cli(*base, *argv) if "--wall-max" not in argv else run_cli("tradeoff", SEED, *argv)
    assert code == 2, err
    assert_one_line_error(err, where)


@pytest.mark.parametrize(
    "argv, where",
    [
        (["--sample-time", "1e-300"], r"--sample-time: 1e-300 s is outside"),
        (["--prewarp", "1e300"], r"--prewarp: 1e\+300 rad/s is outside"),
    ],
)
def test_export_options_bounded(controller, tmp_path, argv, where):
    code, _, err = run_cli("export", controller, *argv, "--out", tmp_path / "x")
    assert code == 2, err
    assert_one_line_error(err, where)
    assert not (tmp_path / "x").exists()


def test_run_starts_bounded(tmp_path):
    code, _, err = run_cli("run", SEED, "--starts", "100000", "--out", tmp_path / "o")
    assert code == 2
    assert_one_line_error(err, r"--starts: must be 1 to 16")


@pytest.mark.parametrize("command", ["run", "report", "reproduce", "export"])
def test_empty_out_refused(controller, command):
    target = {"run": [SEED], "report": [controller], "export": [controller], "reproduce": []}[command]
    code, _, err = run_cli(command, *target, "--out", "")
    assert code == 2
    assert_one_line_error(err, r"--out: is empty")


# ---- controller files -----------------------------------------------------------------------


def _tampered(controller, tmp_path, text: str):
    path = tmp_path / "c.json"
    path.write_text(text, encoding="utf-8")
    return path


def test_controller_huge_integer_and_nesting_and_duplicates(controller, tmp_path):
    text = controller.read_text(encoding="utf-8")
    data = json.loads(text)
    for bad, where in [
        (text.replace('"kp": ', '"kp": 1' + "0" * 400 + ', "kp_old": ', 1), "integer of 401 digits"),
        (text[:-1].rstrip().rstrip("}") + '}, "x": ' + "[" * 5000 + "]" * 5000 + "}", "nested more than 32 levels"),
        (text.replace('"status": ', '"status": "verified", "status": ', 1), "duplicate key 'status'"),
    ]:
        for command in ("verify", "export", "simulate", "report"):
            out = [] if command == "verify" else ["--out", tmp_path / "o"]
            code, _, err = run_cli(command, _tampered(controller, tmp_path, bad), *out)
            assert code == 2, (command, err)
            assert_one_line_error(err, where)
    assert data["status"] == "verified"


def test_controller_with_200_sections_refused(controller, tmp_path):
    data = json.loads(controller.read_text(encoding="utf-8"))
    data["filter"]["sections"] = data["filter"]["sections"] * 200
    del data["filter"]["num"], data["filter"]["den"]
    code, _, err = run_cli("verify", _tampered(controller, tmp_path, json.dumps(data)))
    assert code == 2
    assert_one_line_error(err, r"filter\.sections has 200 sections, more than 6")


def test_export_of_filter_given_by_sections_only_is_malformed(controller, tmp_path):
    """A filter with ``sections`` but no ``num``/``den`` was a KeyError; the shipped schema requires both."""
    data = json.loads(controller.read_text(encoding="utf-8"))
    del data["filter"]["num"], data["filter"]["den"]
    code, _, err = run_cli(
        "export", _tampered(controller, tmp_path, json.dumps(data)), "--format", "json", "--out", tmp_path / "a"
    )
    assert code == 2, err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert re.search(r"filter: 'num' is a required property", err)
    assert not (tmp_path / "a").exists()


# ---- numerical failures at the command line's boundary ----------------------------------------


@pytest.mark.parametrize(
    "exc, code, pattern",
    [
        (np.linalg.LinAlgError("Singular matrix"), 3, r"numerical failure \(LinAlgError: Singular matrix\)"),
        (OverflowError("int too large to convert to float"), 3, r"numerical failure \(OverflowError"),
        (ZeroDivisionError("float division by zero"), 3, r"numerical failure \(ZeroDivisionError"),
        (RecursionError("maximum recursion depth exceeded"), 2, r"too large or too deeply nested"),
    ],
)
def test_numerical_failure_is_one_line(controller, monkeypatch, exc, code, pattern):
    import synth.commands.verify as command

    def fail(args):
        raise exc

    monkeypatch.setattr(command, "run", fail)
    got, _, err = run_cli("verify", controller)
    assert got == code
    assert_one_line_error(err, pattern)


def test_internal_error_is_one_line_exit_1(controller, monkeypatch):
    import synth.commands.verify as command

    def fail(args):
        raise KeyError("num")

    monkeypatch.setattr(command, "run", fail)
    got, _, err = run_cli("verify", controller)
    assert got == 1
    assert err.count("\n") == 1 and "Traceback" not in err and err.startswith("synth: internal error: KeyError")


def test_yaml_key_with_line_break_stays_one_line(tmp_path):
    data = seed_dict()
    data["servo"]["bad\nkey"] = 1.0
    err = _refused(tmp_path, yaml.safe_dump(data), r"servo\.bad\\nkey: unknown key")
    assert "\n" not in err
