"""The ``scipy.signal`` routines written out in :mod:`synth.model.signal_routines` give SciPy's numbers.

To the bit, except the zero-order hold's exponential: NumPy's (:mod:`synth.model.matrix_exponential`)
agrees with ``scipy.linalg.expm`` to a few units in the last place, and the hold's
transfer function is SciPy's ``ss2tf`` of that state space, to the bit.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.signal as sg

from synth.model.signal_routines import bilinear_zpk, cont2discrete_tf, tf2zpk, zoh, zpk2sos


def _same(got, want) -> None:
    got, want = np.asarray(got), np.asarray(want)
    assert got.shape == want.shape and got.dtype == want.dtype, (got, want)
    assert got.tobytes() == want.tobytes(), (got, want)


def _block(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A random real block, orders 0-6: stable, lightly damped, near-integrating or unstable poles; leading zeros now and then."""
    rng = np.random.default_rng(seed)
    order = int(rng.integers(0, 7))
    poles = []
    while len(poles) < order:
        if order - len(poles) >= 2 and rng.random() < 0.5:
            w, zeta = 10.0 ** rng.uniform(-1, 3), 10.0 ** rng.uniform(-4, 0)
            poles += [complex(-zeta * w, w * np.sqrt(1 - zeta**2)), complex(-zeta * w, -w * np.sqrt(1 - zeta**2))]
        else:
            poles.append(-(10.0 ** rng.uniform(-3, 3)) * (1 if rng.random() < 0.9 else -1))
    den = np.real(np.poly(poles)) * 10.0 ** rng.uniform(-2, 2) if order else np.array([10.0 ** rng.uniform(-2, 2)])
    num = rng.normal(size=int(rng.integers(1, order + 2))) * 10.0 ** rng.uniform(-3, 3)
    if seed % 5 == 0:
        num = np.r_[0.0, num]
    return num, den


@pytest.mark.parametrize("seed", range(60))
def test_tustin_is_scipys(seed):
    num, den = _block(seed)
    dt = 10.0 ** np.random.default_rng(seed + 1000).uniform(-5, -1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sg.BadCoefficients)
        nz, dz, _ = sg.cont2discrete((num, den), dt, method="bilinear")
    got = cont2discrete_tf(num, den, dt, "tustin")
    _same(got[0], nz[0])
    _same(got[1], dz)


@pytest.mark.parametrize("seed", range(60))
def test_zoh_block_is_scipys_transfer_function_of_the_held_state_space(seed):
    num, den = _block(seed)
    dt = 10.0 ** np.random.default_rng(seed + 1000).uniform(-5, -1)
    a, b, c, d = sg.tf2ss(num, den)
    ad, bd = zoh(a, b, dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sg.BadCoefficients)
        nz, dz = sg.ss2tf(ad, bd, c, d)
        want_ad, want_bd, *_ = sg.cont2discrete((a, b, c, d), dt, method="zoh")
    got = cont2discrete_tf(num, den, dt, "zoh")
    _same(got[0], nz[0])
    _same(got[1], dz)
    scale = np.abs(np.block([[want_ad, want_bd]])).max()
    assert np.abs(np.block([[ad - want_ad, bd - want_bd]])).max() <= 1e-13 * scale


@pytest.mark.parametrize("seed", range(20))
def test_zoh_of_a_state_space_is_scipys(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 7)), int(rng.integers(1, 3))
    a, b = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-1, 3), rng.normal(size=(n, m))
    dt = 10.0 ** rng.uniform(-5, -2)
    ad, bd, *_ = sg.cont2discrete((a, b, np.zeros((1, n)), np.zeros((1, m))), dt, method="zoh")
    got = zoh(a, b, dt)
    scale = np.abs(np.block([[ad, bd]])).max()
    assert np.abs(np.block([[got[0] - ad, got[1] - bd]])).max() <= 1e-13 * scale


@pytest.mark.parametrize("seed", range(60))
def test_tf2zpk_bilinear_and_zpk2sos_are_scipys(seed):
    num, den = _block(seed)
    if num.size > den.size or np.trim_zeros(num, "f").size == 0:
        pytest.skip("improper or zero block")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sg.BadCoefficients)
        want = sg.tf2zpk(num, den)
    got = tf2zpk(num, den)
    for g, w in zip(got, want):
        _same(g, w)
    fs = 10.0 ** np.random.default_rng(seed + 7).uniform(1, 5)
    zb, pb, kb = sg.bilinear_zpk(*want, fs)
    for g, w in zip(bilinear_zpk(*got, fs), (zb, pb, kb)):
        _same(g, w)
    _same(zpk2sos(zb, pb, kb), sg.zpk2sos(zb, pb, kb))


@pytest.mark.parametrize("seed", range(40))
def test_zpk2sos_is_scipys_on_unit_disc_roots(seed):
    """Digital roots in conjugate pairs and reals, unequal counts (zeros padded at the origin), odd and even orders."""
    rng = np.random.default_rng(seed)

    def roots(count):
        out = []
        while len(out) < count:
            r = rng.uniform(0.0, 1.2)
            if count - len(out) >= 2 and rng.random() < 0.6:
                th = rng.uniform(0.0, np.pi)
                out += [r * np.exp(1j * th), r * np.exp(-1j * th)]
            else:
                out.append(complex(r * rng.choice([-1.0, 1.0]), 0.0))
        return np.array(out, dtype=complex)

    z, p, k = roots(int(rng.integers(0, 6))), roots(int(rng.integers(0, 7))), float(rng.normal())
    _same(zpk2sos(z, p, k), sg.zpk2sos(z, p, k))


def test_a_static_gain_and_an_empty_zpk():
    _same(cont2discrete_tf([3.0], [2.0], 1e-3, "tustin")[0], sg.cont2discrete(([3.0], [2.0]), 1e-3, method="bilinear")[0][0])
    _same(zpk2sos([], [], 2.5), sg.zpk2sos([], [], 2.5))
