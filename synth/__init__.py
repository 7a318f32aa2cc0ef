"""synth: robust impedance controllers for manipulators on flexible bases.

Units are SI throughout; frequencies are in rad/s.
"""

#: the one version string; pyproject.toml reads it (``[tool.setuptools.dynamic]``)
__version__ = "0.1.0"

from synth.analysis import analyze as analyze
from synth.errors import DesignError as DesignError
from synth.errors import ProblemError as ProblemError
from synth.errors import SynthError as SynthError
from synth.model import Design as Design
from synth.problem import Problem as Problem
from synth.problem import load_problem as load_problem
from synth.result import Result as Result
from synth.synthesis import synthesize as synthesize

__all__ = ["analyze", "Design", "DesignError", "Problem", "ProblemError", "Result", "SynthError", "load_problem", "synthesize"]

import logging as _logging

_logging.getLogger("synth").addHandler(_logging.NullHandler())
