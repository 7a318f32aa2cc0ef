"""The exported controller in a physics engine: the seed's rig (§4.1) in MuJoCo.

:mod:`synth.engine.rig` describes the rig (arm, pose, normal, base modes, wall),
:mod:`synth.engine.mujoco_rig` writes it as MJCF, :mod:`synth.engine.contact_test` runs the
controller on it and :mod:`synth.engine.wall_limit` bisects the stiffest wall it holds.
MuJoCo is imported only inside the functions that need it.

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from synth.engine.rig import Rig as Rig
from synth.engine.rig import load_rig as load_rig

__all__ = ["Rig", "load_rig"]
