"""Routines that call a library instead of hand-written code give the numbers the hand-written code gave.

- :func:`synth.model.discretise.sos_response` is ``scipy.signal.sosfreqz``: checked against
  the section-by-section product in extended precision and in plain float64;
- :func:`synth.simulate.shared.static_gain` is ``control.dcgain``: checked against ``num(0)/den(0)``.
"""

from __future__ import annotations

import numpy as np
import pytest

from synth.controller.file import discrete_for
from synth.model.discretise import sos_response
from synth.model.law import force_path
from synth.model.loop import filter_polys, prefilter_polys
from synth.model.plant import plant_of
from synth.simulate.shared import static_gain


def _product(sos, w, ts, dtype=complex):
    """The hand-written route: ``prod (b0 + b1/z + b2/z^2)/(a0 + a1/z + a2/z^2)`` at ``z = exp(j w Ts)``."""
    real = np.longdouble if dtype is np.clongdouble else float
    zi = np.exp(-1j * np.asarray(w, dtype=real) * real(ts)).astype(dtype)
    out = np.ones_like(zi)
    for row in np.asarray(sos).astype(real):
        b0, b1, b2, a0, a1, a2 = row
        out = out * (b0 + b1 * zi + b2 * zi * zi) / (a0 + a1 * zi + a2 * zi * zi)
    return out


@pytest.fixture(params=["position", "force"])
def result(request, seed_result, force_result):
    return seed_result if request.param == "position" else force_result


@pytest.mark.parametrize("sample_time", [1e-3, 1e-4])
def test_sos_response_is_sosfreqz_and_agrees_with_the_product(result, sample_time):
    ctrl = discrete_for(result.problem, result.design, sample_time=sample_time)
    w = np.geomspace(0.05, 0.999 * np.pi / sample_time, 3001)
    eps = np.finfo(float).eps
    for blk in (ctrl.filter, ctrl.prefilter, ctrl.force_path):
        got = sos_response(blk.sos, w, sample_time)
        exact = _product(blk.sos, w, sample_time, np.clongdouble).astype(complex)
        err_lib = np.abs(got - exact) / np.abs(exact)
        err_hand = np.abs(_product(blk.sos, w, sample_time) - exact) / np.abs(exact)
        # any float64 evaluation loses digits as eps/(w Ts)^2 near z = 1 (a section's 1 + a1/z + a2/z^2 cancels)
        bound = 1e-12 + 100.0 * eps / (w * sample_time) ** 2
        assert np.all(err_lib <= bound), float(np.max(err_lib / bound))
        assert np.max(err_lib) <= 2.0 * np.max(err_hand) + 1e-15, (np.max(err_lib), np.max(err_hand))
    assert np.ndim(sos_response(ctrl.filter.sos, 3.0, sample_time)) == 0


def test_static_gain_is_num0_over_den0(result):
    plant = plant_of(result.problem)
    for num, den in (
        force_path(plant, result.design),
        prefilter_polys(plant, result.design),
        filter_polys(result.design),
    ):
        expected = np.polyval(num, 0.0) / np.polyval(den, 0.0)
        assert static_gain(num, den) == pytest.approx(expected, rel=1e-15, abs=0.0)
