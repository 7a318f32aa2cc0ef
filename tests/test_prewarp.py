"""One prewarp rule: the force path the sampled certificate judges is the one controller.json carries.

On the seed problem (first base mode 50 rad/s) the default prewarp is the first
base mode while it lies below half the Nyquist frequency ``pi/Ts`` and no prewarp
above (plain Tustin). Over ``Ts`` in 1e-4 ... 5e-2 s both sides of that switch are
crossed (at ``Ts = pi/100 = 31.4 ms``); at every ``Ts`` the law
:func:`synth.criteria.sampled_loop.check_sampled` certifies and the ``discrete`` section
written to controller.json (and run by the exported runtime) must be the same ``H(z)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import PROBLEMS

from synth.controller.file import discrete_for, discrete_section
from synth.criteria.sampled_loop import check_sampled
from synth.export.runtime import Controller
from synth.model.design import Design
from synth.model.law import force_path, prewarp_rule, runtime_law
from synth.model.plant import plant_of
from synth.model.sections import discretise
from synth.problem.kinds import Method
from synth.problem.spec import load_problem

SEED = PROBLEMS / "seed-fig3-13.yaml"
SAMPLE_TIMES = np.geomspace(1e-4, 5e-2, 12)


def _at(sample_time: float, method: str = "tustin"):
    raw = load_problem(SEED).model_dump(mode="json")
    raw["runtime"].update(sample_time=float(sample_time), method=method, wall_range=[1e3, 1e3])
    problem = load_problem(raw)
    plant = plant_of(problem)
    return problem, plant, Design.from_alpha(plant, 20.0, [(1e-3, 0.0279)])


def _close(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 1e-12 * np.max(np.abs(b))))


@pytest.mark.parametrize("sample_time", SAMPLE_TIMES, ids=[f"{t:.2e}" for t in SAMPLE_TIMES])
@pytest.mark.parametrize("method", ["tustin", "zoh"])
def test_certified_force_path_is_the_exported_one(sample_time, method):
    problem, plant, design = _at(sample_time, method)
    certified = runtime_law(plant, design, problem.runtime)  # the law check_sampled judges
    report = check_sampled(plant, design, problem.runtime)
    disc = discrete_section(discrete_for(problem, design))
    assert report.prewarp == certified.prewarp == disc["prewarp"]
    h = disc["force_path"]
    assert _close(h["num"], certified.num) and _close(h["den"], certified.den)
    assert _close(h["sos"], certified.sos)
    assert (disc["servo"]["kp"], disc["servo"]["kd"]) == (certified.kp, certified.kd)
    runtime = Controller.from_design(
        plant, design, sample_time=sample_time, method=method
    )  # what the exported runtime runs
    assert _close(runtime.sos, certified.sos)


@pytest.mark.parametrize("sample_time", SAMPLE_TIMES, ids=[f"{t:.2e}" for t in SAMPLE_TIMES])
def test_default_prewarp_is_the_first_mode_below_half_nyquist(sample_time):
    problem, plant, _ = _at(sample_time)
    expected = 50.0 if 50.0 < 0.5 * math.pi / sample_time else None
    got = prewarp_rule(plant, sample_time, Method.TUSTIN, None)
    assert got == (None if expected is None else pytest.approx(expected, rel=1e-15))
    assert prewarp_rule(plant, sample_time, Method.ZOH, None) is None


def test_the_rule_matters_at_the_sample_time_the_two_rules_disagreed():
    """At Ts = 0.05 s prewarping at the base mode gives a visibly different H(z) than plain Tustin."""
    problem, plant, design = _at(0.05)
    h = discrete_section(discrete_for(problem, design))["force_path"]
    hn, hd = force_path(plant, design)
    warped, _ = discretise(hn, hd, 0.05, method="tustin", prewarp=50.0)
    plain, _ = discretise(hn, hd, 0.05, method="tustin", prewarp=None)
    assert np.max(np.abs(warped - plain)) > 1.0  # not a rounding matter
    assert _close(h["num"], plain)
