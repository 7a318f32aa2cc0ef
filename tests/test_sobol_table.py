"""The scan's Sobol points read from the package's table are SciPy's ``qmc.Sobol`` points bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import qmc

from synth.synthesis import search


@pytest.mark.parametrize("d", [1, 2, 3, 5, 8, 13, 20, 32])
def test_table_equals_scipy_sobol(d):
    search._sobol.cache_clear()
    got = search._sobol(d, 256)
    want = qmc.Sobol(d=d, scramble=False).random(256)
    assert got.shape == want.shape and got.tobytes() == want.tobytes()
    assert not got.flags.writeable


def test_fewer_points_are_the_first_ones():
    want = qmc.Sobol(d=4, scramble=False).random(128)
    assert search._sobol(4, 128).tobytes() == want.tobytes()


def test_beyond_the_table_is_scipy():
    search._sobol.cache_clear()
    got = search._sobol(33, 256)
    assert got.tobytes() == qmc.Sobol(d=33, scramble=False).random(256).tobytes()


def test_largest_layout_fits_the_table():
    from synth.problem.limits import MAX_ORDER, MAX_SECTIONS
    from synth.problem.section_kinds import KINDS

    widest = max(k.width() for k in KINDS.values())
    assert 2 + max(MAX_SECTIONS * widest, MAX_ORDER * 2) <= np.load(search._SOBOL_TABLE).shape[1]
