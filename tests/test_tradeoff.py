"""synth tradeoff on a small range: verified controllers, J non-decreasing with the wall range, the CLI's files."""

from __future__ import annotations

import json

import pytest
from conftest import PROBLEMS, assert_one_line_error, run_cli

from synth.studies.tradeoff import point_dir, tradeoff
from synth.verify import verify

SEED_1E5 = PROBLEMS / "seed-sampled-1e5.yaml"


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("tradeoff")
    return out, tradeoff(SEED_1E5, wall_max=(1e3, 1e4), sample_times=(1e-3,), points=2, out=out)


@pytest.mark.slow
def test_points_are_verified_controllers_with_j_non_decreasing(small):
    out, res = small
    assert len(res.points) == 2 and all(p.verified for p in res.points)
    js = [p.objective for p in sorted(res.points, key=lambda p: p.wall_max)]
    assert js[0] <= js[1] * (1 + 1e-9)
    for p in res.points:
        path = point_dir(out, p.sample_time, p.wall_max) / "controller.json"
        assert path == p.path and path.exists()
        v = verify(path)
        assert v.status == "verified"
        assert v.sampled.required == (1e2, p.wall_max) and v.sampled.required_holds
        assert json.loads(path.read_text())["problem"]["runtime"]["sample_time"] == pytest.approx(1e-3)


@pytest.mark.slow
def test_table_names_every_point_and_the_continuous_optimum(small):
    _, res = small
    text = res.table()
    assert "1e+03" in text and "1e+04" in text and "continuous optimum" in text


def test_cli_rejects_a_bad_range():
    code, _, err = run_cli("tradeoff", str(SEED_1E5), "--wall-max", "1e5:1e3")
    assert code == 2 and "--wall-max" in err and "LO:HI" in err


def test_a_point_the_problem_cannot_be_is_refused_before_any_synthesis(tmp_path, monkeypatch):
    """The uncertain base's 9 models at 2000 points are too many for the sampled constraint every point imposes."""
    import synth.studies.tradeoff as study
    from synth.errors import ProblemError

    def no_synthesis(*args, **kwargs):
        raise AssertionError("a synthesis ran before every trade-off point was checked")

    monkeypatch.setattr(study, "synthesize", no_synthesis)
    with pytest.raises(ProblemError, match=r"^grid\.points: .* at the trade-off point Ts = 0\.001 s"):
        study.tradeoff(PROBLEMS / "seed-uncertain-base.yaml", wall_max=(1e3, 1e4), sample_times=(1e-3,), points=2)
    monkeypatch.undo()
    code, out, err = run_cli(
        "tradeoff", PROBLEMS / "seed-uncertain-base.yaml", "--wall-max", "1e3:1e4", "--out", tmp_path / "t"
    )
    assert code == 2 and out == "" and not (tmp_path / "t").exists()
    assert_one_line_error(err, r"grid\.points: .*runtime\.wall_stiffness \[100, 1e\+03\] N/m; use at most")


def test_suggestion_names_higher_order_shorter_sample_time_and_alpha():
    from synth.problem.spec import load_problem
    from synth.studies.tradeoff import suggestions

    text = suggestions(load_problem(SEED_1E5), 1e-3, 1e6)
    assert "order: 3" in text and "shorter sample time" in text and "servo.alpha below 20" in text


@pytest.mark.slow
def test_the_stiffest_quarter_millisecond_point_is_refined_to_a_fixed_point_below_the_first_curve():
    """At 0.25 ms and walls to 1e6 N/m one refinement left J at 0.427317, above the first (SLSQP) curve's 0.427313;
    refined until it stops gaining, it is below."""
    from synth.problem.spec import load_problem
    from synth.studies.tradeoff import _at
    from synth.synthesis.core import synthesize

    res = tradeoff(SEED_1E5, wall_max=(1e3, 1e6), sample_times=(2.5e-4,), points=4)
    last = max(res.points, key=lambda p: p.wall_max)
    # the first (SLSQP) curve's 0.427313, within the solvers' relative tolerance of 1e-4
    assert last.verified and last.objective <= 0.427313 * (1 + 1e-4)
    again = synthesize(_at(load_problem(SEED_1E5), 2.5e-4, 1e6), start=last.result.design)
    assert again.status != "verified" or again.objective >= last.objective * (1.0 - 1e-9)
