"""The base as it is measured: a hammer test or an FRF in, modes with their uncertainty out (MATH.md section 12).

One module per stage: :mod:`.read` (UFF with pyuff, CSV), :mod:`.estimate` (H1 and coherence
with sdypy-FRF), :mod:`.fit` (LSCF poles and LSFD constants with sdypy-EMA),
:mod:`.convert` (modes to ``{mass, damping, stiffness}``), :mod:`.uncertainty` (intervals and
gamma), :mod:`.write` and :mod:`.store` (the output folder), :mod:`.hammer` (simulated tests).
Frequencies in rad/s, SI units.
"""

from synth.identify.core import Identification as Identification
from synth.identify.core import identify as identify
from synth.identify.store import MeasuredFrf as MeasuredFrf
from synth.identify.store import load_measured as load_measured

__all__ = ["Identification", "MeasuredFrf", "identify", "load_measured"]
