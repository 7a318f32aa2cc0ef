"""The rig as an MJCF model for MuJoCo.

What is in the model (SI units, angles in rad):

- **Base**: one body per base mode on a slide joint along the normal, each mode's body
  carried by the previous one (modes in series). The base compliance of docs/theory.md §1 is a
  sum ``G_b = Σ 1/(m_i s² + b_i s + k_i)``: the displacements of the modes add and each
  carries the same force, which is exactly springs in series. Each joint has the mode's
  ``stiffness`` and ``damping``, and the mode's mass as its ``armature`` (a diagonal
  joint-space inertia) on a body of negligible mass, so that with several modes the
  chain's inertia is ``diag(m_i)`` and not the coupled inertia of stacked bodies; with one
  mode this is the same as a body of mass ``m_1``. The last mode carries the ``plate``,
  on which the arm stands. Without modes the plate is fixed to the world (base locked).
- **Arm**, planar (:class:`synth.model.arm.PlanarArm`): one body per link on a hinge about
  Z, its frame at the joint with X along the link, mass, centre of mass and moment of
  inertia from the links; URDF (:class:`synth.model.arm.UrdfArm`): one body per joint of
  the arm's Pinocchio model (fixed joints merged into their parent, as Pinocchio does),
  placed at the joint's placement in its parent, a hinge or slide along the joint's axis,
  and the body's full inertia (mass, centre of mass, 3×3 inertia about it) from Pinocchio;
  the root link's inertia rides on the plate. Written from Pinocchio's model rather than
  read by MuJoCo's own URDF parser so that both engines use one set of joints and inertias
  and the MJCF written beside the results is the whole model (no meshes, no paths). A motor
  (gear 1, unlimited) per joint.
- **Tip**: a massless body with the site ``tip``, at the end of the last link
  (planar) or at the URDF frame ``tip``, where a MuJoCo ``force`` sensor measures what the
  arm feels.
- **Wall**: not a MuJoCo contact. Contacts are disabled; the wall is the force
  ``max(0, k_e X + b_e X')`` for ``X > 0`` along ``-normal``, applied to the tip body
  (``xfrc_applied``) at every physics step from the tip's penetration by
  :mod:`synth.engine.contact_test`. A MuJoCo contact with a negative ``solref`` sets stiffness and
  damping of its reference acceleration, but the force it produces is scaled by the
  constraint impedance and regularised through the effective mass at the pose, so it
  would need calibrating pose by pose; the applied force is the one-DOF simulator's wall
  exactly, and being a Cartesian force on the tip body it is what the tip's force sensor
  measures. The wall geom in the model is drawn only.
- **Gravity** is zero: a planar arm and the base move in the horizontal plane, where
  gravity (along −Z) does no work on any joint; for a URDF arm this is an ideal gravity
  compensation (the torques ``g(q)`` added to the law's are left out of both).
- **Integrator**: semi-implicit ``Euler`` (the wall force is set between ``mj_step1`` and
  ``mj_step2``, which only this integrator supports), time step ``timestep`` [s].

Sensors: ``tip_force`` (force, in the tip site's frame), ``tip_rel`` (tip position in
the plate's frame), ``tip_vel`` and ``plate_vel`` (world linear velocities),
``plate_pos`` (world) and ``base_acc`` (accelerometer on the plate).

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np

from synth.engine.rig import Rig
from synth.extras import require
from synth.model.arm import PlanarArm

__all__ = ["TINY_MASS", "build_model", "rig_mjcf"]

#: [kg] mass of the bodies that carry only joints or sites (mode chain, plate); the tip's
#: body, welded to the last link, has none (MuJoCo needs mass only where a joint moves)
TINY_MASS = 1e-6

# the tip body's inertial frame at its origin: the wall's force (``xfrc_applied``) acts at
# that frame, which MuJoCo otherwise puts elsewhere for a body without an inertial
_MASSLESS = '<inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>'


def _v(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _tiny() -> str:
    return f'<inertial pos="0 0 0" mass="{TINY_MASS!r}" diaginertia="{_v([TINY_MASS * 1e-3] * 3)}"/>'


def _arm_xml(rig: Rig) -> list[str]:
    lines, close = [], []
    offset = 0.0
    for i, link in enumerate(rig.arm.links, start=1):
        lines += [
            f'<body name="link{i}" pos="{_v([offset, 0, 0])}">',
            f'<joint name="q{i}" type="hinge" axis="0 0 1"/>',
            f'<inertial pos="{_v([link.com, 0, 0])}" mass="{link.mass!r}" diaginertia="{_v([link.inertia] * 3)}"/>',
            f'<geom type="capsule" fromto="{_v([0, 0, 0, link.length, 0, 0])}" size="0.012" rgba="0.3 0.5 0.8 1"/>',
        ]
        close.append("</body>")
        offset = link.length
    lines += [
        f'<body name="sensor" pos="{_v([offset, 0, 0])}">',
        _MASSLESS,
        '<site name="tip" size="0.008" rgba="0.9 0.2 0.2 1"/>',
        "</body>",
    ]
    return lines + close


def _inertial(mass: float, com, inertia) -> str:
    """An ``<inertial>`` element: ``mass`` [kg] at ``com`` [m], ``inertia`` [kg m²] the 3×3 about it."""
    if mass < TINY_MASS:
        return _tiny()
    i = np.asarray(inertia, dtype=float)
    full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    return f'<inertial pos="{_v(com)}" mass="{float(mass)!r}" fullinertia="{_v(full)}"/>'


def _placement(se3) -> str:
    """``pos`` and ``quat`` (w x y z) attributes of a Pinocchio placement."""
    pin = require("pinocchio")  # heavy optional library

    quat = pin.Quaternion(se3.rotation)
    return f'pos="{_v(se3.translation)}" quat="{_v([quat.w, quat.x, quat.y, quat.z])}"'


def _joint_axis(model, data, i: int) -> tuple[str, np.ndarray]:
    """``(MJCF joint type, unit axis in the joint's frame)`` of Pinocchio joint ``i`` (one coordinate)."""
    motion = np.asarray(data.joints[i].S).ravel()  # [linear; angular] in the joint's frame
    linear, angular = motion[:3], motion[3:]
    if np.linalg.norm(angular) > 1e-12:
        return "hinge", angular / np.linalg.norm(angular)
    return "slide", linear / np.linalg.norm(linear)


def _drawn(end) -> str:
    """A capsule from the body's origin to ``end`` [m] (drawn only: the inertias are given, not computed from geoms)."""
    return (
        f'<geom type="capsule" fromto="{_v([0, 0, 0, *end])}" size="0.012" rgba="0.3 0.5 0.8 1"/>'
        if np.linalg.norm(end) > 1e-9
        else ""
    )


def _urdf_body(model, data, i: int, tip) -> list[str]:
    """Pinocchio joint ``i`` as the MJCF body ``link<i>`` with its joint ``q<i>``, and its children."""
    kind, axis = _joint_axis(model, data, i)
    inertia = model.inertias[i]
    children = [c for c in range(i + 1, model.njoints) if model.parents[c] == i]
    lines = [
        f'<body name="link{i}" {_placement(model.jointPlacements[i])}>',
        f'<joint name="q{i}" type="{kind}" axis="{_v(axis)}"/>',
        _inertial(inertia.mass, inertia.lever, inertia.inertia),
    ]
    lines += [_drawn(model.jointPlacements[c].translation) for c in children]
    if tip.parentJoint == i:
        lines += [
            _drawn(tip.placement.translation),
            f'<body name="sensor" {_placement(tip.placement)}>',
            _MASSLESS,
            '<site name="tip" size="0.008" rgba="0.9 0.2 0.2 1"/>',
            "</body>",
        ]
    for child in children:
        lines += _urdf_body(model, data, child, tip)
    return [line for line in lines if line] + ["</body>"]


def _urdf_arm_xml(rig: Rig) -> tuple[str, list[str]]:
    """``(the plate's inertial, the arm's bodies)`` of a URDF arm from its Pinocchio model."""
    pin = require("pinocchio")  # heavy optional library

    model = rig.arm.pinocchio_model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))  # fills each joint's motion subspace
    tip = model.frames[model.getFrameId(rig.arm.tip)]
    root = model.inertias[0]
    lines = []
    for child in range(1, model.njoints):
        if model.parents[child] == 0:
            lines += _urdf_body(model, data, child, tip)
    if tip.parentJoint == 0:
        lines += [
            f'<body name="sensor" {_placement(tip.placement)}>',
            _MASSLESS,
            '<site name="tip" size="0.008" rgba="0.9 0.2 0.2 1"/>',
            "</body>",
        ]
    return _inertial(root.mass, root.lever, root.inertia), lines


def _wall_geom(rig: Rig) -> str:
    """The wall drawn: a plate 2 cm thick behind the surface, 0.6 m along the first tangent, 0.1 m (planar) or 0.6 m
    across."""
    n, t = rig.normal3, rig.tangents[0]
    centre = n * (rig.surface + 0.01)
    across = 0.05 if isinstance(rig.arm, PlanarArm) else 0.3
    return (
        f'<geom name="wall" type="box" pos="{_v(centre)}" xyaxes="{_v([*t, *np.cross(n, t)])}" '
        f'size="0.3 {across!r} 0.01" rgba="0.6 0.6 0.6 0.5"/>'
    )


def rig_mjcf(rig: Rig, *, timestep: float) -> str:
    """The MJCF text of ``rig`` with physics time step ``timestep`` [s]."""
    axis = _v(rig.normal3)
    body, close = [], []
    for i, (mass, damping, stiffness) in enumerate(rig.modes, start=1):
        body += [
            f'<body name="base_mode{i}">',
            f'<joint name="base{i}" type="slide" axis="{axis}" stiffness="{stiffness!r}" '
            f'damping="{damping!r}" armature="{mass!r}"/>',
            _tiny(),
        ]
        close.append("</body>")
    plate, arm = (_tiny(), _arm_xml(rig)) if isinstance(rig.arm, PlanarArm) else _urdf_arm_xml(rig)
    body += [
        '<body name="plate">',
        plate,
        '<site name="plate" size="0.01"/>',
        '<geom type="box" size="0.15 0.15 0.005" pos="0 0 -0.02" rgba="0.5 0.5 0.5 1"/>',
    ]
    body += arm + ["</body>"] + close[::-1]
    motors = [
        f'<motor name="tau{i}" joint="q{i}" gear="1"/>' for i in range(1, rig.arm.dof + 1)
    ]  # Pinocchio's joint i is the arm's coordinate i - 1
    return "\n".join(
        [
            f"<mujoco model={quoteattr('synth-rig')}>",
            '<compiler angle="radian" inertiafromgeom="false" autolimits="true"/>',
            f'<option timestep="{float(timestep)!r}" integrator="Euler" gravity="0 0 0">',
            '<flag contact="disable"/>',
            "</option>",
            '<visual><global offwidth="800" offheight="600"/></visual>',
            "<worldbody>",
            '<light pos="0 0 2" dir="0 0 -1"/>',
            '<camera name="top" pos="0.1 0 1.0" xyaxes="1 0 0 0 1 0"/>',
            _wall_geom(rig),
            *body,
            "</worldbody>",
            "<actuator>",
            *motors,
            "</actuator>",
            "<sensor>",
            '<force name="tip_force" site="tip"/>',
            '<framepos name="tip_rel" objtype="site" objname="tip" reftype="site" refname="plate"/>',
            '<framelinvel name="tip_vel" objtype="site" objname="tip"/>',
            '<framelinvel name="plate_vel" objtype="site" objname="plate"/>',
            '<framepos name="plate_pos" objtype="site" objname="plate"/>',
            '<accelerometer name="base_acc" site="plate"/>',
            "</sensor>",
            "</mujoco>",
            "",
        ]
    )


def build_model(rig: Rig, *, timestep: float):
    """``(xml, mujoco.MjModel)`` of ``rig``."""
    mujoco = require("mujoco")  # heavy optional library

    xml = rig_mjcf(rig, timestep=timestep)
    return xml, mujoco.MjModel.from_xml_string(xml)
