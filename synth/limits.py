"""Named limits of what the command line accepts and prints, by block.

Each block says what its limits bound and why the figure was chosen. The limits of a
problem file's own values (sizes, ranges of physical values) are in
:mod:`synth.problem.limits`; the ones here bound what a command does with its inputs:
the cost of a simulation, the files it reads, the messages it prints.
"""

from __future__ import annotations

__all__ = [
    "MAX_ERROR_LINE",
    "MAX_SIM_STEPS",
    "SIM_STEPS_PER_PERIOD",
]

# ---- command-line messages and simulations ------------------------------------------------------
#
# A message names the field, what is wrong and how to fix it; an echoed value (a long key, a
# list, a string of a file) must not make it longer than a terminal can show in a few lines.
# A simulation integrates the contact dynamics with a step that resolves its fastest period:
# the cost of a run is its duration over that step, and the limit keeps the slowest run allowed
# to about a minute on this machine (2.2 million steps of the one-dof model measured at 37k
# steps/s; docs/cli-behaviour.md).

#: characters of one error or warning line; a longer one keeps its start and its end around " ... "
MAX_ERROR_LINE = 300
#: integrator steps per period of the stiffest contact mode sqrt(k_wall / m) (the solver's step
#: is about 1/20 of that period at its tolerances, measured on the seed problem)
SIM_STEPS_PER_PERIOD = 20
#: steps the contact test may imply: duration x sqrt(k_wall / m) / (2 pi) x SIM_STEPS_PER_PERIOD
MAX_SIM_STEPS = 2_000_000
