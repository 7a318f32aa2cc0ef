"""The mass range made cheap: the general loop's objective factors, and the +-5 % mass-range design held
on masses it never saw.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import SEED_1E5
from test_sampled_constraint import independent_sigma

from synth.criteria.sampled_loop import check_sampled
from synth.model.cplx import jw
from synth.model.loop import combine, fidelity_error, general_error_abs2, general_error_factors, poly_eval, terms
from synth.model.plant import Plant, plant_of
from synth.problem.spec import load_problem
from synth.synthesis.core import synthesize

#: the +-5 % arm-mass range on the seed's sampled problem
_RANGE = {"min": 9.5, "max": 10.5}


@pytest.mark.parametrize("scheme", ["position", "force"])
@pytest.mark.parametrize(("tau_f", "plant_mass"), [(0.0, 9.5), (0.003, 10.0), (0.02, 10.7)])
def test_general_factors_give_the_fidelity_error_of_the_closed_loop(scheme, tau_f, plant_mass):
    """|T/G_d - 1|^2 from the cleared factors equals A (1 + delta)/(c + delta) - 1 of combine, to rounding (1e-12)."""
    modes = np.array([[15.0, 300.0, 37500.0], [5.0, 2000.0, 4e6]])
    pl = Plant(scheme, 10.0, 1.0, 1.4, 1.0, (modes,), 1.0, tau_f=tau_f, m_plant=plant_mass)
    s = jw(np.logspace(-2, 4, 61))
    t = terms(pl, modes, s, general=True)
    rng = np.random.default_rng(3)
    for _ in range(5):
        num, den = rng.uniform(1e-4, 2.0, 3), rng.uniform(1e-4, 2.0, 3)
        n, d = poly_eval(tuple(num), s), poly_eval(tuple(den), s)
        kp, kd = rng.uniform(10.0, 500.0, 2)
        c, delta = combine(scheme, t, n / d, kp, kd)
        ref = fidelity_error(t, c, delta).abs2()
        gs = kd * s + kp if scheme == "position" else None
        got = general_error_abs2(general_error_factors(scheme, t), n, d, gs)
        np.testing.assert_allclose(got, ref, rtol=1e-12)


def test_nlp_objective_of_a_mass_range_is_the_objective_of_its_models():
    """The compiled NLP's objective rows of a general (mass-range) problem equal each model's J by NumPy (1e-10)."""
    import casadi as ca

    from synth.synthesis.backends import ipopt
    from synth.synthesis.context import context_of
    from synth.synthesis.objective import objective_value

    data = load_problem(SEED_1E5).model_dump(mode="python")
    data["manipulator"] = {"mass": _RANGE}
    data["runtime"]["wall_stiffness"] = None
    prob = load_problem(data)
    ctx = context_of(prob, plant_of(prob))
    assert ctx.plant.general and ctx.plant.n_models == 3
    sh = ipopt._shape_of(ctx)
    nlp, _, n_epi = ipopt._nlp(ca, sh)
    g = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["g"]])
    lb, ub = ctx.layout.bounds()
    x = lb + 0.37 * (ub - lb)
    slots = np.array([1.0, 10.0])
    p = np.concatenate(ipopt._parameters(ctx, np.r_[slots, np.full(ipopt.SLOTS - 2, 10.0)]))
    n_lin = ctx.layout.filt.linear_constraints().shape[0] if ctx.layout.filt.linear_constraints().size else 0
    rows = np.asarray(g(np.r_[x, 0.0], p)).ravel()[n_lin : n_lin + n_epi]
    design = ctx.design(x)
    want = [
        objective_value(replace(ctx.plant, mass_models=(pair,)), design, ctx.w_obj, ctx.scale_obj, ctx.obj_kind)
        for pair in ctx.plant.mass_models
    ]
    np.testing.assert_allclose(rows, want, rtol=1e-10)


@pytest.fixture(scope="module")
def mass_range_result():
    data = load_problem(SEED_1E5).model_dump(mode="python")
    data["manipulator"] = {"mass": _RANGE}
    prob = load_problem(data)
    return prob, synthesize(prob)


@pytest.mark.slow
def test_mass_range_sampled_design_is_verified(mass_range_result):
    """Designed from scratch (no start), the +-5 % range is verified: the continuous criteria and walls 1e2-1e5 N/m."""
    _, res = mass_range_result
    assert res.status == "verified", res.diagnosis
    assert res.sampled.required_holds
    assert res.certificate.holds and res.certificate.ratio.max_ratio <= 0.99 + 2e-3


@pytest.mark.slow
def test_mass_range_sampled_loop_holds_on_a_denser_set_of_masses(mass_range_result):
    """The exact eigenvalue check on 21 masses across the range (the design used 3, the judge 5); an independent loop on
    9.
    """
    prob, res = mass_range_result
    lo, hi = _RANGE["min"], _RANGE["max"]
    dense = plant_of(prob)
    masses = np.geomspace(lo, hi, 21)
    dense = dense.with_mass_pairs(tuple((dense.m, float(m)) for m in masses))
    rt = prob.runtime.model_copy(update={"wall_range": tuple(prob.runtime.wall_stiffness)})
    report = check_sampled(dense, res.design, rt)
    assert report.required_holds, report
    walls = np.geomspace(1e2, 1e5, 241)
    for m in np.geomspace(lo, hi, 9):
        assert np.max(independent_sigma(prob, res.design, walls, plant_mass=float(m))) < 0.0, m
    assert math.isclose(dense.m, math.sqrt(lo * hi), rel_tol=1e-12)


def _box_problem() -> dict:
    """The seed's sampled problem on a two-mode base whose first mode's mass is known within +-5 %."""
    raw = load_problem(SEED_1E5).model_dump(mode="json")
    raw["grid"] = {**raw["grid"], "points": 470}
    modes = [{"mass": 15.0, "damping": 300.0, "stiffness": 37500.0}, {"mass": 5.0, "damping": 2000.0, "stiffness": 4e6}]
    box = [dict(m) for m in modes]
    box[0]["mass"] = {"min": 14.25, "max": 15.75}
    raw["base"] = {"ranges": box}
    return raw


@pytest.mark.slow
def test_a_base_range_with_walls_is_designed_from_its_centre_and_holds_on_a_denser_box():
    """A box of one uncertain base mass with walls 1e2-1e5 N/m: verified (the scan's starts alone ended unverified);
    the continuous certificate on a 9-point box and the sampled loop, assembled independently, on 9 base masses."""
    from synth.criteria.certify import certify
    from synth.verdict import continuous_holds

    raw = _box_problem()
    prob = load_problem(raw)
    res = synthesize(prob)
    assert res.status == "verified", res.diagnosis
    dense = plant_of(prob, box_points=9, checks=True)
    cert = certify(dense, res.design, w_min=prob.grid.w_min, w_max=prob.grid.w_max)
    assert continuous_holds(prob, cert, res.design) and len(cert.scenarios) == 9
    walls = np.geomspace(1e2, 1e5, 121)
    for m in np.linspace(14.25, 15.75, 9):
        one = {
            **raw,
            "base": {
                "scenarios": [{"modes": [{**raw["base"]["ranges"][0], "mass": float(m)}, raw["base"]["ranges"][1]]}]
            },
        }
        assert np.max(independent_sigma(load_problem(one), res.design, walls)) < 0.0, m
