"""What ros2_control's stock ``admittance_controller`` accepts as parameters: the definition's facts and a checker.

Read from ros2_controllers at commit ``94e74de35f9d04f313aca8f29df66c3a76004aa7``
(``admittance_controller/src/admittance_controller_parameters.yaml``, a
generate_parameter_library definition), and from ros2_control at commit
``53b9999d19908a00403739e59b894b6d95de2f36`` for the two ``update_rate`` keys
(``controller_manager/src/controller_manager_parameters.yaml``: an ``int`` [Hz],
default 100, ``> 0``; ``controller_interface/src/controller_interface_base.cpp``:
each controller's own ``update_rate`` [Hz], an ``int`` declared with the manager's
rate as default, ``>= 0``, never above the manager's).

How a value in a parameter file is refused, which the checker reproduces:

- a parameter without a default that the file does not give: generate_parameter_library
  throws ``ParameterUninitializedException`` when the controller is initialised;
- a value of another type (``1`` where a ``double`` is declared, ROS 2 reads it as an
  integer): rclcpp throws ``InvalidParameterTypeException``;
- a ``fixed_size``, ``element_bounds`` or ``gt_eq`` validator that fails: the generated
  listener throws ``InvalidParameterValueException``;
- an empty list (``[]``): ROS 2's YAML parser gives it no type and rclcpp refuses it
  ("No parameter value set"), so the controller's node is not created;
- an empty ``kinematics.plugin_name``: ``AdmittanceRule::configure`` refuses it ("A
  differential IK plugin name was not specified"). The checker reports every empty
  required string the same way: the robot's keys have no meaningful empty value.

Units as the controller reads them: masses [kg], stiffness [N/m], damping ratio [-],
rates [Hz].
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "COMMIT",
    "ROS2_CONTROL_COMMIT",
    "PLUGIN_TYPE",
    "Parameter",
    "Issue",
    "PARAMETERS",
    "BY_NAME",
    "REQUIRED",
    "DESIGN_KEYS",
    "ROBOT_KEYS",
    "MANAGER_UPDATE_RATE",
    "check_parameters",
    "check_file",
    "check_value",
    "issues",
    "lookup",
]

#: ros2_controllers commit the table below was read at.
COMMIT = "94e74de35f9d04f313aca8f29df66c3a76004aa7"
#: ros2_control commit the ``update_rate`` facts were read at.
ROS2_CONTROL_COMMIT = "53b9999d19908a00403739e59b894b6d95de2f36"
#: The plugin name a controller manager entry gives as ``type``.
PLUGIN_TYPE = "admittance_controller/AdmittanceController"


@dataclass(frozen=True)
class Parameter:
    """One parameter: dotted name, ROS 2 type, default (``None``: must be given), array size, bounds.

    ``bounds`` bound each element of an array, ``lower`` a scalar (``value >= lower``,
    or ``> lower`` with ``strict``).
    """

    name: str
    type: str
    default: object = None
    size: int | None = None
    bounds: tuple[float, float] | None = None
    lower: float | None = None
    strict: bool = False

    @property
    def required(self) -> bool:
        """True when the parameter has no default, so a file must give it."""
        return self.default is None


def _p(name: str, kind: str, default: object = None, **rules) -> Parameter:
    return Parameter(name, kind, default, **rules)


#: Every parameter of ``admittance_controller``, and ``update_rate`` of controller_interface.
PARAMETERS: tuple[Parameter, ...] = (
    _p("update_rate", "int", "the controller manager's update_rate", lower=0.0),
    _p("joints", "string_array"),
    _p("command_joints", "string_array", ()),
    _p("command_interfaces", "string_array"),
    _p("state_interfaces", "string_array"),
    _p("chainable_command_interfaces", "string_array", ("position", "velocity")),
    _p("kinematics.plugin_name", "string"),
    _p("kinematics.plugin_package", "string"),
    _p("kinematics.base", "string"),
    _p("kinematics.tip", "string"),
    _p("kinematics.alpha", "double", 0.01),
    _p("ft_sensor.name", "string"),
    _p("ft_sensor.frame.id", "string"),
    _p("ft_sensor.filter_coefficient", "double", 0.05),
    _p("control.frame.id", "string"),
    _p("fixed_world_frame.frame.id", "string"),
    _p("gravity_compensation.frame.id", "string"),
    _p("gravity_compensation.CoG.pos", "double_array", size=3),
    _p("gravity_compensation.CoG.force", "double", 0.0),
    _p("admittance.selected_axes", "bool_array", size=6),
    _p("admittance.mass", "double_array", size=6, bounds=(0.0001, 1000000.0)),
    _p("admittance.damping_ratio", "double_array", size=6),
    _p("admittance.stiffness", "double_array", size=6, bounds=(0.0, 100000000.0)),
    _p("admittance.joint_damping", "double", 5.0, lower=0.0),
    _p("enable_parameter_update_without_reactivation", "bool", True),
)
BY_NAME = {p.name: p for p in PARAMETERS}
REQUIRED = tuple(p.name for p in PARAMETERS if p.required)
#: What a design sets (synth writes these; a robot's own keys never do).
DESIGN_KEYS = (
    "update_rate",
    "ft_sensor.filter_coefficient",
    "admittance.selected_axes",
    "admittance.mass",
    "admittance.damping_ratio",
    "admittance.stiffness",
    "admittance.joint_damping",
)
#: The robot's keys the controller needs and no design can give (13).
ROBOT_KEYS = tuple(n for n in REQUIRED if n not in DESIGN_KEYS)
#: ``controller_manager.ros__parameters.update_rate`` [Hz].
MANAGER_UPDATE_RATE = Parameter("update_rate", "int", 100, lower=0.0, strict=True)
_CONTROLLER_INTERFACE_KEYS = ("is_async", "thread_priority")  # declared by controller_interface, with defaults

_PY = {"string": str, "double": float, "bool": bool, "int": int}


@dataclass(frozen=True)
class Issue:
    """Why a parameter file would be refused: the parameter, the kind (missing, empty, unknown, type, size, bounds),
    the text."""

    name: str
    kind: str
    text: str

    def __str__(self) -> str:
        return self.text


def lookup(params: dict, dotted: str):
    """The value at ``dotted`` in the nested ``params`` mapping; ``KeyError`` when absent."""
    node = params
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(dotted)
        node = node[part]
    return node


def _leaves(node, prefix: str = ""):
    for key, value in node.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and name not in BY_NAME:
            yield from _leaves(value, name + ".")
        else:
            yield name, value


def _typed(value, kind: str) -> bool:
    base = _PY[kind.removesuffix("_array")]
    if base is bool:
        return isinstance(value, bool)
    if base is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, base) and not isinstance(value, bool)


def check_value(p: Parameter, value) -> list[Issue]:
    """What makes the controller refuse ``value`` for the parameter ``p`` (its type, emptiness, size, bounds)."""
    array = p.type.endswith("_array")
    if array and not isinstance(value, list):
        return [
            Issue(p.name, "type", f"{p.name} = {value!r} is not a list; admittance_controller declares it {p.type}")
        ]
    items = value if array else [value]
    if array and not items:
        return [
            Issue(
                p.name,
                "empty",
                f"{p.name} is an empty list, which ROS 2 cannot type: the controller refuses to load; give {p.type}"
                + (f" of {p.size} entries" if p.size else ""),
            )
        ]
    wrong = [v for v in items if not _typed(v, p.type)]
    if wrong:
        hint = " (a ROS 2 double needs a decimal point: 1.0, not 1)" if p.type.startswith("double") else ""
        return [Issue(p.name, "type", f"{p.name} = {value!r} is not of type {p.type}{hint}")]
    out = []
    if p.type == "string" and value == "" and p.required:
        out.append(
            Issue(p.name, "empty", f"{p.name} is empty: give your robot's (the controller does not run without it)")
        )
    if p.size is not None and len(items) != p.size:
        out.append(
            Issue(p.name, "size", f"{p.name} has {len(items)} entries; admittance_controller needs exactly {p.size}")
        )
    if p.bounds is not None:
        lo, hi = p.bounds
        out += [
            Issue(p.name, "bounds", f"{p.name} entry {v!r} is outside [{lo!r}, {hi!r}]")
            for v in items
            if not lo <= v <= hi
        ]
    if p.lower is not None and not (value > p.lower if p.strict else value >= p.lower):
        out.append(Issue(p.name, "bounds", f"{p.name} = {value!r} is not {'>' if p.strict else '>='} {p.lower!r}"))
    return out


def issues(params: dict) -> list[Issue]:
    """Everything in an ``admittance_controller`` ``ros__parameters`` mapping that makes the controller refuse it.

    Missing required parameters, empty required values, names the definition does not
    have, wrong types, array sizes and bounds, in the order of :data:`PARAMETERS`
    (unknown names last, sorted).
    """
    if not isinstance(params, dict):
        return [Issue("", "type", f"the ros__parameters are {type(params).__name__}, not a mapping of parameter names")]
    out = []
    for p in PARAMETERS:
        try:
            value = lookup(params, p.name)
        except KeyError:
            if p.required:
                out.append(
                    Issue(p.name, "missing", f"{p.name} is missing: admittance_controller has no default for it")
                )
            continue
        out += check_value(p, value)
    known = set(BY_NAME) | set(_CONTROLLER_INTERFACE_KEYS)
    for name, _ in sorted(_leaves(params)):
        if name not in known:
            out.append(
                Issue(
                    name,
                    "unknown",
                    f"{name} is not a parameter of admittance_controller (ros2_controllers {COMMIT[:7]})",
                )
            )
    return out


def check_parameters(params: dict) -> list[str]:
    """:func:`issues` as one line each: empty when ``admittance_controller`` loads ``params`` as they are."""
    return [i.text for i in issues(params)]


def check_file(doc) -> list[str]:
    """:func:`check_parameters` for a whole parameter file's content, with the controller manager's entry and rate.

    The file must have a ``controller_manager`` entry of type :data:`PLUGIN_TYPE` (the
    controller's name; ``admittance_controller`` when there is none, which is then
    reported), the manager's ``update_rate`` an ``int > 0`` [Hz], the controller's own
    ``update_rate``, when given, not above it, and the controller's parameters as
    :func:`check_parameters` wants them.
    """
    if not isinstance(doc, dict):
        return ["the file is not a mapping of node names"]
    cm = (
        (doc.get("controller_manager") or {}).get("ros__parameters")
        if isinstance(doc.get("controller_manager"), dict)
        else None
    )
    cm = cm if isinstance(cm, dict) else {}
    names = [k for k, v in cm.items() if isinstance(v, dict) and v.get("type") == PLUGIN_TYPE]
    out = [] if len(names) == 1 else [f"the controller manager has {len(names)} entries of type {PLUGIN_TYPE}, not one"]
    name = names[0] if names else "admittance_controller"
    rate = cm.get("update_rate", MANAGER_UPDATE_RATE.default)
    out += [f"controller_manager.{i.text}" for i in check_value(MANAGER_UPDATE_RATE, rate)]
    node = doc.get(name) if isinstance(doc.get(name), dict) else {}
    params = node.get("ros__parameters")
    if not isinstance(params, dict):
        return out + [f"{name}.ros__parameters is missing"]
    own = params.get("update_rate")
    if isinstance(own, int) and isinstance(rate, int) and 0 < rate < own:
        out.append(f"{name}.update_rate {own} Hz is above the controller manager's {rate} Hz")
    return out + check_parameters(params)
