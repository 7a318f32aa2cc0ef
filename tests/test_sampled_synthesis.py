"""The sampled loop as a synthesis constraint, on the seed example at 1 ms held to 1e5 N/m (docs/theory.md section
7)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SEED_1E5, math7_reference

from synth.model.closed_loop import closed_loop_matrix, sigma_tolerance
from synth.model.law import discrete_law
from synth.model.plant import plant_of
from synth.problem.spec import load_problem
from synth.synthesis.backends import load
from synth.synthesis.context import context_of
from synth.synthesis.continuation import wall_continuation
from synth.synthesis.core import synthesize
from synth.synthesis.objective import grid_of
from synth.verify import assess

#: the reference design of docs/theory.md section 7 (kept under this name for the benchmarks that import it)
_reference = math7_reference


@pytest.fixture(scope="module")
def seed_result(sampled_1e5_result):
    return sampled_1e5_result


@pytest.mark.slow
def test_seed_1e5_is_verified_with_small_j(seed_result):
    r = seed_result
    assert r.status == "verified", r.diagnosis
    assert r.objective <= 0.24
    assert r.certificate.holds and r.certificate.ratio.max_ratio < 1.0
    assert r.sampled.required_holds
    assert r.design.alpha >= 20.0 * (1 - 1e-9)


@pytest.mark.slow
def test_seed_1e5_sampled_loop_stable_on_denser_walls(seed_result):
    """Independent of the check it was made with: one eigenvalue problem per wall, 200 walls per decade."""
    prob = seed_result.problem
    pl = plant_of(prob)
    rt = prob.runtime
    law = discrete_law(
        pl,
        seed_result.design,
        sample_time=rt.sample_time,
        delay_samples=rt.delay_samples,
        method=rt.method,
        prewarp=rt.prewarp,
    )
    walls = np.logspace(2, 5, 601)
    tol = sigma_tolerance(rt.sample_time)
    worst = max(
        float(np.max(np.log(np.abs(np.linalg.eigvals(closed_loop_matrix(pl, pl.modes[0], law, k)))))) / rt.sample_time
        for k in walls
    )
    assert worst < -tol


def test_reference_design_fails_the_requirement_that_the_synthesis_meets():
    """The reference design of docs/theory.md section 7 stops just short of 1e5 N/m with Tustin prewarped: the
    constraint is not a formality."""
    prob = load_problem(SEED_1E5)
    v = assess(prob, _reference(plant_of(prob)))
    assert not v.sampled.required_holds
    assert v.sampled.stable_wall_range[1] > 9e4


@pytest.mark.slow
def test_without_the_constraint_the_continuous_optimum_fails_at_1e5():
    data = load_problem(SEED_1E5).model_dump(mode="python")
    data["runtime"]["wall_stiffness"] = None
    r = synthesize(data, starts=1)
    assert r.status == "verified"
    rep = r.sampled_report()
    assert rep.stable_wall_range is None or rep.stable_wall_range[1] < 1e5


@pytest.mark.slow
def test_wall_continuation_reaches_a_verified_design():
    """From the continuous optimum, raising the required wall step by step ends on a design that holds (checked on
    denser walls)."""
    data = load_problem(SEED_1E5).model_dump(mode="python")
    data["runtime"]["wall_stiffness"] = (1e2, 5e4)
    prob = load_problem(data)
    pl = plant_of(prob)
    out = wall_continuation(prob, pl, grid_of(prob), load("sampled"), 3)
    assert out is not None
    x, design, cert, _ = out
    ctx = context_of(prob, pl)
    assert ctx.holds(design, cert)
    assert cert.ratio.max_ratio < 1.0 and not any(sc.crossings for sc in cert.scenarios)
    rt = prob.runtime
    law = discrete_law(
        pl, design, sample_time=rt.sample_time, delay_samples=rt.delay_samples, method=rt.method, prewarp=rt.prewarp
    )
    tol = sigma_tolerance(rt.sample_time)
    worst = max(
        float(np.max(np.log(np.abs(np.linalg.eigvals(closed_loop_matrix(pl, pl.modes[0], law, k)))))) / rt.sample_time
        for k in np.logspace(2, math.log10(5e4), 541)
    )
    assert worst < -tol
    # the continuous optimum it started from does not hold these walls: the continuation did the work
    data["runtime"]["wall_stiffness"] = None

    free = synthesize(data, starts=3)
    rep = free.sampled_report()
    assert rep.stable_wall_range is None or rep.stable_wall_range[1] < 5e4


def _decay_at(prob, design, walls) -> np.ndarray:
    """sigma = max ln|eig|/Ts [1/s] of the sampled loop against each wall [N/m]: one eigenvalue problem per wall."""
    pl = plant_of(prob)
    rt = prob.runtime
    law = discrete_law(
        pl, design, sample_time=rt.sample_time, delay_samples=rt.delay_samples, method=rt.method, prewarp=rt.prewarp
    )
    return np.array(
        [
            np.max(np.log(np.abs(np.linalg.eigvals(closed_loop_matrix(pl, pl.modes[0], law, k))))) / rt.sample_time
            for k in walls
        ]
    )


@pytest.mark.slow
def test_seed_1e5_holds_the_decay_margin_at_both_ends_of_the_range(seed_result):
    """The constraint's margin SIGMA_MIN holds at the required range's end walls (once missed at 1e5 N/m by 2e-5
    1/s)."""
    from synth.synthesis.backends._wall_rows import SIGMA_MIN

    prob = seed_result.problem
    assert np.all(_decay_at(prob, seed_result.design, prob.runtime.wall_stiffness) <= SIGMA_MIN)


@pytest.mark.slow
def test_shipped_1e5_design_holds_the_decay_margin_at_the_top_wall():
    from synth.synthesis.backends._wall_rows import SIGMA_MIN

    prob = load_problem(SEED_1E5)
    r = synthesize(prob)
    assert r.status == "verified", r.diagnosis
    assert np.all(_decay_at(prob, r.design, prob.runtime.wall_stiffness) <= SIGMA_MIN)


def test_end_walls_take_the_first_sampled_slots_however_many_walls_are_asked():
    """More walls than slots: the rows of the two end walls are those a solve with only them gets, the others fill
    what is left."""
    from synth.synthesis.backends._wall_rows import slot_count, slot_parameters
    from synth.synthesis.exchange import wall_scan

    prob = load_problem(SEED_1E5)
    ctx = context_of(prob, plant_of(prob))
    lb, ub = ctx.layout.bounds()
    x = 0.5 * (np.asarray(lb) + np.asarray(ub))
    ends, end_used = slot_parameters(ctx, x, np.array(prob.runtime.wall_stiffness), {})
    many = wall_scan(prob)
    rows, used = slot_parameters(ctx, x, many, {})
    assert 0 < end_used < used <= slot_count(ctx)
    assert used < 14 * many.size  # the scan's walls do not all fit
    np.testing.assert_array_equal(rows[:end_used], ends[:end_used])
