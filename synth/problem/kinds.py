"""The choices a problem makes, as str-valued enums.

Each member is also the string the YAML file and controller.json carry, so
``Scheme.FORCE == "force"`` holds, ``json.dumps`` writes ``"force"`` and an
f-string shows ``force``.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["Scheme", "Phase", "Environment", "Structure", "Method"]


class _Choice(str, Enum):
    """A str-valued enum that prints as its value (``str`` and ``format`` alike)."""

    def __str__(self) -> str:
        return str(self.value)

    def __format__(self, spec: str) -> str:
        return format(str(self.value), spec)

    def __repr__(self) -> str:
        return repr(str(self.value))

    def __hash__(self) -> int:  # hash as the string it equals, so sets and dict keys of plain strings find it
        return hash(str(self.value))


class Scheme(_Choice):
    """Which impedance law the controller runs (docs/theory.md section 2)."""

    POSITION = "position"
    FORCE = "force"


class Phase(_Choice):
    """Whether the base's phase is trusted (docs/theory.md sections 3 and 4)."""

    UNKNOWN = "unknown"
    KNOWN = "known"


class Environment(_Choice):
    """The environments contact must be stable with: rigid walls, or every passive one."""

    RIGID = "rigid"
    PASSIVE = "passive"


class Structure(_Choice):
    """The built-in structures of the filter ``Q(s)``; their rules are in :mod:`synth.problem.section_kinds`."""

    LAG = "lag"
    LEAD_LAG = "lead_lag"
    NOTCH = "notch"
    RATIONAL = "rational"
    NONE = "none"


class Method(_Choice):
    """How the force path is discretised: bilinear (Tustin) or zero-order hold."""

    TUSTIN = "tustin"
    ZOH = "zoh"
