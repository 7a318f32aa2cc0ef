"""The limits on every size ``synth`` accepts, in one place.

Each bound is chosen so that the largest problem it allows finishes on a
2-core machine within 10 minutes and 4 GB (the figures are in the README,
section "Problem limits"), and so that no input can make the numerics
overflow: values outside these ranges are refused when the problem or the
controller file is read (exit status 2), before anything is computed.
"""

from __future__ import annotations

__all__ = [
    "FREQUENCY_RANGE",
    "MAX_BOX_CORNERS",
    "MAX_BOX_MODE_MODELS",
    "MAX_CONTROLLER_BYTES",
    "MAX_DESIGN_COST",
    "MAX_DURATION",
    "MAX_FREE_PARAMETERS",
    "MAX_GRID_DECADES",
    "MAX_GRID_POINTS",
    "MAX_INT",
    "MAX_MODES",
    "MAX_NESTING",
    "MAX_NODES",
    "MAX_ORDER",
    "MAX_POLY_DEGREE",
    "MAX_PROBLEM_BYTES",
    "MAX_SAMPLED_DESIGN_COST",
    "MAX_SCENARIOS",
    "MAX_SECTIONS",
    "MAX_SIM_SAMPLES",
    "MAX_STARTS",
    "MAX_TOTAL_MODES",
    "SAMPLE_TIME_RANGE",
    "TIME_CONSTANT_RANGE",
    "VALUE_RANGE",
]

#: size of a problem file [bytes], checked before it is parsed
MAX_PROBLEM_BYTES = 1 << 20
#: size of a controller file [bytes], checked before it is parsed
MAX_CONTROLLER_BYTES = 8 << 20
#: levels of nested mappings and lists in a problem or controller file
MAX_NESTING = 32
#: values (scalars, lists, mappings) a problem file may expand to, aliases counted at each use
MAX_NODES = 200_000
#: largest magnitude of an integer literal (int64)
MAX_INT = 2**63 - 1
#: points of the design grid
MAX_GRID_POINTS = 20_000
#: base scenarios
MAX_SCENARIOS = 32
#: modes per scenario (and entries of base.ranges)
MAX_MODES = 8
#: modes summed over all scenarios
MAX_TOTAL_MODES = 64
#: the design's cost: grid points times modes summed over its base models times the square of
#: the filter's size (sections; half the order of a rational filter, rounded up; 1 without a filter)
MAX_DESIGN_COST = 160_000
#: the same cost when runtime.wall_stiffness makes the sampled loop a constraint of the design
#: (forward differences of closed-loop eigenvalues: far slower per point)
MAX_SAMPLED_DESIGN_COST = 16_000
#: parameters of base.ranges with min < max (the certificate checks a grid of 5 points per parameter)
MAX_FREE_PARAMETERS = 4
#: most corners of the box of base.ranges the design evaluates; beyond, the two ends of every interval
MAX_BOX_CORNERS = 16
#: models of that certificate grid (5 ** free parameters) times the entries of base.ranges
MAX_BOX_MODE_MODELS = 1250
#: filter sections (lag, lead_lag, notch) and in a controller file
MAX_SECTIONS = 6
#: degree of a rational filter
MAX_ORDER = 8
#: degree of a filter polynomial in a controller file
MAX_POLY_DEGREE = 2 * MAX_SECTIONS
#: optimiser starts of synth run --starts
MAX_STARTS = 16
#: output rows or controller samples of one simulation
MAX_SIM_SAMPLES = 200_000
#: longest contact test [s]: MAX_SIM_SAMPLES rows of its 1 ms output grid
MAX_DURATION = MAX_SIM_SAMPLES * 1e-3
#: frequencies [rad/s]: grid ends, prewarp
FREQUENCY_RANGE = (1e-6, 1e9)
#: decades from grid.w_min to grid.w_max
MAX_GRID_DECADES = 10
#: filter time constants [s]
TIME_CONSTANT_RANGE = (1e-9, 1e6)
#: runtime.sample_time [s]
SAMPLE_TIME_RANGE = (1e-7, 1.0)
#: every other physical value (masses, damping, stiffness, forces, walls, times) [SI]
VALUE_RANGE = (1e-12, 1e12)
