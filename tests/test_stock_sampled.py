"""The sampled loop of the stock law against an independent model: plant, base and wall by ZOH, the update as code,
eigenvalues."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from synth.criteria.sampled_loop import check_sampled
from synth.model.plant import Plant
from synth.model.stock_law import StockDesign
from synth.problem.spec import Runtime

MODES = np.array([[11.97, 52.65, 23155.0]])
PLANT = Plant("position", 6.0, 2.0, 177.7, 3947.8, (MODES,), 1.0)
TS = 2e-3


def naive(c):
    return StockDesign(2.0, 177.7 / (2 * np.sqrt(2 * 3947.8)), 3947.8, c, sample_time=TS, kp=25148.0, kd=560.3)


def independent_radius(d: StockDesign, m: float, base, k_e: float, delay: int = 1) -> float:
    """Spectral radius of the sampled loop, built from unit states pushed through one period.

    Plant state (X, V, X_b, V_b): m X'' = F - k_e X, m_b X_b'' = -F - b_b X_b' - k_b X_b;
    the update written out as the source does, its state (f, v, p); ``delay`` stored forces.
    """
    mb, bb, kb = base
    a = np.array([[0, 1, 0, 0], [-k_e / m, 0, 0, 0], [0, 0, 0, 1], [0, 0, -kb / mb, -bb / mb]])
    b = np.array([0, 1 / m, 0, -1 / mb])
    big = np.zeros((5, 5))
    big[:4, :4], big[:4, 4] = a, b
    e = expm(big * TS)
    phi, gam = e[:4, :4], e[:4, 4]
    n = 4 + 3 + delay

    def period(xi):
        x, st, stored = xi[:4], xi[4:7], xi[7:]
        xr, vr, fe = x[0] - x[2], x[1] - x[3], -k_e * x[0]
        f = d.filter_coefficient * fe + (1 - d.filter_coefficient) * st[0]
        acc = (f - d.damping * st[1] - d.stiffness * xr) / d.mass
        v = st[1] + acc * TS
        p = st[2] + v * TS
        force = d.kp * (p - xr) + d.kd * (v - vr)
        applied = stored[-1] if delay else force
        new_stored = np.r_[force, stored[:-1]] if delay else stored
        return np.r_[phi @ x + gam * applied, f, v, p, new_stored]

    loop = np.column_stack([period(col) for col in np.eye(n)])
    return float(np.max(np.abs(np.linalg.eigvals(loop))))


@pytest.mark.parametrize("c", [1.0, 0.05, 0.3])
def test_wall_range_agrees_with_an_independent_model(c):
    d = naive(c)
    report = check_sampled(PLANT, d, Runtime(sample_time=TS, delay_samples=1, wall_range=(1e2, 1e7)))
    # every edge: stable just inside, unstable just outside (1 % either side, far above the 1e-7 bisection)
    for lo, hi in report.unstable_walls:
        for wall, stable in ((lo / 1.01, True), (lo * 1.01, False), (hi / 1.01, False), (hi * 1.01, True)):
            if 1e2 < wall < 1e7:
                assert (independent_radius(d, 6.0, MODES[0], wall) < 1.0) == stable, (c, wall)
    # and on a grid denser than the check's
    for wall in np.geomspace(1e2, 1e7, 97):
        inside = any(lo * 1.001 < wall < hi / 1.001 for lo, hi in report.stable_walls)
        outside = any(lo * 1.001 < wall < hi / 1.001 for lo, hi in report.unstable_walls)
        if inside or outside:
            assert (independent_radius(d, 6.0, MODES[0], wall) < 1.0) == inside, (c, wall)


def test_naive_settings_lose_walls_near_2e3_and_4e3_n_per_m():
    """c = 1 loses a wall near 2e3 N/m, c = 0.05 one between 3e3 and 6e3 N/m (500 Hz, one sample of delay)."""
    for c, wall in ((1.0, 2.5e3), (0.05, 4.5e3)):
        assert independent_radius(naive(c), 6.0, MODES[0], wall) > 1.0
        report = check_sampled(PLANT, naive(c), Runtime(sample_time=TS, delay_samples=1, wall_range=(1e2, 1e7)))
        assert any(lo < wall < hi for lo, hi in report.unstable_walls)


@pytest.mark.parametrize("c, wall, delay", [(0.05, 3e3, 1), (1.0, 2e4, 1), (0.3, 1e5, 2), (0.3, 1e3, 0)])
def test_characteristic_value_vanishes_at_the_loop_eigenvalues(c, wall, delay):
    """a(z) of the optimiser's sampled constraint is zero at every eigenvalue of the loop that is not a plant pole."""
    from synth.model.closed_loop import discretised_walls, loop_from_discrete, loop_responses
    from synth.model.stock_law import stock_law
    from synth.synthesis.stock_sampled import _value

    d = naive(c)
    law = stock_law(d, delay_samples=delay)
    phi, gam, cm = discretised_walls(PLANT, MODES, np.array([wall]), TS)[0]
    ev = np.linalg.eigvals(loop_from_discrete(phi, gam, cm, law, law.realisation))
    plant_poles = np.linalg.eigvals(phi)
    ev = np.array([z for z in ev if np.min(np.abs(plant_poles - z)) > 1e-6 and abs(z) > 1e-9])
    # scaled by the same value at points of the same modulus and no root: relative smallness
    px, pv, pf = loop_responses(phi, gam, cm, ev)
    at_roots = np.abs(_value(d, ev, px, pv, pf, delay))
    ref_z = ev * np.exp(0.05j)
    px, pv, pf = loop_responses(phi, gam, cm, ref_z)
    ref = np.abs(_value(d, ref_z, px, pv, pf, delay))
    assert ev.size >= 3
    assert np.all(at_roots < 1e-6 * ref), at_roots / ref
