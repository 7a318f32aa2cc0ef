"""The Python reference runtime of the stock admittance_controller's update along the contact axis.

For a robot that runs the stock law without ROS 2 (or to replay what the ROS 2 controller
computes). Each sample ``k`` (period ``Ts`` [s]) it reads the measured contact force
``f_e`` [N] and the measured displacement ``x`` [m] of the tool from its reference
(relative to the robot's base) and returns the offset ``p`` [m] and velocity ``v`` [m/s]
to add to the reference the robot's position loop tracks, operation for operation as
ros2_controllers' ``AdmittanceRule`` does it (:mod:`synth.model.stock_law`)::

    f = c f_e + (1 - c) f                       exponentialSmoothing
    a = M_inv (f - D v - K x)                   M_inv = 1/M, D = zeta 2 sqrt(M K)
    v = v + a Ts
    p = p + v Ts

in plain double-precision Python floats, as the exported C code (:mod:`synth.export.stock_c`)
does, so the two agree to the bit. Sign of ``f_e``: as the seed runtime's
(:mod:`synth.export.runtime`), the environment's force on the tool along ``X``.

Fail-safe: a sample with a non-finite input, or whose state would not be finite, changes
nothing: the runtime returns the last good ``(p, v)``, sets :attr:`StockController.fault`
and keeps returning them until :meth:`StockController.reset`.

Terms: *seed*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from pathlib import Path

from synth.controller.file import load_controller
from synth.errors import DesignError
from synth.export.runtime import FAULT_INPUT, FAULT_NUMERIC, limit_command
from synth.model.stock_law import LAW, StockDesign

__all__ = ["StockController", "StockServo"]


class StockController:
    """The stock update of one design; :meth:`step` per sample.

    Parameters
    ----------
    mass : float
        M [kg].
    damping_ratio : float
        zeta [-].
    stiffness : float
        K [N/m].
    filter_coefficient : float
        c in (0, 1] [-].
    sample_time : float
        Ts [s].
    """

    def __init__(
        self, mass: float, damping_ratio: float, stiffness: float, filter_coefficient: float, sample_time: float
    ):
        design = StockDesign(
            mass, damping_ratio, stiffness, filter_coefficient, sample_time=sample_time, kp=0.0, kd=0.0
        )
        self.mass, self.damping_ratio, self.stiffness = design.mass, design.damping_ratio, design.stiffness
        self.coefficient, self.sample_time = design.filter_coefficient, design.sample_time
        self.damping = design.damping
        self.mass_inv = 1.0 / design.mass
        self.reset()

    @classmethod
    def from_dict(cls, data: dict) -> "StockController":
        """The runtime of a ``controller.json`` content with ``law: admittance_controller``.

        Raises
        ------
        DesignError
            When the file is of another law.
        """
        if data.get("law") != LAW:
            raise DesignError(
                f"controller: law is {data.get('law', 'seed')!r}, not {LAW}; use "
                "synth.export.runtime.Controller for the seed's law"
            )
        cf = load_controller(data)
        d = cf.design
        return cls(d.mass, d.damping_ratio, d.stiffness, d.filter_coefficient, d.sample_time)

    @classmethod
    def from_json(cls, path: str | Path) -> "StockController":
        """:meth:`from_dict` of the file ``path``."""
        return cls.from_dict(load_controller(path).data)

    def reset(self) -> None:
        """Zero the state ``(f, v, p)`` and clear :attr:`fault`."""
        self.f = 0.0
        self.v = 0.0
        self.p = 0.0
        self.fault = 0

    def step(self, f_e: float, x: float) -> tuple[float, float]:
        """One update: ``f_e`` [N], ``x`` [m]; returns ``(p, v)`` [m, m/s]."""
        if self.fault:
            return self.p, self.v
        if not (math.isfinite(f_e) and math.isfinite(x)):
            self.fault |= FAULT_INPUT
            return self.p, self.v
        c, ts = self.coefficient, self.sample_time
        f = c * f_e + (1.0 - c) * self.f
        acc = self.mass_inv * (f - self.damping * self.v - self.stiffness * x)
        v = self.v + acc * ts
        p = self.p + v * ts
        if not (math.isfinite(f) and math.isfinite(v) and math.isfinite(p)):
            self.fault |= FAULT_NUMERIC
            return self.p, self.v
        self.f, self.v, self.p = f, v, p
        return p, v


class StockServo:
    """The stock update and the robot's position loop as one force command, for the simulators.

    ``F = kp (x_set + p - x_rel) + kd (v - v_rel)`` [N], ``(p, v)`` the update's output
    (:class:`StockController`) for ``x = x_rel - x_set``; the command bounded by
    ``output_limit`` [N] and ``rate_limit`` [N/s] as the seed runtime bounds its own
    (:func:`synth.export.runtime.limit_command`). The interface of
    :class:`synth.export.runtime.Controller` the simulators use (``step``, ``mass_range``).
    """

    mass_range = None

    def __init__(self, design: StockDesign, *, output_limit: float | None = None, rate_limit: float | None = None):
        self.update = StockController(
            design.mass, design.damping_ratio, design.stiffness, design.filter_coefficient, design.sample_time
        )
        self.kp, self.kd = design.kp, design.kd
        self.output_limit = output_limit
        self.rate_step = None if rate_limit is None else rate_limit * design.sample_time
        self.last = 0.0

    def settle(self, f_e: float, x_rel: float, x_set: float, force: float) -> None:
        """Put the state at rest: the filter at ``f_e`` [N], no velocity, the offset that makes the command ``force``
        [N]."""
        self.update.reset()
        self.update.f = f_e
        self.update.p = force / self.kp + x_rel - x_set
        self.last = limit_command(force, 0.0, self.output_limit, None)[0]

    def step(self, f_e: float, x_rel: float, v_rel: float, x_set: float = 0.0, mass: float | None = None) -> float:
        """One sample: the measured force [N], relative position [m] and velocity [m/s], the set-point [m]; returns F
        [N]."""
        p, v = self.update.step(f_e, x_rel - x_set)
        force, _ = limit_command(
            self.kp * (x_set + p - x_rel) + self.kd * (v - v_rel), self.last, self.output_limit, self.rate_step
        )
        self.last = force
        return force
