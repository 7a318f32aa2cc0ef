"""The sorted distinct values of an array, as ``numpy.unique`` gives them, without importing ``numpy.ma``.

``numpy.unique`` asks ``numpy.ma.is_masked`` first, so its first call in a process
imports ``numpy.ma`` (20-50 ms on this package's machines), every run once.
"""

from __future__ import annotations

import numpy as np

__all__ = ["unique"]


def unique(values) -> np.ndarray:
    """``numpy.unique(values)``: the distinct values of the flattened array, ascending (NaNs last, as one)."""
    x = np.sort(np.asarray(values).ravel())
    if x.size < 2:
        return x
    new = x[1:] != x[:-1]
    if x.dtype.kind in "fc":
        new &= ~(np.isnan(x[1:]) & np.isnan(x[:-1]))
    return x[np.concatenate(([True], new))]
