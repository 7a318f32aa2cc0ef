"""One BLAS thread for the many small matrix operations of the sampled loop.

The sampled loop's checks and constraints are thousands of exponentials and
eigenvalue problems of matrices of order 5-12. OpenBLAS threads them by default,
and on a busy machine waking its threads costs more than the work: a 7x7
exponential in SciPy took 12-16 ms with two threads under load and 0.5 ms with
one. :func:`one_blas_thread` runs a function with one BLAS thread (through
threadpoolctl) and restores the setting afterwards; the results are the same.
"""

from __future__ import annotations

import functools
import sys

__all__ = ["one_blas_thread"]


def _controller():
    # a controller limits the BLAS copies loaded when it is made: made again once SciPy's own OpenBLAS is in
    return _controller_for("scipy.linalg" in sys.modules)


@functools.cache
def _controller_for(scipy_loaded: bool):
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def one_blas_thread(func):
    """Decorate ``func`` to run with one BLAS thread; the earlier limit is back when it returns or raises."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with _controller().limit(limits=1, user_api="blas"):
            return func(*args, **kwargs)

    return wrapper
