"""What ``verified`` covers with the runtime's force smoothing (docs/search.md): the continuous criteria judge the
idealised law, the sampled loop judges the smoothing exactly."""

from __future__ import annotations

import dataclasses

import pytest
from conftest import SEED_1E5

from synth.criteria.certify import certify
from synth.model.plant import filter_time_constant, plant_of
from synth.problem.spec import load_problem
from synth.verify import assess


def _smoothed(c: float):
    data = load_problem(SEED_1E5).model_dump(mode="json", exclude_none=True)
    data["runtime"]["force_filter"] = {"coefficient": c}
    return load_problem(data)


@pytest.mark.slow
@pytest.mark.parametrize("c", [0.9999, 0.05])
def test_the_smoothing_is_judged_in_the_sampled_loop_not_in_the_continuous_criteria(sampled_1e5_result, c):
    design = sampled_1e5_result.design
    base, prob = load_problem(SEED_1E5), _smoothed(c)
    plain, smoothed = assess(base, design), assess(prob, design)
    assert plant_of(prob).tau_f == 0.0
    # the continuous certificate is that of the idealised law, the same with and without the smoothing
    assert smoothed.certificate.ratio.max_ratio == plain.certificate.ratio.max_ratio
    assert smoothed.continuous
    # the smoothing's continuous equivalent in (3.55) would fail the design: the criterion tests a loop that does not
    # run
    lagged = dataclasses.replace(plant_of(prob), tau_f=filter_time_constant(c, prob.runtime.sample_time))
    assert certify(lagged, design, w_min=prob.grid.w_min, w_max=prob.grid.w_max).ratio.max_ratio > 1.0
    # the sampled loop has the smoothing in it: a light one still holds every required wall, a heavy one does not
    assert smoothed.sampled.required_holds is (c > 0.5)
    assert smoothed.status == ("verified" if c > 0.5 else "unverified")
    if c < 0.5:
        assert any("worst decay rate" in line and "held from 100 up to" in line for line in smoothed.diagnosis)
