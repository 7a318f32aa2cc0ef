"""What a URDF says about masses and geometry, checked before and after Pinocchio reads it.

urdfdom, the parser behind ``pinocchio.buildModelFromUrdf``, does not refuse a link whose
``<mass value="nan"/>`` or ``<inertia ixx="inf" .../>`` it cannot parse: it prints "Could not
parse inertial element" and builds the link without mass. A design for that lighter arm is
not a design for the real one. So every number the file gives (masses [kg], inertias
[kg m^2], origins [m, rad], axes, joint limits) is read here first and must be finite and
physical, and after the build the model must carry every kilogram the file lists.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from synth.errors import ProblemError

__all__ = ["check_urdf_numbers", "check_masses_kept"]

_FIX = "give every <inertial> a finite mass >= 0 kg and a physical inertia, and finite origins, axes and limits"
#: attributes holding numbers, by element tag
_NUMERIC = {
    "origin": ("xyz", "rpy"),
    "axis": ("xyz",),
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "limit": ("lower", "upper", "effort", "velocity"),
}


#: attributes holding three numbers; every other numeric attribute holds one
_TRIPLES = ("xyz", "rpy")


def _numbers(text: str, where: str, count: int = 1) -> list[float]:
    try:
        values = [float(part) for part in text.split()]
    except ValueError:
        raise ProblemError("arm.urdf", f"{where} is {text!r}, not a number", _FIX) from None
    if len(values) != count:
        raise ProblemError("arm.urdf", f"{where} is {text!r}, not {count} number{'s' if count > 1 else ''}", _FIX)
    if not all(math.isfinite(v) for v in values):
        raise ProblemError("arm.urdf", f"{where} is {text!r}, not a finite number", _FIX)
    return values


def _inertia_is_physical(values: dict[str, float]) -> bool:
    i = np.array(
        [
            [values.get("ixx", 0.0), values.get("ixy", 0.0), values.get("ixz", 0.0)],
            [values.get("ixy", 0.0), values.get("iyy", 0.0), values.get("iyz", 0.0)],
            [values.get("ixz", 0.0), values.get("iyz", 0.0), values.get("izz", 0.0)],
        ]
    )
    principal = np.linalg.eigvalsh(i)
    scale = max(1e-300, float(np.max(np.abs(principal))))
    a, b, c = principal
    # positive semi-definite, and each principal moment at most the sum of the other two
    return bool(principal[0] >= -1e-9 * scale and a + b >= c * (1 - 1e-9) - 1e-12 * scale)


def check_urdf_numbers(path: Path) -> float:
    """Check every number of the URDF at ``path``; return the total mass [kg] its links list.

    Raises
    ------
    ProblemError
        ``arm.urdf``: the file is not XML, or a number is missing its value, not finite,
        a negative mass or an inertia no rigid body has.
    """
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ProblemError("arm.urdf", f"{str(path)!r} cannot be read as XML ({exc})", "fix the URDF") from None
    total = 0.0
    for link in root.iter("link"):
        name = link.get("name", "?")
        for element in link.iter():
            for attr in _NUMERIC.get(element.tag, ()):
                if element.get(attr) is not None:
                    _numbers(
                        element.get(attr, ""), f"link {name!r}: <{element.tag} {attr}>", 3 if attr in _TRIPLES else 1
                    )
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = inertial.find("mass")
        if mass is None or mass.get("value") is None:
            raise ProblemError("arm.urdf", f"link {name!r}: <inertial> has no <mass value>", _FIX)
        (m,) = _numbers(mass.get("value", ""), f"link {name!r}: <mass value>")
        if m < 0:
            raise ProblemError("arm.urdf", f"link {name!r}: mass {m:g} kg is negative", _FIX)
        inertia = inertial.find("inertia")
        if inertia is not None:
            values = {
                k: _numbers(v, f"link {name!r}: <inertia {k}>")[0]
                for k, v in inertia.attrib.items()
                if k in _NUMERIC["inertia"]
            }
            if not _inertia_is_physical(values):
                raise ProblemError("arm.urdf", f"link {name!r}: the inertia {values} is not that of a rigid body", _FIX)
        total += m
    for joint in root.iter("joint"):
        name = joint.get("name", "?")
        for element in joint:
            for attr in _NUMERIC.get(element.tag, ()):
                if element.get(attr) is not None:
                    _numbers(
                        element.get(attr, ""), f"joint {name!r}: <{element.tag} {attr}>", 3 if attr in _TRIPLES else 1
                    )
    return total


def check_masses_kept(model: Any, listed: float, path: Path) -> None:
    """Check that the Pinocchio ``model`` built from ``path`` carries the ``listed`` mass [kg] with finite inertias.

    Raises
    ------
    ProblemError
        ``arm.urdf``: the parser dropped an inertial element (the model is lighter than
        the file), or left a non-finite inertia.
    """
    masses = [float(inertia.mass) for inertia in model.inertias]
    if not all(
        math.isfinite(v) for inertia in model.inertias for v in np.asarray(inertia.toDynamicParameters()).ravel()
    ):
        raise ProblemError("arm.urdf", f"{path.name}: the model read has a non-finite inertia", _FIX)
    kept = sum(masses)
    if abs(kept - listed) > 1e-9 * max(1.0, listed):
        raise ProblemError(
            "arm.urdf",
            f"{path.name} lists {listed:.6g} kg of links but the model read "
            f"carries {kept:.6g} kg (an element was dropped)",
            _FIX,
        )
