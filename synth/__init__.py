"""synth: robust impedance controllers for manipulators on flexible bases.

Units are SI throughout; frequencies are in rad/s.

Terms used throughout the package (a module's docstring defines its own):

- *seed*: the research report this project implements (:mod:`synth.seed`); equation and figure
  numbers such as (3.55) are its;
- *(3.55)*: the seed's robust contact condition: with the base's phase unknown and only a bound on
  its magnitude trusted, no admissible base makes the Nyquist curve of ``T`` cross the negative real
  axis; its ratio (the base's magnitude bound over the largest the design tolerates, at each
  frequency) must stay below 1, and the synthesis aims at ``robustness.max_ratio`` (default 0.99);
- *criterion*: the continuous robustness condition a design must meet: (3.55), or, with the base's
  phase known (``robustness.phase: known``), no crossing of the negative real axis
  (:mod:`synth.criteria.registry` decides which a problem requires);
- *certificate*: the exact check of the continuous loop (:func:`synth.criteria.certify.certify`, no
  grid): stability of ``T``, crossings of the negative real axis, the (3.55) ratio at every
  frequency;
- *exchange*: solve, check the design exactly, add the frequencies (and walls) where the check fails
  to those imposed, solve again (:mod:`synth.synthesis.exchange`);
- *scheme*: position-based or force-based impedance control (the seed's chapter 3);
- *rig*: the seed's lab set-up (chapter 4), an arm on a flexible base pressed against a wall;
- *stock*: ros2_control's ``admittance_controller`` as shipped (``law: admittance_controller``), as
  opposed to the seed's law with its filter ``Q`` (``law: seed``).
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
