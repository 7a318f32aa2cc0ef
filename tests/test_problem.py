"""The problem schema: every bad input of the problem file is rejected with one line
naming the key path, what is wrong and how to fix it; good files load, whatever the
number notation.
"""

from __future__ import annotations

import re

import pydantic
import pytest
import yaml
from conftest import BAD_INPUTS, PROBLEMS, SEED, bad_input_text, seed_dict

from synth import ProblemError, load_problem
from synth.problem.spec import Problem, safe_name


@pytest.mark.parametrize("case", BAD_INPUTS, ids=[c[0] for c in BAD_INPUTS])
def test_bad_input_is_rejected_with_path_and_fix(case, tmp_path):
    _, _, where, fix = case
    path = tmp_path / "problem.yaml"
    path.write_text(bad_input_text(case), encoding="utf-8")
    with pytest.raises(ProblemError, match=where) as info:
        load_problem(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert re.search(fix, msg), msg
    assert msg.count("(got ") <= 1, msg
    # "path: what; fix" with the fix after the last semicolon
    assert info.value.fix and msg.endswith(info.value.fix)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("case", [c for c in BAD_INPUTS if not isinstance(c[1], str)], ids=lambda c: c[0])
def test_bad_dict_is_rejected_like_the_file(case):
    _, how, where, _ = case
    d = seed_dict()
    how(d)
    with pytest.raises(ProblemError, match=where):
        load_problem(d)


def test_missing_file_names_the_path(tmp_path):
    with pytest.raises(ProblemError, match=r"nope\.yaml: no such file; check the path"):
        load_problem(tmp_path / "nope.yaml")


def test_non_text_key():
    d = seed_dict()
    d[3] = "x"
    with pytest.raises(ProblemError, match=r"^3: key is not text"):
        load_problem(d)


NUMBERS = """\
name: numbers
scheme: position
manipulator: {mass: 1.0e1}
desired: {mass: 1e0, damping: 14e-1, stiffness: +1.}
base:
  scenarios:
    - modes:
        - {mass: 1.5E1, damping: 3e2, stiffness: 3.75e4}
  uncertainty_factor: 1
servo:
  alpha: {min: 2e1, max: 1.0e2}
filter: {structure: lag, sections: 1, tau: {min: 1e-3, max: 1.0e+1}}
grid: {w_min: 1e-1, w_max: 1.0e3, points: 2000}
objective: {band: [1e-1, 1e1]}
"""


def test_exponent_numbers_are_numbers(tmp_path):
    path = tmp_path / "numbers.yaml"
    path.write_text(NUMBERS, encoding="utf-8")
    p = load_problem(path)
    seed = load_problem(SEED)
    assert p.model_dump(exclude={"name"}) == seed.model_dump(exclude={"name"})
    assert p.filter.tau.min == 1e-3 and p.base.scenarios[0].modes[0].stiffness == 37500.0
    assert isinstance(p.manipulator.mass, float)


def test_numbers_given_as_text_are_accepted():
    d = seed_dict()
    d["manipulator"]["mass"] = "1.0e1"
    d["filter"]["tau"] = {"min": "1e-3", "max": " 10 "}
    p = load_problem(d)
    assert p.manipulator.mass == 10.0 and p.filter.tau.min == 1e-3 and p.filter.tau.max == 10.0


@pytest.mark.parametrize("path", sorted(PROBLEMS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_problems_load(path):
    p = load_problem(path)
    assert isinstance(p, Problem)
    assert load_problem(p.model_dump(mode="json")) == p


def test_problem_is_immutable(seed_problem):
    with pytest.raises(pydantic.ValidationError, match="frozen"):
        seed_problem.name = "other"  # type: ignore[misc]


def test_alpha_number_fixes_it():
    d = seed_dict()
    d["servo"]["alpha"] = 20
    p = load_problem(d)
    assert p.servo.alpha.min == p.servo.alpha.max == 20.0 and p.servo.alpha.fixed


def test_band_at_grid_edges_is_accepted():
    d = seed_dict()
    d["objective"]["band"] = [d["grid"]["w_min"], d["grid"]["w_max"]]
    assert load_problem(d).objective.band == (0.1, 1000.0)


def test_force_problem_without_servo_loads():
    d = seed_dict()
    d["scheme"] = "force"
    del d["servo"]
    assert load_problem(d).servo is None


@pytest.mark.parametrize(
    ("name", "stem"),
    [("seed-fig3-13", "seed-fig3-13"), ("../../etc/passwd", "etc_passwd"), ("  ", "problem"), ("a b/c", "a_b_c"), ("..", "problem"), (".hidden", "hidden")],
)
def test_safe_name(name, stem):
    assert safe_name(name) == stem
    assert "/" not in safe_name(name) and not safe_name(name).startswith(".")


def test_yaml_text_round_trip(tmp_path, seed_problem):
    path = tmp_path / "again.yaml"
    path.write_text(yaml.safe_dump(seed_problem.model_dump(mode="json")), encoding="utf-8")
    assert load_problem(path) == seed_problem
