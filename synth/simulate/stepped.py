"""The contact test with the sampled controller, stepped as it runs.

The controller is ``H(z)`` of :func:`synth.model.law.discrete_law` at the problem's
``runtime`` (sample time, delay, method, prewarp): every ``Ts`` it reads the contact
force ``F_e`` [N], ``X_r`` [m] and ``V_r`` [m/s] and computes
``F = H(z) F_e + kp (X_0 - X_r) - kd V_r``, limited by the runtime's ``output_limit``
[N] and ``rate_limit`` [N/s] (:func:`synth.export.runtime.limit_command`), applied
``delay_samples`` samples later through a zero-order hold; the plant is integrated
between samples (:func:`synth.simulate.shared.integrate`). The force path runs either
as the state space of :func:`synth.model.closed_loop.law_realisation` or, with
``runtime=True``, through :class:`synth.export.runtime.Controller` (the arithmetic of
the exported C code). With Q switched on late, the laws without and with Q run side
by side from the start. Times in s, forces in N, positions in m.
"""

from __future__ import annotations

import math

import numpy as np

from synth.export.runtime import Controller, limit_command
from synth.export.stock_runtime import StockServo
from synth.model.closed_loop import law_realisation
from synth.model.law import discrete_law
from synth.model.stock_law import StockDesign
from synth.simulate.shared import RunSetup, integrate

__all__ = ["run_sampled"]


def _at_rest(reals, f0: float) -> list[np.ndarray]:
    """The state of each realisation ``(A, B, C, D)`` at rest with the contact force ``-f0`` [N]."""
    states = []
    for a, b, _, _ in reals:
        n = a.shape[0]
        states.append(np.linalg.solve(np.eye(n) - a, b[:, 0] * (-f0)) if n else np.zeros(0))
    return states


class _Realised:
    """The force paths as the state spaces of :func:`synth.model.closed_loop.law_realisation`, the active command
    limited."""

    def __init__(self, laws, setup: RunSetup):
        rt = setup.problem.runtime
        self.reals = [law_realisation(law) for law in laws]
        self.states = _at_rest(self.reals, setup.f0)
        self.kp, self.kd = setup.kp, setup.kd
        self.output_limit = rt.output_limit
        self.rate_step = None if rt.rate_limit is None else rt.rate_limit * laws[0].sample_time
        self.last = limit_command(setup.f0, 0.0, rt.output_limit, None)[0]  # the previous command, for the rate limit

    def step(self, fe: float, xr: float, vr: float, x0: float, active: int) -> float:
        outs = [((c @ st)[0] if st.size else 0.0) + dd[0, 0] * fe for (a, b, c, dd), st in zip(self.reals, self.states)]
        force = outs[active] + self.kp * (x0 - xr) - self.kd * vr
        self.states = [a @ st + b[:, 0] * fe if st.size else st for (a, b, c, dd), st in zip(self.reals, self.states)]
        force, _ = limit_command(float(force), self.last, self.output_limit, self.rate_step)
        self.last = force
        return force


class _Runtimes:
    """The force paths run by :class:`synth.export.runtime.Controller`, each started at the static equilibrium."""

    def __init__(self, laws, setup: RunSetup):
        rt = setup.problem.runtime
        coeff = None if rt.force_filter is None else rt.force_filter.coefficient
        self.ctrls = [
            Controller(
                law.sos,
                law.kp,
                law.kd,
                sample_time=law.sample_time,
                delay_samples=law.delay_samples,
                force_filter=coeff,
                output_limit=rt.output_limit,
                rate_limit=rt.rate_limit,
            )
            for law in laws
        ]
        for ctrl, state in zip(self.ctrls, _at_rest([law_realisation(law) for law in laws], setup.f0)):
            ctrl.set_state(state, output=setup.f0, filtered_force=-setup.f0)

    def step(self, fe: float, xr: float, vr: float, x0: float, active: int) -> float:
        return [ctrl.step(fe, xr, vr, x0) for ctrl in self.ctrls][active]


def _stock(setup: RunSetup) -> StockServo:
    """The stock update and the robot's loop (:class:`synth.export.stock_runtime.StockServo`) at rest at the start."""
    rt = setup.problem.runtime
    servo = StockServo(setup.variants[0], output_limit=rt.output_limit, rate_limit=rt.rate_limit)
    xr, _, _ = setup.loop.measured(setup.loop.plant_state(setup.x0, setup.f0))
    servo.settle(-setup.f0, xr, setup.setpoint(0.0), setup.f0)
    return servo


class _StockStep:
    def __init__(self, servo: StockServo):
        self.servo = servo

    def step(self, fe: float, xr: float, vr: float, x0: float, active: int) -> float:
        return self.servo.step(fe, xr, vr, x0)


def run_sampled(setup: RunSetup, *, runtime: bool = False, progress=None) -> tuple[list, int]:
    """Run the contact test of ``setup`` with the sampled controller; returns the recorded rows and the contact losses.

    A stock design runs the stock update (the runtime's arithmetic either way) and the robot's loop.
    ``progress(t)``, when given, is called with the time [s] of each sample.
    """
    rt = setup.problem.runtime
    if isinstance(setup.variants[0], StockDesign):
        law, ts, delay = _StockStep(_stock(setup)), rt.sample_time, rt.delay_samples
    else:
        laws = [
            discrete_law(
                setup.plant,
                d,
                sample_time=rt.sample_time,
                delay_samples=rt.delay_samples,
                method=rt.method,
                prewarp=rt.prewarp,
            )
            for d in setup.variants
        ]
        ts, delay = laws[0].sample_time, laws[0].delay_samples
        law = (_Runtimes if runtime else _Realised)(laws, setup)
    loop, duration = setup.loop, setup.experiment.duration
    buffer = [setup.f0] * delay
    held = {"F": setup.f0, "x0": setup.setpoint(0.0), "i": setup.active(0.0)}  # zero-order hold of the applied force
    rows: list = []

    def rhs(t, yy, contact):
        return loop.rhs(yy, held["F"], loop.wall(yy, contact))

    def record(tq, ys, contact):
        fw = loop.wall(ys, contact)
        xr, _, xb = loop.measured(ys)
        acc = loop.base_acceleration(ys, held["F"], fw)
        n = len(tq)
        rows.extend(
            zip(
                tq,
                np.broadcast_to(fw, (n,)),
                acc,
                ys[0],
                xb,
                xr,
                [held["x0"]] * n,
                [held["F"]] * n,
                [setup.q_active(held["i"])] * n,
                [contact] * n,
            )
        )

    tol = loop.tolerances(setup.scale)
    n_intervals = int(math.ceil(duration / ts - 1e-9))
    y, contact, losses = loop.plant_state(setup.x0, setup.f0), True, 0
    for k in range(n_intervals):
        tk = k * ts
        if progress is not None:
            progress(tk)
        xr, vr, _ = loop.measured(y)
        held["x0"], held["i"] = setup.setpoint(tk + 1e-9 * ts), setup.active(tk + 1e-9 * ts)
        force = law.step(-loop.wall(y, contact), xr, vr, held["x0"], held["i"])
        if delay:
            buffer.append(force)
            held["F"] = buffer.pop(0)
        else:
            held["F"] = force
        y, contact, lost = integrate(
            loop, rhs, y, tk, min((k + 1) * ts, duration), contact, setup.t_out, record, tol, k == n_intervals - 1
        )
        losses += lost
    return rows, losses
