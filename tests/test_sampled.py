"""The sampled contact loop (MATH.md section 7): the controller as it runs, against walls.

Checked against MATH.md's numbers for the seed example at Ts = 1 ms with one
sample of delay, against the continuous certificate in the limit of fast
sampling without delay, and against time-domain simulations of the sampled
controller (an independent route: solve_ivp between samples, not eigenvalues).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HAND_ALPHA, HAND_TAUS, seed_dict

from synth import load_problem
from synth.criteria.certify import certify
from synth.model.loop import Design, plant_of
from synth.problem.spec import Experiment, Runtime
from synth.criteria.sampled import check_sampled, sigma_tolerance
from synth.simulate.contact import simulate
from synth.verify import assess


def _design(plant, which, seed_result=None):
    if which == "hand":
        return Design.from_alpha(plant, HAND_ALPHA, HAND_TAUS)
    if which == "none":
        return Design.from_alpha(plant, 20.0, [])
    if which == "lag27":  # MATH.md section 7: alpha = 20, tau1 = 1 ms, tau2 ~ 27 ms
        return Design.from_alpha(plant, 20.0, [(1e-3, 0.027)])
    return seed_result.design


# ---- MATH.md section 7 on the seed example, Ts = 1 ms, one sample of delay ----------------------

@pytest.mark.parametrize(
    "which, method, upper",
    [
        ("hand", "tustin", 7.18e3),     # MATH.md: "up to about 7e3 N/m"
        ("lag27", "tustin", 2.57e4),    # MATH.md: "about 2.6e4 N/m" at tau2 ~ 27 ms
        ("optimised", "tustin", 2.50e4),  # tau2 = 27.9 ms
        ("optimised", "zoh", 1.65e4),   # a zero-order hold on H costs a third of the range
    ],
)
def test_math_section7_upper_walls(which, method, upper, seed_plant, seed_result):
    design = _design(seed_plant, which, seed_result)
    rep = check_sampled(seed_plant, design, Runtime(method=method))
    assert rep.sample_time == 1e-3 and rep.delay_samples == 1
    assert rep.stable_wall_range is not None
    lo, hi = rep.stable_wall_range
    assert lo == 1e2 and hi == pytest.approx(upper, rel=0.01)
    assert len(rep.stable_walls) == 1  # unstable from there to 1e7 N/m
    assert rep.unstable_walls == ((pytest.approx(hi, rel=1e-12), 1e7),)


def test_without_q_unstable_band_and_stiff_walls(seed_plant, seed_problem):
    design = _design(seed_plant, "none")
    rep = check_sampled(seed_plant, design, Runtime())
    (band, stiff) = rep.unstable_walls
    cont = certify(seed_plant, design, w_min=0.1, w_max=1e3).scenarios[0].unstable_walls[0]  # (367.6, 4858)
    # sampling with a delay widens the continuous band a little on both sides
    assert band[0] < cont[0] and band[0] == pytest.approx(cont[0], rel=0.1)
    assert band[1] > cont[1] and band[1] == pytest.approx(cont[1], rel=0.03)
    assert stiff[0] == pytest.approx(1.55e4, rel=0.01) and stiff[1] == 1e7
    assert rep.stable_wall_range == (1e2, pytest.approx(band[0]))


@pytest.mark.parametrize("which", ["hand", "none", "optimised"])
def test_every_design_fails_against_1e5(which, seed_plant, seed_result):
    rep = check_sampled(seed_plant, _design(seed_plant, which, seed_result), Runtime(wall_range=(1e4, 1e6)))
    assert any(a <= 1e5 <= b for a, b in rep.unstable_walls)


def test_fast_sampling_without_delay_recovers_the_continuous_band(seed_plant):
    design = _design(seed_plant, "none")
    cont = certify(seed_plant, design, w_min=0.1, w_max=1e3).scenarios[0].unstable_walls
    rep = check_sampled(seed_plant, design, Runtime(sample_time=1e-4, delay_samples=0, wall_range=(1e2, 1e5)))
    assert len(rep.unstable_walls) == len(cont) == 1
    assert np.allclose(rep.unstable_walls[0], cont[0], rtol=5e-3)


def test_small_sample_time_keeps_eigenvalues_accurate(seed_plant):
    """At 10 us the closed-loop eigenvalues crowd around z = 1; the verdict must still be right."""
    design = _design(seed_plant, "hand")
    rep = check_sampled(seed_plant, design, Runtime(sample_time=1e-5, wall_range=(1e2, 1e5)))
    assert rep.holds_everywhere, rep.summary()
    assert rep.tolerance == pytest.approx(sigma_tolerance(1e-5)) and rep.tolerance == pytest.approx(1e-2)
    # the slowest closed-loop pole of the continuous loop, -0.7335 1/s, is found as it is
    assert max(s.worst_sigma for s in rep.scenarios) == pytest.approx(-0.7335, abs=5e-3)


# ---- the eigenvalue verdict against the sampled controller in the time domain ----------------------

def test_eigenvalue_verdict_matches_sampled_simulation(seed_problem, seed_plant):
    design = _design(seed_plant, "hand")
    edge = check_sampled(seed_plant, design, Runtime()).stable_wall_range[1]
    small = dict(step=1e-4, step_time=0.2, duration=1.6)
    below = simulate(seed_problem, design, sampled=True, experiment=Experiment(wall_stiffness=0.85 * edge, **small)).summary
    above = simulate(seed_problem, design, sampled=True, experiment=Experiment(wall_stiffness=1.15 * edge, **small)).summary
    w_below = [w["p2p"] for w in below["force_p2p_windows"]]
    assert below["contact_losses"] == 0 and w_below[-1] < 0.1 * w_below[0]
    assert above["contact_losses"] > 0 and above["force_p2p_last_s"] > 10 * abs(above["force_step"])


# ---- robust in continuous time, not at a coarse sample time --------------------------------------

def _seed_with_runtime(**runtime):
    d = seed_dict()
    d["runtime"] = runtime
    return load_problem(d)


def test_coarse_sample_time_is_reported(seed_result):
    design = seed_result.design
    coarse = _seed_with_runtime(sample_time=0.01)
    v = assess(coarse, design)
    assert v.continuous and v.certificate.holds  # robust in continuous time ...
    rep = v.sampled
    assert not rep.holds_everywhere  # ... and the sampled loop says where it is not
    lo, hi = rep.stable_wall_range
    assert lo == 1e2 and hi < 2e3  # 1.4e3 N/m at 10 ms, 2.5e4 N/m at 1 ms
    assert v.status == "verified"  # no wall range required: reported beside it
    block = rep.to_dict()  # controller.json's "sampled"
    assert block["sample_time"] == 0.01 and block["delay_samples"] == 1 and block["method"] == "tustin"
    assert block["stable_wall_range"] == {"min": 1e2, "max": pytest.approx(hi)}
    assert block["unstable_walls"][0]["min"] == pytest.approx(hi) and block["wall_grid"]["points"] >= 200
    # required walls: the coarse loop fails, the 1 ms loop holds the same range
    v = assess(_seed_with_runtime(sample_time=0.01, wall_stiffness=[1e2, 1e4]), design)
    assert v.status == "unverified" and v.sampled.required_holds is False
    assert any(line.startswith("sampled loop: unstable against walls") for line in v.diagnosis)
    v = assess(_seed_with_runtime(sample_time=0.001, wall_stiffness=[1e2, 1e4]), design)
    assert v.status == "verified" and v.sampled.required_holds is True and not v.diagnosis
    # and the coarse loop does lose contact stability in the time domain, inside its unstable range
    sim = simulate(coarse, design, sampled=True, experiment=Experiment(wall_stiffness=3 * hi, step=1e-4, step_time=0.2, duration=3.0)).summary
    assert not sim["settled"] and sim["force_p2p_last_s"] > 10 * abs(sim["force_step"])


def test_required_range_beyond_the_checked_range_is_checked(seed_plant, seed_result):
    rep = check_sampled(seed_plant, seed_result.design, Runtime(wall_range=(1e2, 1e3), wall_stiffness=(1e2, 1e5)))
    assert rep.wall_range == (1e2, 1e5)
    assert rep.required_holds is False
