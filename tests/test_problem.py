"""The problem schema: every bad input of the problem file is rejected with one line
naming the key path, what is wrong and how to fix it; good files load, whatever the
number notation.
"""

from __future__ import annotations

import copy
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


@pytest.mark.parametrize(
    "value",
    ["1.0e1", " 10 ", "1_0", "\u0661\u0660", "\uff11\uff10"],
    ids=["exponent", "spaces", "underscore", "arabic-indic", "fullwidth"],
)
def test_numbers_given_as_text_are_refused(value):
    """float("1_0"), float("١٠") and float("１０") are 10.0: text must stay text, and a number is needed here."""
    d = seed_dict()
    d["manipulator"]["mass"] = value
    with pytest.raises(
        ProblemError,
        match=r"^manipulator\.mass: must be a number \(got .*\): text is never read as a "
        r"number: not quoted, not !!str, not digits other than 0-9",
    ):
        load_problem(d)
    d = seed_dict()
    d["filter"]["tau"] = {"min": value, "max": 10.0}
    with pytest.raises(ProblemError, match=r"^filter\.tau\.min: must be a number \(got .*\): text is never read"):
        load_problem(d)


@pytest.mark.parametrize("written", ['"1_0"', "'10'", "!!str 10", "\u0661\u0660", "\uff11\uff10"])
def test_quoted_or_tagged_numbers_in_yaml_stay_text(written, tmp_path):
    """The strict reader keeps quoted, !!str and non-ASCII-digit scalars as text; the schema refuses them for a
    number."""
    text = SEED.read_text(encoding="utf-8")
    assert "points: 2000" in text and "mass: 10.0" in text
    for old, key in (("points: 2000", "grid.points"), ("mass: 10.0", "manipulator.mass")):
        path = tmp_path / "p.yaml"
        path.write_text(text.replace(old, f"{old.split(':')[0]}: {written}", 1), encoding="utf-8")
        with pytest.raises(
            ProblemError,
            match=rf"^{re.escape(key)}: must be a (valid integer|number) \(got '.*'\): text is never read as a number",
        ):
            load_problem(path)
    path.write_text(text.replace("points: 2000", "points: 10"), encoding="utf-8")
    assert load_problem(path).grid.points == 10  # a plain number is still a number


def test_an_alias_without_anchor_names_it(tmp_path):
    path = tmp_path / "p.yaml"
    path.write_text("name: *mass\n", encoding="utf-8")
    with pytest.raises(ProblemError, match=r"alias \*mass has no anchor .*; define &mass first$"):
        load_problem(path)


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
    [
        ("seed-fig3-13", "seed-fig3-13"),
        ("../../etc/passwd", "etc_passwd"),
        ("  ", "problem"),
        ("a b/c", "a_b_c"),
        ("..", "problem"),
        (".hidden", "hidden"),
    ],
)
def test_safe_name(name, stem):
    assert safe_name(name) == stem
    assert "/" not in safe_name(name) and not safe_name(name).startswith(".")


def test_yaml_text_round_trip(tmp_path, seed_problem):
    path = tmp_path / "again.yaml"
    path.write_text(yaml.safe_dump(seed_problem.model_dump(mode="json")), encoding="utf-8")
    assert load_problem(path) == seed_problem


# ---- manipulator.arm: the arm and its poses instead of one mass -----------------------------------

SEED_LINKS = [
    {"mass": 6.97, "inertia": 0.2262, "length": 0.202, "com": 0.0524},
    {"mass": 2.76, "inertia": 0.0098, "length": 0.1625, "com": 0.1288},
]
_ARM = {"links": SEED_LINKS, "joints": [0.3, 1.2]}
_FORM = r"give \[q1, q2, \.\.\.\] \[rad\], a list of such poses, or \{min"


def arm_dict(**manipulator) -> dict:
    """The seed problem with the seed's arm at one pose, ``manipulator`` keys replaced."""
    d = seed_dict()
    d["manipulator"] = {"arm": copy.deepcopy(_ARM), **manipulator}
    return d


def _arm(**keys):
    return {**copy.deepcopy(_ARM), **keys}


ARM_ERRORS = [
    (
        "mass-and-arm",
        {"mass": 5.0, "arm": _ARM},
        r"^manipulator: gives both mass and arm",
        r"give mass: m \[kg\] \(or \{min, max\}\), or arm",
    ),
    ("neither", {"law_mass": 5.0}, r"^manipulator: needs mass or arm", r"or arm: \{links or urdf, joints\}"),
    (
        "pose-without-arm",
        {"mass": 5.0, "law_mass": "pose"},
        r"^manipulator\.law_mass: is 'pose' but there is no arm",
        r"give a number \[kg\], or give manipulator\.arm",
    ),
    (
        "normal-without-arm",
        {"mass": 5.0, "normal": [1, 0]},
        r"^manipulator\.normal: is given without an arm",
        r"remove it",
    ),
    (
        "tangential-without-arm",
        {"mass": 5.0, "tangential": "held"},
        r"^manipulator\.tangential: is given without an arm",
        r"remove it",
    ),
    (
        "law-mass-word",
        {"arm": _ARM, "law_mass": "current"},
        r"^manipulator\.law_mass: is 'current'",
        r"or 'pose' \(with an arm\)",
    ),
    (
        "law-mass-range",
        {"arm": _ARM, "law_mass": {"min": 1, "max": 2}},
        r"^manipulator\.law_mass: must be a number",
        r"give one mass \[kg\]",
    ),
    (
        "law-mass-negative",
        {"arm": _ARM, "law_mass": -2},
        r"^manipulator\.law_mass: .*greater than 0",
        r"use a value in that range",
    ),
    (
        "tangential-unknown",
        {"arm": _ARM, "tangential": "stiff"},
        r"^manipulator\.tangential: Input should be 'free' or 'held'",
        r"use one of the listed values",
    ),
    (
        "normal-zero",
        {"arm": _ARM, "normal": [0, 0]},
        r"^manipulator\.normal: \[0\.0, 0\.0\] is not a direction",
        r"give 2 numbers, not all zero",
    ),
    ("normal-3-planar", {"arm": _ARM, "normal": [1, 0, 0]}, r"^manipulator\.normal: .*planar arm", r"give 2 numbers"),
    (
        "normal-nan",
        {"arm": _ARM, "normal": [1, float("nan")]},
        r"^manipulator\.normal\[1\]: must be a finite number",
        r"see the README",
    ),
    (
        "links-and-urdf",
        {"arm": _arm(urdf="problem.yaml", tip="tool")},
        r"^manipulator\.arm: gives both links and urdf",
        r"give links: .* or urdf: PATH with tip: NAME",
    ),
    (
        "no-links-no-urdf",
        {"arm": {"joints": [0.3, 1.2]}},
        r"^manipulator\.arm: needs links or urdf",
        r"or urdf: PATH with tip: NAME",
    ),
    ("no-links", {"arm": _arm(links=[])}, r"^manipulator\.arm\.links: .*at least 1 item", r"give at least 1 entry"),
    (
        "link-mass-zero",
        {"arm": _arm(links=[{**SEED_LINKS[0], "mass": 0}, SEED_LINKS[1]])},
        r"^manipulator\.arm\.links\[0\]\.mass: .*greater than 0",
        r"use a value in that range",
    ),
    (
        "link-length-negative",
        {"arm": _arm(links=[SEED_LINKS[0], {**SEED_LINKS[1], "length": -0.1}])},
        r"^manipulator\.arm\.links\[1\]\.length: .*greater than 0",
        r"use a value",
    ),
    (
        "link-inertia-negative",
        {"arm": _arm(links=[{**SEED_LINKS[0], "inertia": -1}, SEED_LINKS[1]])},
        r"^manipulator\.arm\.links\[0\]\.inertia: .*greater than or equal to 0",
        r"use a value",
    ),
    (
        "link-unknown-key",
        {"arm": _arm(links=[{**SEED_LINKS[0], "colour": 1}, SEED_LINKS[1]])},
        r"^manipulator\.arm\.links\[0\]\.colour: unknown key",
        r"remove it",
    ),
    (
        "tip-without-urdf",
        {"arm": _arm(tip="tool")},
        r"^manipulator\.arm\.tip: is given without urdf",
        r"give tip: NAME .* together with urdf",
    ),
    (
        "urdf-without-tip",
        {"arm": {"urdf": "problem.yaml", "joints": [0.3, 1.2]}},
        r"^manipulator\.arm\.tip: missing key",
        r"together with urdf",
    ),
    (
        "urdf-missing",
        {"arm": {"urdf": "robots/none.urdf", "tip": "tool", "joints": [0.3, 1.2]}},
        r"^manipulator\.arm\.urdf: file 'robots/none\.urdf' not found \(looked for '.*robots/none\.urdf'\)",
        r"relative to the problem file's folder",
    ),
    ("joints-missing", {"arm": {"links": SEED_LINKS}}, r"^manipulator\.arm\.joints: missing key", r"add it"),
    (
        "joints-short",
        {"arm": _arm(joints=[0.3])},
        r"^manipulator\.arm\.joints: has poses of \[1\] angles for 2 links",
        r"one angle \[rad\] per joint",
    ),
    (
        "joints-ragged",
        {"arm": _arm(joints=[[0.3, 1.2], [0.3, 1.2, 0.1]])},
        r"^manipulator\.arm\.joints: has poses of \[2, 3\] angles for 2 links",
        r"one angle \[rad\] per joint",
    ),
    (
        "joints-mixed",
        {"arm": _arm(joints=[[0.3, 1.2], 0.4])},
        r"^manipulator\.arm\.joints: mixes angles and lists of angles",
        _FORM,
    ),
    (
        "joints-text",
        {"arm": _arm(joints="upright")},
        r"^manipulator\.arm\.joints: is not a pose, a list of poses or a box \(got 'upright'\)",
        _FORM,
    ),
    ("joints-empty", {"arm": _arm(joints=[])}, r"^manipulator\.arm\.joints: is not a pose", _FORM),
    (
        "angle-text",
        {"arm": _arm(joints=[0.3, "bent"])},
        r"^manipulator\.arm\.joints: pose 0, joint 1 must be a number \(got 'bent'\)",
        r"give every angle as a number \[rad\]",
    ),
    (
        "angle-boolean",
        {"arm": _arm(joints=[[0.3, 1.2], [True, 1.2]])},
        r"^manipulator\.arm\.joints: pose 1, joint 0 must be a number, not a boolean",
        r"\[rad\]",
    ),
    (
        "angle-huge",
        {"arm": _arm(joints=[0.3, 1e3])},
        r"^manipulator\.arm\.joints: pose 0, joint 1 is 1000\.0",
        r"within \+-100",
    ),
    (
        "angle-nan",
        {"arm": _arm(joints=[0.3, float("nan")])},
        r"^manipulator\.arm\.joints: pose 0, joint 1 must be a finite number",
        r"\[rad\]",
    ),
    (
        "too-many-poses",
        {"arm": _arm(joints=[[0.3, 1.2]] * 33)},
        r"^manipulator\.arm\.joints: lists 33 poses, more than 32",
        r"or a box \{min, max, points\}",
    ),
    (
        "box-min-above-max",
        {"arm": _arm(joints={"min": [0, 1.5], "max": [1, 1.0], "points": 3})},
        r"^manipulator\.arm\.joints\.min: is above max at joint 1 \(1\.5 > 1 rad\)",
        r"swap them or widen the box",
    ),
    (
        "box-lengths",
        {"arm": _arm(joints={"min": [0, 1], "max": [1], "points": 3})},
        r"^manipulator\.arm\.joints\.max: has 1 angles, min has 2",
        r"one angle \[rad\] per joint in both",
    ),
    (
        "box-joints",
        {"arm": _arm(joints={"min": [0, 1, 0], "max": [1, 1, 0], "points": 3})},
        r"^manipulator\.arm\.joints: has poses of \[3\] angles for 2 links",
        r"per joint",
    ),
    (
        "box-one-point",
        {"arm": _arm(joints={"min": [0, 1], "max": [1, 2], "points": 1})},
        r"^manipulator\.arm\.joints\.points: .*greater than or equal to 2",
        r"use a value in that range",
    ),
    (
        "box-too-big",
        {"arm": _arm(joints={"min": [0, 1], "max": [1, 2], "points": 65})},
        r"^manipulator\.arm\.joints\.points: 65 per joint over 2 moving joints make 4225 poses, more than 4096",
        r"use at most 64 points",
    ),
    (
        "box-no-points",
        {"arm": _arm(joints={"min": [0, 1], "max": [1, 2]})},
        r"^manipulator\.arm\.joints\.points: missing key",
        r"add it",
    ),
    (
        "box-unknown-key",
        {"arm": _arm(joints={"min": [0, 1], "max": [1, 2], "points": 3, "step": 1})},
        r"^manipulator\.arm\.joints\.step: unknown key",
        r"remove it",
    ),
    (
        "box-angle-text",
        {"arm": _arm(joints={"min": [0, "x"], "max": [1, 2], "points": 3})},
        r"^manipulator\.arm\.joints\.min\[1\]: must be a number \(got 'x'\)",
        r"see the README",
    ),
    (
        "arm-not-mapping",
        {"arm": 5},
        r"^manipulator\.arm: must be a mapping of keys \(got 5\)",
        r"see the README for its keys",
    ),
    (
        "arm-unknown-key",
        {"arm": _arm(pose=[0, 1])},
        r"^manipulator\.arm\.pose: unknown key",
        r"remove it or check its spelling",
    ),
]


@pytest.mark.parametrize("case", ARM_ERRORS, ids=[c[0] for c in ARM_ERRORS])
def test_bad_arm_is_rejected_with_path_and_fix(case, tmp_path):
    _, manipulator, where, fix = case
    d = seed_dict()
    d["manipulator"] = manipulator
    path = tmp_path / "problem.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False), encoding="utf-8")
    for load in (lambda: load_problem(path), lambda: load_problem(d, base_dir=tmp_path)):
        with pytest.raises(ProblemError, match=where) as info:
            load()
        msg = str(info.value)
        assert "\n" not in msg and info.value.fix and msg.endswith(info.value.fix)
        assert re.search(fix, info.value.fix), msg


def test_arm_defaults_and_the_law_mass():
    man = load_problem(arm_dict()).manipulator
    assert man.mass is None and man.normal == (1.0, 0.0) and man.tangential == "free"
    assert man.law_mass == "pose" and man.law_mass_is_pose
    assert man.arm.joints == ((0.3, 1.2),) and man.arm.dof == 2
    with pytest.raises(
        ProblemError, match=r"^manipulator\.law_mass: is 'pose': the law's mass follows the pose; take the masses from"
    ):
        _ = man.law_mass_value
    with pytest.raises(
        ProblemError, match=r"^manipulator\.arm: gives its masses at its poses, not as one range; take them from"
    ):
        _ = man.mass_range
    fixed = load_problem(arm_dict(law_mass=6.5, tangential="held", normal=[0, -2])).manipulator
    assert (
        not fixed.law_mass_is_pose
        and fixed.law_mass_value == 6.5
        and fixed.tangential == "held"
        and fixed.normal == (0.0, -2.0)
    )
    seed = load_problem(SEED).manipulator
    assert not seed.law_mass_is_pose and seed.law_mass_value == seed.mass == 10.0 and seed.mass_range == (10.0, 10.0)


def test_a_mass_problem_dumps_as_before_the_arm_keys():
    assert load_problem(SEED).model_dump(mode="json")["manipulator"] == {"mass": 10.0, "law_mass": None}
    arm = load_problem(arm_dict()).model_dump(mode="json")["manipulator"]
    assert set(arm) == {"arm", "normal", "law_mass", "tangential"}


@pytest.mark.parametrize(
    "joints",
    [[0.3, 1.2], [[0.3, 1.2], [-1.2042, 1.2]], {"min": [-1.4042, 0.9], "max": [-1.0042, 1.5], "points": 5}],
    ids=["pose", "list", "box"],
)
def test_arm_problem_round_trips_and_hashes(joints, tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text(
        yaml.safe_dump(arm_dict(arm={"links": SEED_LINKS, "joints": joints}, tangential="held")), encoding="utf-8"
    )
    first, again = load_problem(path), load_problem(path)
    assert first == again and hash(first) == hash(again) and first is not again
    assert load_problem(first.model_dump(mode="json")) == first
    dumped = tmp_path / "dumped.yaml"
    dumped.write_text(yaml.safe_dump(first.model_dump(mode="json")), encoding="utf-8")
    assert load_problem(dumped) == first
    assert {first: 1}[again] == 1


def test_urdf_path_is_taken_from_the_problem_files_folder(tmp_path, monkeypatch):
    folder = tmp_path / "rig"
    (folder / "robots").mkdir(parents=True)
    (folder / "robots" / "arm.urdf").write_text("<robot name='planar'/>", encoding="utf-8")
    d = arm_dict(arm={"urdf": "robots/arm.urdf", "tip": "tool", "joints": [0.3, 1.2]})
    (folder / "arm.yaml").write_text(yaml.safe_dump(d), encoding="utf-8")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    p = load_problem(folder / "arm.yaml")
    assert p.manipulator.arm.urdf == str((folder / "robots" / "arm.urdf").resolve())
    assert p.manipulator.normal == (1.0, 0.0, 0.0) and p.manipulator.arm.links is None
    assert load_problem(p.model_dump(mode="json")) == p  # resolved once, then absolute
    with pytest.raises(ProblemError, match=r"^manipulator\.arm\.urdf: file 'robots/arm\.urdf' not found"):
        load_problem(d)  # a dictionary: from the current directory
    assert load_problem(d, base_dir=folder) == p
    monkeypatch.chdir(folder)
    assert load_problem(d) == p
