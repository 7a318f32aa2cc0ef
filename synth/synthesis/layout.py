"""The optimiser's variables: the servo part and the filter parameters, in log coordinates.

A point ``x`` of the NLP is ``(log alpha)`` or ``(log kp, log kd)`` (none for the
force scheme), then the filter structure's parameters (time constants [s],
natural frequencies [rad/s], damping ratios), each as its logarithm; a fixed
quantity has equal bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.errors import DesignError
from synth.model.design import Design
from synth.model.filters import FilterStructure, structure_of
from synth.model.plant import Plant, servo_gains
from synth.problem.kinds import Scheme
from synth.problem.section_kinds import FirstOrder
from synth.problem.spec import Problem

__all__ = ["Layout", "layout_of", "design_from_x", "x_of_design", "snap_to_structure"]


@dataclass(frozen=True)
class Layout:
    """The optimiser's variables (log coordinates): servo part, then filter parameters.

    ``servo`` is ``none`` (force scheme), ``alpha`` (log alpha) or ``gains``
    (log kp, log kd); a fixed quantity has equal bounds.
    """

    servo: str
    servo_lb: tuple[float, ...]
    servo_ub: tuple[float, ...]
    filt: FilterStructure
    servo_fixed: tuple[float | None, ...] = ()

    @property
    def n_servo(self) -> int:
        return len(self.servo_lb)

    @property
    def n(self) -> int:
        return self.n_servo + self.filt.n_params

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lb, ub = self.filt.bounds()
        return np.r_[self.servo_lb, lb], np.r_[self.servo_ub, ub]

    def gains(self, plant: Plant, x):
        """``(kp, kd, alpha)`` at ``x`` (rows of NumPy arrays allowed)."""
        v = [np.exp(x[i]) if fixed is None else fixed for i, fixed in enumerate(self.servo_fixed)]
        if self.servo == "alpha":
            kp, kd = servo_gains(plant, v[0])
            return kp, kd, v[0]
        if self.servo == "gains":
            return v[0], v[1], None
        return 0.0, 0.0, None


def layout_of(problem: Problem, plant: Plant | None = None) -> Layout:
    """The variable layout of ``problem``."""
    filt = structure_of(problem.filter)
    sv = problem.servo
    if problem.scheme == Scheme.FORCE:
        return Layout("none", (), (), filt)
    ranges = (sv.alpha,) if sv.alpha is not None else (sv.kp, sv.kd)
    return Layout(
        "alpha" if sv.alpha is not None else "gains",
        tuple(math.log(r.min) for r in ranges),
        tuple(math.log(r.max) for r in ranges),
        filt,
        tuple(r.min if r.fixed else None for r in ranges),
    )


def design_from_x(problem: Problem, plant: Plant, layout: Layout, x: np.ndarray) -> Design:
    """The :class:`Design` at optimiser point ``x`` (log coordinates)."""
    x = np.asarray(x, dtype=float)
    kp, kd, alpha = layout.gains(plant, x)
    xf = x[layout.n_servo :]
    return Design(
        problem.scheme,
        float(kp),
        float(kd),
        layout.filt.numeric_sections(xf),
        None if alpha is None else float(alpha),
        layout.filt.name,
        {"sections": layout.filt.describe(xf)},
    )


def snap_to_structure(layout: Layout, x: np.ndarray) -> np.ndarray:
    """``x`` with its filter part put exactly on the order conditions (``tau1 <= tau2``, ...), which a solver meets only
    to its tolerance.
    """
    return np.r_[x[: layout.n_servo], layout.filt.project(x[None, layout.n_servo :])[0]]


def x_of_design(layout: Layout, plant: Plant, design: Design) -> np.ndarray:
    """The optimiser point (log coordinates) of ``design``, a design of ``layout``'s structure (inverse of
    :func:`design_from_x`).

    Raises
    ------
    synth.errors.DesignError
        When the design's filter is not of the layout's structure.
    """
    # a design without descriptions is a cascade of first-order sections (Design.lag)
    secs = design.params.get("sections") or [
        {"type": FirstOrder.name, "tau1": n[0], "tau2": d[0]} for n, d in design.sections
    ]
    if len(secs) != layout.filt.n_sections:
        raise DesignError(
            f"design has {len(secs)} filter sections but the structure {layout.filt.name} has "
            f"{layout.filt.n_sections}; give a design of the problem's structure"
        )
    xf = []
    for kind, sec in zip(layout.filt.kinds, secs):
        if sec.get("type", FirstOrder.name) != kind.name:
            raise DesignError(
                f"design section {sec.get('type')!r} does not fit the structure {layout.filt.name} "
                f"(expects {kind.name}); give a design of the problem's structure"
            )
        xf += [math.log(float(sec[k])) for k in kind.keys]
    if layout.servo == "alpha":
        xs = [math.log(design.alpha if design.alpha is not None else design.kp / (plant.m / plant.md * plant.kd))]
    elif layout.servo == "gains":
        xs = [math.log(design.kp), math.log(design.kd)]
    else:
        xs = []
    return np.array(xs + xf)
