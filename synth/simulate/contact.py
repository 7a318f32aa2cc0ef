"""The seed's contact test in the time domain: nonlinear wall, flexible base, the controller as it runs.

Geometry and signs: ``X`` [m] is the end-effector position along the wall
normal, the wall surface at ``X = 0`` and the wall filling ``X > 0``. The wall
pushes back with ``f_w = max(0, k_w X + b_w X')`` while ``X > 0`` and not at
all otherwise (it never pulls); the contact force on the manipulator is
``F_e = -f_w`` [N], and ``contact_force`` in every output is ``f_w >= 0``.
The plant is ``m X'' = F + F_e`` on the base modes of one scenario,
``m_i x_bi'' + b_i x_bi' + k_i x_bi = -F``, ``X_b = sum x_bi``; the sensor
measures ``X_r = X - X_b`` and its velocity. The controller is
:mod:`synth.model.law`'s ``F = H F_e + kp (X_0 - X_r) - kd V_r``, either continuous
(``H(s)`` integrated with the plant) or sampled (``H(z)`` of
:func:`synth.model.law.discrete_law`, updated at every sample, its force applied
``delay_samples`` samples later through a zero-order hold, the plant
integrated between samples).

The run starts at rest in the static equilibrium with the set-point
``initial_penetration`` inside the wall; the set-point moves ``step`` further in
at ``step_time``. With ``q_on_time`` the controller without Q and the one with
Q run side by side from the start (both driven by the measured force) and the
force switches from the first to the second at ``q_on_time``.

Integration is :func:`scipy.integrate.solve_ivp` with terminal events at every
contact transition (``min(X, k_w X + b_w X')`` crossing zero), restarted at each
event, at the step, at the switch and, for the sampled controller, at every
sample. Times in s, forces in N, positions in m.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synth.atomic import write_bytes_atomic, write_text_atomic
from synth.model.law import discrete_law, feedback_gains, force_path
from synth.model.loop import Design, Plant
from synth.problem.spec import Experiment, Problem
from synth.criteria.sampled import law_realisation

__all__ = ["Simulation", "simulate", "equilibrium", "COLUMNS"]

#: columns of ``timeseries.csv`` (SI units)
COLUMNS = ("t", "contact_force", "base_acceleration", "x", "x_b", "x_r", "setpoint", "command", "q_active", "in_contact")

_RTOL = 1e-9
_MAX_EVENTS = 200_000


@dataclass(frozen=True)
class Simulation:
    """A simulated contact test.

    Attributes
    ----------
    series : dict of ndarray
        One array per name in :data:`COLUMNS`, on a uniform time grid [s].
    summary : dict
        ``settled``, ``force_p2p_last_s`` [N], ``contact_losses``,
        ``steady_force`` [N] and more; see :func:`simulate`.
    """

    series: dict
    summary: dict
    title: str = ""
    marks: tuple[tuple[float, str], ...] = field(default=())

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``timeseries.csv``, ``contact.png`` and ``summary.json`` into ``out_dir`` atomically."""
        out = Path(out_dir)
        buf = io.StringIO()
        data = np.column_stack([np.asarray(self.series[c], dtype=float) for c in COLUMNS])
        np.savetxt(buf, data, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.10g")
        paths = [write_text_atomic(out / "timeseries.csv", buf.getvalue())]
        paths.append(write_bytes_atomic(out / "contact.png", self._figure()))
        paths.append(write_text_atomic(out / "summary.json", json.dumps(self.summary, indent=2, allow_nan=False) + "\n"))
        return paths

    def _figure(self) -> bytes:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        t = self.series["t"]
        fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(8, 6), constrained_layout=True)
        ax1.plot(t, self.series["base_acceleration"], lw=0.8, color="tab:blue")
        ax1.set_ylabel("base acceleration [m/s$^2$]")
        ax2.plot(t, self.series["contact_force"], lw=0.8, color="tab:red")
        ax2.set_ylabel("contact force [N]")
        ax2.set_xlabel("time [s]")
        for ax in (ax1, ax2):
            ax.grid(True, alpha=0.3)
            for tm, label in self.marks:
                ax.axvline(tm, color="0.4", ls="--", lw=0.8)
        for tm, label in self.marks:
            ax1.annotate(label, (tm, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -12), textcoords="offset points", fontsize=8)
        ax1.set_title(self.title, fontsize=10)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=120)
        plt.close(fig)
        return buf.getvalue()


def _without_q(design: Design) -> Design:
    return Design(design.scheme, design.kp, design.kd, (), design.alpha, "none")


def _static_gain(num, den) -> float:
    """``num(0)/den(0)`` of a block with no pole at the origin (python-control ``dcgain``)."""
    import control

    return float(control.dcgain(control.tf(np.asarray(num, dtype=float), np.asarray(den, dtype=float))))


def equilibrium(plant: Plant, modes: np.ndarray, design: Design, setpoint: float, wall_stiffness: float) -> tuple[float, float]:
    """Static position ``X`` [m] and contact force ``f_w`` [N] with the set-point ``setpoint`` [m].

    In contact ``F = k_w X``, ``X_b = -F sum 1/k_i`` and ``F = H(0) F_e + kp (X_0 - X + X_b)``;
    when that gives no penetration the end-effector rests at the set-point, free.
    """
    kp, _ = feedback_gains(plant, design)
    h0 = _static_gain(*force_path(plant, design))
    cb = float(np.sum(1.0 / modes[:, 2]))
    k = wall_stiffness
    x = kp * setpoint / (k * (1.0 + h0) + kp * (1.0 + k * cb))
    if x <= 0.0:
        return float(setpoint), 0.0
    return float(x), float(k * x)


class _Loop:
    """State layout and right-hand sides of the plant and the continuous controller."""

    def __init__(self, plant: Plant, modes: np.ndarray, exp: Experiment, kp: float, kd: float):
        self.m = plant.m
        self.modes = np.asarray(modes, dtype=float)
        self.nb = len(self.modes)
        self.n_plant = 2 + 2 * self.nb
        self.k, self.b = exp.wall_stiffness, exp.wall_damping
        self.kp, self.kd = kp, kd

    def wall(self, x, v, contact: bool):
        """Pushing force of the wall [N] in the given contact mode."""
        return (self.k * x + self.b * v) if contact else 0.0 * x

    def gap(self, y):
        """Event function: positive exactly when the wall pushes."""
        return min(y[0], self.k * y[0] + self.b * y[1])

    def measured(self, y):
        xb = np.sum(y[2 : self.n_plant : 2], axis=0)
        vb = np.sum(y[3 : self.n_plant : 2], axis=0)
        return y[0] - xb, y[1] - vb, xb

    def plant_rhs(self, y, force, fw):
        dy = np.empty_like(y[: self.n_plant])
        dy[0] = y[1]
        dy[1] = (force - fw) / self.m
        for i, (mb, bb, kb) in enumerate(self.modes):
            j = 2 + 2 * i
            dy[j] = y[j + 1]
            dy[j + 1] = (-force - bb * y[j + 1] - kb * y[j]) / mb
        return dy

    def base_acceleration(self, y, force):
        acc = 0.0
        for i, (mb, bb, kb) in enumerate(self.modes):
            j = 2 + 2 * i
            acc = acc + (-force - bb * y[j + 1] - kb * y[j]) / mb
        return acc

    def plant_state(self, x: float, force: float) -> np.ndarray:
        y = np.zeros(self.n_plant)
        y[0] = x
        y[2 : self.n_plant : 2] = -force / self.modes[:, 2]
        return y


def _integrate(loop: _Loop, rhs, y0, t0, t1, contact, t_out, record, tol, final):
    """Integrate from ``t0`` to ``t1`` across contact events; returns (y, contact, losses).

    ``record(times, states, contact)`` receives the output times in ``[t0, t1)``
    (and ``t1`` itself when ``final``).
    """
    from scipy.integrate import solve_ivp

    losses = 0
    t, y = t0, np.asarray(y0, dtype=float)
    events = 0
    while t < t1:
        def ev(tt, yy, _c=contact):
            return loop.gap(yy)

        ev.terminal = True
        ev.direction = -1.0 if contact else 1.0
        sol = solve_ivp(lambda tt, yy, _c=contact: rhs(tt, yy, _c), (t, t1), y, method="DOP853", rtol=_RTOL, atol=tol, events=ev, dense_output=True)
        if sol.status < 0:
            raise RuntimeError(f"simulation: the integrator failed at t = {t:.6g} s ({sol.message})")
        t_end = float(sol.t[-1])
        hit = sol.status == 1 and sol.t_events[0].size > 0
        if hit:
            t_end = float(sol.t_events[0][0])
        sel = (t_out >= t) & ((t_out < t_end) | (final and not hit and (t_out <= t1)))
        if np.any(sel):
            record(t_out[sel], sol.sol(t_out[sel]), contact)
        if hit:
            y = np.asarray(sol.y_events[0][0], dtype=float)
            if contact:
                losses += 1
            contact = not contact
            events += 1
            if events > _MAX_EVENTS:
                raise RuntimeError(f"simulation: more than {_MAX_EVENTS} contact transitions before t = {t_end:.6g} s (chattering contact)")
        else:
            y = np.asarray(sol.y[:, -1], dtype=float)
        t = t_end
    return y, contact, losses


def simulate(
    problem: Problem,
    design: Design,
    *,
    use_q: bool = True,
    q_on_time: float | None = None,
    sampled: bool = False,
    runtime: bool = False,
    scenario: int = 0,
    experiment: Experiment | None = None,
    output_step: float = 1e-3,
) -> Simulation:
    """Run the contact test of ``problem.experiment`` with ``design``.

    Parameters
    ----------
    problem : Problem
    design : Design
    use_q : bool
        False runs without Q (``Q = 1``) throughout.
    q_on_time : float, optional
        [s] Switch Q on at this time (default ``experiment.q_on_time``; ignored when ``use_q`` is False).
    sampled : bool
        Run the sampled controller of ``problem.runtime`` instead of the continuous one,
        with the runtime's ``output_limit`` [N] and ``rate_limit`` [N/s] on its command.
    runtime : bool
        With ``sampled``: compute the force command with :class:`synth.export.runtime.Controller`,
        the exported reference runtime (the arithmetic of the exported C code), from the
        same sections ``H(z)`` and gains.
    scenario : int
        Which base scenario of the problem to use.
    experiment : Experiment, optional
        Overrides ``problem.experiment``.
    output_step : float
        [s] Spacing of the recorded time series.

    Returns
    -------
    Simulation
        ``summary`` holds ``settled`` (the peak-to-peak contact force over the
        last second is below 1 % of the force step, and contact held through it),
        ``force_p2p_last_s`` [N], ``contact_losses`` (transitions from contact
        to free), ``steady_force`` (mean contact force over the last second, N),
        ``expected_steady_force`` and ``force_step`` (static equilibria, N),
        ``force_p2p_windows`` (peak-to-peak per second after the step, N),
        ``time_out_of_contact`` [s] and the options of the run.
    """
    from synth.model.loop import plant_of

    exp = experiment if experiment is not None else problem.experiment
    plant = plant_of(problem)
    if runtime and not sampled:
        raise ValueError("runtime=True computes the sampled controller's commands; pass sampled=True as well")
    if not 0 <= scenario < len(plant.modes):
        raise ValueError(f"scenario {scenario} does not exist; the problem has {len(plant.modes)} base model(s) (0 to {len(plant.modes) - 1})")
    modes = plant.modes[scenario]
    q_time = None if not use_q else (q_on_time if q_on_time is not None else exp.q_on_time)
    plain = _without_q(design)
    variants = [design] if (use_q and q_time is None) else [plain] if not use_q else [plain, design]
    kp, kd = feedback_gains(plant, design)
    loop = _Loop(plant, modes, exp, kp, kd)

    def setpoint(t):
        return exp.initial_penetration + (exp.step if t >= exp.step_time else 0.0)

    def active(t):  # index into variants of the filter in use
        return 1 if (len(variants) == 2 and t >= q_time) else 0

    # static equilibria before and after the step, from H(0) of the filter in use
    x0, f0 = equilibrium(plant, modes, variants[0], exp.initial_penetration, exp.wall_stiffness)
    late = variants[active(exp.duration)]
    _, f1 = equilibrium(plant, modes, late, exp.initial_penetration + exp.step, exp.wall_stiffness)
    force0 = f0  # F = -F_e at rest
    y_plant = loop.plant_state(x0, force0)

    t_out = np.arange(0.0, exp.duration + 0.5 * output_step, output_step)
    t_out = t_out[t_out <= exp.duration + 1e-12]
    rows: list[tuple] = []
    scale = max(abs(x0), abs(exp.step) * 1e-3, exp.initial_penetration * 1e-6)
    breaks = sorted({0.0, exp.duration, *(t for t in (exp.step_time, q_time) if t is not None and 0.0 < t < exp.duration)})

    if not sampled:
        import scipy.signal as sg

        blocks = []
        for d in variants:
            num, den = force_path(plant, d)
            if np.trim_zeros(np.asarray(den, dtype=float), "f").size == 1:  # a static gain (force scheme, Q = 1): no state
                blocks.append((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), float(_static_gain(num, den))))
                continue
            a, b, c, dd = sg.tf2ss(num, den)
            blocks.append((np.atleast_2d(a), np.atleast_2d(b), np.atleast_2d(c), float(np.atleast_2d(dd)[0, 0])))
        n_h = [blk[0].shape[0] for blk in blocks]
        offs = np.cumsum([loop.n_plant, *n_h])
        y = np.concatenate([y_plant, *[(-np.linalg.solve(a, b[:, 0]) * (-f0)) if a.size else np.zeros(0) for a, b, _, _ in blocks]])
        tol = np.full(y.size, 1e-10 * scale)
        tol[1 : loop.n_plant : 2] = 1e-10 * scale * 1e3
        for i, (a, b, c, dd) in enumerate(blocks):
            seg = slice(offs[i], offs[i] + n_h[i])
            tol[seg] = 1e-10 * np.maximum(np.abs(y[seg]), max(f0, 1e-12) * 1e-3)

        seg = {"x0": setpoint(0.0), "i": active(0.0)}  # set-point and filter in use, constant on a segment

        def command(yy, contact):
            fw = loop.wall(yy[0], yy[1], contact)
            xr, vr, _ = loop.measured(yy)
            i = seg["i"]
            c, dd = blocks[i][2], blocks[i][3]
            hy = (c @ yy[offs[i] : offs[i] + n_h[i]])[0] if n_h[i] else 0.0
            return hy - dd * fw + kp * (seg["x0"] - xr) - kd * vr, fw

        def rhs(t, yy, contact):
            force, fw = command(yy, contact)
            parts = [loop.plant_rhs(yy, force, fw)]
            for i, (a, b, _, _) in enumerate(blocks):
                parts.append(a @ yy[offs[i] : offs[i] + n_h[i]] - b[:, 0] * fw)
            return np.concatenate(parts)

        def record(ts, ys, contact):
            for j, tt in enumerate(ts):
                yy = ys[:, j]
                force, fw = command(yy, contact)
                xr, _, xb = loop.measured(yy)
                rows.append((tt, fw, loop.base_acceleration(yy, force), yy[0], xb, xr, seg["x0"], force, seg["i"], contact))

        contact, losses = True, 0
        for a_t, b_t in zip(breaks[:-1], breaks[1:]):
            seg["x0"], seg["i"] = setpoint(a_t), active(a_t)
            y, contact, lost = _integrate(loop, rhs, y, a_t, b_t, contact, t_out, record, tol, b_t >= exp.duration)
            losses += lost
    else:
        law_of = [
            discrete_law(plant, d, sample_time=problem.runtime.sample_time, delay_samples=problem.runtime.delay_samples, method=problem.runtime.method, prewarp=problem.runtime.prewarp)
            for d in variants
        ]
        reals = [law_realisation(law) for law in law_of]
        ts = law_of[0].sample_time
        delay = law_of[0].delay_samples
        states = []
        for a, b, c, dd in reals:
            n = a.shape[0]
            states.append(np.linalg.solve(np.eye(n) - a, b[:, 0] * (-f0)) if n else np.zeros(0))
        ctrls = None
        if runtime:
            from synth.export.runtime import Controller

            rt = problem.runtime
            coeff = None if rt.force_filter is None else rt.force_filter.coefficient
            ctrls = [Controller(law.sos, law.kp, law.kd, sample_time=ts, delay_samples=delay, force_filter=coeff, output_limit=rt.output_limit, rate_limit=rt.rate_limit) for law in law_of]
            for ctrl, st in zip(ctrls, states):
                ctrl.set_state(st, output=force0, filtered_force=-f0)
        buffer = [force0] * delay
        tol = np.full(loop.n_plant, 1e-10 * scale)
        tol[1::2] = 1e-10 * scale * 1e3
        n_intervals = int(math.ceil(exp.duration / ts - 1e-9))
        y = y_plant
        contact, losses = True, 0
        held = {"F": force0, "x0": setpoint(0.0), "i": active(0.0)}  # zero-order hold of the applied force
        from synth.export.runtime import limit_command

        rate_step = None if problem.runtime.rate_limit is None else problem.runtime.rate_limit * ts
        last = {"F": limit_command(force0, 0.0, problem.runtime.output_limit, None)[0]}  # the previous command, for the rate limit

        def rhs(t, yy, contact):
            return loop.plant_rhs(yy, held["F"], loop.wall(yy[0], yy[1], contact))

        def record(tq, ys, contact):
            for j, tt in enumerate(tq):
                yy = ys[:, j]
                fw = loop.wall(yy[0], yy[1], contact)
                xr, _, xb = loop.measured(yy)
                rows.append((tt, fw, loop.base_acceleration(yy, held["F"]), yy[0], xb, xr, held["x0"], held["F"], held["i"], contact))

        for k in range(n_intervals):
            tk = k * ts
            fe = -loop.wall(y[0], y[1], contact)
            xr, vr, _ = loop.measured(y)
            held["x0"], held["i"] = setpoint(tk + 1e-9 * ts), active(tk + 1e-9 * ts)
            if ctrls is not None:
                force_k = [ctrl.step(fe, xr, vr, held["x0"]) for ctrl in ctrls][held["i"]]
            else:
                outs = [((c @ st)[0] if st.size else 0.0) + dd[0, 0] * fe for (a, b, c, dd), st in zip(reals, states)]
                force_k = outs[held["i"]] + kp * (held["x0"] - xr) - kd * vr
                states = [a @ st + b[:, 0] * fe if st.size else st for (a, b, c, dd), st in zip(reals, states)]
                force_k, _ = limit_command(float(force_k), last["F"], problem.runtime.output_limit, rate_step)
                last["F"] = force_k
            if delay:
                buffer.append(force_k)
                held["F"] = buffer.pop(0)
            else:
                held["F"] = force_k
            t_next = min((k + 1) * ts, exp.duration)
            y, contact, lost = _integrate(loop, rhs, y, tk, t_next, contact, t_out, record, tol, k == n_intervals - 1)
            losses += lost

    return _finish(rows, exp, problem, design, use_q, q_time, sampled, scenario, losses, f0, f1, t_out)


def _finish(rows, exp: Experiment, problem: Problem, design: Design, use_q, q_time, sampled, scenario, losses, f0, f1, t_out) -> Simulation:
    rows.sort(key=lambda r: r[0])
    arr = np.array(rows, dtype=float)
    # drop duplicates of a time recorded at a segment boundary (keep the later record)
    _, last = np.unique(arr[::-1, 0], return_index=True)
    arr = arr[::-1][last]
    series = {name: arr[:, i] for i, name in enumerate(COLUMNS)}
    t = series["t"]
    fw = series["contact_force"]
    inside = series["in_contact"] > 0.5
    last_s = t >= exp.duration - 1.0 - 1e-12
    p2p_last = float(np.ptp(fw[last_s])) if np.any(last_s) else 0.0
    step_ref = abs(f1 - f0)
    ref = step_ref if step_ref > 0 else max(abs(f1), 1e-12)
    windows = []
    start = exp.step_time
    while start < exp.duration - 1e-9:
        end = min(start + 1.0, exp.duration)
        sel = (t >= start) & (t <= end)
        if np.any(sel):
            windows.append({"start": float(start), "end": float(end), "p2p": float(np.ptp(fw[sel]))})
        start = end
    dt = np.diff(t)
    out_time = float(np.sum(dt[~inside[:-1]])) if t.size > 1 else 0.0
    held_last = bool(np.all(inside[last_s])) if np.any(last_s) else True
    settled = bool(p2p_last <= 0.01 * ref and held_last)
    if not use_q:
        q_mode = "none"
    elif q_time is None:
        q_mode = "from the start"
    else:
        q_mode = f"switched on at {q_time:g} s"
    summary = {
        "settled": settled,
        "force_p2p_last_s": p2p_last,
        "contact_losses": int(losses),
        "steady_force": float(np.mean(fw[last_s])) if np.any(last_s) else float(fw[-1]),
        "expected_steady_force": float(f1),
        "initial_force": float(f0),
        "force_step": float(f1 - f0),
        "settle_tolerance": 0.01 * ref,
        "force_p2p_windows": windows,
        "max_force": float(np.max(fw)),
        "min_force": float(np.min(fw)),
        "time_out_of_contact": out_time,
        "controller": "sampled" if sampled else "continuous",
        "sample_time": problem.runtime.sample_time if sampled else None,
        "delay_samples": problem.runtime.delay_samples if sampled else None,
        "q": q_mode,
        "limits": (
            {"output_limit": problem.runtime.output_limit, "rate_limit": problem.runtime.rate_limit} if sampled
            else "not applied: the continuous law (runtime.output_limit and rate_limit act on the sampled controller, --sampled)"
        ),
        "scenario": int(scenario),
        "experiment": exp.model_dump(mode="json"),
        "design": {
            "scheme": design.scheme,
            "alpha": design.alpha,
            "kp": design.kp,
            "kd": design.kd,
            "filter_sections": [{"num": list(map(float, n)), "den": list(map(float, d))} for n, d in design.sections],
        },
        "sign_convention": "contact_force is the wall's push (>= 0); the wall fills X > 0",
    }
    marks = [(exp.step_time, "step")]
    if q_time is not None:
        marks.append((q_time, "Q on"))
    title = f"{problem.name}: wall {exp.wall_stiffness:g} N/m, {'sampled' if sampled else 'continuous'} controller, Q {q_mode}"
    return Simulation(series, summary, title, tuple(marks))
