"""The base as it is measured: a hammer test or an FRF in, modes with their uncertainty out (docs/theory.md section 12).

One module per stage: :mod:`.read` (UFF with pyuff, CSV), :mod:`.estimate` (H1 and coherence
with sdypy-FRF), :mod:`.fit` (LSCF poles and LSFD constants with sdypy-EMA),
:mod:`.convert` (modes to ``{mass, damping, stiffness}``), :mod:`.uncertainty` (intervals and
gamma), :mod:`.write` and :mod:`.store` (the output folder), :mod:`.hammer` (simulated tests).
Frequencies in rad/s, SI units.
"""

import sys as _sys
import types as _types

from synth.identify.fit import ORDERS as _ORDERS
from synth.identify.pipeline import Identification as Identification
from synth.identify.pipeline import identify as identify
from synth.identify.store import MeasuredFrf as MeasuredFrf
from synth.identify.store import load_measured as load_measured

__all__ = ["Identification", "MeasuredFrf", "identify", "load_measured"]


class _CallableModule(_types.ModuleType):
    """This package, callable: ``synth.identify(measurement, ...)`` is :func:`synth.identify.pipeline.identify`."""

    def __call__(self, measurement, *, kind=None, modes=None, band=None, exponential=None, orders=_ORDERS):
        return identify(measurement, kind=kind, modes=modes, band=band, exponential=exponential, orders=orders)


_sys.modules[__name__].__class__ = _CallableModule
