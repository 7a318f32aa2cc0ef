"""Passive environments: the exact Im T <= 0 test against dense sampling, a narrow band the grid misses, and the
requirement in verify."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from conftest import SEED

from synth.criteria.certify import passivity
from synth.errors import ProblemError
from synth.model.design import Design
from synth.model.loop import admittance_polys, frequency_data
from synth.model.plant import plant_of, servo_gains
from synth.problem.spec import load_problem, read_yaml
from synth.synthesis.core import synthesize
from synth.verify import assess


def _problem(environment="passive"):
    data = read_yaml(SEED)
    data["robustness"] = {"environment": environment}
    return load_problem(data)


def _design(pl, extra=()):
    kp, kd = servo_gains(pl, 20.0)
    return Design("position", kp, kd, (((0.01, 1.0), (0.1, 1.0)), *extra), 20.0, "lag")


def _notch(w0, zn, zd):
    return ((1 / w0**2, 2 * zn / w0, 1.0), (1 / w0**2, 2 * zd / w0, 1.0))


def _dense_im(pl, design, w):
    t = frequency_data(pl, design, w).T[0]
    return t.imag / np.abs(t)


@pytest.mark.parametrize("extra", [(), (_notch(30.0, 0.05, 0.5),), (_notch(2.0, 0.3, 0.05),)])
def test_exact_test_agrees_with_dense_sampling(extra):
    pl = plant_of(_problem())
    d = _design(pl, extra)
    pv = passivity(pl, pl.modes[0], d, admittance_polys(pl, pl.modes[0], d))
    w = np.logspace(-3, 5, 400_001)
    rel = _dense_im(pl, d, w)
    positive = rel > 1e-9
    assert pv.passive == (not positive.any())
    for wi in w[positive][:: max(1, positive.sum() // 50)]:
        assert any(lo <= wi <= hi for lo, hi in pv.violations), f"Im T > 0 at {wi} rad/s outside the reported intervals"
    for lo, hi in pv.violations:
        mid = np.sqrt(lo * hi) if np.isfinite(hi) else lo * 10
        assert _dense_im(pl, d, np.array([mid]))[0] > 0


def test_narrow_band_between_grid_points_is_rejected():
    prob = _problem()
    pl = plant_of(prob)
    d = _design(pl, (_notch(0.5, 1e-5, 1e-3),))
    grid = np.logspace(np.log10(prob.grid.w_min), np.log10(prob.grid.w_max), prob.grid.points)
    assert _dense_im(pl, d, grid).max() < 0, "the design grid should miss the band"
    pv = passivity(pl, pl.modes[0], d, admittance_polys(pl, pl.modes[0], d))
    assert not pv.passive
    ((lo, hi),) = pv.violations
    assert 0.499 < lo < hi < 0.5001 and hi / lo - 1 < 2e-3
    fine = np.linspace(lo, hi, 2001)[1:-1]
    assert np.all(_dense_im(pl, d, fine) > 0)
    v = assess(prob, d)
    assert v.status == "unverified" and any(line.startswith("passivity:") for line in v.diagnosis)
    # the same design is not judged on passivity for rigid walls
    assert not any(line.startswith("passivity:") for line in assess(_problem("rigid"), d).diagnosis)


@pytest.mark.slow
def test_synthesis_with_passive_environment_is_passive():
    prob = _problem()
    r = synthesize(prob, starts=1)
    assert r.status == "verified"
    pl = plant_of(prob)
    assert r.certificate.passive
    assert _dense_im(pl, r.design, np.logspace(-3, 5, 200_001)).max() <= 0


def test_environment_is_validated():
    data = read_yaml(SEED)
    data["robustness"] = {"environment": "soft"}

    with pytest.raises(ProblemError, match="robustness.environment"):
        load_problem(copy.deepcopy(data))
