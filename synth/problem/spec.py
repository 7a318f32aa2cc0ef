"""The validated, immutable problem: what the user asks ``synth`` to design.

A problem is read from YAML (:func:`load_problem`) or built from a dictionary
with the same keys. Units are SI throughout: masses in kg, damping in N s/m,
stiffness in N/m, time constants and sample times in s, frequencies in rad/s.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    SerializerFunctionWrapHandler,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)

from synth.errors import ProblemError
from synth.problem import limits
from synth.problem.admittance import Admittance, Law, check_law
from synth.problem.kinds import Environment, Method, Phase, Scheme, Structure
from synth.problem.section_kinds import structure_named, structure_value
from synth.problem.yaml_reader import read_yaml as _read_yaml_strict

__all__ = [
    "Problem",
    "Mode",
    "Scenario",
    "Base",
    "Servo",
    "FilterSpec",
    "Grid",
    "Objective",
    "Robustness",
    "Runtime",
    "ForceFilter",
    "Experiment",
    "Range",
    "Manipulator",
    "ArmSpec",
    "ArmLink",
    "JointBox",
    "load_problem",
    "safe_name",
]


_TEXT = (
    "text is never read as a number: not quoted, not !!str, not digits other than 0-9 (PyYAML reads 1.0e5, without a "
    "sign "
    "in the exponent, as text: read problem files with synth.load_problem(path), which reads YAML 1.2)"
)


def _real(value: Any) -> Any:
    """Accept ints and floats; text is refused however it reads (``"10"``, ``"1_0"``, ``!!str 10``, other digits)."""
    if isinstance(value, bool):
        raise ValueError("must be a number, not a boolean")
    if isinstance(value, str):
        raise ValueError(f"must be a number (got {value!r}): {_TEXT}")
    if isinstance(value, int) and abs(value) > limits.MAX_INT:
        raise ValueError(
            f"is an integer of {len(str(abs(value)))} digits, out of range; write it as a float such as 1e30"
        )
    if isinstance(value, (int, float)) and not math.isfinite(float(value)):
        raise ValueError(f"must be a finite number (got {value!r})")
    return value


def _whole(value: Any) -> Any:
    """Integers as numbers only: text (``"10"``, fullwidth digits) is refused, not converted."""
    if isinstance(value, str):
        raise ValueError(f"must be a valid integer (got {value!r}): {_TEXT}")
    return value


Whole = BeforeValidator(_whole)


def _physical(value: float) -> float:
    """Refuse magnitudes outside :data:`synth.problem.limits.VALUE_RANGE` (zero allowed where the field allows it)."""
    lo, hi = limits.VALUE_RANGE
    if value != 0.0 and not lo <= abs(value) <= hi:
        raise ValueError(f"{value:g} is outside the magnitudes synth computes with, [{lo:g}, {hi:g}] (SI units)")
    return value


def _enum_value(member: Any) -> str:
    """The plain string value an enum field dumps as (python or JSON mode)."""
    return member.value


_AsValue = PlainSerializer(_enum_value, return_type=str)
SchemeField = Annotated[Scheme, _AsValue]
PhaseField = Annotated[Phase, _AsValue]
EnvironmentField = Annotated[Environment, _AsValue]
#: a structure of :data:`synth.problem.section_kinds.STRUCTURES` (built-in or registered), dumped as its name
StructureField = Annotated[Structure, PlainValidator(structure_value), PlainSerializer(str, return_type=str)]
MethodField = Annotated[Method, _AsValue]

Real = Annotated[float, BeforeValidator(_real), AfterValidator(_physical)]
Positive = Annotated[float, BeforeValidator(_real), Field(gt=0.0), AfterValidator(_physical)]
NonNegative = Annotated[float, BeforeValidator(_real), Field(ge=0.0), AfterValidator(_physical)]


def _within(value: float, bounds: tuple[float, float], key: str, unit: str) -> None:
    """Raise :class:`ProblemError` at ``key`` when ``value`` is outside ``bounds`` [unit]."""
    if not bounds[0] <= value <= bounds[1]:
        raise ProblemError(
            key,
            f"{value:g} {unit} is outside the allowed [{bounds[0]:g}, {bounds[1]:g}] {unit}",
            "see the README's 'Problem limits'",
        )


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Range(_Frozen):
    """A closed interval ``[min, max]`` of a positive quantity; ``min == max`` fixes it.

    A bare number given where a range is expected fixes the quantity at that value.
    """

    min: Positive
    max: Positive

    @model_validator(mode="before")
    @classmethod
    def _number_fixes(cls, value: Any) -> Any:
        if isinstance(value, (int, float, str)) and not isinstance(value, bool):
            return {"min": value, "max": value}
        return value

    @model_validator(mode="after")
    def _ordered(self) -> "Range":
        if self.min > self.max:
            raise ProblemError("min", f"is above max ({self.min:g} > {self.max:g})", "swap them or widen the range")
        return self

    @property
    def fixed(self) -> bool:
        """True when the interval is a single value."""
        return self.min == self.max


class Mode(_Frozen):
    """One base mode with compliance ``1/(mass s^2 + damping s + stiffness)``."""

    mass: Positive = Field(description="modal mass [kg]")
    damping: NonNegative = Field(description="modal damping [N s/m]")
    stiffness: Positive = Field(description="modal stiffness [N/m]")

    @property
    def natural_frequency(self) -> float:
        """Undamped natural frequency [rad/s]."""
        return math.sqrt(self.stiffness / self.mass)


class Scenario(_Frozen):
    """One base model: the compliance ``G_b`` is the sum of its modes."""

    name: str | None = None
    modes: tuple[Mode, ...] = Field(min_length=1, max_length=limits.MAX_MODES)


class ModeRange(_Frozen):
    """Intervals of one base mode's mass [kg], damping [N s/m] and stiffness [N/m]."""

    mass: Range
    damping: Range
    stiffness: Range


class Base(_Frozen):
    """The flexible base and its uncertainty.

    ``scenarios``: one or more base models; or ``ranges``: one entry of intervals
    per mode (the box of all base models within them). ``uncertainty_factor``
    gamma >= 1 scales the bound on the base's contribution (docs/theory.md section 4).
    ``measured``: a ``synth identify`` folder whose ``base.yaml`` gives ``ranges`` and gamma
    (docs/theory.md section 12); the design is also checked on its measured FRF.
    """

    scenarios: tuple[Scenario, ...] | None = Field(default=None, min_length=1, max_length=limits.MAX_SCENARIOS)
    ranges: tuple[ModeRange, ...] | None = Field(default=None, min_length=1, max_length=limits.MAX_MODES)
    uncertainty_factor: Annotated[float, BeforeValidator(_real), Field(ge=1.0)] = 1.0
    #: a ``synth identify`` folder, relative to the problem file's folder (stored resolved)
    measured: str | None = Field(default=None, min_length=1)

    @model_validator(mode="before")
    @classmethod
    def _from_measured(cls, value: Any, info: ValidationInfo) -> Any:
        if not isinstance(value, dict) or value.get("measured") is None:
            return value
        return _measured_base(value, Path((info.context or {}).get("base_dir") or Path.cwd()))

    @model_serializer(mode="wrap")
    def _measured_if_given(self, handler: SerializerFunctionWrapHandler) -> dict:
        data = handler(self)  # a base without a measurement dumps as before the key existed
        return {k: v for k, v in data.items() if k != "measured" or v is not None}

    @model_validator(mode="after")
    def _one_form(self) -> "Base":
        if (self.scenarios is None) == (self.ranges is None):
            what = "gives both scenarios and ranges" if self.scenarios is not None else "missing key"
            raise ProblemError(
                "scenarios", what, "give base.scenarios (a list of mode lists) or base.ranges (intervals per mode)"
            )
        self._bounded_size()
        return self

    def _bounded_size(self) -> None:
        free = self.free_parameters
        fix = "fix the parameters that matter least (min = max) or give scenarios"
        if free > limits.MAX_FREE_PARAMETERS:
            raise ProblemError(
                "ranges",
                f"has {free} uncertain parameters (min < max); at most {limits.MAX_FREE_PARAMETERS} are allowed",
                fix,
            )
        if self.ranges is not None and len(self.ranges) * 5**free > limits.MAX_BOX_MODE_MODELS:
            raise ProblemError(
                "ranges",
                f"{len(self.ranges)} modes with {free} uncertain parameters make {len(self.ranges) * 5**free} mode "
                "models "
                f"to certify (5 points per parameter), more than {limits.MAX_BOX_MODE_MODELS}",
                fix,
            )
        total = sum(len(sc.modes) for sc in self.scenarios or ())
        if total > limits.MAX_TOTAL_MODES:
            raise ProblemError(
                "scenarios",
                f"have {total} modes in all, more than {limits.MAX_TOTAL_MODES}",
                "give fewer scenarios or fewer modes per scenario",
            )

    @property
    def box_corners(self) -> bool:
        """With ``ranges``: True when the design's base models are the box's centre and its corners
        (at most :data:`synth.problem.limits.MAX_BOX_CORNERS`), False when they are the centre and
        the two ends of every uncertain interval around it."""
        return 2**self.free_parameters <= limits.MAX_BOX_CORNERS

    @property
    def box_model_count(self) -> int:
        """Base models the design evaluates with ``ranges``: the centre, then the corners or two per uncertain
        parameter.
        """
        free = self.free_parameters
        return 1 + (2**free if self.box_corners else 2 * free)

    @property
    def design_modes(self) -> int:
        """Modes summed over the base models the design evaluates (the scenarios, or the box's centre and corners or
        edges).
        """
        if self.scenarios is not None:
            return sum(len(sc.modes) for sc in self.scenarios)
        assert self.ranges is not None  # _one_form: exactly one of scenarios and ranges is given
        return len(self.ranges) * self.box_model_count

    @property
    def free_parameters(self) -> int:
        """Parameters of ``ranges`` with ``min < max`` (0 with scenarios)."""
        return sum(not getattr(r, key).fixed for r in self.ranges or () for key in ("mass", "damping", "stiffness"))


def _measured_base(value: dict, folder: Path) -> dict:
    """``base`` with ``measured: DIR`` filled in from ``DIR/base.yaml`` (written by ``synth identify``)."""
    given = value["measured"]
    if not isinstance(given, str) or not given.strip():
        raise ProblemError("measured", f"must be a folder path (got {given!r})", "give the folder synth identify wrote")
    path = (folder / given).resolve()
    fix = "give the folder synth identify wrote (base.yaml, identify.json), relative to the problem file's folder"
    if not (path / "base.yaml").is_file() or not (path / "identify.json").is_file():
        raise ProblemError("measured", f"{given!r} is not a synth identify folder (looked in {str(path)!r})", fix)
    found = read_yaml(path / "base.yaml")
    block = found.get("base") if isinstance(found, dict) else None
    if not isinstance(block, dict) or "ranges" not in block:
        raise ProblemError("measured", f"{str(path / 'base.yaml')!r} holds no base: ranges block", fix)
    if value.get("scenarios") is not None:
        raise ProblemError("measured", "is given together with scenarios", "give measured or scenarios, not both")
    if value.get("ranges") is not None and value["ranges"] != block["ranges"]:
        raise ProblemError("ranges", f"differ from those of the measured base {given!r}", "leave ranges out")
    gamma = float(block.get("uncertainty_factor", 1.0))
    if value.get("uncertainty_factor") is not None and _real(value["uncertainty_factor"]) < gamma:
        what = f"{value['uncertainty_factor']!r} is below the measured base's {gamma:.6g}"
        raise ProblemError("uncertainty_factor", what, "leave it out or give a larger value")
    return {"uncertainty_factor": gamma, **value, "measured": str(path), "ranges": block["ranges"]}


def _mass(value: Any) -> Any:
    """A positive number, or ``{min, max}`` (a :class:`Range`) of the arm's effective mass."""
    if isinstance(value, dict):
        return Range.model_validate(value)
    value = _real(value)
    if isinstance(value, (int, float)):
        if float(value) <= 0.0:
            raise ProblemError(
                "", f"Input should be greater than 0 (got {value!r})", "use a value in that range (SI units)"
            )
        return _physical(float(value))
    return value


#: links of a planar arm
MAX_ARM_LINKS = 12
#: poses of a box's check grid (points per joint to the power of the joints)
MAX_ARM_GRID_POSES = 4096
#: poses of a list: each is a design scenario, so as many as base scenarios
MAX_ARM_POSES = limits.MAX_SCENARIOS
#: largest |joint angle| [rad]
MAX_JOINT_ANGLE = 100.0

_POSE_FORM = "give [q1, q2, ...] [rad], a list of such poses, or {min: [...], max: [...], points: N}"

Angle = Annotated[float, BeforeValidator(_real), Field(ge=-MAX_JOINT_ANGLE, le=MAX_JOINT_ANGLE)]


class ArmLink(_Frozen):
    """One link of a planar arm with a revolute joint at its inner end (docs/theory.md section 10)."""

    mass: Positive = Field(description="link mass [kg]")
    inertia: NonNegative = Field(
        description="moment of inertia about the centre of mass, about the joint axis [kg m^2]"
    )
    length: Positive = Field(description="joint to next joint (or tip) [m]")
    com: Real = Field(description="joint to the centre of mass, along the link [m]")


class JointBox(_Frozen):
    """A box of poses: ``points`` angles per joint from ``min`` to ``max`` [rad], a product grid.

    A joint with ``min == max`` is held at that angle (one grid value).
    """

    min: tuple[Angle, ...] = Field(min_length=1, max_length=MAX_ARM_LINKS)
    max: tuple[Angle, ...] = Field(min_length=1, max_length=MAX_ARM_LINKS)
    points: Annotated[int, Whole, Field(ge=2, le=MAX_ARM_GRID_POSES)]

    @model_validator(mode="after")
    def _ordered(self) -> "JointBox":
        if len(self.min) != len(self.max):
            raise ProblemError(
                "max", f"has {len(self.max)} angles, min has {len(self.min)}", "give one angle [rad] per joint in both"
            )
        for joint, (lo, hi) in enumerate(zip(self.min, self.max)):
            if lo > hi:
                raise ProblemError(
                    "min", f"is above max at joint {joint} ({lo:g} > {hi:g} rad)", "swap them or widen the box"
                )
        count = math.prod(self.points_per_joint)
        if count > MAX_ARM_GRID_POSES:
            moving = sum(p > 1 for p in self.points_per_joint)
            most = int(math.floor(MAX_ARM_GRID_POSES ** (1.0 / moving) + 1e-9))
            raise ProblemError(
                "points",
                f"{self.points} per joint over {moving} moving joints make {count} poses, more than "
                f"{MAX_ARM_GRID_POSES}",
                f"use at most {most} points, or hold some joints (min = max)",
            )
        return self

    @property
    def points_per_joint(self) -> tuple[int, ...]:
        """Grid values of each joint: ``points``, or 1 for a joint held at ``min == max``."""
        return tuple(1 if lo == hi else self.points for lo, hi in zip(self.min, self.max))


def _joints(value: Any) -> Any:
    """One pose or a list of poses as a tuple of poses (each a tuple of floats [rad]), or a :class:`JointBox`."""
    if isinstance(value, (JointBox, dict)):
        try:
            return JointBox.model_validate(value)
        except ValidationError as err:
            raise _from_validation_error(err) from None
    if not isinstance(value, (list, tuple)) or not value:
        raise ProblemError("", f"is not a pose, a list of poses or a box (got {value!r})", _POSE_FORM)
    nested = [isinstance(v, (list, tuple)) for v in value]
    if any(nested) and not all(nested):
        raise ProblemError("", "mixes angles and lists of angles", _POSE_FORM)
    poses = tuple(tuple(v) for v in value) if all(nested) else (tuple(value),)
    if len(poses) > MAX_ARM_POSES:
        raise ProblemError(
            "",
            f"lists {len(poses)} poses, more than {MAX_ARM_POSES}",
            "give fewer poses, or a box {min, max, points} for a region",
        )
    return tuple(tuple(_angle(q, f"pose {i}, joint {j}") for j, q in enumerate(pose)) for i, pose in enumerate(poses))


def _angle(value: Any, where: str) -> float:
    """A joint angle [rad]: a finite number of magnitude at most :data:`MAX_JOINT_ANGLE`."""
    try:
        angle = _real(value)
    except ValueError as err:
        raise ProblemError("", f"{where} {err}", "give every angle as a number [rad]") from None
    if not isinstance(angle, (int, float)) or abs(angle) > MAX_JOINT_ANGLE:
        raise ProblemError(
            "", f"{where} is {value!r}", f"give every angle as a number [rad] within +-{MAX_JOINT_ANGLE:g}"
        )
    return float(angle)


class ArmSpec(_Frozen):
    """The arm: a planar serial arm (``links``) or a URDF (``urdf`` and ``tip``), and its poses.

    ``links``: from the base outward, revolute joints about the plane's normal.
    ``urdf``: a path, relative to the problem file's folder (the current directory for a
    dictionary); stored resolved. ``tip``: the URDF link or frame in contact with the wall.
    ``joints`` [rad]: one pose, a list of poses, or a :class:`JointBox`.
    """

    links: tuple[ArmLink, ...] | None = Field(default=None, min_length=1, max_length=MAX_ARM_LINKS)
    urdf: str | None = Field(default=None, min_length=1)
    tip: str | None = Field(default=None, min_length=1)
    joints: Annotated[tuple[tuple[Angle, ...], ...] | JointBox, BeforeValidator(_joints)]

    @field_validator("urdf")
    @classmethod
    def _resolved(cls, value: str | None, info: ValidationInfo) -> str | None:
        if value is None:
            return None
        folder = Path((info.context or {}).get("base_dir") or Path.cwd())
        path = (folder / value).resolve()
        from synth.files import not_regular

        if (kind := not_regular(path)) is not None:
            raise ProblemError(
                "",
                f"{value!r} is {kind}, not a regular file",
                "give the path of the robot's URDF, relative to the problem file's folder",
            )
        if not path.is_file():
            raise ProblemError(
                "",
                f"file {value!r} not found (looked for {str(path)!r})",
                "give the path of the robot's URDF, relative to the problem file's folder",
            )
        return str(path)

    @model_validator(mode="after")
    def _one_form(self) -> "ArmSpec":
        if (self.links is None) == (self.urdf is None):
            what = "gives both links and urdf" if self.links is not None else "needs links or urdf"
            raise ProblemError(
                "", what, "give links: [{mass, inertia, length, com}, ...] (planar) or urdf: PATH with tip: NAME"
            )
        if (self.urdf is None) != (self.tip is None):
            raise ProblemError(
                "tip",
                "missing key" if self.tip is None else "is given without urdf",
                "give tip: NAME (the URDF's link in contact) together with urdf",
            )
        sizes = {len(self.joints.min)} if isinstance(self.joints, JointBox) else {len(pose) for pose in self.joints}
        want = {len(self.links)} if self.links is not None else sizes
        if len(sizes) > 1 or sizes != want:
            told = f"{len(self.links)} links" if self.links is not None else "one URDF"
            raise ProblemError(
                "joints", f"has poses of {sorted(sizes)} angles for {told}", "give every pose one angle [rad] per joint"
            )
        return self

    @property
    def dof(self) -> int:
        """Joints: the angles of each pose."""
        return len(self.joints.min) if isinstance(self.joints, JointBox) else len(self.joints[0])


def _law_mass(value: Any) -> Any:
    """``"pose"``, or a positive number [kg]."""
    if value is None or value == "pose":
        return value
    fix = "give one mass [kg] the law keeps, or 'pose' (with an arm)"
    if isinstance(value, dict):
        raise ProblemError("", f"must be a number (got {value!r})", fix)
    if isinstance(value, str):
        raise ProblemError("", f"is {value!r} ({_TEXT})", fix)
    return _mass(value)


class Manipulator(_Frozen):
    """The manipulator along the contact normal: a mass, or an arm and its poses.

    ``mass`` [kg] is a number, or ``{min, max}`` when the arm's effective mass
    along the normal is only known to lie in a range (docs/theory.md section 10); the law
    is then built with ``law_mass`` [kg] (default: the geometric mean of the
    range), and the criteria must hold for every plant mass in the range
    (docs/theory.md section 9).

    ``arm`` instead of ``mass``: the masses along the unit ``normal`` (base frame, 2
    entries planar, 3 for a URDF; default along X) at the arm's poses
    (:func:`synth.model.arm.arm_masses`), with the ``tangential`` directions ``free``
    (default) or ``held`` by a stiff impedance; ``law_mass`` is then ``pose`` (default:
    the law uses the mass of the current pose) or a number [kg] the law keeps.
    """

    mass: Annotated[float | Range, BeforeValidator(_mass)] | None = Field(
        default=None, description="effective mass m [kg], or {min, max}"
    )
    arm: ArmSpec | None = None
    normal: tuple[Real, ...] | None = Field(default=None, description="contact normal in the base frame [-], with arm")
    law_mass: Annotated[float | Literal["pose"], BeforeValidator(_law_mass)] | None = Field(
        default=None,
        description="the mass the law is built with [kg] (default: mass, the geometric mean of its range, or pose with "
        "an arm)",
    )
    tangential: Literal["free", "held"] | None = Field(
        default=None, description="with arm: free (default) or held tangential directions"
    )

    @model_validator(mode="before")
    @classmethod
    def _arm_defaults(cls, data: Any) -> Any:
        if not isinstance(data, dict) or data.get("arm") is None:
            return data
        arm = data["arm"]
        urdf = arm.urdf is not None if isinstance(arm, ArmSpec) else isinstance(arm, dict) and "urdf" in arm
        defaults = {"normal": [1.0, 0.0, 0.0] if urdf else [1.0, 0.0], "law_mass": "pose", "tangential": "free"}
        return {**data, **{key: value for key, value in defaults.items() if data.get(key) is None}}

    @model_validator(mode="after")
    def _one_form(self) -> "Manipulator":
        if (self.mass is None) == (self.arm is None):
            what = "gives both mass and arm" if self.arm is not None else "needs mass or arm"
            raise ProblemError("", what, "give mass: m [kg] (or {min, max}), or arm: {links or urdf, joints}")
        if self.arm is None:
            for key in ("normal", "tangential"):
                if getattr(self, key) is not None:
                    raise ProblemError(
                        key, "is given without an arm", "remove it, or give manipulator.arm instead of mass"
                    )
            if self.law_mass == "pose":
                raise ProblemError(
                    "law_mass",
                    "is 'pose' but there is no arm to take the pose's mass from",
                    "give a number [kg], or give manipulator.arm instead of mass",
                )
            return self
        assert self.normal is not None  # _arm_defaults
        want = 2 if self.arm.links is not None else 3
        if len(self.normal) != want or not any(self.normal):
            raise ProblemError(
                "normal",
                f"{list(self.normal)} is not a direction of the {'planar arm' if want == 2 else 'URDF'}'s base frame",
                f"give {want} numbers, not all zero",
            )
        return self

    @model_serializer(mode="wrap")
    def _only_given(self, handler: SerializerFunctionWrapHandler) -> dict:
        # a mass problem dumps as before the arm keys existed; an arm problem has no mass
        data = handler(self)
        unused = ("arm", "normal", "tangential") if self.arm is None else ("mass",)
        return {key: value for key, value in data.items() if key not in unused}

    @property
    def law_mass_is_pose(self) -> bool:
        """True when the law uses the mass along the normal of the current pose (``law_mass: pose``)."""
        return self.law_mass == "pose"

    @property
    def law_mass_value(self) -> float:
        """The mass [kg] the law is built with (a problem with ``law_mass: pose`` has none:
        :func:`synth.model.arm.arm_masses`).
        """
        if self.law_mass == "pose":
            raise ProblemError(
                "manipulator.law_mass",
                "is 'pose': the law's mass follows the pose",
                "take the masses from synth.model.arm.arm_masses",
            )
        if self.law_mass is not None:
            return float(self.law_mass)
        if isinstance(self.mass, Range):
            return math.sqrt(self.mass.min * self.mass.max)
        if self.mass is None:
            raise ProblemError(
                "manipulator.law_mass",
                "is not given and there is no mass",
                "take the masses from synth.model.arm.arm_masses",
            )
        return float(self.mass)

    @property
    def mass_range(self) -> tuple[float, float]:
        """``(min, max)`` of the plant's mass [kg] (equal ends for a single mass); an arm's masses come from
        :func:`synth.model.arm.arm_masses`.
        """
        if isinstance(self.mass, Range):
            return float(self.mass.min), float(self.mass.max)
        if self.mass is None:
            raise ProblemError(
                "manipulator.arm",
                "gives its masses at its poses, not as one range",
                "take them from synth.model.arm.arm_masses",
            )
        return float(self.mass), float(self.mass)


class Desired(_Frozen):
    """Desired impedance ``Z_d = mass s^2 + damping s + stiffness``."""

    mass: Positive = Field(description="m_d [kg]")
    damping: Positive = Field(description="b_d [N s/m]")
    stiffness: Positive = Field(description="k_d [N/m]")


class Servo(_Frozen):
    """Position servo ``G_s(s) = kd s + kp`` of the position-based scheme.

    Either ``alpha`` (the seed's eq. 3.57, ``G_s = alpha (m/m_d)(b_d s + k_d)``),
    or ``kp`` [N/m] and ``kd`` [N s/m]; each a number (fixed) or a range to
    optimise over.
    """

    alpha: Range | None = None
    kp: Range | None = None
    kd: Range | None = None

    @model_validator(mode="after")
    def _one_form(self) -> "Servo":
        gains = (self.kp is not None, self.kd is not None)
        if self.alpha is not None and any(gains):
            raise ProblemError("", "gives both alpha and kp/kd", "give either alpha or kp and kd")
        if self.alpha is None and gains != (True, True):
            missing = "kd" if gains[0] else "kp" if gains[1] else "alpha"
            raise ProblemError(missing, "missing key", "give servo.alpha, or both servo.kp and servo.kd")
        return self


class FilterSpec(_Frozen):
    """Structure and bounds of the filter ``Q(s)`` (see :mod:`synth.model.filters`).

    ``structure``: ``lag`` (``sections`` of ``(tau1 s + 1)/(tau2 s + 1)``,
    ``tau1 <= tau2``), ``lead_lag`` (the same, unordered), ``notch`` (``sections``
    second-order notches), ``rational`` (numerator and denominator of degree
    ``order``), ``none`` (``Q = 1``) or one registered with its section kind
    (:func:`synth.problem.section_kinds.register`). Every time constant lies in ``tau`` [s],
    every natural frequency in ``[1/tau.max, 1/tau.min]`` [rad/s], every damping
    ratio in ``damping``.
    """

    structure: StructureField = Structure.LAG
    sections: Annotated[int, Whole, Field(ge=1, le=limits.MAX_SECTIONS)] = 1
    order: Annotated[int, Whole, Field(ge=1, le=limits.MAX_ORDER)] = 2
    tau: Range = Range(min=1e-3, max=10.0)
    damping: Range = Range(min=0.01, max=50.0)

    @property
    def size(self) -> int:
        """Sections in cascade (half the order of a rational filter, rounded up; 1 for ``none``): the cost measure of
        the limits.
        """
        return structure_named(self.structure).size(self.sections, self.order)

    @model_validator(mode="after")
    def _bounded(self) -> "FilterSpec":
        for end in ("min", "max"):
            _within(getattr(self.tau, end), limits.TIME_CONSTANT_RANGE, f"tau.{end}", "s")
        _within(self.damping.min, (1e-6, 1e6), "damping.min", "")
        _within(self.damping.max, (1e-6, 1e6), "damping.max", "")
        return self


class Grid(_Frozen):
    """Log-spaced design grid of ``points`` frequencies from ``w_min`` to ``w_max`` [rad/s]."""

    w_min: Positive
    w_max: Positive
    points: Annotated[int, Whole, Field(ge=10, le=limits.MAX_GRID_POINTS)] = 2000

    @model_validator(mode="after")
    def _ordered(self) -> "Grid":
        _within(self.w_min, limits.FREQUENCY_RANGE, "w_min", "rad/s")
        _within(self.w_max, limits.FREQUENCY_RANGE, "w_max", "rad/s")
        if self.w_min >= self.w_max:
            raise ProblemError("w_min", f"is not below w_max ({self.w_min:g} >= {self.w_max:g})", "make w_min < w_max")
        if self.w_max > self.w_min * 10.0**limits.MAX_GRID_DECADES:
            raise ProblemError(
                "w_max",
                f"is more than {limits.MAX_GRID_DECADES} decades above w_min ({self.w_min:g} to {self.w_max:g} rad/s)",
                "narrow the grid",
            )
        return self


class Objective(_Frozen):
    """How closely ``T`` should follow ``G_d``, over ``band`` [rad/s].

    ``band_l2`` (default): ``J`` = mean over band grid points of ``|T/G_d - 1|^2``;
    ``band_max``: ``J`` = the largest ``|T/G_d - 1|`` on the band grid points;
    ``step``: ``J`` = integral squared error [m^2 s/N^2] between the unit-force
    step responses of ``T`` and ``G_d`` (Parseval, over the band).
    Each is the worst over the base models.
    """

    type: Literal["band_l2", "band_max", "step"] = "band_l2"
    band: tuple[Positive, Positive]

    @model_validator(mode="after")
    def _ordered(self) -> "Objective":
        if self.band[0] >= self.band[1]:
            raise ProblemError(
                "band",
                f"lower edge is not below upper edge ({self.band[0]:g} >= {self.band[1]:g})",
                "give [low, high] in rad/s",
            )
        return self


class Robustness(_Frozen):
    """Robustness requirement.

    ``phase: unknown`` (default): the seed's (3.55), robust to any base phase
    within the magnitude bound; ``phase: known``: the base model is trusted, and
    only stability and no crossing of the negative real axis are required for
    each base model (exact, less conservative). ``max_ratio``: the design target
    for the (3.55) ratio ``g/d``; the certificate requires the true worst ratio
    over all frequencies to stay below 1. ``environment: passive`` adds contact
    stability with every passive environment (``Im T(jw) <= 0`` for all
    ``w > 0`` [rad/s], proven from the roots of a polynomial).
    """

    phase: PhaseField = Phase.UNKNOWN
    max_ratio: Annotated[float, BeforeValidator(_real), Field(gt=0.0, lt=1.0)] = 0.99
    #: ``rigid`` (default): walls ``F_e = -k_e X``; ``passive``: contact stable with any passive
    #: environment, i.e. ``Im T(jw) <= 0`` for every ``w > 0`` (with ``T`` stable), also required
    environment: EnvironmentField = Environment.RIGID


class ForceFilter(_Frozen):
    """Exponential smoothing of the measured contact force, as the runtime applies it.

    ``f[k] = f[k-1] + coefficient (F_e[k] - f[k-1])``: the discrete filter
    ``c z / (z - (1 - c))``, exactly ros2_control admittance_controller's
    ``ft_sensor.filter_coefficient``. ``coefficient = 1`` passes the force through.
    Its continuous equivalent is ``1/(tau s + 1)``, ``tau = -Ts / ln(1 - c)`` [s].
    """

    coefficient: Annotated[float, BeforeValidator(_real), Field(gt=0.0, le=1.0)] = Field(
        description="smoothing coefficient c in (0, 1] [-]"
    )


class Runtime(_Frozen):
    """The sampled controller.

    ``sample_time`` [s]; ``delay_samples`` of computation delay; ``method`` and
    ``prewarp`` [rad/s] of the discretisation of the force path (default prewarp:
    the first base mode while it is below half the Nyquist frequency, else none;
    :func:`synth.model.law.prewarp_rule`); ``wall_range`` [N/m] the walls the sampled loop is
    checked against; ``wall_stiffness`` [N/m], when given, a range the sampled
    loop must hold for the design to count as verified; ``force_filter`` the
    runtime's smoothing of the measured force (none by default);
    ``output_limit`` [N] and ``rate_limit`` [N/s] bounds the runtime puts on
    the force command (none by default).
    """

    sample_time: Positive = 1e-3
    delay_samples: Annotated[int, Whole, Field(ge=0, le=10)] = 1
    method: MethodField = Method.TUSTIN
    prewarp: Positive | None = None
    wall_range: tuple[Positive, Positive] = (1e2, 1e7)
    wall_stiffness: tuple[Positive, Positive] | None = None
    force_filter: ForceFilter | None = None
    output_limit: Positive | None = Field(default=None, description="largest |force command| [N]")
    rate_limit: Positive | None = Field(
        default=None, description="largest |change of the force command| per second [N/s]"
    )

    @model_validator(mode="after")
    def _prewarp_below_nyquist(self) -> "Runtime":
        _within(self.sample_time, limits.SAMPLE_TIME_RANGE, "sample_time", "s")
        if self.prewarp is not None:
            _within(self.prewarp, limits.FREQUENCY_RANGE, "prewarp", "rad/s")
        if self.prewarp is not None and self.prewarp >= math.pi / self.sample_time:
            raise ProblemError(
                "prewarp",
                f"{self.prewarp:g} rad/s is not below the Nyquist frequency pi/sample_time = "
                f"{math.pi / self.sample_time:.6g} rad/s",
                "give a lower prewarp frequency or a shorter sample_time",
            )
        for key in ("wall_range", "wall_stiffness"):
            pair = getattr(self, key)
            if pair is not None and pair[0] > pair[1]:
                raise ProblemError(key, f"min is above max ({pair[0]:g} > {pair[1]:g})", "give [min, max] in N/m")
        return self


class Experiment(_Frozen):
    """The contact test ``synth simulate`` runs (the seed's section 4.1.3).

    The wall surface is at ``X = 0`` and the wall fills ``X > 0``; it pushes
    with ``wall_stiffness`` [N/m] times the penetration plus ``wall_damping``
    [N s/m] times its rate, and never pulls. The set-point starts
    ``initial_penetration`` [m] inside the wall (the run starts at rest in the
    static equilibrium) and moves ``step`` [m] further in at ``step_time`` [s];
    the run lasts ``duration`` [s]. ``q_on_time`` [s], when given, runs the
    controller without Q until then and with Q after (None: Q from the start).
    """

    wall_stiffness: Positive = Field(default=1e3, description="wall stiffness [N/m]")
    wall_damping: NonNegative = Field(default=0.0, description="wall damping [N s/m]")
    initial_penetration: Positive = Field(default=0.01, description="set-point inside the wall at the start [m]")
    step: Real = Field(default=0.01, description="set-point step further into the wall [m]")
    step_time: NonNegative = Field(default=1.0, description="time of the step [s]")
    duration: Positive = Field(default=10.0, description="length of the run [s]")
    q_on_time: NonNegative | None = Field(default=None, description="time Q is switched on [s]; None: from the start")

    @model_validator(mode="after")
    def _inside(self) -> "Experiment":
        if self.step_time >= self.duration:
            raise ProblemError(
                "step_time",
                f"is not before the end of the run ({self.step_time:g} >= {self.duration:g} s)",
                "make step_time < duration",
            )
        _within(self.duration, (0.0, limits.MAX_DURATION), "duration", "s")
        if self.q_on_time is not None and self.q_on_time > self.duration:
            raise ProblemError(
                "q_on_time",
                f"is after the end of the run ({self.q_on_time:g} > {self.duration:g} s)",
                "give a time in [0, duration] s",
            )
        return self


def _ros2_text(value: Any) -> str:
    """The ``ros2:`` section, checked loosely (a mapping of names to ROS 2 values), kept as JSON text (hashable)."""
    import json

    def scalar(v: Any) -> bool:
        return isinstance(v, (str, bool, int, float)) and not (isinstance(v, float) and not math.isfinite(v))

    def check(node: Any, path: str) -> None:
        for key, v in node.items():
            where = f"{path}.{key}" if path else str(key)
            if not isinstance(key, str) or not key:
                raise ProblemError(
                    where, "key is not a name", "write the robot's admittance_controller parameter names"
                )
            if isinstance(v, dict):
                check(v, where)
            elif not (scalar(v) or (isinstance(v, list) and all(scalar(x) for x in v))):
                raise ProblemError(
                    where, f"{v!r} is not a ROS 2 parameter value", "give a string, number, boolean, or a list of them"
                )

    if not isinstance(value, dict):
        raise ProblemError(
            "", f"must be a mapping of the robot's admittance_controller parameters (got {value!r})", "see docs/ros2.md"
        )
    check(value, "")
    return json.dumps(value)


def _ros2_mapping(text: str) -> dict:
    import json

    return json.loads(text)


class Problem(_Frozen):
    """A complete, validated design problem (immutable).

    Build it with :func:`load_problem`; see the README for every key. ``ros2`` (optional):
    the robot's own ros2_control admittance_controller parameters (joints, interfaces,
    kinematics, frames, gravity compensation) for the ROS 2 file of a stock-law design,
    checked loosely here and against the controller's definition by the exporter
    (:mod:`synth.export.ros2`); :attr:`ros2_keys` gives it as a mapping.
    """

    name: str = Field(min_length=1)
    scheme: SchemeField
    manipulator: Manipulator
    desired: Desired
    base: Base
    servo: Servo | None = None
    filter: FilterSpec = FilterSpec()
    grid: Grid
    objective: Objective
    robustness: Robustness = Robustness()
    runtime: Runtime = Runtime()
    experiment: Experiment = Experiment()
    ros2: Annotated[str, BeforeValidator(_ros2_text), PlainSerializer(_ros2_mapping, return_type=dict)] | None = None
    #: ``seed`` (default): the seed's law with Q; ``admittance_controller``: the stock ros2_control law
    law: Law = "seed"
    #: the stock law's parameters to design (:class:`synth.problem.admittance.Admittance`); None: its defaults
    admittance: Admittance | None = None

    @model_serializer(mode="wrap")
    def _optional_keys_when_given(self, handler: SerializerFunctionWrapHandler) -> dict:
        # a problem without ROS 2 keys, of the seed's law, dumps as before those keys existed
        data = handler(self)
        drop = {"ros2"} if self.ros2 is None else set()
        if self.law == "seed":
            drop |= {"law", "admittance"}
        return {k: v for k, v in data.items() if k not in drop}

    @property
    def ros2_keys(self) -> dict:
        """The ``ros2:`` section as a mapping (empty when not given)."""
        return {} if self.ros2 is None else _ros2_mapping(self.ros2)

    @model_validator(mode="after")
    def _consistent(self) -> "Problem":
        check_law(self)
        if self.scheme is Scheme.FORCE and self.servo is not None:
            raise ProblemError(
                "servo", "is given for a force-based problem", "remove the servo block or set scheme: position"
            )
        if self.scheme is Scheme.POSITION and self.servo is None:
            raise ProblemError(
                "servo", "missing key", "a position-based problem needs servo.alpha, or servo.kp and servo.kd"
            )
        self._bounded_cost()
        lo, hi = self.objective.band
        if lo < self.grid.w_min * (1 - 1e-12) or hi > self.grid.w_max * (1 + 1e-12):
            raise ProblemError(
                "objective.band",
                f"[{lo:g}, {hi:g}] rad/s is outside the grid [{self.grid.w_min:g}, {self.grid.w_max:g}] rad/s",
                "narrow the band or widen the grid",
            )
        return self

    def _bounded_cost(self) -> None:
        per_point = self.base.design_modes * self.filter.size**2
        sampled = self.runtime.wall_stiffness is not None
        budget = limits.MAX_SAMPLED_DESIGN_COST if sampled else limits.MAX_DESIGN_COST
        if self.grid.points * per_point > budget:
            raise ProblemError(
                "grid.points",
                f"{self.grid.points} points times {self.base.design_modes} base modes times {self.filter.size}^2 for "
                "the filter's size "
                f"is {self.grid.points * per_point}, more than {budget}"
                + (" (the limit with runtime.wall_stiffness)" if sampled else ""),
                f"use at most {budget // per_point} points, fewer base models or a smaller filter",
            )

    @property
    def file_stem(self) -> str:
        """The problem name made safe for a file or folder name."""
        return safe_name(self.name)


def safe_name(name: str) -> str:
    """Return ``name`` reduced to ``[A-Za-z0-9._-]``, never empty, never a hidden or parent path."""
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._-")
    return cleaned[:80] or "problem"


_ERROR_FIXES = {
    "missing": ("missing key", "add it"),
    "extra_forbidden": ("unknown key", "remove it or check its spelling"),
}


def _key_path(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def _from_validation_error(err: ValidationError) -> ProblemError:
    first = err.errors(include_url=False)[0]
    path = _key_path(first["loc"])
    kind = first["type"]
    ctx = first.get("ctx") or {}
    inner = ctx.get("error")
    if isinstance(inner, ProblemError):
        sub = inner.path
        full = f"{path}.{sub}" if path and sub else path or sub
        return ProblemError(full, inner.what, inner.fix)
    if kind in _ERROR_FIXES:
        what, fix = _ERROR_FIXES[kind]
        return ProblemError(path, what, fix)
    got = first.get("input")
    msg = first["msg"].removeprefix("Value error, ")
    shown = f" (got {got!r})" if not isinstance(got, (dict, list)) and "(got " not in msg else ""
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return ProblemError(path, f"{msg}{shown}", "use a value in that range (SI units)")
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return ProblemError(path, f"must be a mapping of keys{shown}", "see the README for its keys")
    if kind in ("too_short", "too_long"):
        n = ctx.get("min_length" if kind == "too_short" else "max_length", 1)
        bound = "at least" if kind == "too_short" else "at most"
        return ProblemError(
            path,
            f"{msg}{shown}",
            f"give {bound} {n} {'entry' if n == 1 else 'entries'} (see the README's problem format)",
        )
    if kind in ("tuple_type", "list_type"):
        return ProblemError(path, f"{msg}{shown}", "give a list (see the README's problem format for its entries)")
    if kind in ("literal_error", "enum"):
        return ProblemError(path, f"{msg}{shown}", "use one of the listed values")
    return ProblemError(path, f"{msg}{shown}".replace("\n", " "), "see the README for the expected form")


def read_yaml(path: str | Path) -> Any:
    """Read a YAML problem file strictly (:func:`synth.problem.yaml_reader.read_yaml`), raising
    :class:`ProblemError`.
    """
    return _read_yaml_strict(path)


def load_problem(source: str | Path | dict | Problem, *, base_dir: str | Path | None = None) -> Problem:
    """Validate a problem given as a YAML file path, a dictionary, or a ``Problem``.

    Parameters
    ----------
    source : str, pathlib.Path, dict or Problem
        Path of a YAML problem file, or its content as a dictionary.
    base_dir : str or pathlib.Path, optional
        The folder relative paths in the problem (``manipulator.arm.urdf``) start from:
        by default the YAML file's folder, or the current directory for a dictionary.

    Returns
    -------
    Problem
        The validated, immutable problem.

    Raises
    ------
    ProblemError
        With a one-line message naming the key path, what is wrong and how to fix it.
    """
    if isinstance(source, Problem):
        return source
    data = read_yaml(source) if isinstance(source, (str, Path)) else source
    if data is None and isinstance(source, (str, Path)):
        raise ProblemError(str(source), "is empty", "write the problem's keys (name:, scheme:, ...)")
    if not isinstance(data, dict):
        raise ProblemError(
            "",
            f"the problem must be a mapping of keys, not {type(data).__name__}",
            "start the file with 'name:', 'scheme:', ...",
        )
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise ProblemError(str(bad[0]), "key is not text", "write keys as names")
    if base_dir is None and isinstance(source, (str, Path)):
        base_dir = Path(source).absolute().parent
    try:
        return Problem.model_validate(data, context={"base_dir": base_dir})
    except ValidationError as err:
        raise _from_validation_error(err) from None
    except ProblemError:
        raise
