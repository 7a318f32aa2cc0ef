"""Beyond one lag: filter structures, servo gains, objectives, uncertainty boxes, the known-phase criterion.

Every design is re-checked here by routes independent of the optimiser: roots of
polynomials, a frequency grid denser than the design grid, a parameter grid denser
than the certificate's, and a time-domain simulation for the step objective.
Frequencies in rad/s.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import yaml
from conftest import PROBLEMS, assert_close, run_cli

from synth import load_problem, synthesize
from synth.criteria.certify import certify, crossings, is_stable
from synth.model.design import Design
from synth.model.filters import structure_of
from synth.model.loop import admittance_polys, filter_polys, frequency_data, ratio
from synth.model.plant import plant_of
from synth.problem.spec import FilterSpec, Range, read_yaml
from synth.synthesis.objective import band_of


def _dict(name: str) -> dict:
    return read_yaml((PROBLEMS / name))


def _dense_ratio(problem, design, factor: int = 10) -> float:
    g = problem.grid
    lo, hi = g.w_min / 100, g.w_max * 100
    w = np.logspace(math.log10(lo), math.log10(hi), g.points * factor)
    return float(ratio(plant_of(problem), design, w).max())


def _no_crossing_dense(plant, design, w) -> bool:
    t = frequency_data(plant, design, w).T
    for row in t:
        flips = np.flatnonzero(np.sign(row.imag[1:]) != np.sign(row.imag[:-1]))
        if np.any(row.real[flips] < 0) or np.any(row.real[flips + 1] < 0):
            return False
    return True


# ---- structures --------------------------------------------------------------------------------

SPECS = [
    FilterSpec(structure="lag", sections=2),
    FilterSpec(structure="lead_lag", sections=2),
    FilterSpec(structure="notch", sections=2),
    FilterSpec(structure="rational", order=2),
    FilterSpec(structure="rational", order=3),
    FilterSpec(structure="rational", order=4, damping=Range(min=0.05, max=20.0)),
]


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: f"{s.structure}-{s.sections}-{s.order}")
def test_every_structure_is_stable_minimum_phase_biproper_with_unit_dc_gain(spec):
    filt = structure_of(spec)
    lb, ub = filt.bounds()
    rng = np.random.default_rng(7)
    x = filt.project(lb + rng.random((200, lb.size)) * (ub - lb))
    lin = filt.linear_constraints()
    for row in x:
        if lin.size:
            assert np.all(lin @ row <= 1e-12), "projected point breaks the structure's order conditions"
        design = Design("force", sections=filt.numeric_sections(row), structure=filt.name)
        num, den = filter_polys(design)
        assert num.size == den.size, "Q must be biproper"
        assert np.all(np.roots(den).real < 0), "Q must be stable"
        assert np.all(np.roots(num).real < 0), "Q must be minimum-phase"
        assert num[-1] / den[-1] == pytest.approx(1.0, rel=1e-12), "Q(0) must be 1"


def test_rational_covers_the_two_section_lead_lag_of_math_md():
    # (1.02 s + 1)(0.001 s + 1) / ((0.0228 s + 1)(0.31 s + 1)) as one rational section of order 2
    filt = structure_of(FilterSpec(structure="rational", order=2))

    def pair(ta, tb):
        w = 1 / math.sqrt(ta * tb)
        return math.log(w), math.log((ta + tb) * w / 2)

    x = np.array([*pair(1.02, 0.001), *pair(0.0228, 0.31)])
    ((num, den),) = filt.numeric_sections(x)
    assert_close(num, np.polymul([1.02, 1], [0.001, 1]), rtol=1e-12, what="numerator")
    assert_close(den, np.polymul([0.0228, 1], [0.31, 1]), rtol=1e-12, what="denominator")


# ---- higher order on two modes -----------------------------------------------------------------


@pytest.fixture(scope="module")
def two_mode_results():
    base = _dict("two-mode-base.yaml")
    out = {}
    for key, filt in {
        "lag": {"structure": "lag", "sections": 1},
        "rational": {"structure": "rational", "order": 2},
    }.items():
        d = copy.deepcopy(base)
        d["filter"] = {**filt, "tau": {"min": 0.001, "max": 10.0}}
        out[key] = synthesize(d)
    return out


@pytest.mark.slow
def test_higher_order_q_beats_the_best_single_lag_on_two_modes(two_mode_results):
    lag, rat = two_mode_results["lag"], two_mode_results["rational"]
    assert lag.status == rat.status == "verified"
    assert rat.objective < 0.1 * lag.objective, (rat.objective, lag.objective)
    for res in (lag, rat):
        assert _dense_ratio(res.problem, res.design) < 1.0
        plant = plant_of(res.problem)
        for modes in plant.modes:
            assert is_stable(admittance_polys(plant, modes, res.design)[1])[0]
            assert crossings(plant, modes, res.design, admittance_polys(plant, modes, res.design)) == ()


# ---- servo gains ---------------------------------------------------------------------------------


@pytest.mark.slow
def test_bounded_servo_gains_stay_within_their_bounds_and_verify():
    d = _dict("seed-fig3-13.yaml")
    d["servo"] = {"kp": {"min": 150.0, "max": 400.0}, "kd": {"min": 200.0, "max": 600.0}}
    res = synthesize(d)
    assert res.status == "verified"
    assert 150.0 * (1 - 1e-9) <= res.design.kp <= 400.0 * (1 + 1e-9)
    assert 200.0 * (1 - 1e-9) <= res.design.kd <= 600.0 * (1 + 1e-9)
    assert res.design.alpha is None
    assert _dense_ratio(res.problem, res.design) < 1.0


@pytest.mark.slow
def test_fixed_experimental_servo_is_used_as_given():
    res = synthesize(PROBLEMS / "lab-rig.yaml")
    assert (res.design.kp, res.design.kd) == (25148.0, 560.3)


# ---- objectives ----------------------------------------------------------------------------------


@pytest.mark.slow
def test_band_max_objective_is_the_worst_relative_error_on_the_band():
    d = _dict("seed-fig3-13.yaml")
    d["objective"] = {"type": "band_max", "band": [0.1, 10.0]}
    res = synthesize(d)
    assert res.status == "verified"

    band = band_of(res.problem)
    fd = frequency_data(plant_of(res.problem), res.design, band)
    assert res.objective == pytest.approx(float(np.max(np.abs(fd.T[0] / fd.Gd - 1))), rel=1e-9)


@pytest.mark.slow
def test_step_objective_equals_the_time_domain_integral_squared_error():
    import control

    d = _dict("seed-fig3-13.yaml")
    d["grid"] = {"w_min": 1e-3, "w_max": 1e4, "points": 6000}
    d["objective"] = {"type": "step", "band": [1e-3, 1e4]}
    res = synthesize(d)
    assert res.status == "verified"
    plant = plant_of(res.problem)
    num, den = admittance_polys(plant, plant.modes[0], res.design)
    err = control.tf(num, den) - control.tf([1.0], [plant.md, plant.bd, plant.kd])
    t = np.linspace(0.0, 40.0, 400_001)
    _, y = control.step_response(err, t)
    ise = float(np.trapezoid(y**2, t))
    assert res.objective == pytest.approx(ise, rel=0.02), (res.objective, ise)


# ---- uncertainty box -----------------------------------------------------------------------------


@pytest.mark.slow
def test_box_design_holds_on_a_denser_parameter_grid_than_it_was_checked_on():
    res = synthesize(PROBLEMS / "seed-uncertain-base.yaml")
    assert res.status == "verified"
    dense_box = plant_of(res.problem, box_points=7)
    assert len(dense_box.modes) == 7**3
    w = np.logspace(-2, 4, 12000)
    r = frequency_data(dense_box, res.design, w).ratio
    assert float(r.max()) < 1.0, f"worst model ratio {r.max():.4g}"
    # the nominal-only optimum is not robust over the box, which is why the box matters
    nominal = _dict("seed-uncertain-base.yaml")
    nominal["base"] = {"scenarios": [{"modes": [{"mass": 15.0, "damping": 300.0, "stiffness": 37500.0}]}]}
    nom = synthesize(nominal)
    assert float(frequency_data(dense_box, nom.design, w).ratio.max()) > 1.0


# ---- known phase -----------------------------------------------------------------------------------


@pytest.mark.slow
def test_lab_rig_is_ruled_out_by_355_but_designed_exactly_with_known_phase(tmp_path):
    unknown = _dict("lab-rig.yaml")
    unknown["robustness"] = {"phase": "unknown"}
    path = tmp_path / "rig-unknown.yaml"
    path.write_text(yaml.safe_dump(unknown))
    code, out, _ = run_cli("run", path, "--out", tmp_path / "u")
    assert code == 3 and "no filter Q can meet (3.55)" in out

    res = synthesize(PROBLEMS / "lab-rig.yaml")
    assert res.status == "verified"
    plant = plant_of(res.problem)
    assert is_stable(admittance_polys(plant, plant.modes[0], res.design)[1])[0]
    assert crossings(plant, plant.modes[0], res.design, admittance_polys(plant, plant.modes[0], res.design)) == ()
    assert _no_crossing_dense(plant, res.design, np.logspace(-2, 5, 200_000))
    # the same experimental servo without Q is unstable against stiff walls
    bare = Design.lag("position", (), kp=25148.0, kd=560.3)
    cert = certify(plant, bare, w_min=0.1, w_max=1000.0)
    assert cert.scenarios[0].crossings and cert.scenarios[0].unstable_walls


@pytest.mark.slow
def test_soft_base_against_stiff_desired_impedance_is_ruled_out_at_low_frequency(tmp_path):
    # gamma k_d / k_b >= 1: (3.55) fails as w -> 0 whatever Q is, since Q(0) = 1
    d = _dict("seed-fig3-13.yaml")
    d["desired"]["stiffness"] = 40000.0
    path = tmp_path / "soft.yaml"
    path.write_text(yaml.safe_dump(d))
    code, out, _ = run_cli("run", path, "--out", tmp_path / "o")
    assert code == 3
    assert "as w -> 0" in out and "1.067" in out
    r = ratio(
        plant_of(load_problem(d)), Design.from_alpha(plant_of(load_problem(d)), 20.0, [(0.001, 0.03)]), np.array([1e-6])
    )
    assert r[0] == pytest.approx(40000.0 / 37500.0, rel=1e-6)
