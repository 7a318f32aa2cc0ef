"""python-control in and out: the blocks of a design as TransferFunctions, base modes from them.

The continuous responses are checked against ``synth.model.loop``'s own evaluation (the
closed form over ``Cplx``), to 1e-12 relative; the discrete blocks must carry exactly
the coefficients of the project's discretisation (:func:`synth.controller.file.discrete_for`).
"""

from __future__ import annotations

import control
import numpy as np
import pytest
from conftest import SEED, assert_close

import synth
from synth.controller.file import discrete_for
from synth.interop import mode_from_control, to_control, with_base
from synth.model.cplx import jw
from synth.model.loop import filter_response, frequency_data
from synth.model.plant import plant_of


def _synth_blocks(plant, design, w):
    """Q, the prefilter and H at ``j w`` from synth.model.loop's Q and the definitions of docs/theory.md section 7."""
    s = 1j * w
    q = filter_response(design.sections, jw(w)).to_complex()
    zd = plant.md * s**2 + plant.bd * s + plant.kd
    if design.scheme == "position":
        gs = design.kd * s + design.kp
        gm = 1.0 / (plant.m * s**2)
        gf = (1.0 + gs * gm) / (gs * gm) / zd / q - 1.0 / gs
        return q, gf, gs * gf
    ff = plant.m / plant.md / q - 1.0
    return q, ff, ff


@pytest.fixture(params=["position", "force"])
def result(request, seed_result, force_result):
    return seed_result if request.param == "position" else force_result


def test_continuous_blocks_equal_synth_model(result):
    plant = plant_of(result.problem)
    w = np.geomspace(1e-2, 1e5, 4001)
    blocks = to_control(result)
    assert all(
        isinstance(b, control.TransferFunction) and b.dt == 0 for b in (*blocks.T, blocks.Q, blocks.prefilter, blocks.H)
    )
    fd = frequency_data(plant, result.design, w)
    assert len(blocks.T) == len(plant.modes)
    for j, t in enumerate(blocks.T):
        assert_close(np.asarray(t(1j * w)).ravel(), fd.T[j], rtol=1e-12, what=f"T scenario {j}")
    q, pre, h = _synth_blocks(plant, result.design, w)
    assert_close(np.asarray(blocks.Q(1j * w)).ravel(), q, rtol=1e-12, what="Q")
    assert_close(np.asarray(blocks.prefilter(1j * w)).ravel(), pre, rtol=1e-12, what=blocks.prefilter_kind)
    assert_close(np.asarray(blocks.H(1j * w)).ravel(), h, rtol=1e-12, what="H")
    assert blocks.prefilter_kind == ("G_f" if result.design.scheme == "position" else "force_feedforward")


def test_discrete_blocks_are_the_project_discretisation(result):
    blocks = to_control(result)
    ctrl = discrete_for(result.problem, result.design)
    rt = result.problem.runtime
    assert blocks.sample_time == rt.sample_time and blocks.method == rt.method
    for tf, blk in ((blocks.Q_d, ctrl.filter), (blocks.prefilter_d, ctrl.prefilter), (blocks.H_d, ctrl.force_path)):
        assert tf.dt == rt.sample_time
        num, den = tf.num[0][0], tf.den[0][0]
        assert np.array_equal(den, blk.den)
        assert np.array_equal(np.trim_zeros(num, "f"), np.trim_zeros(blk.num, "f"))
    assert (blocks.kp, blocks.kd) == (ctrl.kp, ctrl.kd)
    # the discrete H follows the continuous one at the Tustin-warped frequency (an independent identity)
    if ctrl.method == "tustin":
        w = np.geomspace(10.0, 0.5 * np.pi / rt.sample_time, 200)
        period = (
            rt.sample_time if ctrl.prewarp is None else 2.0 * np.tan(ctrl.prewarp * rt.sample_time / 2.0) / ctrl.prewarp
        )
        warped = 2.0 / period * np.tan(w * rt.sample_time / 2.0)
        assert_close(
            np.asarray(blocks.H_d(np.exp(1j * w * rt.sample_time))).ravel(),
            np.asarray(blocks.H(1j * warped)).ravel(),
            rtol=1e-6,
            what="H(z) against H(s)",
        )


def test_other_sample_time_and_controller_file(seed_result, tmp_path):
    path = seed_result.to_json(tmp_path / "controller.json")
    from_file = to_control(str(path), sample_time=1e-4)
    assert from_file.H_d.dt == 1e-4
    direct = to_control(seed_result, sample_time=1e-4)
    assert np.array_equal(from_file.H_d.den[0][0], direct.H_d.den[0][0])
    loaded = synth.load_controller(path)
    assert loaded.status == seed_result.status
    assert np.array_equal(to_control(loaded).T[0].den[0][0], direct.T[0].den[0][0])


def test_to_control_rejects_what_holds_no_design(seed_problem):
    with pytest.raises(synth.DesignError, match="give a Result, a controller.json path, or a problem and a design"):
        to_control(seed_problem)


def test_base_mode_from_a_transfer_function(seed_problem):
    mode = seed_problem.base.scenarios[0].modes[0]
    tf = control.tf([2.0], [2.0 * mode.mass, 2.0 * mode.damping, 2.0 * mode.stiffness])
    assert mode_from_control(tf) == pytest.approx(
        {"mass": mode.mass, "damping": mode.damping, "stiffness": mode.stiffness}, rel=1e-15
    )
    again = with_base(seed_problem, [[tf]])
    assert again.base == seed_problem.base
    two = with_base(SEED, [[tf], [tf, {"mass": 1.0, "damping": 2.0, "stiffness": 1e4}]])
    assert [len(sc.modes) for sc in two.base.scenarios] == [1, 2]
    assert np.array_equal(plant_of(two).modes[1][1], [1.0, 2.0, 1e4])


@pytest.mark.parametrize(
    ("tf", "match"),
    [
        (
            control.tf([1.0, 0.0], [1.0, 2.0, 3.0]),
            r"base.scenarios\[0\].modes\[0\]: is of numerator degree 1 over denominator degree 2",
        ),
        (control.tf([1.0], [1.0, 2.0]), "numerator degree 0 over denominator degree 1"),
        (control.tf([1.0], [1.0, 2.0, 3.0], 0.001), r"is discrete \(dt = 0.001\)"),
        (control.tf([1.0], [-1.0, 2.0, 3.0]), "gives mass -1 kg"),
        (control.tf([[[1.0]], [[1.0]]], [[[1.0, 2.0, 3.0]], [[1.0, 2.0, 3.0]]]), "has 2 outputs and 1 inputs"),
        ({"mass": 1.0}.items(), "is a dict_items, not a control.TransferFunction"),
    ],
)
def test_base_mode_errors_say_what_and_how(seed_problem, tf, match):
    with pytest.raises(synth.ProblemError, match=match) as info:
        with_base(seed_problem, [[tf]])
    assert "control.tf([1], [m, b, k])" in str(info.value)
