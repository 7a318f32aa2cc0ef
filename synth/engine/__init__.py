"""The exported controller in a physics engine: the seed's rig (§4.1) in MuJoCo.

:mod:`synth.engine.rig` describes the rig (arm, pose, normal, base modes, wall),
:mod:`synth.engine.mujoco_rig` writes it as MJCF, :mod:`synth.engine.contact_test` runs the
controller on it and :mod:`synth.engine.wall_limit` bisects the stiffest wall it holds.
MuJoCo is imported only inside the functions that need it.

Terms:

- *seed*: the research report this project implements (:mod:`synth.seed`); equation and figure
  numbers such as (3.55) are its;
- *rig*: the seed's lab set-up (chapter 4), an arm on a flexible base pressed against a wall.
"""

from synth.engine.rig import Rig as Rig
from synth.engine.rig import load_rig as load_rig

__all__ = ["Rig", "load_rig"]
