"""The rig a physics engine runs: an arm (planar or URDF) on a compliant base against a wall.

Frames: for a planar arm the base frame's X and Y span the plane the arm moves in (the
seed's arm is horizontal, §4.1.1), joints turn about Z; a URDF arm's root link is the base
frame. ``normal`` is the unit direction, in the base frame, from the tip into the wall (2
entries planar, 3 for a URDF; :attr:`Rig.normal3` is it in 3-D); :attr:`Rig.tangents` are
the unit directions orthogonal to it that the tip can move in (planar: ``normal`` turned
by +90° about Z; URDF: an orthonormal basis of the arm's task directions orthogonal to
``normal``, two for a spatial arm). At rest the base frame coincides with the world frame
and the tip at the contact pose ``pose`` touches the wall: the wall surface is the plane
``normal · p = surface`` with ``surface = normal · tip(pose)`` [m]. Along the normal the one-DOF quantities of
:mod:`synth.simulate.contact` are then ``X = normal · p_tip − surface`` (penetration when > 0),
``X_b = normal · p_base`` and ``X_r = X − X_b``.

The base is ``modes``: each ``(m_i, b_i, k_i)`` [kg, N s/m, N/m] a compliance
``1/(m_i s² + b_i s + k_i)`` along the normal; their sum is the base compliance ``G_b``
of docs/theory.md §1 (no modes: the base is locked).

Terms: *seed*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from synth.errors import ProblemError
from synth.model.arm import PlanarArm, UrdfArm, effective_mass, load_arm

__all__ = ["Rig", "load_rig"]


@dataclass(frozen=True)
class Rig:
    """An arm at a contact pose on a compliant base, and the wall it pushes.

    Parameters
    ----------
    arm : PlanarArm or UrdfArm
        The arm (:mod:`synth.model.arm`).
    pose : tuple of float
        Contact pose [rad]: the tip touches the wall there with the base at rest.
    normal : tuple of float
        Direction into the wall in the base frame (2 entries planar, 3 for a URDF arm;
        normalised here).
    modes : tuple of (mass, damping, stiffness)
        Base modes along the normal [kg, N s/m, N/m]; empty: the base is locked.
    wall_stiffness : float
        ``k_e`` [N/m].
    wall_damping : float
        ``b_e`` [N s/m].
    tangential_frequency : float
        [rad/s] natural frequency of the PD that holds the tip along the tangent.
    tangential_damping_ratio : float
        Damping ratio of that PD.
    """

    arm: PlanarArm | UrdfArm
    pose: tuple[float, ...]
    normal: tuple[float, float] = (1.0, 0.0)
    modes: tuple[tuple[float, float, float], ...] = ()
    wall_stiffness: float = 1e3
    wall_damping: float = 0.0
    tangential_frequency: float = 100.0
    tangential_damping_ratio: float = 0.7

    def __post_init__(self):
        if not isinstance(self.arm, (PlanarArm, UrdfArm)):
            raise ProblemError(
                "rig.arm",
                f"is a {type(self.arm).__name__}",
                "give a planar arm as links: [{mass, inertia, length, com}, ...] or urdf: PATH with tip: FRAME",
            )
        pose = tuple(float(v) for v in np.ravel(self.pose))
        if len(pose) != self.arm.dof or not all(math.isfinite(v) for v in pose):
            raise ProblemError(
                "rig.pose",
                f"{list(pose)} has {len(pose)} angles for {self.arm.dof} joints",
                f"give {self.arm.dof} finite joint angles [rad]",
            )
        n = np.asarray(self.normal, dtype=float).ravel()
        dim = self.arm.task_dim
        size = float(np.linalg.norm(n)) if n.shape == (dim,) else 0.0
        if not (math.isfinite(size) and size > 0):
            example = "[1, 0]" if dim == 2 else "[1, 0, 0]"
            raise ProblemError(
                "rig.normal",
                f"{np.asarray(self.normal).tolist()} is not a direction of the arm's {dim}-D task space",
                f"give {dim} numbers, not all zero, e.g. {example}",
            )
        modes = tuple(tuple(float(v) for v in mode) for mode in self.modes)
        if any(len(m) != 3 or not all(math.isfinite(v) and v > 0 for v in m[::2]) or m[1] < 0 for m in modes):
            raise ProblemError(
                "rig.modes",
                f"{list(modes)} are not (mass > 0, damping >= 0, stiffness > 0)",
                "give each base mode as (kg, N s/m, N/m)",
            )
        for name, value, ok in (
            ("wall_stiffness", self.wall_stiffness, self.wall_stiffness > 0),
            ("wall_damping", self.wall_damping, self.wall_damping >= 0),
            ("tangential_frequency", self.tangential_frequency, self.tangential_frequency > 0),
            ("tangential_damping_ratio", self.tangential_damping_ratio, self.tangential_damping_ratio >= 0),
        ):
            if not (math.isfinite(float(value)) and ok):
                raise ProblemError(
                    f"rig.{name}", f"is {value!r}", "give a finite number (positive, or >= 0 for damping)"
                )
        object.__setattr__(self, "pose", pose)
        object.__setattr__(self, "normal", tuple(float(v) for v in n / size))
        object.__setattr__(self, "modes", modes)
        effective_mass(self.arm, pose, self.normal)  # refuses a singular pose, naming it

    @property
    def normal3(self) -> np.ndarray:
        """The unit normal in 3-D base axes, shape (3,)."""
        return np.array([*self.normal, 0.0][:3])

    @property
    def tangents(self) -> np.ndarray:
        """Unit tangents in 3-D base axes, shape (count, 3): see the module docstring."""
        n = self.normal3
        if isinstance(self.arm, PlanarArm):
            return np.array([[-n[1], n[0], 0.0]])
        basis = self.arm.task_basis
        rest = basis - np.outer(n, n @ basis)
        u, sigma, _ = np.linalg.svd(rest, full_matrices=False)
        return u[:, sigma > 1e-9].T

    def tip3(self, q) -> np.ndarray:
        """[m] tip position in 3-D base axes at the joint angles ``q`` [rad], shape (3,)."""
        return np.array([*self.arm.tip_position(np.asarray(q, dtype=float)), 0.0][:3])

    def jacobian3(self, q) -> np.ndarray:
        """[m/rad] translational tip Jacobian in 3-D base axes, shape (3, dof)."""
        jac = self.arm.jacobian(np.asarray(q, dtype=float))
        return np.vstack([jac, np.zeros((3 - jac.shape[0], jac.shape[1]))])

    @property
    def surface(self) -> float:
        """[m] ``normal · tip(pose)``: where the wall surface lies along the normal."""
        return float(self.normal3 @ self.tip3(self.pose))

    def normal_mass(self, tangential: str = "held") -> float:
        """[kg] the mass the wall sees at the contact pose (:func:`synth.model.arm.effective_mass`)."""
        return effective_mass(self.arm, self.pose, self.normal, tangential=tangential)

    def tangential_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """``(k_t, d_t)`` [N/m, N s/m], one entry per tangent, of the tangential PD: ``m_t ω_t²`` and ``2 ζ_t m_t ω_t``.

        ``m_t`` is the held mass along that tangent (:func:`synth.model.arm.effective_mass`).
        """
        m_t = np.array(
            [effective_mass(self.arm, self.pose, t[: self.arm.task_dim], tangential="held") for t in self.tangents]
        )
        w = self.tangential_frequency
        return m_t * w * w, 2.0 * self.tangential_damping_ratio * m_t * w

    def with_wall(self, stiffness: float, damping: float | None = None) -> Rig:
        """The same rig against another wall [N/m, N s/m]."""
        return replace(
            self, wall_stiffness=float(stiffness), wall_damping=self.wall_damping if damping is None else float(damping)
        )

    def joint_angles(self, along_normal: float) -> np.ndarray:
        """[rad] the pose whose tip, relative to the base, is ``along_normal`` [m] further along the normal than at
        ``pose``.

        Newton's method (least-squares steps) on the arm's tip position from the contact pose.
        """
        q = np.array(self.pose)
        target = self.tip3(q) + along_normal * self.normal3
        for _ in range(50):
            err = target - self.tip3(q)
            if float(np.max(np.abs(err))) < 1e-15:
                break
            q = q + np.linalg.lstsq(self.jacobian3(q), err, rcond=None)[0]
        return q


def load_rig(
    spec: dict, *, modes, wall_stiffness: float, wall_damping: float = 0.0, base_dir: Path | None = None
) -> Rig:
    """A :class:`Rig` from its file form, the base and the wall.

    ``spec`` is ``{arm: {links: [...]}, pose: [q1, ...], normal: [nx, ny]}`` (a ``rig:``
    block; ``arm`` may be ``{urdf: PATH, tip: FRAME}`` with a 3-entry ``normal``) or an arm
    mapping with its ``links`` (or ``urdf`` and ``tip``), ``joints`` (the contact pose)
    and optionally ``normal``; ``tangential_frequency`` and ``tangential_damping_ratio``
    are optional in both. A relative URDF path is taken from ``base_dir``.
    """
    if not isinstance(spec, dict):
        raise ProblemError("rig", f"is {type(spec).__name__}", "give a mapping with arm, pose and normal")
    arm_spec = spec.get("arm", spec)
    pose = spec.get("pose", arm_spec.get("joints") if isinstance(arm_spec, dict) else None)
    if pose is None:
        raise ProblemError("rig.pose", "is missing", "give the contact pose [rad], e.g. pose: [-1.2042, 1.2]")
    known = (
        {"arm", "pose", "normal", "tangential_frequency", "tangential_damping_ratio"}
        if "arm" in spec
        else {"links", "urdf", "tip", "joints", "normal", "tangential_frequency", "tangential_damping_ratio"}
    )
    unknown = sorted(set(spec) - known)
    if unknown:
        raise ProblemError(f"rig.{unknown[0]}", "unknown key", f"use {', '.join(sorted(known))}")
    given = {k for k, v in arm_spec.items() if v is not None} if isinstance(arm_spec, dict) else set()
    if not ({"links"} <= given or {"urdf", "tip"} <= given):
        raise ProblemError(
            "rig.arm", "is not an arm", "give links: [{mass, inertia, length, com}, ...] or urdf: PATH with tip: FRAME"
        )
    arm = load_arm({k: arm_spec[k] for k in ("links", "urdf", "tip") if arm_spec.get(k) is not None}, base_dir=base_dir)
    extra = {k: float(spec[k]) for k in ("tangential_frequency", "tangential_damping_ratio") if k in spec}
    normal = spec.get("normal", (1.0, 0.0) if isinstance(arm, PlanarArm) else (1.0, 0.0, 0.0))
    return Rig(
        arm,
        tuple(np.ravel(pose)),
        tuple(normal),
        tuple(tuple(m) for m in modes),
        float(wall_stiffness),
        float(wall_damping),
        **extra,
    )
