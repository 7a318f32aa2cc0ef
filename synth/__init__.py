"""synth: robust impedance controllers for manipulators on flexible bases.

Units are SI throughout; frequencies are in rad/s.
"""

from synth import identify as identify  # the subpackage, callable as synth.identify(...)
from synth.errors import DesignError as DesignError
from synth.errors import ProblemError as ProblemError
from synth.errors import SynthError as SynthError
from synth.interop import ControlBlocks as ControlBlocks
from synth.interop import load_controller as load_controller
from synth.interop import mode_from_control as mode_from_control
from synth.interop import to_control as to_control
from synth.interop import with_base as with_base
from synth.model.design import Design as Design
from synth.problem.spec import Problem as Problem
from synth.problem.spec import load_problem as load_problem
from synth.result import Result as Result
from synth.synthesis.analysis import analyze as analyze
from synth.synthesis.core import synthesize as synthesize
from synth.version import __version__ as __version__

__all__ = [
    "analyze",
    "ControlBlocks",
    "Design",
    "DesignError",
    "identify",
    "Problem",
    "ProblemError",
    "Result",
    "SynthError",
    "load_controller",
    "load_problem",
    "mode_from_control",
    "synthesize",
    "to_control",
    "with_base",
]

import logging as _logging

_logging.getLogger("synth").addHandler(_logging.NullHandler())
