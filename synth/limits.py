"""Named limits on what a command may ask for, one block per command.

A request beyond one of these is refused before anything is generated, run or
written: a one-line error naming the option, the value and the limit, exit
status 2. The limits of a problem file itself (sizes, ranges of values) are in
:mod:`synth.problem.limits`.
"""

from __future__ import annotations

__all__ = [
    "MAX_POINT_BYTES",
    "MAX_SWEEP_AXES",
    "MAX_SWEEP_POINTS",
    "POINT_RETRIES",
]

# ---- synth sweep ---------------------------------------------------------------------------------
#: points of one sweep (the product of the --set axes' N), checked before any value is generated;
#: at about 0.1-1 s of CPU a point (the seed problem), the largest sweep is 20 min to 3 h on 2 cores
MAX_SWEEP_POINTS = 10_000
#: swept keys (--set) of one sweep
MAX_SWEEP_AXES = 8
#: size of a point.json read back when a sweep resumes [bytes] (one is about 300 bytes)
MAX_POINT_BYTES = 64 << 10
#: times a point whose worker died is run again before its row is written with the error
POINT_RETRIES = 1
