"""``verified`` means the controller as it runs holds its walls, never the continuous certificate alone.

A design is verified only when its sampled loop, at the runtime's own sample time, holds
the required walls: ``runtime.wall_stiffness``, or by default every wall from the softest
of ``runtime.wall_range`` up to ``experiment.wall_stiffness``. The verdicts are checked
against the independent sampled loop of ``tests/test_sampled.py`` (SciPy's zero-order hold
and bilinear transform, NumPy's eigenvalues), and a URDF whose numbers the parser would
drop is refused before anything is designed from it.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import (
    HAND_ALPHA,
    HAND_TAUS,
    PROBLEMS,
    SEED,
    SEED_FORCE,
    assert_one_line_error,
    read_json,
    run_cli,
    seed_dict,
    write_yaml,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_arm import SEED as SEED_ARM
from test_arm import planar_urdf
from test_sampled import _reference_loop

from synth import load_problem, synthesize
from synth.model.arm import UrdfArm
from synth.model.design import Design
from synth.model.plant import plant_of
from synth.problem.spec import read_yaml
from synth.verdict import assess, required_walls


def _seed_known_phase(experiment_wall: float):
    raw = seed_dict()
    raw["robustness"] = {"phase": "known"}
    raw["experiment"] = {"wall_stiffness": experiment_wall}
    return load_problem(raw)


@pytest.mark.parametrize("wall, holds", [(3e3, True), (2e4, False)])
def test_the_hand_design_is_verified_only_up_to_the_walls_its_sampled_loop_holds(wall, holds):
    # the seed's hand design holds walls up to about 7e3 N/m at 1 ms (docs/theory.md, the sampled loop)
    problem = _seed_known_phase(wall)
    plant = plant_of(problem)
    design = Design.from_alpha(plant, HAND_ALPHA, HAND_TAUS)
    v = assess(problem, design)
    assert v.continuous, "phase known: stable, no crossing, realisable"
    max_z = _reference_loop(plant, design, problem.runtime)
    assert (max_z(wall) < 1.0) is holds, "the independent loop decides the wall"
    assert v.holds is holds
    assert required_walls(problem) == ((100.0, wall), "experiment.wall_stiffness")
    assert "up to experiment.wall_stiffness by default" in v.headline
    if not holds:
        assert any("required by experiment.wall_stiffness" in line for line in v.diagnosis), v.diagnosis


def test_a_design_that_fails_the_experiment_wall_is_designed_again_with_it(tmp_path):
    problem = load_problem(SEED_FORCE)
    result = synthesize(problem)
    assert result.status == "verified", result.diagnosis
    wall = problem.experiment.wall_stiffness
    rng = result.sampled.stable_wall_range
    assert rng is not None and rng[1] >= wall
    max_z = _reference_loop(plant_of(problem), result.design, problem.runtime)
    for k in np.geomspace(problem.runtime.wall_range[0], wall, 7):
        assert max_z(k) < 1.0, f"the independent loop is unstable against {k:.4g} N/m"


def test_export_at_a_sample_time_whose_loop_fails_writes_no_runtime_file_unless_forced(tmp_path):
    out = tmp_path / "seed"
    code, _, err = run_cli("run", SEED, "--out", out)
    assert code == 0, err
    slow = tmp_path / "slow"
    code, _, err = run_cli("export", out / "controller.json", "--sample-time", "0.1", "--out", slow)
    assert code == 3
    assert "not verified" in err and "sampled loop" in err
    assert not any(p.name.endswith((".c", ".h", ".yaml")) for p in slow.glob("*")) if slow.exists() else True
    code, _, err = run_cli("export", out / "controller.json", "--sample-time", "0.1", "--out", slow, "--force")
    assert code == 3
    (header,) = slow.glob("*_controller.h")
    text = header.read_text(encoding="utf-8")
    assert "NOT VERIFIED" in text and "Certificate status: verified" not in text
    data = read_json(slow / "controller.json")
    assert data["status"] == "unverified" and data["sampled"]["required"]["holds"] is False


@pytest.mark.parametrize(
    "old, new, what",
    [
        ('mass value="6.97"', 'mass value="nan"', r"link 'link0': <mass value> is 'nan', not a finite number"),
        ('ixx="0.2262"', 'ixx="inf"', r"<inertia ixx> is 'inf', not a finite number"),
        ('mass value="6.97"', 'mass value="-2"', r"mass -2 kg is negative"),
        ('ixx="0.2262" iyy="0.2262" izz="0.2262"', 'ixx="1" iyy="0.1" izz="0.1"', r"not that of a rigid body"),
        ('xyz="0.202 0 0"', 'xyz="0.202 nan 0"', r"joint 'q1': <origin xyz>"),
    ],
    ids=["nan-mass", "inf-inertia", "negative-mass", "unphysical-inertia", "nan-origin"],
)
def test_a_urdf_the_parser_would_read_lighter_is_refused(tmp_path, old, new, what):
    pytest.importorskip("pinocchio")
    good = planar_urdf(SEED_ARM, tmp_path / "arm.urdf")
    assert UrdfArm(good, "tool").dof == 2
    text = (tmp_path / "arm.urdf").read_text(encoding="utf-8")
    assert old in text
    (tmp_path / "arm.urdf").write_text(text.replace(old, new, 1), encoding="utf-8")
    raw = seed_dict()
    raw["manipulator"] = {"arm": {"urdf": "arm.urdf", "tip": "tool", "joints": [0.3, 1.2]}, "normal": [1.0, 0.0, 0.0]}
    path = write_yaml(tmp_path / "problem.yaml", raw)
    out = tmp_path / "out"
    code, _, err = run_cli("run", path, "--out", out)
    assert code == 2
    assert_one_line_error(err, r"arm\.urdf", what)
    assert not out.exists()


def test_analyze_judges_a_design_as_synthesize_does_over_the_box():
    # base.ranges: the judge's models are a grid of the box, more than the design models
    from conftest import PROBLEMS

    from synth import analyze
    from synth.verdict import certificate_plant

    problem = load_problem(PROBLEMS / "seed-uncertain-base.yaml")
    assert problem.base.ranges is not None
    result = synthesize(problem)
    again = analyze(problem, result.design)
    judge = certificate_plant(problem)
    assert len(judge.models()) > len(plant_of(problem).models())
    assert len(again.certificate.scenarios) == len(judge.models())
    assert again.status == result.status == assess(problem, result.design).status
    assert again.objective == pytest.approx(result.objective, rel=1e-12)


def test_a_loop_too_fast_to_judge_is_not_headlined_unstable():
    # at 1e-7 s every eigenvalue decays, but more slowly than the tolerance on ln|z|/Ts can resolve
    raw = seed_dict()
    raw["runtime"] = {"sample_time": 1e-7, "wall_range": [1.0e3, 1.0e3]}
    raw["experiment"] = {"wall_stiffness": 1.0e3}
    problem = load_problem(raw)
    plant = plant_of(problem)
    v = assess(problem, Design.from_alpha(plant, 20.0, [(1e-3, 0.0279)]))
    assert v.sampled.undecided
    assert "not proven stable at 1e3 N/m" in v.headline and "unstable" not in v.headline
    assert (
        not v.holds
        and len(v.diagnosis) == 1
        and v.diagnosis[0].startswith(
            "sampled loop: not proven stable (every eigenvalue decays, within the "
            "numerical tolerance) against walls [1000, 1000] N/m "
            "inside the walls required by experiment.wall_stiffness [1000, 1000] N/m (Ts = 1e-07 s, 1 sample delay)"
        )
    )


_URDF_VALUES = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "-1", "1e400", "", "abc", "0x10", "1_0", "--1", "1e-400", "0"]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_hostile_urdf_is_read_whole_or_refused_with_one_line(tmp_path, data):
    # any number of the file replaced: either every kilogram it lists reaches the model, or one line names the field
    pytest.importorskip("pinocchio")
    import re

    from synth.errors import ProblemError

    if not (tmp_path / "arm.urdf").exists():
        planar_urdf(SEED_ARM, tmp_path / "arm.urdf")
    text = (tmp_path / "arm.urdf").read_text(encoding="utf-8")
    numbers = list(re.finditer(r'(?<=")-?[0-9][0-9.e+-]*(?=")', text))
    picks = data.draw(st.lists(st.integers(0, len(numbers) - 1), min_size=1, max_size=3, unique=True))
    out, last = [], 0
    for i in sorted(picks):
        m = numbers[i]
        out += [text[last : m.start()], data.draw(_URDF_VALUES)]
        last = m.end()
    hostile = tmp_path / "hostile.urdf"
    hostile.write_text("".join(out) + text[last:], encoding="utf-8")
    try:
        arm = UrdfArm(hostile, "tool")
    except ProblemError as exc:
        message = str(exc)
        assert "\n" not in message and message.startswith("arm.urdf") or message.startswith("arm.tip"), message
        return
    listed = []
    for value in re.findall(r'<mass value="([^"]*)"', hostile.read_text(encoding="utf-8")):
        try:
            listed.append(float(value))
        except ValueError:
            listed.append(float("nan"))
    assert all(np.isfinite(listed)) and min(listed) >= 0.0, f"accepted a URDF listing the masses {listed}"
    kept = sum(float(i.mass) for i in arm.pinocchio_model.inertias)
    assert kept == pytest.approx(sum(listed), rel=1e-12), "the model does not carry the masses the file lists"


def test_a_stock_parameter_given_as_text_is_refused_as_every_number_of_a_problem_is():
    from synth.errors import ProblemError
    from synth.problem.admittance import Bounds

    assert Bounds.model_validate(2.0).fixed
    with pytest.raises(Exception, match=r"not text \(got '2'\)"):
        Bounds.model_validate("2")
    raw = read_yaml(PROBLEMS / "stock-lab-rig.yaml")
    raw["admittance"]["mass"] = "2.0"
    with pytest.raises(ProblemError, match=r"admittance\.mass.*not text"):
        load_problem(raw)


def test_the_share_of_walls_a_failing_design_misses_is_where_the_independent_loop_goes_unstable():
    # a search that meets no design ranks the failures by this share, so its answer and diagnosis are the closest
    from synth.synthesis.context import context_of
    from synth.synthesis.exchange import walls_short

    raw = seed_dict()
    raw["robustness"] = {"phase": "known"}
    raw["runtime"] = {"wall_stiffness": [1e2, 1e5]}
    problem = load_problem(raw)
    plant = plant_of(problem)
    ctx = context_of(problem, plant)
    design = Design.from_alpha(plant, HAND_ALPHA, HAND_TAUS)
    short = walls_short(ctx, design)
    assert 0.0 < short < 1.0, short
    held = 1e5 / (1e5 / 1e2) ** short
    max_z = _reference_loop(plant, design, problem.runtime)
    assert max_z(held * 0.98) < 1.0 < max_z(held * 1.02), held
    raw["runtime"] = {"wall_stiffness": [1e2, held * 0.9]}
    inside = load_problem(raw)
    assert walls_short(context_of(inside, plant_of(inside)), design) == 0.0


def test_a_problem_too_large_to_design_with_the_default_walls_says_so():
    # 16 100 points of a lag are within the continuous design cost, beyond the 16 000 of a wall requirement
    raw = seed_dict()
    raw["grid"] = {**raw["grid"], "points": 16_100}
    raw["experiment"] = {**raw.get("experiment", {}), "wall_stiffness": 1.0e6}
    result = synthesize(load_problem(raw))
    assert result.status == "unverified" and result.verdict.continuous
    lo, hi = required_walls(result.problem)[0]
    assert result.sampled.stable_wall_range[1] < hi
    note = [line for line in result.diagnosis if line.startswith("search: ")]
    assert note == [
        f"search: not designed again with the walls {lo:g}-{hi:g} N/m imposed: grid.points: 16100 points times 1 "
        "base modes times 1^2 for the filter's size is 16100, more than 16000 (the limit with runtime.wall_stiffness); "
        "use at most 16000 points, fewer base models or a smaller filter"
    ]
