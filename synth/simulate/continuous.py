"""The contact test with the continuous controller: ``H(s)`` integrated with the plant.

The controller is :mod:`synth.model.law`'s ``F = H F_e + kp (X_0 - X_r) - kd V_r``,
``H(s)`` (:func:`synth.model.law.force_path`) as a state space
(:func:`scipy.signal.tf2ss`) whose states are integrated with the plant's by
:func:`scipy.integrate.solve_ivp`, restarted at every contact event, at the step
and at the switch of Q. With Q switched on late, ``H`` without and with Q run side
by side from the start (both driven by the measured force). Times in s, forces in
N, positions in m.
"""

from __future__ import annotations

import numpy as np
import scipy.signal as sg

from synth.model.law import force_path
from synth.simulate.shared import RunSetup, integrate, static_gain

__all__ = ["run_continuous"]


def _force_blocks(plant, variants) -> list[tuple]:
    """``(A, B, C, D)`` of ``H(s)`` of each design; a static gain (force scheme, Q = 1) has no state."""
    blocks = []
    for d in variants:
        num, den = force_path(plant, d)
        if np.trim_zeros(np.asarray(den, dtype=float), "f").size == 1:
            blocks.append((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), float(static_gain(num, den))))
            continue
        a, b, c, dd = sg.tf2ss(num, den)
        blocks.append((np.atleast_2d(a), np.atleast_2d(b), np.atleast_2d(c), float(np.atleast_2d(dd)[0, 0])))
    return blocks


class _Controlled:
    """The plant and the states of every ``H(s)``, with the set-point and the filter in use on the current segment."""

    def __init__(self, setup: RunSetup, rows: list):
        self.setup, self.loop, self.rows = setup, setup.loop, rows
        self.blocks = _force_blocks(setup.plant, setup.variants)
        self.n_h = [blk[0].shape[0] for blk in self.blocks]
        self.offs = np.cumsum([self.loop.n_plant, *self.n_h])
        self.x0, self.i = setup.setpoint(0.0), setup.active(0.0)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The static start (plant and filters at rest with the wall's push ``f0``) and the absolute tolerances."""
        s, f0 = self.setup, self.setup.f0
        y = np.concatenate(
            [
                s.loop.plant_state(s.x0, f0),
                *[(-np.linalg.solve(a, b[:, 0]) * (-f0)) if a.size else np.zeros(0) for a, b, _, _ in self.blocks],
            ]
        )
        tol = [self.loop.tolerances(s.scale)]
        for i in range(len(self.blocks)):
            tol.append(1e-10 * np.maximum(np.abs(y[self._states(i)]), max(f0, 1e-12) * 1e-3))
        return y, np.concatenate(tol)

    def _states(self, i: int) -> slice:
        return slice(self.offs[i], self.offs[i] + self.n_h[i])

    def command(self, yy, contact: bool):
        """The force ``F`` [N] of the filter in use, and the wall's push [N]."""
        fw = self.loop.wall(yy, contact)
        xr, vr, _ = self.loop.measured(yy)
        _, _, c, dd = self.blocks[self.i]
        hy = (c @ yy[self._states(self.i)])[0] if self.n_h[self.i] else 0.0
        return hy - dd * fw + self.setup.kp * (self.x0 - xr) - self.setup.kd * vr, fw

    def rhs(self, t, yy, contact: bool):
        force, fw = self.command(yy, contact)
        parts = [self.loop.rhs(yy, force, fw)]
        for i, (a, b, _, _) in enumerate(self.blocks):
            parts.append(a @ yy[self._states(i)] - b[:, 0] * fw)
        return np.concatenate(parts)

    def record(self, ts, ys, contact: bool) -> None:
        for j, tt in enumerate(ts):  # one state at a time: H's output is a dot product, the same arithmetic as in rhs
            yy = ys[:, j]
            force, fw = self.command(yy, contact)
            xr, _, xb = self.loop.measured(yy)
            self.rows.append(
                (
                    tt,
                    fw,
                    self.loop.base_acceleration(yy, force, fw),
                    yy[0],
                    xb,
                    xr,
                    self.x0,
                    force,
                    self.setup.q_active(self.i),
                    contact,
                )
            )


def run_continuous(setup: RunSetup, *, progress=None) -> tuple[list, int]:
    """Run the contact test of ``setup`` with the continuous controller; returns the recorded rows and the contact
    losses.

    ``progress(t)``, when given, is called with the time [s] the integrator evaluates.
    """
    rows: list = []
    run = _Controlled(setup, rows)
    rhs = run.rhs
    if progress is not None:

        def rhs(t, yy, contact):
            progress(t)
            return run.rhs(t, yy, contact)

    y, tol = run.initial_state()
    duration = setup.experiment.duration
    contact, losses = True, 0
    breaks = setup.breaks
    for a_t, b_t in zip(breaks[:-1], breaks[1:]):
        run.x0, run.i = setup.setpoint(a_t), setup.active(a_t)
        y, contact, lost = integrate(
            setup.loop, rhs, y, a_t, b_t, contact, setup.t_out, run.record, tol, b_t >= duration
        )
        losses += lost
    return rows, losses
