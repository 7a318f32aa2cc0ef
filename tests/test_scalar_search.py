""":func:`synth.model.scalar_search.minimize_bounded` is SciPy's bounded ``minimize_scalar`` to the bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from synth.model.scalar_search import minimize_bounded


def _functions(seed: int):
    rng = np.random.default_rng(seed)
    c, w, p = rng.normal(size=3), 10.0 ** rng.uniform(-1, 1), rng.uniform(-3, 3)
    return [
        lambda x: float((x - p) ** 2 + c[0]),
        lambda x: float(np.sin(w * x) + c[1] * x),
        lambda x: float(-1.0 / (1e-3 + (x - p) ** 2)),  # a narrow peak, as the certificates refine
        lambda x: float(abs(x - p)),  # a kink: golden sections only
        lambda x: float(np.exp(c[2] * x)),  # monotone: the minimum at a bound
    ]


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("xatol", [1e-10, 1e-4, 1e-5])
def test_minimize_bounded_is_scipys(seed, xatol):
    rng = np.random.default_rng(seed + 100)
    a = rng.uniform(-5, 0)
    bounds = (np.float64(a), np.float64(a + 10.0 ** rng.uniform(-6, 1)))
    for f in _functions(seed):
        want = minimize_scalar(f, bounds=bounds, method="bounded", options={"xatol": xatol})
        x, fun = minimize_bounded(f, bounds, xatol=xatol)
        assert np.asarray(x).tobytes() == np.asarray(want.x).tobytes() and np.asarray(fun).tobytes() == np.asarray(want.fun).tobytes()


def test_bad_bounds_are_refused():
    with pytest.raises(ValueError, match="finite and ordered"):
        minimize_bounded(abs, (1.0, 0.0))
    with pytest.raises(ValueError, match="finite and ordered"):
        minimize_bounded(abs, (0.0, np.inf))
