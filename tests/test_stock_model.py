"""The stock admittance_controller law: its continuous equivalent against a block-diagram solve, its update against
its state space."""

from __future__ import annotations

import numpy as np
import pytest

from synth.errors import DesignError
from synth.model.cplx import jw
from synth.model.loop import admittance_polys, base_response, c_polys, delta_polys, frequency_data
from synth.model.plant import Plant
from synth.model.stock_law import StockDesign, stock_law, stock_update_matrices

MODES = np.array([[11.97, 52.65, 23155.0]])
PLANT = Plant("position", 6.0, 2.0, 177.7, 3947.8, (MODES,), 1.0)


def design(c=0.05, ts=2e-3, mass=2.0, zeta=1.0, k=3947.8):
    return StockDesign(mass, zeta, k, c, sample_time=ts, kp=25148.0, kd=560.3)


def block_solve(d: StockDesign, mp: float, modes, w):
    """T = X/F_e from the loop's blocks: A p = F_f F_e - K (X - X_b), F = G_s (p - (X - X_b)), m s^2 X = F + F_e, X_b
    = -G_b F."""
    s = 1j * np.asarray(w)
    gb = base_response(modes, jw(w)).to_complex()
    out = []
    for si, g in zip(s, gb):
        a = d.mass * si**2 + d.damping * si
        ff = 1.0 / (d.tau * si + 1.0)
        gs = d.kd * si + d.kp
        # unknowns (X, X_b, F, p), F_e = 1
        mat = np.array(
            [
                [mp * si**2, 0, -1, 0],
                [0, 1, g, 0],
                [d.stiffness, -d.stiffness, 0, a],
                [gs, -gs, 1, -gs],
            ],
            dtype=complex,
        )
        rhs = np.array([1, 0, ff, 0], dtype=complex)
        out.append(np.linalg.solve(mat, rhs)[0])
    return np.array(out)


@pytest.mark.parametrize("c", [0.05, 0.3, 1.0])
@pytest.mark.parametrize("mp", [6.0, 9.0])
def test_continuous_equivalent_is_the_block_diagram(c, mp):
    d = design(c=c)
    plant = PLANT.with_plant_mass(mp)
    w = np.geomspace(0.1, 3000.0, 400)
    blocks = block_solve(d, mp, MODES, w)
    fd = frequency_data(plant, d, w)
    np.testing.assert_allclose(fd.T[0], blocks, rtol=1e-10)
    num, den = admittance_polys(plant, MODES, d)
    np.testing.assert_allclose(np.polyval(num, 1j * w) / np.polyval(den, 1j * w), blocks, rtol=1e-9)
    cn, cd = c_polys(plant, d)
    dn, dd = delta_polys(plant, MODES, d)
    np.testing.assert_allclose(np.polyval(cn, 1j * w) / np.polyval(cd, 1j * w), fd.c[0], rtol=1e-9)
    np.testing.assert_allclose(np.polyval(dn, 1j * w) / np.polyval(dd, 1j * w), fd.delta[0], rtol=1e-9)


def test_static_compliance_is_the_spring_and_the_base_in_series():
    d = design()
    num, den = admittance_polys(PLANT, MODES, d)
    assert num[-1] / den[-1] == pytest.approx(1 / d.stiffness + 1 / MODES[0, 2], rel=1e-12)


def test_sampled_update_tends_to_the_continuous_equivalent():
    """The update's response to F_e (x = 0) and to x (F_e = 0) at z = exp(j w Ts) against G_s F_f/A and G_s Z/A, Ts
    small."""
    ts = 1e-5
    d = design(c=1 - np.exp(-ts / 0.02), ts=ts)
    a, b, cm, dm = stock_update_matrices(d)
    w = np.array([1.0, 10.0, 100.0])
    z = np.exp(1j * w * ts)
    s = 1j * w
    gs, am = d.kd * s + d.kp, d.mass * s**2 + d.damping * s
    for col, want in ((2, gs / (d.tau * s + 1) / am), (0, -(gs * (am + d.stiffness) / am))):
        got = np.array([(cm @ np.linalg.solve(zi * np.eye(3) - a, b[:, col]) + dm[0, col])[0] for zi in z])
        # the velocity input enters as -kd v_rel: add it back so that x carries the whole G_s Z/A with v_rel = s x
        if col == 0:
            got = got + (-d.kd) * s
        np.testing.assert_allclose(got, want, rtol=2e-3)
    assert d.tau == pytest.approx(0.02, rel=1e-12)


def test_step_is_the_state_space():
    d = design(c=0.2)
    law = stock_law(d, delay_samples=1)
    a, b, cm, dm = stock_update_matrices(d)
    rng = np.random.default_rng(3)
    state, xi = (0.0, 0.0, 0.0), np.zeros(3)
    for _ in range(50):
        u = rng.normal(size=3) * np.array([1e-3, 1e-2, 10.0])
        state, force = law.step(state, u[0], u[1], u[2])
        out = (cm @ xi + dm @ u)[0]
        xi = a @ xi + b @ u
        np.testing.assert_allclose(np.array(state), xi, rtol=1e-12, atol=1e-15)
        assert force == pytest.approx(out, rel=1e-9, abs=1e-9)


def test_damping_is_the_stock_formula():
    d = design(mass=3.0, zeta=0.7, k=1000.0)
    assert d.damping == pytest.approx(0.7 * 2 * np.sqrt(3000.0), rel=1e-15)
    assert d.admittance()["damping"] == d.damping


def test_zero_stiffness_is_refused():
    with pytest.raises(DesignError, match="D = 2 zeta sqrt"):
        design(k=0.0)
