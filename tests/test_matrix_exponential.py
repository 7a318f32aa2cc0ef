"""The matrix exponential on NumPy (:mod:`synth.model.matrix_exponential`) against closed forms and SciPy."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sl

from synth.model.contact_plant import mass_state_space
from synth.model.matrix_exponential import expm

#: SciPy's own error: where the two differ most (random seeds 13 and 23, the plant at 1e8 N/m and 4 ms),
#: a 50-digit exponential is within 1.1e-14, 1.5e-16 and 9.6e-16 of this module's and 9.7e-14,
#: 1.8e-13 and 2.4e-13 of SciPy's
SCIPY_AGREEMENT = 5e-13


def _rel(got, want) -> float:
    return float(np.abs(got - want).max() / np.abs(want).max())


@pytest.mark.parametrize("t", [1e-6, 0.3, 2.0, 40.0, 1e3])
def test_rotation_generator_gives_the_rotation(t):
    got = expm([[0.0, -t], [t, 0.0]])
    want = np.array([[math.cos(t), -math.sin(t)], [math.sin(t), math.cos(t)]])
    # the angle itself is known to one rounding of t: the error grows with t times the unit roundoff
    assert np.abs(got - want).max() <= 4e-15 * max(1.0, t)


@pytest.mark.parametrize("size", [2, 3, 6, 9])
def test_nilpotent_shift_gives_the_finite_series(size):
    a = np.diag(np.full(size - 1, 1.7), k=1)  # a^size = 0: e^a = sum a^k / k!
    want = sum(np.linalg.matrix_power(a, k) / math.factorial(k) for k in range(size))
    assert _rel(expm(a), want) <= 4e-16


def test_diagonal_zero_and_scalar():
    assert np.array_equal(expm(np.diag([0.0, -2.0, 3.0])), np.diag(np.exp([0.0, -2.0, 3.0])))
    assert np.array_equal(expm(np.zeros((4, 4))), np.eye(4))
    assert expm([[2.0]])[0, 0] == math.exp(2.0)
    with pytest.raises(ValueError, match="square"):
        expm(np.zeros((2, 3)))


@pytest.mark.parametrize("lam", [(-1.0, -3.0), (-1e3, -2.0), (5.0, -40.0), (-1e-3, -2e-3)])
def test_two_by_two_with_known_eigenvectors(lam):
    v = np.array([[1.0, 2.0], [-0.5, 1.5]])
    a = v @ np.diag(lam) @ np.linalg.inv(v)
    want = v @ np.diag(np.exp(lam)) @ np.linalg.inv(v)
    assert _rel(expm(a), want) <= 1e-13


@pytest.mark.parametrize("seed", range(40))
def test_random_matrices_agree_with_scipy(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 12))
    a = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-4, 1.5)
    assert _rel(expm(a), sl.expm(a)) <= SCIPY_AGREEMENT


@pytest.mark.parametrize("wall", [1e2, 1e4, 1e5, 1e6, 1e7, 1e8])
@pytest.mark.parametrize("sample_time", [1e-4, 1e-3, 4e-3])
def test_zero_order_hold_of_the_contact_plant_agrees_with_scipy(wall, sample_time):
    """The exponentials every run takes: the plant on two base modes against a stiff wall, ``Ts [[A, B], [0, 0]]``."""
    a, b, _ = mass_state_space(6.0, np.array([[11.97, 20.0, 3e5], [50.0, 100.0, 1e6]]), wall, 0.0)
    n = a.shape[0]
    em = np.zeros((n + 1, n + 1))
    em[:n, :n], em[:n, n:] = a, b
    assert _rel(expm(em * sample_time), sl.expm(em * sample_time)) <= SCIPY_AGREEMENT


@pytest.mark.parametrize("seed", range(10))
def test_a_stack_gives_each_matrix_its_own_bits(seed):
    """The sampled loop's holds are computed in stacks of whatever walls are new: a wall's hold must not depend on its company."""
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(1, 9)), int(rng.integers(2, 30))
    stack = rng.normal(size=(k, n, n)) * 10.0 ** rng.uniform(-4, 2, size=(k, 1, 1))
    stack[::4] = np.diag(rng.normal(size=n))  # some diagonal ones among them
    together = expm(stack)
    for i in range(k):
        assert together[i].tobytes() == expm(stack[i]).tobytes()
    assert expm(stack.reshape(2, -1, n, n) if k % 2 == 0 else stack[None]).reshape(k, n, n).tobytes() == together.tobytes()


def test_the_sampled_loops_holds_do_not_depend_on_which_walls_came_first():
    from synth.criteria import sampled
    from synth.model.loop import plant_of
    from synth.problem.spec import load_problem

    plant = plant_of(load_problem(Path(__file__).resolve().parents[1] / "problems" / "seed-fig3-13.yaml"))
    modes = plant.modes[0]
    walls = np.geomspace(1e2, 1e7, 37)
    sampled._HOLDS.clear()
    one_by_one = [sampled.discretised_walls(plant, modes, np.array([w]), 1e-3)[0] for w in walls[::-1]]
    sampled._HOLDS.clear()
    together = sampled.discretised_walls(plant, modes, walls, 1e-3)[::-1]
    for a, b in zip(one_by_one, together):
        assert all(x.tobytes() == y.tobytes() for x, y in zip(a, b))
