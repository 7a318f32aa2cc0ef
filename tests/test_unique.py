"""``synth.model.unique.unique`` is ``numpy.unique`` of a flattened array, to the bit, without importing ``numpy.ma``."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from synth.model.unique import unique


@pytest.mark.parametrize("seed", range(60))
def test_unique_is_numpys(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 40))
    kind = seed % 4
    if kind == 0:
        x = rng.integers(-5, 5, size=n)
    elif kind == 1:
        x = rng.choice([0.0, -0.0, 1.5, -2.0, np.nan, np.inf, -np.inf, 3.0], size=n)
    elif kind == 2:
        x = rng.normal(size=(n, 2))
    else:
        x = np.round(rng.normal(size=n), 1)
    want, got = np.unique(x), unique(x)
    assert got.dtype == want.dtype and got.shape == want.shape and got.tobytes() == want.tobytes()


def test_unique_does_not_import_numpy_ma():
    code = "import sys, numpy; from synth.model.unique import unique; unique([3.0, 1.0, 3.0]); print('numpy.ma' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()[-1]
    assert out == "False"
