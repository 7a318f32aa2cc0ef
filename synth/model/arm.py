"""Arms along the contact normal: the mass the wall sees at a pose.

A serial arm with revolute joints has a joint-space inertia ``M(q)`` [kg m²] and a
translational tip Jacobian ``J(q)`` [m/rad], rows the base frame's axes. Along a unit
normal ``n`` the wall sees (docs/theory.md §10)

- ``tangential="free"``: ``m_n = 1 / (nᵀ J M⁻¹ Jᵀ n)``, the tangential directions move freely;
- ``tangential="held"``: ``m_n = nᵀ Λ n`` with ``Λ = (J M⁻¹ Jᵀ)⁻¹``, a stiff tangential
  impedance holds them.

Two arms: :class:`PlanarArm` (links in the base's XY plane, joints about Z, closed form for
any number of links, two task rows X, Y) and :class:`UrdfArm` (a URDF through Pinocchio,
three task rows X, Y, Z). Joint angles in rad; poses are arrays shaped (pose, joint).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np

from synth.errors import ProblemError
from synth.extras import require
from synth.model.urdf_check import check_masses_kept, check_urdf_numbers
from synth.problem.spec import JointBox, Manipulator

__all__ = [
    "Arm",
    "ArmMasses",
    "Link",
    "PlanarArm",
    "PoseBox",
    "SingularPoseError",
    "UrdfArm",
    "arm_masses",
    "effective_mass",
    "load_arm",
    "pose_array",
    "pose_masses",
]

Tangential = Literal["free", "held"]

#: a pose is near-singular when the tip Jacobian's smallest singular value is below this
#: fraction of its largest (for the two-link arm of Table 4.1: an elbow within 2.8° of
#: straight or 0.5° of folded)
RCOND = 1e-2


class SingularPoseError(ProblemError):
    """A pose at or near a singularity of the arm, where the mass along the normal is unbounded."""


class Arm(Protocol):
    """What :func:`effective_mass` needs of an arm."""

    @property
    def dof(self) -> int:
        """Number of joints."""

    @property
    def task_dim(self) -> int:
        """Number of translational tip rows (2 planar, 3 spatial)."""

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia ``M(q)`` [kg m²], shape (dof, dof)."""

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Translational tip Jacobian ``J(q)`` [m/rad], shape (task_dim, dof)."""

    @property
    def task_basis(self) -> np.ndarray:
        """Orthonormal columns spanning the directions the tip can move in at some pose."""


@dataclass(frozen=True)
class Link:
    """One link of a planar arm, hinged at its inner end.

    Parameters
    ----------
    mass : float
        Mass [kg], > 0.
    inertia : float
        Moment of inertia about the centre of mass, about the joint axis [kg m²], >= 0.
    length : float
        Distance from this link's joint to the next joint (or the tip) [m], > 0.
    com : float
        Distance from this link's joint to its centre of mass, along the link [m].
    """

    mass: float
    inertia: float
    length: float
    com: float

    def __post_init__(self):
        for name, ok, need in (
            ("mass", self.mass > 0, "> 0 kg"),
            ("inertia", self.inertia >= 0, ">= 0 kg m²"),
            ("length", self.length > 0, "> 0 m"),
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and ok):
                raise ProblemError(f"link.{name}", f"is {value!r}", f"give a finite number {need}")
        if not np.isfinite(self.com):
            raise ProblemError(
                "link.com", f"is {self.com!r}", "give the distance [m] from the joint to the centre of mass"
            )


@dataclass(frozen=True)
class PlanarArm:
    """A planar serial arm with revolute joints about Z, from the base outward.

    ``q[i]`` is the angle [rad] of link i relative to link i-1 (link 0: to the base's X
    axis). Closed form: ``M = Σ_i m_i Jc_iᵀ Jc_i + I_i ω_iᵀ ω_i`` with ``Jc_i`` the Jacobian
    of link i's centre of mass and ``ω_i = [1, ..., 1, 0, ..., 0]`` (i+1 ones).

    Parameters
    ----------
    links : tuple of Link
        At least one link.
    """

    links: tuple[Link, ...]

    def __post_init__(self):
        object.__setattr__(self, "links", tuple(self.links))
        if not self.links or not all(isinstance(link, Link) for link in self.links):
            raise ProblemError("arm.links", "needs at least one link", "give a list of {mass, inertia, length, com}")

    @property
    def dof(self) -> int:
        return len(self.links)

    @property
    def task_dim(self) -> int:
        return 2

    @property
    def task_basis(self) -> np.ndarray:
        return np.eye(2)

    def _frames(self, q):
        q = _pose(self, q)
        theta = np.cumsum(q)
        along = np.stack([np.cos(theta), np.sin(theta)], axis=1)  # (link, xy)
        perp = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
        return along, perp

    def tip_position(self, q) -> np.ndarray:
        """Tip position [m] in the base frame, shape (2,)."""
        along, _ = self._frames(q)
        return np.array([link.length for link in self.links]) @ along

    def jacobian(self, q) -> np.ndarray:
        """Translational tip Jacobian [m/rad], shape (2, dof): column j = Σ_{k>=j} l_k e⊥(θ_k)."""
        _, perp = self._frames(q)
        lengths = np.array([link.length for link in self.links])
        return np.cumsum((lengths[:, None] * perp)[::-1], axis=0)[::-1].T

    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia [kg m²], shape (dof, dof), symmetric positive definite."""
        _, perp = self._frames(q)
        n = self.dof
        lengths = np.array([link.length for link in self.links])
        # prefix[k] = Σ_{m<k} l_m e⊥(θ_m): the com Jacobian of link i, column j <= i, is
        # prefix[i] - prefix[j] + c_i e⊥(θ_i)
        prefix = np.vstack([np.zeros(2), np.cumsum(lengths[:, None] * perp, axis=0)])
        mass = np.zeros((n, n))
        for i, link in enumerate(self.links):
            jc = np.zeros((2, n))
            jc[:, : i + 1] = (prefix[i] - prefix[: i + 1] + link.com * perp[i]).T
            spin = np.zeros(n)
            spin[: i + 1] = 1.0
            mass += link.mass * jc.T @ jc + link.inertia * np.outer(spin, spin)
        return mass


@dataclass(frozen=True)
class UrdfArm:
    """A serial arm read from a URDF through Pinocchio, its root fixed to the base frame.

    Parameters
    ----------
    urdf : Path
        The URDF file. Joints must be revolute or prismatic (one coordinate each; a
        ``continuous`` joint has two in Pinocchio and is refused).
    tip : str
        Name of the link or frame in contact with the wall.
    """

    urdf: Path
    tip: str
    _model: Any = field(init=False, repr=False, compare=False)
    _frame: int = field(init=False, repr=False, compare=False)
    _basis: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        pin = require("pinocchio")  # heavy optional library

        from synth.files import not_regular

        object.__setattr__(self, "urdf", Path(self.urdf))
        if (kind := not_regular(self.urdf)) is not None:
            raise ProblemError(
                "arm.urdf", f"{str(self.urdf)!r} is {kind}, not a regular file", "give the path of the robot's URDF"
            )
        if not self.urdf.is_file():
            raise ProblemError("arm.urdf", f"file {str(self.urdf)!r} not found", "give the path of the robot's URDF")
        listed = check_urdf_numbers(self.urdf)
        try:
            model = pin.buildModelFromUrdf(str(self.urdf))
        except (RuntimeError, ValueError) as exc:
            raise ProblemError(
                "arm.urdf", f"{str(self.urdf)!r} cannot be read ({str(exc).splitlines()[0]})", "fix the URDF"
            ) from None
        check_masses_kept(model, listed, self.urdf)
        if model.nq != model.nv or model.nv == 0:
            raise ProblemError(
                "arm.urdf",
                f"has {model.nq} coordinates for {model.nv} joint velocities",
                "use revolute or prismatic joints (a continuous joint with limits becomes revolute)",
            )
        if not model.existFrame(self.tip):
            names = ", ".join(frame.name for frame in model.frames[1:])
            raise ProblemError("arm.tip", f"{self.tip!r} is not a frame of {self.urdf.name}", f"use one of: {names}")
        object.__setattr__(self, "_model", model)
        object.__setattr__(self, "_frame", model.getFrameId(self.tip))
        object.__setattr__(self, "_basis", self._reachable_directions())

    def _reachable_directions(self) -> np.ndarray:
        # a planar robot in a URDF never moves its tip along its plane's normal: that is
        # structure, not a singular pose, so the checks below work in the span over poses
        lo = np.where(np.isfinite(self._model.lowerPositionLimit), self._model.lowerPositionLimit, -np.pi)
        hi = np.where(np.isfinite(self._model.upperPositionLimit), self._model.upperPositionLimit, np.pi)
        hi = np.where(hi > lo, hi, lo + 1.0)
        poses = np.random.default_rng(0).uniform(lo, hi, size=(16, self.dof))
        u, sigma, _ = np.linalg.svd(np.hstack([self.jacobian(q) for q in poses]), full_matrices=False)
        return u[:, sigma > 1e-9 * sigma[0]]

    @property
    def pinocchio_model(self) -> Any:
        """The arm's ``pinocchio.Model`` (read it; do not change it), e.g. for building an engine's model from its
        joints and inertias."""
        return self._model

    @property
    def dof(self) -> int:
        return int(self._model.nv)

    @property
    def task_dim(self) -> int:
        return 3

    @property
    def task_basis(self) -> np.ndarray:
        return self._basis

    def mass_matrix(self, q) -> np.ndarray:
        """Joint-space inertia [kg m²] (Pinocchio's CRBA), shape (dof, dof)."""
        pin = require("pinocchio")  # heavy optional library

        data = self._model.createData()
        upper = np.array(pin.crba(self._model, data, _pose(self, q)))
        return np.triu(upper) + np.triu(upper, 1).T

    def tip_position(self, q) -> np.ndarray:
        """Position [m] of the tip frame's origin in the base frame, shape (3,)."""
        pin = require("pinocchio")  # heavy optional library

        data = self._model.createData()
        pin.framesForwardKinematics(self._model, data, _pose(self, q))
        return np.array(data.oMf[self._frame].translation)

    def jacobian(self, q) -> np.ndarray:
        """Translational Jacobian [m/rad] of the tip frame's origin in base axes, shape (3, dof)."""
        pin = require("pinocchio")  # heavy optional library

        data = self._model.createData()
        full = pin.computeFrameJacobian(
            self._model, data, _pose(self, q), self._frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        return np.array(full[:3])


@dataclass(frozen=True)
class PoseBox:
    """A box of poses sampled on a product grid, ``points[i]`` values of joint i from min to max.

    Parameters
    ----------
    min, max : tuple of float
        Corners [rad], one entry a joint, ``min <= max``.
    points : tuple of int
        Grid points per joint, >= 1 (one number: the same for every joint); a joint with
        one point sits at the middle of its range.
    """

    min: tuple[float, ...]
    max: tuple[float, ...]
    points: tuple[int, ...]

    def __post_init__(self):
        lo, hi = tuple(float(v) for v in self.min), tuple(float(v) for v in self.max)
        points = self.points
        points = (int(points),) * len(lo) if np.ndim(points) == 0 else tuple(int(p) for p in points)
        if not (len(lo) == len(hi) == len(points)) or not lo:
            raise ProblemError(
                "joints",
                f"min, max and points have {len(lo)}, {len(hi)} and {len(points)} entries",
                "give one entry per joint in each",
            )
        if any(a > b for a, b in zip(lo, hi)) or any(p < 1 for p in points):
            raise ProblemError(
                "joints",
                f"box min {list(lo)}, max {list(hi)}, points {list(points)}",
                "need min <= max and points >= 1 for every joint",
            )
        object.__setattr__(self, "min", lo)
        object.__setattr__(self, "max", hi)
        object.__setattr__(self, "points", points)

    def poses(self) -> np.ndarray:
        """The grid's poses [rad], shape (prod(points), joints), the last joint varying fastest."""
        axes = [
            np.linspace(a, b, p) if p > 1 else np.array([(a + b) / 2])
            for a, b, p in zip(self.min, self.max, self.points)
        ]
        return np.array(list(itertools.product(*axes)), dtype=float)


def pose_array(joints) -> np.ndarray:
    """Poses [rad] shaped (pose, joint) from one pose, a list of poses or a box.

    Parameters
    ----------
    joints : sequence of float, sequence of sequences, mapping or PoseBox
        ``[0.3, 1.2]`` (one pose), ``[[0.3, 1.2], [0.5, 0.9]]`` (several) or
        ``{min: [...], max: [...], points: N or [...]}`` (a product grid, :class:`PoseBox`).
    """
    if isinstance(joints, dict):
        unknown = set(joints) - {"min", "max", "points"}
        if unknown or not {"min", "max", "points"} <= set(joints):
            raise ProblemError("joints", f"box has keys {sorted(joints)}", "give exactly min, max and points")
        joints = PoseBox(joints["min"], joints["max"], joints["points"])
    if isinstance(joints, PoseBox):
        return joints.poses()
    try:
        poses = np.array(joints, dtype=float)
    except (TypeError, ValueError):
        raise ProblemError(
            "joints",
            f"{joints!r} is not a pose, a list of poses or a box",
            "give [q1, q2, ...] [rad], a list of them, or {min, max, points}",
        ) from None
    if poses.ndim == 1:
        poses = poses[None, :]
    if poses.ndim != 2 or poses.shape[1] == 0 or not np.all(np.isfinite(poses)):
        raise ProblemError(
            "joints",
            f"{joints!r} is not a pose, a list of poses or a box",
            "give [q1, q2, ...] [rad], a list of them, or {min, max, points}",
        )
    return poses


def _pose(arm, q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (arm.dof,) or not np.all(np.isfinite(q)):
        raise ProblemError(
            "joints", f"pose {q.tolist()} has shape {q.shape}", f"give {arm.dof} finite joint angles [rad]"
        )
    return q


def _unit_normal(arm, normal) -> np.ndarray:
    """The normal in the coordinates of ``arm.task_basis``, unit length."""
    n = np.asarray(normal, dtype=float)
    size = float(np.linalg.norm(n)) if n.shape == (arm.task_dim,) else 0.0
    if not np.isfinite(size) or size == 0.0:
        raise ProblemError(
            "normal",
            f"{np.asarray(normal).tolist()} is not a direction in the base frame",
            f"give {arm.task_dim} numbers, not all zero",
        )
    n = n / size
    inside = arm.task_basis.T @ n
    if abs(float(inside @ inside) - 1.0) > 1e-9:
        raise ProblemError(
            "normal",
            f"{n.tolist()} points partly where the tip can never move",
            f"give a normal in the span of {arm.task_basis.T.round(6).tolist()}",
        )
    return inside


def _mass_at(arm, q, n, tangential, rcond) -> float:
    jac = arm.task_basis.T @ arm.jacobian(q)
    sigma = np.linalg.svd(jac, compute_uv=False)
    mobility = jac @ np.linalg.solve(arm.mass_matrix(q), jac.T)  # J M⁻¹ Jᵀ [1/kg]
    pose = np.round(q, 6).tolist()
    fix = "move the pose away from the singularity (e.g. bend the elbow) or drop it from the poses"
    if sigma[-1] < rcond * sigma[0]:
        raise SingularPoseError(
            "joints",
            f"pose {pose} rad is singular or nearly so (tip Jacobian singular values {sigma.round(6).tolist()})",
            fix,
        )
    if tangential == "free":
        along = float(n @ mobility @ n)
        if along <= rcond**2 * float(np.linalg.norm(mobility, 2)):
            raise SingularPoseError("joints", f"pose {pose} rad cannot move its tip along the normal {n.tolist()}", fix)
        return 1.0 / along
    if np.linalg.cond(mobility) > 1.0 / rcond**2:
        raise SingularPoseError(
            "joints",
            f"pose {pose} rad cannot move its tip in every direction, so no tangential impedance can hold it",
            "use tangential='free', or give an arm with as many joints as task directions, " + fix,
        )
    return float(n @ np.linalg.solve(mobility, n))


def effective_mass(arm: Arm, q, normal, *, tangential: Tangential = "free", rcond: float = RCOND):
    """The mass [kg] the wall sees along ``normal`` at pose ``q``.

    Parameters
    ----------
    arm : PlanarArm or UrdfArm
        The arm.
    q : pose, list of poses, box mapping or PoseBox
        Joint angles [rad]; see :func:`pose_array`.
    normal : sequence of float
        Contact normal in the base frame (2 entries planar, 3 URDF); normalised here.
    tangential : {"free", "held"}
        ``free``: ``1/(nᵀ J M⁻¹ Jᵀ n)``; ``held``: ``nᵀ (J M⁻¹ Jᵀ)⁻¹ n``, >= the free mass.
    rcond : float
        Poses whose tip Jacobian has singular values in a ratio below ``rcond`` are refused.

    Returns
    -------
    float or numpy.ndarray
        A float for one pose given as a flat sequence; otherwise shape (pose,).

    Raises
    ------
    SingularPoseError
        A pose at or near a singularity (named in the message).
    """
    if tangential not in ("free", "held"):
        raise ProblemError("tangential", f"is {tangential!r}", "use 'free' or 'held'")
    n = _unit_normal(arm, normal)
    single = not isinstance(q, (dict, PoseBox)) and np.ndim(q) == 1
    masses = np.array([_mass_at(arm, pose, n, tangential, rcond) for pose in pose_array(q)])
    return float(masses[0]) if single else masses


def load_arm(spec: dict, *, base_dir: Path | None = None) -> PlanarArm | UrdfArm:
    """An arm from its problem-file form: ``{links: [{mass, inertia, length, com}, ...]}``
    or ``{urdf: PATH, tip: NAME}`` (a relative PATH is taken from ``base_dir``)."""
    keys = set(spec) - {"joints"}
    if keys == {"links"}:
        try:
            links = tuple(Link(**link) for link in spec["links"])
        except TypeError as exc:
            raise ProblemError(
                "arm.links", f"entry not understood ({exc})", "give each link as {mass, inertia, length, com}"
            ) from None
        return PlanarArm(links)
    if keys == {"urdf", "tip"}:
        path = Path(spec["urdf"])
        return UrdfArm(path if path.is_absolute() or base_dir is None else Path(base_dir) / path, str(spec["tip"]))
    raise ProblemError(
        "arm", f"has keys {sorted(spec)}", "give either links: [...] or urdf: PATH with tip: NAME (and joints)"
    )


@dataclass(frozen=True, eq=False)
class ArmMasses:
    """The masses along the contact normal of a problem's arm (:func:`arm_masses`).

    Attributes
    ----------
    poses : numpy.ndarray
        The design poses [rad], shape (pose, joint).
    masses : numpy.ndarray
        ``m_n`` at the design poses [kg], shape (pose,).
    check_poses, check_masses : numpy.ndarray
        The poses [rad] the design is checked at and their ``m_n`` [kg]: the design poses
        for a pose or a list, the box's product grid for a box.
    law_mass : float or None
        The mass [kg] the law keeps, or None with ``law_mass: pose`` (the law uses ``m_n``
        of the current pose).
    tangential : str
        ``free`` or ``held`` (:func:`effective_mass`).
    normal : numpy.ndarray
        The unit contact normal in the base frame, shape (2,) planar or (3,) URDF.
    """

    poses: np.ndarray
    masses: np.ndarray
    check_poses: np.ndarray
    check_masses: np.ndarray
    law_mass: float | None
    tangential: str
    normal: np.ndarray


def _in_problem(err: ProblemError) -> ProblemError:
    """``err`` with its key path from the problem's root (``manipulator.arm.joints``, ...)."""
    path = err.path
    if path.startswith("joints"):
        path = f"arm.{path}"
    elif path.startswith("link."):
        path = f"arm.links.{path.removeprefix('link.')}"
    return type(err)(f"manipulator.{path}", err.what, err.fix)


@functools.lru_cache(maxsize=8)
def _arm_of(manipulator: Manipulator) -> PlanarArm | UrdfArm:
    if manipulator.arm is None:
        raise ProblemError(
            "manipulator.arm",
            "is not given (the problem gives a mass)",
            "give manipulator.arm, or use manipulator.mass_range",
        )
    try:
        return load_arm(manipulator.arm.model_dump(exclude={"joints"}, exclude_none=True))
    except ProblemError as err:
        raise _in_problem(err) from None


def pose_masses(manipulator: Manipulator, poses) -> np.ndarray:
    """``m_n`` [kg] of the problem's arm along its normal at ``poses`` [rad], shape (pose,).

    Parameters
    ----------
    manipulator : Manipulator
        A problem's ``manipulator`` with an ``arm``.
    poses : array_like
        Shape (pose, joint) or (joint,), any poses (not only the problem's).

    Raises
    ------
    SingularPoseError
        At ``manipulator.arm.joints``, naming the singular or near-singular pose [rad].
    """
    arm = _arm_of(manipulator)
    try:
        return np.atleast_1d(
            effective_mass(
                arm,
                np.atleast_2d(np.asarray(poses, dtype=float)),
                manipulator.normal,
                tangential=manipulator.tangential or "free",
            )
        )
    except ProblemError as err:
        raise _in_problem(err) from None


def _extreme(manipulator: Manipulator, box: JointBox, start: np.ndarray, sign: float) -> np.ndarray:
    """The pose of the box where ``sign * m_n`` is least, refined by L-BFGS-B from ``start``."""
    from scipy.optimize import minimize

    bounds = list(zip(box.min, box.max))
    found = minimize(
        lambda q: sign * float(pose_masses(manipulator, q)[0]),
        start,
        method="L-BFGS-B",
        bounds=bounds,
        options={"ftol": 1e-15, "gtol": 1e-12},
    )
    refined = np.clip(found.x, box.min, box.max)
    return refined if sign * pose_masses(manipulator, refined)[0] < sign * pose_masses(manipulator, start)[0] else start


def _box_design_poses(manipulator: Manipulator, box: JointBox, grid: np.ndarray, masses: np.ndarray) -> np.ndarray:
    """The box's centre, then the poses of least and largest ``m_n`` in the box, without repeats."""
    centre = (np.array(box.min) + np.array(box.max)) / 2.0
    lightest = _extreme(manipulator, box, grid[int(np.argmin(masses))], 1.0)
    heaviest = _extreme(manipulator, box, grid[int(np.argmax(masses))], -1.0)
    poses: list[np.ndarray] = []
    for pose in (centre, lightest, heaviest):
        if not any(np.allclose(pose, seen, rtol=0.0, atol=1e-12) for seen in poses):
            poses.append(pose)
    return np.array(poses)


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


@functools.lru_cache(maxsize=16)
def arm_masses(manipulator: Manipulator) -> ArmMasses:
    """The design and check poses of a problem's arm and ``m_n`` [kg] at each (docs/theory.md section 10).

    One pose or a list: the design and the check poses are the given poses. A box
    ``{min, max, points}``: the check poses are its product grid (:class:`PoseBox`); the design
    poses are its centre and the poses of least and largest ``m_n`` in it (the best grid pose
    refined by a bounded L-BFGS-B), without repeats: the loop along the normal depends on the
    pose only through ``m_n``, so these extremes bound it over the box.

    Parameters
    ----------
    manipulator : Manipulator
        A problem's ``manipulator`` with an ``arm``.

    Raises
    ------
    SingularPoseError
        At ``manipulator.arm.joints``, naming a design or check pose [rad] at or near a singularity.
    ProblemError
        A URDF that cannot be read, a tip it does not have, a pose of the wrong size, a normal
        the tip cannot move along.
    """
    _arm_of(manipulator)
    assert manipulator.arm is not None  # _arm_of
    joints = manipulator.arm.joints
    if isinstance(joints, JointBox):
        check = PoseBox(joints.min, joints.max, joints.points_per_joint).poses()
        check_masses = pose_masses(manipulator, check)
        poses = _box_design_poses(manipulator, joints, check, check_masses)
        masses = pose_masses(manipulator, poses)
    else:
        poses = check = np.array(joints, dtype=float)
        masses = check_masses = pose_masses(manipulator, poses)
    normal = np.asarray(manipulator.normal, dtype=float)
    law = manipulator.law_mass
    return ArmMasses(
        poses=_frozen(poses),
        masses=_frozen(masses),
        check_poses=_frozen(check),
        check_masses=_frozen(check_masses),
        law_mass=None if law == "pose" or law is None else float(law),
        tangential=manipulator.tangential or "free",
        normal=_frozen(normal / np.linalg.norm(normal)),
    )
