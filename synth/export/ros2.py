"""ROS 2 parameter files: ros2_control's stock ``admittance_controller`` as designed, or a custom controller's filters.

What the file holds depends on the design's law (``controller.json`` key ``law``):

- ``law: admittance_controller`` (:mod:`synth.export.ros2_definition`, docs/theory.md section 11):
  a file the stock controller loads and runs as designed. Every parameter of its
  definition without a default is present; on the contact axis the designed
  ``admittance.mass`` [kg], ``damping_ratio`` [-] and ``stiffness`` [N/m],
  ``selected_axes`` only that axis, ``ft_sensor.filter_coefficient`` the designed
  ``c``, ``joint_damping: 0.0``, and ``update_rate`` [Hz] = 1/Ts for the controller
  manager and the controller (a sample time whose rate is not a whole number of Hz is
  refused: ros2_control's rates are integers, and the certificate is for Ts exactly).
  The robot's own keys (joints, interfaces, kinematics plugin, frames, gravity
  compensation) come from the problem's ``ros2:`` section and from the user's own
  parameter file (``synth export --ros2-params THEIRS.yaml``), merged into that file
  with ruamel.yaml's round trip so its comments and layout are kept. Without them they
  are written empty (``""``, ``[]``), which the controller refuses to load, and
  :func:`ros2_notes` names them. A design that is not verified (``--force``) gets
  ``admittance.mass`` 0.0 on every axis but the contact axis, which the definition's
  bounds (``>= 1e-4``) reject: the file refuses to load, stamped NOT VERIFIED.
- the seed's law (``law: seed`` or none): the stock controller does not run it (its
  update puts the spring on the measured displacement, smooths the wrench and runs the
  robot's own position loop; the seed law's ``G_f`` or force feed-forward and its ``Q``
  are none of these), so the file has no ``admittance_controller`` parameters at all and
  cannot load as its configuration. It gives the sampled blocks for a custom controller
  under ``synth_controller``: ``filters/TransferFunctionFilterDouble`` parameter blocks
  (``a`` denominator, ``b`` numerator, ascending powers of ``z^-1``; one filter per
  second-order section, chained), and its header says to run the exported C/C++
  controller or design with ``law: admittance_controller``.

A law whose mass is a runtime input (``discrete.mass_input``) has its law per unit mass
under ``synth_controller.mass_input``, with the range of masses it was verified for.

Floats are written with a decimal point (``1.0``, ``1.0e-05``) and read back exactly, as
ROS 2 parameter files need for ``double`` parameters; rates [Hz] are integers.

Terms: *seed*, *certificate*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import io
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.atomic import write_text_atomic
from synth.errors import DesignError
from synth.export import ros2_definition as definition
from synth.export.c_code import SIGN_CHECK, SIGN_TEXT

__all__ = [
    "AXES",
    "STOCK_LAW",
    "Ros2Export",
    "ros2_float",
    "ros2_parameters",
    "ros2_notes",
    "write_ros2",
    "expressible",
    "check_robot_keys",
    "check_problem",
    "read_parameters",
    "controller_parameters",
]

#: Cartesian axes of admittance_controller, in its order.
AXES = ("x", "y", "z", "rx", "ry", "rz")
#: The ``law`` of ``controller.json`` the stock controller runs.
STOCK_LAW = "admittance_controller"


def ros2_float(x: float) -> str:
    """``x`` as a YAML float with a decimal point that reads back exactly (``1.0``, ``2.5e-05``)."""
    x = float(x)
    if not math.isfinite(x):
        raise DesignError(f"value {x!r} is not finite; it cannot be a ROS 2 parameter")
    text = repr(x)
    if "e" in text:
        mant, exp = text.split("e")
        if "." not in mant:
            mant += ".0"
        if exp[0] not in "+-":
            exp = "+" + exp
        return f"{mant}e{exp}"
    return text if "." in text else text + ".0"


def _floats(values) -> str:
    return "[" + ", ".join(ros2_float(v) for v in values) + "]"


def _comment(text: str) -> str:
    return re.sub(r"[^\x20-\x7e]", "_", str(text))


def _string(text: str) -> str:
    return json.dumps(str(text))  # a JSON string is a YAML double-quoted scalar


@dataclass(frozen=True)
class Ros2Export:
    """What :func:`write_ros2` wrote: the path, whether the stock controller runs the design, and why not."""

    path: Path
    expressible: bool
    reasons: tuple[str, ...]
    update_rate: int
    rate_exact: bool


def expressible(data: dict) -> tuple[bool, tuple[str, ...]]:
    """Whether the stock admittance_controller runs the design of ``controller.json`` content, and why not.

    Only a design of ``law: admittance_controller`` is run as designed. For the seed's
    law the reasons say so, and that Q is not 1 where it is not.
    """
    if data.get("law") == STOCK_LAW:
        return True, ()
    filt = data.get("filter") or {}
    num, den = list(filt.get("num", [1.0])), list(filt.get("den", [1.0]))
    reasons = [
        "the design is of the seed's law, not law: admittance_controller: the stock controller's update (spring on the "
        "measured displacement, its own wrench smoothing and the robot's position loop) is not the loop "
        "controller.json certifies"
    ]
    if not (len(num) == len(den) and np.allclose(num, den, rtol=1e-12, atol=0.0)):
        kind = "G_f" if data["problem"]["scheme"] == "position" else "the force feed-forward (m/m_d)/Q - 1"
        reasons.append(
            f"the filter Q(s) is not 1 (numerator degree {len(num) - 1}, denominator degree {len(den) - 1}), "
            f"so {kind} is of higher order than the admittance M s^2 + D s + K that admittance_controller renders"
        )
    return False, tuple(reasons)


def _round_rates(rate: float) -> tuple[int, int]:
    """The rates [Hz] of the form 2^a 5^b (a sample time with a short decimal) nearest below and above ``rate``."""
    rates = sorted({2**a * 5**b for a in range(24) for b in range(10) if 2**a * 5**b <= 1e7})
    below = max((r for r in rates if r < rate), default=1)
    return below, min(r for r in rates if r > rate)


def _rate(ts: float) -> tuple[int, bool]:
    rate = 1.0 / ts
    update_rate = max(1, int(round(rate)))
    return update_rate, abs(update_rate - rate) <= 1e-9 * rate


def ros2_parameters(
    data: dict, *, axis: str = "z", stamp: str = "", theirs: str | Path | None = None
) -> tuple[str, bool, tuple[str, ...], int, bool]:
    """The parameter file text for ``controller.json`` content with a ``discrete`` section.

    Parameters
    ----------
    data : dict
        ``controller.json`` content; ``problem.ros2``, when given, holds the robot's keys.
    axis : {"x", "y", "z"}
        The Cartesian axis of the contact normal.
    stamp : str
        For a design that is not verified: the NOT VERIFIED line, written at the top.
    theirs : str or pathlib.Path, optional
        The user's own ros2_control parameter file: for a stock-law design the result is
        that file, comments kept, with the design's keys (and the problem's ``ros2:``
        keys) merged in. Not read for a seed-law design.

    Returns
    -------
    (text, expressible, reasons, update_rate, rate_exact)
        ``update_rate`` [Hz] is ``round(1/Ts)``; ``rate_exact`` whether it is 1/Ts.

    Raises
    ------
    DesignError
        A bad axis, no ``discrete`` section, a stock-law sample time whose rate is not a
        whole number of Hz, designed values the controller's bounds reject, or a
        ``theirs`` file that cannot be read or has robot keys the controller refuses.
    """
    if axis not in AXES[:3]:
        raise DesignError(f"contact axis {axis!r} is not one of x, y, z; give --axis x, y or z")
    disc = _sampling(data)
    ts = float(disc["sample_time"])
    rate, exact = _rate(ts)
    ok, reasons = expressible(data)
    if not ok:
        return _seed_file(data, axis, stamp, reasons), ok, reasons, rate, exact
    if not exact:
        lo, hi = _round_rates(1.0 / ts)
        raise DesignError(
            f"discrete.sample_time {ts!r} s is {1.0 / ts:.6g} Hz, not a whole number of Hz, and ros2_control's "
            "update_rate is an "
            f"integer; export at a sample time of 1/N s, e.g. synth export --sample-time {1.0 / lo!r} ({lo} Hz) or "
            f"{1.0 / hi!r} "
            f"({hi} Hz), which checks the design again at that rate"
        )
    return _stock_file(data, axis, stamp, theirs, rate), ok, reasons, rate, exact


# ---- the seed's law: no admittance_controller parameters, the custom controller's blocks ----------------------


def _seed_file(data: dict, axis: str, stamp: str, reasons: tuple[str, ...]) -> str:
    """The seed-law file: the header that says the stock controller does not run it, and ``synth_controller``."""
    name = str(data["problem"].get("name", ""))
    lines = [
        "# ROS 2 parameters exported by synth for problem: "
        f"{_comment(name)} (status {_comment(data.get('status', ''))})",
        *(
            [f"# {_comment(stamp)}", "# Do not run this on a robot: the design does not meet its problem's criteria."]
            if stamp
            else []
        ),
        "#",
        "# NOT FOR ros2_control's stock admittance_controller: this file has no admittance_controller",
        "# parameters, so that controller refuses to load it. The stock controller does not run this design:",
        *[f"#   {_comment(r)}." for r in reasons],
        "# Run the design with the exported C/C++ controller (synth export --format c or cpp) in a controller",
        "# plugin; synth_controller below gives its settings and the sampled blocks as filter chains. To use",
        "# the stock controller instead, design for it: law: admittance_controller in the problem.",
        "#",
        f"# Sign of the measured force: {_comment(SIGN_TEXT)}",
        f"# {_comment(SIGN_CHECK)}",
        "",
        *_synth_block(data, name, stamp, False, reasons, _coefficient(data), axis),
    ]
    return "\n".join(lines) + "\n"


def _coefficient(data: dict) -> float:
    return float((data["discrete"].get("force_filter") or {}).get("coefficient", 1.0))


def _chain(prefix: str, sos, indent: str) -> list[str]:
    out = []
    for i, row in enumerate(sos, start=1):
        b0, b1, b2, a0, a1, a2 = (float(v) for v in row)
        out += [
            f"{indent}filter{i}:",
            f"{indent}  name: {prefix}_section_{i}",
            f"{indent}  type: filters/TransferFunctionFilterDouble",
            f"{indent}  params:",
            f"{indent}    a: {_floats([a0, a1, a2])}",
            f"{indent}    b: {_floats([b0, b1, b2])}",
        ]
    return out


def _mass_block(disc: dict) -> list[str]:
    """The ``mass_input`` parameters: the law per unit mass and the masses it may use, for a custom controller."""
    free = disc.get("mass_input")
    if not free:
        return []
    return [
        "    # The law takes the arm's mass along the contact normal as a runtime input (manipulator.law_mass: pose):",
        "    # the mass must be updated every sample from the current pose q, m = 1/(n^T J(q) M(q)^-1 J(q)^T n)",
        "    # (tangential directions free; n^T (J(q) M(q)^-1 J(q)^T)^-1 n when held), M the joint-space inertia,",
        f"    # J the translational tip Jacobian, n the contact normal, within [{ros2_float(free['mass_range'][0])}, "
        f"{ros2_float(free['mass_range'][1])}] kg.",
        "    # the law per unit mass, scaled by the mass m [kg] of the current pose every sample:",
        f"    #   {free['law']}",
        f"    #   {_comment(free['mass'])}",
        f"    #   {_comment(free['fault'])}",
        "    mass_input:",
        "      enabled: true",
        f"      law: {_string(free['law'])}",
        f"      nominal_mass: {ros2_float(free['nominal_mass'])}",
        f"      mass_min: {ros2_float(free['mass_range'][0])}",
        f"      mass_max: {ros2_float(free['mass_range'][1])}",
        f"      kp_per_kg: {ros2_float(free['servo']['kp'])}",
        f"      kd_per_kg: {ros2_float(free['servo']['kd'])}",
        "      force_path_per_kg:",
        *_chain("force_path_per_kg", free["force_path"]["sos"], "        "),
    ]


def _synth_block(
    data: dict, name: str, stamp: str, ok: bool, reasons: tuple[str, ...], coeff: float, axis: str
) -> list[str]:
    """The ``synth_controller`` parameters: the exported sampled law's settings and its filter chains, for a custom
    controller."""
    disc = data["discrete"]
    return [
        "# The exported sampled law, for a custom controller (SI units):",
        f"#   {disc['law']}",
        "# with each chain a cascade of filters/TransferFunctionFilterDouble sections:",
        "#   force_path: H(z), the block that runs; filter: Q(z); prefilter: "
        + ("G_f(z)." if data["problem"]["scheme"] == "position" else "the force feed-forward (m/m_d)/Q(z) - 1."),
        "synth_controller:",
        "  ros__parameters:",
        f"    expressible_as_admittance: {'true' if ok else 'false'}",
        f"    not_expressible_because: {_string('; '.join(reasons))}",
        f"    problem: {_string(name)}",
        f"    status: {_string(data.get('status', ''))}",
        f"    verified: {'true' if data.get('status') == 'verified' else 'false'}",
        *([f"    stamp: {_string(stamp)}"] if stamp else []),
        f"    force_filter_coefficient: {ros2_float(coeff)}",
        *([f"    output_limit: {ros2_float(disc['output_limit'])}"] if disc.get("output_limit") is not None else []),
        *([f"    rate_limit: {ros2_float(disc['rate_limit'])}"] if disc.get("rate_limit") is not None else []),
        f"    sample_time: {ros2_float(float(disc['sample_time']))}",
        f"    method: {_string(disc['method'])}",
        *([f"    prewarp: {ros2_float(disc['prewarp'])}"] if disc["prewarp"] is not None else []),
        f"    delay_samples: {int(disc['delay_samples'])}",
        f"    contact_axis: {_string(axis)}",
        f"    kp: {ros2_float(disc['servo']['kp'])}",
        f"    kd: {ros2_float(disc['servo']['kd'])}",
        f"    velocity: {_string(disc['servo']['velocity'])}",
        "    force_path:",
        *_chain("force_path", disc["force_path"]["sos"], "      "),
        "    filter:",
        *_chain("filter", disc["filter"]["sos"], "      "),
        "    prefilter:",
        *_chain("prefilter", disc["prefilter"]["sos"], "      "),
        *_mass_block(disc),
    ]


# ---- the stock law: a file admittance_controller loads -----------------------------------------------------

#: The file a stock-law design is merged into when the user gives none: every required key, the robot's empty.
_SKELETON = """\
controller_manager:
  ros__parameters:
    update_rate: 100  # [Hz] 1/Ts of the design
    admittance_controller:
      type: admittance_controller/AdmittanceController

admittance_controller:
  ros__parameters:
    update_rate: 100  # [Hz] 1/Ts of the design: the controller runs at every update of the manager
    # The robot's own keys: from the problem's ros2: section or synth export --ros2-params YOUR.yaml.
    # An empty one ("" or []) makes admittance_controller refuse to load: give your robot's.
    joints: []  # the arm's joints, base to tip
    command_interfaces: []  # e.g. [position]
    state_interfaces: []  # e.g. [position, velocity]; position is required
    kinematics:
      plugin_name: ""  # e.g. kinematics_interface_kdl/KinematicsInterfaceKDL
      plugin_package: ""  # e.g. kinematics_interface
      base: ""  # the arm's base link
      tip: ""  # the end-effector link
    ft_sensor:
      name: ""  # the sensor's name in the robot description
      frame:
        id: ""  # the link the wrench is measured in
      filter_coefficient: 1.0  # the design's c
    control:
      frame:
        id: ""  # the frame the admittance is computed in; its contact axis is the selected one
    fixed_world_frame:
      frame:
        id: ""  # a frame in which gravity points down (negative z)
    gravity_compensation:
      frame:
        id: ""  # the frame CoG.pos is given in (usually the sensor's)
      CoG:
        pos: []  # [m] the tool's centre of gravity in that frame: 3 numbers
    admittance:
      selected_axes: []
      mass: []  # [kg]
      damping_ratio: []  # D = 2 damping_ratio sqrt(mass stiffness)
      stiffness: []  # [N/m]
      joint_damping: 0.0  # none: the design holds all the damping (the default 5.0 adds damping it does not know)
"""


class _Float(float):
    """A float written as :func:`ros2_float` writes it."""


def _yaml():
    """A round-trip ruamel.yaml instance that writes floats so they read back exactly."""
    from ruamel.yaml import YAML
    from ruamel.yaml.representer import RoundTripRepresenter
    from ruamel.yaml.scalarfloat import ScalarFloat

    class Representer(RoundTripRepresenter):
        pass

    def exact(rep, value):
        return rep.represent_scalar("tag:yaml.org,2002:float", ros2_float(value))

    def theirs(rep, value):
        node = RoundTripRepresenter.represent_scalar_float(rep, value)
        if math.isfinite(value):  # ruamel may drop a digit of a long exponent form: keep the value, not the look
            try:
                same = float(node.value) == float(value)
            except ValueError:
                same = False
            if not same:
                node.value = ros2_float(value)
        return node

    Representer.add_representer(_Float, exact)
    Representer.add_representer(ScalarFloat, theirs)
    y = YAML(typ="rt")
    y.Representer = Representer
    y.preserve_quotes = True
    y.width = 4096
    y.indent(mapping=2, sequence=4, offset=2)
    return y


def read_parameters(text: str):
    """A ROS 2 parameter file's content as plain Python values (YAML 1.2, as ruamel.yaml reads it)."""
    from ruamel.yaml import YAML

    return YAML(typ="safe", pure=True).load(text)


def _manager_entries(doc) -> list[str]:
    cm = doc.get("controller_manager") if isinstance(doc, dict) else None
    cm = cm.get("ros__parameters") if isinstance(cm, dict) else None
    if not isinstance(cm, dict):
        return []
    return [k for k, v in cm.items() if isinstance(v, dict) and v.get("type") == definition.PLUGIN_TYPE]


def _controller_name(doc, where: str) -> str:
    names = _manager_entries(doc)
    if len(names) > 1:
        raise DesignError(
            f"{where}: the controller manager has {len(names)} admittance controllers ({', '.join(names)}); give a "
            "file with one"
        )
    name = names[0] if names else "admittance_controller"
    return next((k for k in (name, "/" + name) if k in doc), name)


def controller_parameters(doc) -> tuple[str, dict]:
    """The admittance controller's name and ``ros__parameters`` in a parameter file's content."""
    if not isinstance(doc, dict):
        raise DesignError("the ROS 2 file is not a mapping; give a ros2_control parameter file")
    name = _controller_name(doc, "the ROS 2 file")
    params = (doc.get(name) or {}).get("ros__parameters") if isinstance(doc.get(name), dict) else None
    if not isinstance(params, dict):
        raise DesignError(
            f"the ROS 2 file has no {name}.ros__parameters; it holds no admittance_controller configuration"
        )
    return name, params


def _node(parent, key: str, where: str):
    from ruamel.yaml.comments import CommentedMap

    if parent.get(key) is None:
        parent[key] = CommentedMap()
    if not isinstance(parent[key], dict):
        raise DesignError(
            f"{where}{key} is {parent[key]!r}, not a mapping; give the ros2_control layout (name: ros__parameters: ...)"
        )
    return parent[key]


def _set(params, dotted: str, value, where: str) -> None:
    *parents, leaf = dotted.split(".")
    node = params
    for i, key in enumerate(parents):
        node = _node(node, key, where + "".join(p + "." for p in parents[:i]))
    node[leaf] = value


def _seq(items):
    from ruamel.yaml.comments import CommentedSeq

    seq = CommentedSeq(items)
    seq.fa.set_flow_style()
    return seq


def _typed(p: definition.Parameter, value):
    """``value`` of a problem's ``ros2:`` key as ROS 2 reads the parameter's type: doubles as floats, strings quoted."""
    from ruamel.yaml.scalarstring import DoubleQuotedScalarString

    base = p.type.removesuffix("_array")

    def one(v):
        if base == "double" and isinstance(v, (int, float)) and not isinstance(v, bool):
            return _Float(v)
        return DoubleQuotedScalarString(v) if base == "string" and isinstance(v, str) else v

    if p.type.endswith("_array"):
        return _seq([one(v) for v in value]) if isinstance(value, list) else value
    return one(value)


def _flat(mapping, prefix: str = ""):
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and name not in definition.BY_NAME:
            yield from _flat(value, name + ".")
        else:
            yield name, value


def check_robot_keys(mapping) -> list[str]:
    """What is wrong with a problem's ``ros2:`` section of robot keys (empty: nothing), one line each.

    A key must be a parameter of admittance_controller's definition that no design
    sets, of its type, size and bounds (integers are taken for doubles).
    """
    if not mapping:
        return []
    out = []
    for name, value in _flat(mapping):
        p = definition.BY_NAME.get(name)
        if name in definition.DESIGN_KEYS:
            out.append(f"ros2.{name}: comes from the design, not the robot; remove it from ros2:")
        elif p is None:
            out.append(
                f"ros2.{name}: is not a parameter of admittance_controller (ros2_controllers {definition.COMMIT[:7]}); "
                "check its spelling (docs/ros2.md lists the robot's keys)"
            )
        else:
            out += [f"ros2.{i.text}" for i in definition.check_value(p, _typed(p, value))]
    return out


def check_problem(problem) -> list[str]:
    """What keeps a problem's ROS 2 file from being written, found before its synthesis (empty: nothing), one line each.

    The ``ros2:`` section (:func:`check_robot_keys`), and for ``law: admittance_controller``
    a ``runtime.sample_time`` [s] whose rate is a whole number of Hz.
    """
    out = check_robot_keys(problem.ros2_keys)
    law = getattr(problem, "law", None)
    ts = float(problem.runtime.sample_time)
    if str(getattr(law, "value", law)) == STOCK_LAW and not _rate(ts)[1]:
        lo, hi = _round_rates(1.0 / ts)
        out.append(
            f"runtime.sample_time: {ts!r} s is {1.0 / ts:.6g} Hz, not a whole number of Hz, which ros2_control's "
            "update_rate needs for law: admittance_controller; give 1/N s, "
            f"e.g. {1.0 / lo!r} ({lo} Hz) or {1.0 / hi!r} ({hi} Hz)"
        )
    return out


def _load_theirs(y, theirs: str | Path):
    from ruamel.yaml.comments import CommentedMap
    from ruamel.yaml.error import YAMLError

    path = Path(theirs)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DesignError(
            f"--ros2-params {path}: cannot be read ({getattr(exc, 'strerror', None) or exc}); give your ros2_control "
            "parameter file"
        ) from None
    try:
        doc = y.load(text)
    except YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise DesignError(
            f"--ros2-params {path}: is not YAML ({getattr(exc, 'problem', None) or 'unreadable'}{at}); fix the file"
        ) from None
    if doc is None:
        doc = CommentedMap()
    if not isinstance(doc, dict):
        raise DesignError(
            f"--ros2-params {path}: is a {'list' if isinstance(doc, list) else 'single value'}, not a mapping; give a "
            "ros2_control parameter file"
        )
    return doc


def _design(data: dict) -> tuple[float, float, float, float]:
    adm = data.get("admittance")
    if not isinstance(adm, dict):
        raise DesignError(
            "controller.json has law: admittance_controller but no admittance section; write it again with synth run"
        )
    try:
        m, zeta, k, c = (float(adm[key]) for key in ("mass", "damping_ratio", "stiffness", "filter_coefficient"))
    except (KeyError, TypeError, ValueError):
        raise DesignError(
            "controller.json admittance needs numbers mass, damping_ratio, stiffness and filter_coefficient; write "
            "it again with synth run"
        ) from None
    if not 0.0 < c <= 1.0:
        raise DesignError(
            f"controller.json admittance.filter_coefficient {c!r} is not in (0, 1]; write it again with synth run"
        )
    if adm.get("damping") is not None and not math.isclose(
        2.0 * zeta * math.sqrt(m * k), float(adm["damping"]), rel_tol=1e-9, abs_tol=0.0
    ):
        raise DesignError(
            "controller.json admittance.damping is not 2 damping_ratio sqrt(mass stiffness); the file was changed by "
            "hand: write it again"
        )
    return m, zeta, k, c


def _six(params, key: str, value: float, index: int, *, keep: bool) -> list[float]:
    try:
        old = definition.lookup(params, key)
    except KeyError:
        old = None
    ok = keep and isinstance(old, list) and len(old) == 6 and all(isinstance(v, float) for v in old)
    values = [float(v) for v in old] if ok else [value] * 6
    values[index] = value
    return values


def _stock_file(data: dict, axis: str, stamp: str, theirs: str | Path | None, rate: int) -> str:
    """The stock controller's file: ``theirs`` (or the skeleton) with the robot's and the design's keys merged in."""
    y = _yaml()
    doc = y.load(_SKELETON) if theirs is None else _load_theirs(y, theirs)
    where = "the ROS 2 file: " if theirs is None else f"--ros2-params {theirs}: "
    name = _controller_name(doc, where.rstrip(": "))
    cm = _node(_node(doc, "controller_manager", where), "ros__parameters", where + "controller_manager.")
    cm["update_rate"] = rate
    entry = _node(cm, name.lstrip("/"), where + "controller_manager.ros__parameters.")
    entry["type"] = definition.PLUGIN_TYPE
    params = _node(_node(doc, name, where), "ros__parameters", f"{where}{name}.")
    robot = (data.get("problem") or {}).get("ros2") or {}
    bad = check_robot_keys(robot)
    if bad:
        raise DesignError(f"problem {bad[0]}")
    for key, value in _flat(robot):
        _set(params, key, _typed(definition.BY_NAME[key], value), where)
    _fill_empty(params, where)
    _set_design(params, data, axis, stamp, rate, where)
    _refuse_bad(params, stamp, theirs)
    buf = io.StringIO()
    y.dump(doc, buf)
    return "\n".join(_stock_header(data, axis, stamp, rate, theirs, params)) + "\n" + buf.getvalue()


def _fill_empty(params, where: str) -> None:
    """Every robot key the file does not give, written empty: the controller refuses to load until it is filled."""
    for key in definition.ROBOT_KEYS:
        try:
            definition.lookup(params, key)
        except KeyError:
            _set(params, key, _seq([]) if definition.BY_NAME[key].type.endswith("_array") else "", where)


def _set_design(params, data: dict, axis: str, stamp: str, rate: int, where: str) -> None:
    m, zeta, k, c = _design(data)
    i = AXES.index(axis)
    keep = not stamp
    mass = _six(params, "admittance.mass", m, i, keep=keep)
    if stamp:  # NOT VERIFIED: the definition's bounds (mass >= 1e-4 kg) refuse 0.0, so the file does not load
        mass = [m if j == i else 0.0 for j in range(6)]
    values = {
        "update_rate": rate,
        "ft_sensor.filter_coefficient": _Float(c),
        "admittance.selected_axes": _seq([j == i for j in range(6)]),
        "admittance.mass": _seq([_Float(v) for v in mass]),
        "admittance.damping_ratio": _seq(
            [_Float(v) for v in _six(params, "admittance.damping_ratio", zeta, i, keep=keep)]
        ),
        "admittance.stiffness": _seq([_Float(v) for v in _six(params, "admittance.stiffness", k, i, keep=keep)]),
        "admittance.joint_damping": _Float(0.0),
    }
    for key, value in values.items():
        _set(params, key, value, where)


def _refuse_bad(params, stamp: str, theirs) -> None:
    """A designed value the controller's bounds reject, or a robot key of the wrong type, size or bounds: the reason."""
    for issue in definition.issues(params):
        if issue.kind in ("missing", "empty", "unknown"):
            continue
        if issue.name in definition.DESIGN_KEYS:
            if stamp and issue.name == "admittance.mass":
                continue
            raise DesignError(f"the design's {issue.text}; admittance_controller refuses it: design within its bounds")
        source = f"--ros2-params {theirs}" if theirs is not None else "the problem's ros2: section"
        raise DesignError(f"{source}: {issue.text}; admittance_controller refuses it: fix the robot's key")


def _sampling(data: dict) -> dict:
    """Sample time [s] and delay [samples]: the ``discrete`` section, or for the stock law (which has none)
    ``problem.runtime``."""
    disc = data.get("discrete")
    if isinstance(disc, dict) and disc:
        return disc
    if data.get("law") == "admittance_controller":
        rt = (data.get("problem") or {}).get("runtime") or {}
        return {"sample_time": rt.get("sample_time", 1e-3), "delay_samples": rt.get("delay_samples", 1)}
    raise DesignError("the controller has no discrete section; write it with synth run or synth export --format json")


def _stock_header(data: dict, axis: str, stamp: str, rate: int, theirs, params) -> list[str]:
    m, zeta, k, c = _design(data)
    disc = _sampling(data)
    name = str(data["problem"].get("name", ""))
    unfilled = [
        i.name for i in definition.issues(params) if i.kind in ("missing", "empty") and i.name in definition.ROBOT_KEYS
    ]
    robot = (["the problem's ros2: section"] if data["problem"].get("ros2") else []) + (
        [f"{Path(theirs).name} (--ros2-params), merged with its comments kept"] if theirs is not None else []
    )
    lines = [
        "# ROS 2 parameters exported by synth for problem: "
        f"{_comment(name)} (status {_comment(data.get('status', ''))})",
        *(
            [
                f"# {_comment(stamp)}",
                "# admittance.mass is 0.0 on every axis but the contact axis, which admittance_controller refuses",
                "# (mass >= 1e-4): this file does not load. Do not run the design: it does not meet its problem's "
                "criteria.",
            ]
            if stamp
            else []
        ),
        "#",
        f"# ros2_control's stock admittance_controller (ros2_controllers {definition.COMMIT[:7]}) running the design",
        f"# as designed (law: admittance_controller). Contact axis {axis} (index {AXES.index(axis)}), the only "
        "selected axis:",
        f"#   admittance.mass {ros2_float(m)} kg, damping_ratio {ros2_float(zeta)} "
        f"(damping {ros2_float(2.0 * zeta * math.sqrt(m * k))} N s/m),",
        f"#   stiffness {ros2_float(k)} N/m, ft_sensor.filter_coefficient {ros2_float(c)}, admittance.joint_damping "
        "0.0,",
        f"#   update_rate {rate} Hz = 1/Ts (Ts = {ros2_float(float(disc['sample_time']))} s) for the controller "
        "manager and the controller.",
        f"# The design assumes the robot's position loop tracks the command after {int(disc['delay_samples'])} "
        "sample(s) of delay.",
        "# The other axes are not driven by the wrench; they hold their reference with the impedance at their",
        "# index (the contact axis' where the file gave none): set them for your task.",
        "# The robot's keys: " + (" and ".join(robot) if robot else "none given") + ".",
        *(
            [
                "# Written empty, so admittance_controller refuses to load until you give them:",
                *[f"#   {n}" for n in unfilled],
            ]
            if unfilled
            else []
        ),
        "#",
        f"# Sign of the measured force: {_comment(SIGN_TEXT)}",
        f"# {_comment(SIGN_CHECK)}",
    ]
    return lines


def ros2_notes(data: dict, text: str, *, theirs: str | Path | None = None) -> list[str]:
    """What the user must know about the ROS 2 file ``text`` written for ``data``, one line each (often none).

    A seed-law design: one note, only when robot keys were given (the problem's
    ``ros2:`` section or ``theirs``), since the user then expects a stock-controller file
    and does not get one; otherwise the file's header says it, once. A stock-law design:
    the robot keys left empty, names the definition does not know, and a controller
    manager rate changed from the one in ``theirs``.
    """
    from synth.export.c_code import c_identifier

    file = f"{c_identifier(str(data['problem'].get('name', '')))}_ros2.yaml"
    ok, _ = expressible(data)
    if not ok:
        if not (data["problem"].get("ros2") or theirs is not None):
            return []
        return [
            f"ros2: {file} has no admittance_controller parameters: the stock controller does not run this seed-law "
            "design; "
            "run it with the C/C++ controller (synth export --format c or cpp), or design for the stock controller "
            "with "
            "law: admittance_controller (the robot's keys were not used)"
        ]
    doc = read_parameters(text)
    name, params = controller_parameters(doc)
    found = definition.issues(params)
    notes = []
    unfilled = [i.name for i in found if i.kind in ("missing", "empty") and i.name in definition.ROBOT_KEYS]
    if unfilled:
        notes.append(
            f"ros2: fill your robot's keys in {file} (written empty, so admittance_controller refuses to load): "
            f"{', '.join(unfilled)}; give them in the problem's ros2: section or with synth export --ros2-params "
            "YOUR.yaml"
        )
    unknown = [i.name for i in found if i.kind == "unknown"]
    if unknown:
        notes.append(
            f"ros2: {name} has keys admittance_controller's definition does "
            f"not have (left as they are): {', '.join(unknown)}"
        )
    if theirs is not None:
        before = (
            ((read_parameters(Path(theirs).read_text(encoding="utf-8")) or {}).get("controller_manager") or {}).get(
                "ros__parameters"
            )
            or {}
        ).get("update_rate")
        after = doc["controller_manager"]["ros__parameters"]["update_rate"]
        if before is not None and before != after:
            notes.append(
                f"ros2: controller_manager.update_rate is {after} Hz (1/Ts of the design), not {before} Hz as in "
                f"{Path(theirs).name}: "
                "every controller of that manager runs at the new rate"
            )
    return notes


def write_ros2(
    data: dict, out_dir: str | Path, *, ident: str, axis: str = "z", stamp: str = "", theirs: str | Path | None = None
) -> Ros2Export:
    """Write ``<ident>_ros2.yaml`` into ``out_dir`` atomically (:func:`ros2_parameters`)."""
    text, ok, reasons, rate, exact = ros2_parameters(data, axis=axis, stamp=stamp, theirs=theirs)
    path = write_text_atomic(Path(out_dir) / f"{ident}_ros2.yaml", text)
    return Ros2Export(path, ok, reasons, rate, exact)
