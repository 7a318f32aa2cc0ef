"""ROS 2 parameter file: ros2_control's ``admittance_controller`` and the exported filters.

``admittance_controller`` renders a target impedance ``M a + D v + K x = F`` per
Cartesian axis from ``admittance.mass`` [kg], ``admittance.damping_ratio``
(``zeta = D / (2 sqrt(M K))``) and ``admittance.stiffness`` [N/m]. The design's
desired impedance ``m_d s^2 + b_d s + k_d`` maps onto the contact axis exactly; the
filter ``Q`` does not: where ``Q != 1`` (so ``G_f`` or the force feed-forward is of
higher order than the admittance the controller renders) the file says so, in a
comment and in the key ``synth_controller.expressible_as_admittance``, and gives the
sampled blocks as ``filters/TransferFunctionFilterDouble`` parameter blocks (``a``
denominator, ``b`` numerator, ascending powers of ``z^-1``; one filter per
second-order section, chained) for a custom controller that runs the exported law.

A law whose mass is a runtime input (``discrete.mass_input``) cannot be rendered by
admittance_controller, whose ``admittance.mass`` is the rendered (desired) mass
``m_d``, not the arm's: its law per unit mass goes under ``synth_controller``
(``mass_input``), with the nominal mass, the range of masses the design was verified
for and how a custom controller reads the mass of the current pose.

Floats are written with a decimal point (``1.0``, ``1.0e-05``), as ROS 2 parameter
files need for ``double`` parameters; ``update_rate`` [Hz] is an integer.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.atomic import write_text_atomic
from synth.errors import DesignError
from synth.export.c_code import SIGN_CHECK, SIGN_TEXT

__all__ = ["AXES", "Ros2Export", "ros2_float", "ros2_parameters", "write_ros2", "expressible", "merge_into"]

#: Cartesian axes of admittance_controller, in its order.
AXES = ("x", "y", "z", "rx", "ry", "rz")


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
    """What :func:`write_ros2` wrote: the path, whether the design fits admittance_controller, and why not."""

    path: Path
    expressible: bool
    reasons: tuple[str, ...]
    update_rate: int
    rate_exact: bool


def expressible(data: dict) -> tuple[bool, tuple[str, ...]]:
    """Whether admittance_controller can render the design of ``controller.json`` content, and why not."""
    filt = data.get("filter") or {}
    num, den = list(filt.get("num", [1.0])), list(filt.get("den", [1.0]))
    reasons = []
    if not (len(num) == len(den) and np.allclose(num, den, rtol=1e-12, atol=0.0)):
        kind = "G_f" if data["problem"]["scheme"] == "position" else "the force feed-forward (m/m_d)/Q - 1"
        reasons.append(
            f"the filter Q(s) is not 1 (numerator degree {len(num) - 1}, denominator degree {len(den) - 1}), "
            f"so {kind} is of higher order than the admittance M s^2 + D s + K that admittance_controller renders"
        )
    return (not reasons), tuple(reasons)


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


def ros2_parameters(data: dict, *, axis: str = "z", stamp: str = "") -> tuple[str, bool, tuple[str, ...], int, bool]:
    """The parameter file text for ``controller.json`` content with a ``discrete`` section.

    Parameters
    ----------
    data : dict
        ``controller.json`` content.
    axis : {"x", "y", "z"}
        The Cartesian axis of the contact normal.
    stamp : str
        For a design that is not verified: the NOT VERIFIED line, written at the top.

    Returns
    -------
    (text, expressible, reasons, update_rate, rate_exact)
    """
    if axis not in AXES[:3]:
        raise DesignError(f"contact axis {axis!r} is not one of x, y, z; give --axis x, y or z")
    disc = data.get("discrete")
    if not disc:
        raise DesignError("the controller has no discrete section; write it with synth run or synth export --format json")
    prob = data["problem"]
    des = prob["desired"]
    md, bd, kd = float(des["mass"]), float(des["damping"]), float(des["stiffness"])
    ts = float(disc["sample_time"])
    rate = 1.0 / ts
    update_rate = max(1, int(round(rate)))
    rate_exact = abs(update_rate - rate) <= 1e-9 * rate
    ok, reasons = expressible(data)
    coeff = float((disc.get("force_filter") or {}).get("coefficient", 1.0))
    name = str(prob.get("name", ""))
    impedance = f"m_d s^2 + b_d s + k_d = {md:g} s^2 + {bd:g} s + {kd:g}"
    lines = [
        *_header(data, name, stamp, ok, reasons, impedance),
        *_admittance_block(axis, rate, ts, update_rate, rate_exact, coeff, (md, bd, kd)),
        *_mass_comment(disc),
        "",
        *_synth_block(data, name, stamp, ok, reasons, coeff, axis),
    ]
    return "\n".join(lines) + "\n", ok, reasons, update_rate, rate_exact


def _header(data: dict, name: str, stamp: str, ok: bool, reasons: tuple[str, ...], impedance: str) -> list[str]:
    """The comment lines at the top: problem, status, the force's sign and whether admittance_controller can run the design."""
    lines = [
        f"# ROS 2 parameters exported by synth for problem: {_comment(name)} (status {_comment(data.get('status', ''))})",
        *([f"# {_comment(stamp)}", "# Do not run this on a robot: the design does not meet its problem's criteria."] if stamp else []),
        "#",
        f"# Sign of the measured force: {_comment(SIGN_TEXT)}",
        f"# {_comment(SIGN_CHECK)}",
        "#",
    ]
    if ok:
        return lines + [
            "# admittance_controller below renders the design's desired impedance",
            f"# {impedance} on the contact axis; the design has Q = 1.",
        ]
    return lines + [
        "# NOT EXPRESSIBLE as ros2_control's admittance_controller:",
        *[f"#   {_comment(r)}." for r in reasons],
        "# The admittance_controller block below renders only the desired impedance",
        f"# {impedance}, without Q: the robustness certificate",
        "# of controller.json does not hold for it. To run the design, use a custom controller",
        "# with the filter chains under synth_controller (filters/TransferFunctionFilterDouble).",
    ]


def _admittance_block(axis: str, rate: float, ts: float, update_rate: int, rate_exact: bool, coeff: float, impedance: tuple[float, float, float]) -> list[str]:
    """The ``admittance_controller`` parameters: update rate [Hz], the sensor's smoothing, the desired impedance on the contact axis."""
    md, bd, kd = impedance
    zeta = bd / (2.0 * math.sqrt(md * kd))
    i = AXES.index(axis)
    sel = ", ".join("true" if j == i else "false" for j in range(6))
    return [
        "# admittance_controller closes its own position loop through the robot; the designed servo",
        "# (kp, kd under synth_controller) and the flexible base are not part of its parameters.",
        f"# Contact axis: {axis} (index {i}), the only selected axis; the other axes carry the",
        "# contact-axis values, set them for your task.",
        f"# update_rate [Hz] = 1/sample_time = {rate:.12g}"
        + ("" if rate_exact else f", rounded to {update_rate}: the exported filters assume {ts!r} s"),
        "admittance_controller:",
        "  ros__parameters:",
        f"    update_rate: {update_rate}",
        "    ft_sensor:",
        "      # exponential smoothing of the wrench, f[k] = f[k-1] + c (F_e[k] - f[k-1]): "
        + (f"runtime.force_filter of the problem, c = {coeff!r}, which the design accounts for" if coeff != 1.0
           else "1.0 passes the force through, as the design assumes (its problem sets no runtime.force_filter; the default 0.05 would add a lag the design does not know)"),
        f"      filter_coefficient: {ros2_float(coeff)}",
        "    admittance:",
        "      # no joint damping: the design's impedance holds all the damping it assumes (the default 5.0 would add damping outside the model)",
        "      joint_damping: 0.0",
        f"      selected_axes: [{sel}]",
        f"      mass: {_floats([md] * 6)}",
        f"      damping_ratio: {_floats([zeta] * 6)}",
        f"      stiffness: {_floats([kd] * 6)}",
    ]


def _mass_comment(disc: dict) -> list[str]:
    """Comment lines on the arm's mass, for a law that takes it as a runtime input (none otherwise)."""
    free = disc.get("mass_input")
    if not free:
        return []
    lo, hi = free["mass_range"]
    return [
        "      # admittance.mass is the rendered mass m_d, not the arm's. This design's law takes the arm's",
        "      # mass along the contact normal as a runtime input (manipulator.law_mass: pose), which",
        "      # admittance_controller has no parameter for: the mass must be updated every sample from the",
        "      # current pose q, m = 1/(n^T J(q) M(q)^-1 J(q)^T n) (tangential directions free;",
        "      # n^T (J(q) M(q)^-1 J(q)^T)^-1 n when held), M the joint-space inertia, J the translational tip",
        f"      # Jacobian, n the contact normal, within [{ros2_float(lo)}, {ros2_float(hi)}] kg. A custom controller",
        f"      # runs synth_controller.mass_input; its nominal mass is {ros2_float(free['nominal_mass'])} kg.",
    ]


def _mass_block(disc: dict) -> list[str]:
    """The ``mass_input`` parameters: the law per unit mass and the masses it may use, for a custom controller."""
    free = disc.get("mass_input")
    if not free:
        return []
    return [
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


def _synth_block(data: dict, name: str, stamp: str, ok: bool, reasons: tuple[str, ...], coeff: float, axis: str) -> list[str]:
    """The ``synth_controller`` parameters: the exported sampled law's settings and its filter chains, for a custom controller."""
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


def write_ros2(data: dict, out_dir: str | Path, *, ident: str, axis: str = "z", stamp: str = "") -> Ros2Export:
    """Write ``<ident>_ros2.yaml`` into ``out_dir`` atomically."""
    text, ok, reasons, rate, exact = ros2_parameters(data, axis=axis, stamp=stamp)
    path = write_text_atomic(Path(out_dir) / f"{ident}_ros2.yaml", text)
    return Ros2Export(path, ok, reasons, rate, exact)


def _merged(base: dict, extra: dict) -> dict:
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def merge_into(example: dict, fragment: dict, *, controller: str = "admittance_controller") -> dict:
    """A ros2_control parameter file with the generated fragment merged in (neither argument is changed).

    Parameters
    ----------
    example : dict
        A full parameter file, as loaded by ``yaml.safe_load`` (e.g.
        ``examples/ros2/admittance_controller.yaml``): the ``controller_manager`` entry
        and the controller's required keys (joints, interfaces, kinematics, frames).
    fragment : dict
        ``<name>_ros2.yaml`` as loaded by ``yaml.safe_load``.
    controller : str
        The controller's name in ``example``; the fragment's ``admittance_controller``
        block goes there.

    Returns
    -------
    dict
        ``example`` with the fragment's ``admittance_controller`` keys merged into
        ``controller`` (mappings merged, lists and values replaced), its other blocks
        (``synth_controller``) merged in as they are, and
        ``controller_manager.ros__parameters.update_rate`` [Hz] set to the fragment's
        ``update_rate``, the rate the design's filters assume.

    Raises
    ------
    DesignError
        When ``fragment`` is not a parameter file written by synth, or ``example`` is not a mapping.
    """
    params = (fragment.get("admittance_controller") or {}).get("ros__parameters") if isinstance(fragment, dict) else None
    if not isinstance(params, dict) or "update_rate" not in params:
        raise DesignError("the fragment has no admittance_controller.ros__parameters.update_rate; give the <name>_ros2.yaml synth wrote")
    if not isinstance(example, dict):
        raise DesignError("the example parameter file is not a YAML mapping; give a ros2_control parameter file")
    blocks = {(controller if name == "admittance_controller" else name): block for name, block in fragment.items()}
    manager = {"controller_manager": {"ros__parameters": {"update_rate": params["update_rate"]}}}
    return _merged(_merged(example, blocks), manager)
