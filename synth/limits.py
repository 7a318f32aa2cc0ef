"""Named limits of what the command line accepts, runs and prints, one block per concern.

A request beyond one of these is refused before anything is generated, run or written: a
one-line error naming the option, the value and the limit, exit status 2. Each block says what
its limits bound and why the figure was chosen. The limits of a problem file's own values
(sizes, ranges of physical values) are in :mod:`synth.problem.limits`.
"""

from __future__ import annotations

__all__ = [
    "MAX_ERROR_LINE",
    "MAX_SIM_STEPS",
    "SIM_STEPS_PER_PERIOD",
    "MAX_POINT_BYTES",
    "MAX_SWEEP_AXES",
    "MAX_SWEEP_POINTS",
    "POINT_RETRIES",
]

# ---- command-line messages and simulations ------------------------------------------------------
#
# A message names the field, what is wrong and how to fix it; an echoed value (a long key, a
# list, a string of a file) must not make it longer than a terminal can show in a few lines.
# A simulation integrates the contact dynamics with a step that resolves its fastest period:
# the cost of a run is its duration times the rate of that period. Measured on the seed design
# (DOP853, 12 right-hand sides a step): 480, 906 and 9 910 steps for 2 s against walls of 1e3,
# 1e5 and 1e7 N/m, where the rule below gives 477, 955 and 9 549; 30 200 steps (1e8 N/m, 2 s)
# took 56 s on a loaded 2-core machine, so the limit keeps the longest run allowed near a minute
# and a half (docs/cli-behaviour.md).

#: characters of one error or warning line; a longer one keeps its start and its end around " ... "
MAX_ERROR_LINE = 300
#: integrator steps per period of the stiffest contact mode sqrt(k_wall / m) (the solver's step
#: is about 1/20 of that period at its tolerances, measured on the seed problem)
SIM_STEPS_PER_PERIOD = 30
#: steps the contact test may imply: duration x sqrt(k_wall / m) / (2 pi) x SIM_STEPS_PER_PERIOD
MAX_SIM_STEPS = 40_000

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
