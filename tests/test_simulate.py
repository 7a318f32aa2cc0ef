"""``synth simulate``: the seed's contact test (section 4.1.3) in the time domain.

The seed example at alpha = 20 against a 1e3 N/m wall (inside the band where
that loop is unstable without Q, docs/theory.md section 6) must keep oscillating
without Q and settle with the seed's Q and with the optimised Q; walls just
below and just above the lower edge of the band ``verify`` reports must decay
and grow.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from conftest import HAND_ALPHA, HAND_TAUS, assert_one_line_error, run_cli

from synth.model.design import Design
from synth.problem.spec import Experiment
from synth.simulate.contact import COLUMNS, equilibrium, simulate
from synth.verify import assess


@pytest.fixture(scope="module")
def designs(seed_plant, seed_result):
    return {
        "none": Design.from_alpha(seed_plant, 20.0, []),
        "hand": Design.from_alpha(seed_plant, HAND_ALPHA, HAND_TAUS),
        "optimised": seed_result.design,
    }


@pytest.fixture(scope="module")
def runs(seed_problem, designs):
    """The default contact test (wall 1e3 N/m, step at 1 s, 10 s) of each design, continuous controller."""
    return {k: simulate(seed_problem, d) for k, d in designs.items()}


@pytest.mark.slow
def test_without_q_the_oscillation_does_not_decay(runs, seed_problem):
    assert seed_problem.experiment.wall_stiffness == 1e3
    s = runs["none"].summary
    assert not s["settled"]
    assert s["force_p2p_last_s"] > abs(s["force_step"])  # larger than the step itself, after 9 s
    p2p = [w["p2p"] for w in s["force_p2p_windows"]]
    assert p2p[-1] > 0.5 * p2p[0]
    assert s["contact_losses"] > 5 and s["time_out_of_contact"] > 1.0


@pytest.mark.slow
@pytest.mark.parametrize("which", ["hand", "optimised"])
def test_with_q_it_settles(runs, which):
    s = runs[which].summary
    assert s["settled"]
    assert s["force_p2p_last_s"] < 0.01 * abs(s["force_step"])
    assert s["steady_force"] == pytest.approx(s["expected_steady_force"], rel=0.01)
    assert s["force_step"] > 0 and s["initial_force"] > 0


@pytest.mark.slow
def test_switching_q_on_stops_the_oscillation(seed_problem, designs):
    """The seed's Figure 4.8: unstable contact after the step, Q switched on at 6.2 s."""
    sim = simulate(seed_problem, designs["hand"], q_on_time=6.2)
    s = sim.summary
    t, q, fw = sim.series["t"], sim.series["q_active"], sim.series["contact_force"]
    assert np.all(q[t < 6.2] == 0) and np.all(q[t >= 6.2 + 1e-9] == 1)
    before = (t > 5.0) & (t < 6.2)
    assert np.ptp(fw[before]) > abs(s["force_step"])  # oscillating when Q comes on
    assert s["settled"] and s["contact_losses"] > 0 and s["q"] == "switched on at 6.2 s"


@pytest.mark.slow
def test_contact_transitions_are_consistent(runs):
    """Events at every transition: force only while penetrating, none outside the wall."""
    series = runs["none"].series
    inside = series["in_contact"] > 0.5
    x, fw = series["x"], series["contact_force"]
    assert np.any(~inside) and np.any(inside)
    assert np.all(fw[~inside] == 0.0) and np.all(x[~inside] <= 1e-12)
    assert np.all(x[inside] >= -1e-12) and np.all(fw >= 0.0)
    assert np.allclose(fw[inside], 1e3 * x[inside], rtol=1e-12, atol=0.0)


@pytest.mark.slow
def test_band_edges_decay_and_grow(seed_problem, designs):
    """Walls at 0.8x and 1.25x the lower edge of the band verify reports, small step: decay and growth."""
    v = assess(seed_problem, designs["none"])
    lo = v.certificate.scenarios[0].unstable_walls[0][0]
    assert lo == pytest.approx(368.0, rel=3e-3)
    out = {}
    for factor in (0.8, 1.25):
        exp = Experiment(wall_stiffness=factor * lo, step=1e-4, step_time=0.5, duration=4.5)
        s = simulate(seed_problem, designs["none"], experiment=exp).summary
        assert s["contact_losses"] == 0  # linear regime: the rates are the loop's
        out[factor] = [w["p2p"] for w in s["force_p2p_windows"]]
    assert out[0.8][-1] < 0.6 * out[0.8][0] and all(np.diff(out[0.8]) < 0)
    assert out[1.25][-1] > 2.0 * out[1.25][0] and all(np.diff(out[1.25]) > 0)


@pytest.mark.slow
def test_wall_damping_never_pulls(seed_problem, designs):
    exp = Experiment(wall_stiffness=1e3, wall_damping=20.0, duration=3.0)
    sim = simulate(seed_problem, designs["none"], experiment=exp)
    s = sim.summary
    assert s["min_force"] >= 0.0 and s["contact_losses"] > 0
    inside = sim.series["in_contact"] > 0.5
    assert np.all(sim.series["contact_force"][~inside] == 0.0)
    # with damping the wall lets go before the end-effector leaves it: free while still penetrating
    assert np.any(~inside & (sim.series["x"] > 0.0))


@pytest.mark.slow
def test_equilibrium_is_the_static_solution(seed_problem, seed_plant, designs):
    """At rest in contact: m X'' = 0 = F + F_e, the base deflected by F, the law at s = 0."""
    d = designs["optimised"]
    x, f = equilibrium(seed_plant, seed_plant.modes[0], d, 0.01, 1e3)
    kb = seed_plant.modes[0][0, 2]
    xb = -f / kb
    # position scheme at s = 0: F = (kp/k_d - 1) F_e + kp (X_0 - X + X_b), F_e = -f, F = f
    assert f == pytest.approx((d.kp / seed_plant.kd - 1.0) * (-f) + d.kp * (0.01 - x + xb), rel=1e-12)
    assert f == pytest.approx(1e3 * x, rel=1e-15)
    # the run starts there: nothing moves before the step
    sim = simulate(seed_problem, d, experiment=Experiment(duration=1.5))
    before = sim.series["t"] < 1.0
    assert np.ptp(sim.series["contact_force"][before]) < 1e-7 * f  # integrator noise only


@pytest.mark.slow
def test_cli_writes_the_three_files(seed_result, tmp_path):
    ctrl = tmp_path / "controller.json"
    seed_result.to_json(ctrl)
    out = tmp_path / "sim"
    code, stdout, err = run_cli("simulate", ctrl, "--out", out, "--duration", "2.5", "--no-q")
    assert code == 0, stdout + err
    assert {p.name for p in out.iterdir()} == {"timeseries.csv", "contact.png", "summary.json"}
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    for key in ("settled", "force_p2p_last_s", "contact_losses", "steady_force"):
        assert key in summary
    assert summary["q"] == "none" and summary["controller"] == "continuous" and summary["experiment"]["duration"] == 2.5
    with (out / "timeseries.csv").open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == COLUMNS
    assert len(rows) - 1 == 2501 and float(rows[-1][0]) == pytest.approx(2.5)
    assert (out / "contact.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "settled" in stdout and "wrote" in stdout
    # the sampled controller, briefly
    code, stdout, err = run_cli("simulate", ctrl, "--out", tmp_path / "sampled", "--duration", "1.2", "--sampled")
    assert code == 0, stdout + err
    summary = json.loads((tmp_path / "sampled" / "summary.json").read_text(encoding="utf-8"))
    assert summary["controller"] == "sampled" and summary["sample_time"] == 1e-3 and summary["delay_samples"] == 1


@pytest.mark.parametrize(
    "args, pattern",
    [
        (["--scenario", "3"], r"--scenario: 3 does not exist \(the problem has 1 base model"),
        (["--duration", "0.5"], r"experiment\.step_time: is not before the end of the run"),
        (["--q-on", "-1"], r"--q-on: is negative"),
    ],
)
@pytest.mark.slow
def test_cli_bad_arguments_one_line_exit_2(seed_result, tmp_path, args, pattern):
    ctrl = tmp_path / "controller.json"
    seed_result.to_json(ctrl)
    code, out, err = run_cli("simulate", ctrl, "--out", tmp_path / "sim", *args)
    assert code == 2 and out == ""
    assert_one_line_error(err, pattern)
    assert not (tmp_path / "sim").exists()


def _two_mode_plant():
    from synth.model.plant import plant_of
    from synth.problem.spec import load_problem

    data = {
        "name": "two-modes",
        "scheme": "force",
        "manipulator": {"mass": 6.0},
        "desired": {"mass": 50.0, "damping": 439.8, "stiffness": 1974.0},
        "base": {
            "scenarios": [
                {
                    "modes": [
                        {"mass": 11.97, "damping": 52.65, "stiffness": 23155.0},
                        {"mass": 3.0, "damping": 40.0, "stiffness": 9.0e5},
                    ]
                }
            ]
        },
        "filter": {"structure": "lag", "sections": 1, "tau": {"min": 0.001, "max": 10.0}},
        "grid": {"w_min": 0.1, "w_max": 1000.0, "points": 200},
        "objective": {"band": [0.1, 10.0]},
    }
    return plant_of(load_problem(data))


@pytest.mark.parametrize("contact", [True, False])
def test_the_simulated_plant_is_newtons_law_on_the_base_modes(contact):
    """The right-hand side the simulator integrates, against the equations of motion written out here."""
    from synth.simulate.shared import ContactLoop

    plant = _two_mode_plant()
    modes = plant.modes[0]
    k_w, b_w = 4.0e4, 30.0
    loop = ContactLoop(plant, modes, Experiment(wall_stiffness=k_w, wall_damping=b_w))
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = rng.normal(size=6) * np.array([1e-3, 1e-2, 1e-4, 1e-3, 1e-5, 1e-4])
        force = float(rng.normal() * 20.0)
        push = k_w * y[0] + b_w * y[1] if contact else 0.0
        (m1, b1, k1), (m2, b2, k2) = modes
        expected = [
            y[1],
            (force - push) / 6.0,
            y[3],
            (-force - b1 * y[3] - k1 * y[2]) / m1,
            y[5],
            (-force - b2 * y[5] - k2 * y[4]) / m2,
        ]
        fw = loop.wall(y, contact)
        assert fw == pytest.approx(push, rel=1e-14, abs=1e-300)
        np.testing.assert_allclose(loop.rhs(y, force, fw), expected, rtol=1e-12, atol=0.0)
        x_r, v_r, x_b = loop.measured(y)
        assert (x_r, v_r, x_b) == pytest.approx((y[0] - y[2] - y[4], y[1] - y[3] - y[5], y[2] + y[4]), rel=1e-12)
        assert loop.base_acceleration(y, force, fw) == pytest.approx(expected[3] + expected[5], rel=1e-12)


@pytest.mark.parametrize(
    "x0, v0",
    [(1e-15, 1e-4), (1e-19, -1e-4)],
    ids=["starts-a-rounding-error-inside", "bounce-shorter-than-a-step"],
)
def test_a_free_segment_that_meets_the_wall_within_one_step_goes_into_contact(x0, v0):
    """Out of contact on the wall's surface, pushed into it by 50 N: the arm must not pass through the wall.

    Starting a rounding error inside it (as a contact-loss event leaves it), moving in, or moving out at
    0.1 mm/s and turned back by the force within about 24 us (far less than one integrator step), the
    event search sees no sign change of the gap at the step ends; the segment (one sample of 0.5 ms)
    must still end in contact with the wall pushing back.
    """
    from synth.simulate.shared import ContactLoop, integrate

    plant = _two_mode_plant()
    loop = ContactLoop(plant, plant.modes[0], Experiment(wall_stiffness=4.0e4, wall_damping=0.0))
    y0 = loop.plant_state(x0, 50.0)  # the base at rest under the force, as in the contact tests
    y0[1] = v0

    def rhs(t, y, contact):
        return loop.rhs(y, 50.0, loop.wall(y, contact))

    y, contact, losses = integrate(
        loop, rhs, y0, 0.0, 5e-4, False, np.zeros(0), lambda *a: None, loop.tolerances(1e-3), True
    )
    assert contact and losses == 0
    assert 0.0 < y[0] < 2 * 50.0 / 4.0e4 and loop.wall(y, contact) > 0.0  # held by the wall, within its overshoot


def test_a_contact_segment_that_starts_a_rounding_error_outside_the_wall_lets_go():
    """In contact a rounding error outside the wall, pulled away by 50 N: the wall never pulls, the arm leaves."""
    from synth.simulate.shared import ContactLoop, integrate

    plant = _two_mode_plant()
    loop = ContactLoop(plant, plant.modes[0], Experiment(wall_stiffness=4.0e4, wall_damping=0.0))
    y0 = loop.plant_state(-1e-19, -50.0)
    y0[1] = -1e-4

    def rhs(t, y, contact):
        return loop.rhs(y, -50.0, loop.wall(y, contact))

    y, contact, losses = integrate(
        loop, rhs, y0, 0.0, 5e-4, True, np.zeros(0), lambda *a: None, loop.tolerances(1e-3), True
    )
    assert not contact and losses == 1
    assert y[0] < -1e-4 * 5e-4  # in free flight: at least as far out as its starting speed takes it


def test_the_linear_model_is_the_simulated_plant_in_contact():
    """``plant_state_space`` (the sampled criterion's plant) is the simulator's plant with the wall in contact: ``A y
    + B F`` equals its rates."""
    from synth.model.contact_plant import plant_state_space
    from synth.simulate.shared import ContactLoop

    plant = _two_mode_plant()
    modes = plant.modes[0]
    a, b, c = plant_state_space(plant, modes, 4.0e4, 30.0)
    loop = ContactLoop(plant, modes, Experiment(wall_stiffness=4.0e4, wall_damping=30.0))
    rng = np.random.default_rng(5)
    for _ in range(20):
        y = rng.normal(size=6) * np.array([1e-3, 1e-2, 1e-4, 1e-3, 1e-5, 1e-4])
        force = float(rng.normal() * 20.0)
        fw = loop.wall(y, True)
        np.testing.assert_allclose(a @ y + b[:, 0] * force, loop.rhs(y, force, fw), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(c @ y, [*loop.measured(y)[:2], -fw], rtol=1e-12, atol=1e-18)
