"""The Python reference runtime runs the designed law: ``F = H(z) F_e + kp (x_set - x_rel) - kd v_rel``.

Checked against the continuous force path (a slow sinusoid through ``H(z)`` has the
gain and phase of ``H(jw)``), against the discrete law the sampled-loop check
analyses (``synth.model.law.discrete_law``, its transfer function run by SciPy), and for
its own contract (reset, the PD part, errors). Frequencies in rad/s, times in s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SEED_FORCE, assert_close, read_json

from synth.errors import DesignError
from synth.export.runtime import Controller
from synth.model.design import Design
from synth.model.law import discrete_law, force_path
from synth.model.plant import plant_of
from synth.problem.spec import load_problem

TS = 1e-3


@pytest.fixture(scope="module")
def seed_file(tmp_path_factory, seed_result):
    return seed_result.to_json(tmp_path_factory.mktemp("runtime") / "controller.json")


@pytest.fixture(scope="module")
def seed_ctrl(seed_file):
    return Controller.from_json(seed_file)


def _fit(y, w, ts, start):
    """Amplitude and phase [rad] of the sinusoid ``sin(w t)`` component of ``y[start:]``."""
    t = np.arange(len(y))[start:] * ts
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (a, b, _), *_ = np.linalg.lstsq(basis, np.asarray(y)[start:], rcond=None)
    return math.hypot(a, b), math.atan2(b, a)


@pytest.mark.parametrize("w, rtol", [(1.0, 1e-3), (10.0, 1e-3), (None, 1e-7)])
def test_slow_sinusoid_through_h_has_the_continuous_gain_and_phase(seed_ctrl, seed_result, seed_plant, w, rtol):
    """``w = None`` is the prewarp frequency (the first base mode), where Tustin is exact."""
    w = seed_plant.first_mode if w is None else w
    num, den = force_path(seed_plant, seed_result.design)
    h = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    seed_ctrl.reset()
    settle = 30.0  # the slowest pole of H is at -0.7 1/s: e^-21 left of the start transient
    period = 2 * math.pi / w
    n = int(round((settle + 2 * period) / TS))
    u = np.sin(w * np.arange(n) * TS)
    y = seed_ctrl.run(list(u), [0.0] * n, [0.0] * n)
    amp, phase = _fit(y, w, TS, int(round(settle / TS)))
    assert_close(amp, abs(h), rtol=rtol, what=f"|H| at {w:g} rad/s")
    dphi = (phase - np.angle(h) + math.pi) % (2 * math.pi) - math.pi
    assert abs(dphi) <= rtol, f"phase of H at {w:g} rad/s off by {dphi:.3e} rad"


def test_runtime_runs_the_law_of_the_sampled_check(seed_ctrl, seed_result, seed_plant):
    """The sections run by the runtime and ``discrete_law``'s transfer function give the same output."""
    import scipy.signal as sig

    rt = seed_result.problem.runtime
    law = discrete_law(
        seed_plant,
        seed_result.design,
        sample_time=rt.sample_time,
        delay_samples=rt.delay_samples,
        method=rt.method,
        prewarp=rt.prewarp,
    )
    rng = np.random.default_rng(7)
    n = 4000
    f_e = 5.0 * np.sin(np.arange(n) * 0.003) + rng.standard_normal(n)
    x_rel = 1e-3 * np.cos(np.arange(n) * 0.01)
    v_rel = 1e-2 * rng.standard_normal(n)
    x_set = np.full(n, 2e-3)
    seed_ctrl.reset()
    got = np.array(seed_ctrl.run(list(f_e), list(x_rel), list(v_rel), list(x_set)))
    want = sig.lfilter(law.num, law.den, f_e) + law.kp * (x_set - x_rel) - law.kd * v_rel
    assert_close(got, want, rtol=0.0, atol=1e-9 * np.max(np.abs(want)), what="runtime vs discrete_law")
    assert seed_ctrl.delay_samples == law.delay_samples and seed_ctrl.sample_time == law.sample_time


def test_pd_part_is_exact_and_reset_restarts(seed_ctrl):
    c = seed_ctrl
    c.reset()
    assert c.step(0.0, 0.002, -0.01, 0.005) == c.kp * (0.005 - 0.002) - c.kd * (-0.01)
    seq = [1.0, -2.0, 0.5, 3.0, 0.0, 0.0]
    c.reset()
    first = c.run(seq, [0.0] * 6, [0.0] * 6)
    assert any(v != 0.0 for v in c.state)
    c.reset()
    assert all(v == 0.0 for v in c.state)
    assert c.run(seq, [0.0] * 6, [0.0] * 6) == first
    assert first[0] == c.sos[0][0] * c.sos[1][0] * 1.0  # at rest the first output is the direct feed-through


def test_from_design_equals_from_json(seed_file, seed_result, seed_plant):
    rt = seed_result.problem.runtime
    a = Controller.from_json(seed_file)
    b = Controller.from_design(
        seed_plant,
        seed_result.design,
        sample_time=rt.sample_time,
        method=rt.method,
        prewarp=rt.prewarp,
        delay_samples=rt.delay_samples,
    )
    assert a.sos == b.sos and (a.kp, a.kd) == (b.kp, b.kd)
    assert a.name == "seed-fig3-13"


def test_force_scheme_runtime_gains():
    problem = load_problem(SEED_FORCE)
    plant = plant_of(problem)
    c = Controller.from_design(plant, Design.lag("force", [(0.002, 0.05)]), sample_time=TS)
    r = plant.m / plant.md
    assert (c.kp, c.kd) == (r * plant.kd, r * plant.bd)
    # H(1) = H(s=0) = m/m_d - 1 for Tustin: a constant force goes through with that gain at steady state
    c.reset()
    out = c.run([1.0] * 4000, [0.0] * 4000, [0.0] * 4000)
    assert_close(out[-1], r - 1.0, rtol=1e-9, what="static gain of the force feed-forward")


def test_sections_are_normalised_to_a0_one():
    c = Controller([[2.0, 1.0, 0.0, 2.0, -1.0, 0.0]], 0.0, 0.0, sample_time=TS)
    assert c.sos == ((1.0, 0.5, 0.0, 1.0, -0.5, 0.0),)


@pytest.mark.parametrize(
    "build, pattern",
    [
        (
            lambda: Controller([[1.0, 0.0, 1.0]], 0.0, 0.0, sample_time=TS),
            r"section 0 of H\(z\) has 3 coefficients; give \[b0, b1, b2, a0, a1, a2\]",
        ),
        (
            lambda: Controller([[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]], 0.0, 0.0, sample_time=TS),
            r"section 0 of H\(z\) has a non-finite coefficient or a0 = 0",
        ),
        (lambda: Controller([[float("nan"), 0, 0, 1, 0, 0]], 0.0, 0.0, sample_time=TS), r"non-finite coefficient"),
        (lambda: Controller([], 0.0, 0.0, sample_time=TS), r"H\(z\) has no sections"),
        (lambda: Controller([[1, 0, 0, 1, 0, 0]], float("inf"), 0.0, sample_time=TS), r"kp = inf is not finite"),
        (lambda: Controller([[1, 0, 0, 1, 0, 0]], 0.0, 0.0, sample_time=0.0), r"sample_time = 0\.0 s is not positive"),
        (
            lambda: Controller.from_dict({"status": "infeasible", "problem": {"name": "p"}, "discrete": None}),
            r"controller 'p' \(status infeasible\) has no discrete section; write it with synth run",
        ),
        (
            lambda: Controller.from_dict({"problem": {"name": "p"}, "discrete": {"servo": {}}}),
            r"controller 'p': discrete section is malformed \(KeyError",
        ),
    ],
)
def test_bad_controllers_are_refused(build, pattern):
    with pytest.raises(DesignError, match=pattern):
        build()


def test_run_refuses_sequences_of_unequal_length(seed_ctrl):
    with pytest.raises(DesignError, match=r"input sequences differ in length \(3, 2, 3, 3\)"):
        seed_ctrl.run([0.0] * 3, [0.0] * 2, [0.0] * 3)


def test_from_json_reads_the_file_written_by_run(seed_file):
    data = read_json(seed_file)
    c = Controller.from_json(seed_file)
    assert [list(r) for r in c.sos] == data["discrete"]["force_path"]["sos"]
    assert c.kp == data["discrete"]["servo"]["kp"] and c.kd == data["discrete"]["servo"]["kd"]


def test_simulator_runs_the_design_through_the_reference_runtime(seed_problem, seed_plant):
    """``simulate(..., sampled=True, runtime=True)``: the same contact test through :class:`Controller`.

    The two runs differ only in the order of the floating-point operations of ``H(z)``
    (state-space matrices against the sections one by one), so their time series agree
    to the integration tolerance.
    """
    from synth.problem.spec import Experiment
    from synth.simulate.contact import simulate

    design = Design.from_alpha(seed_plant, 20.0, [(0.001, 0.0278854)])
    exp = Experiment(duration=1.5, step_time=0.5, q_on_time=0.8)
    ref = simulate(seed_problem, design, sampled=True, experiment=exp)
    run = simulate(seed_problem, design, sampled=True, runtime=True, experiment=exp)
    for key in ("contact_force", "x", "x_r", "command"):
        a, b = ref.series[key], run.series[key]
        assert a.shape == b.shape
        assert_close(b, a, rtol=0.0, atol=1e-7 * np.max(np.abs(a)), what=key)
    with pytest.raises(
        ValueError, match=r"runtime=True computes the sampled controller's commands; pass sampled=True as well"
    ):
        simulate(seed_problem, design, runtime=True, experiment=exp)


def test_state_follows_the_state_space_order(seed_plant):
    from synth.model.discretise import discretise_design

    design = Design.lag("position", [(1.02, 0.0228), (0.001, 0.31)], kp=200.0, kd=280.0)
    blk = discretise_design(seed_plant, design, sample_time=TS).force_path
    c = Controller(blk.sos, 0.0, 0.0, sample_time=TS)
    x = np.linspace(0.1, 0.4, blk.A.shape[0])
    c.set_state(x)
    assert c.state == tuple(x)
    # one step from that state: y = C x + D u, x' = A x + B u
    y = c.step(2.0, 0.0, 0.0)
    assert_close(y, (blk.C @ x)[0] + blk.D[0, 0] * 2.0, rtol=1e-12, what="output")
    assert_close(np.array(c.state), blk.A @ x + blk.B[:, 0] * 2.0, rtol=1e-12, atol=1e-15, what="next state")
    with pytest.raises(DesignError, match=rf"give {x.size} finite state values \(got 1\)"):
        c.set_state([1.0])
