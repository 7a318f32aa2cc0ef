"""What the continuous and the sampled contact tests share: the plant against the wall, its contact events, the run's
set-up, the summary and the files.

Geometry and signs: ``X`` [m] is the end-effector position along the wall
normal, the wall surface at ``X = 0`` and the wall filling ``X > 0``. The wall
pushes back with ``f_w = max(0, k_w X + b_w X')`` while ``X > 0`` and not at
all otherwise (it never pulls); the contact force on the manipulator is
``F_e = -f_w`` [N], and ``contact_force`` in every output is ``f_w >= 0``.
The plant is :mod:`synth.model.contact_plant`'s: ``m X'' = F + F_e`` on the base
modes of one scenario, ``m_i x_bi'' + b_i x_bi' + k_i x_bi = -F``,
``X_b = sum x_bi``, the sensor measuring ``X_r = X - X_b`` and its velocity; in
contact the wall is the linear one of that module, out of contact there is none.
The run switches between the two at every contact transition
(``min(X, k_w X + b_w X')`` crossing zero), located by the terminal events of
:func:`scipy.integrate.solve_ivp` and, for a bounce shorter than one step that the events
cannot see, on the dense output (:func:`_missed_transition`). Times in s, forces in N,
positions in m.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from synth import limits
from synth.atomic import write_bytes_atomic, write_text_atomic
from synth.errors import ProblemError
from synth.model.contact_plant import measured, plant_rates, wall_push
from synth.model.design import Design
from synth.model.law import feedback_gains, force_path
from synth.model.plant import Plant, plant_of
from synth.model.stock_law import StockDesign
from synth.plots import contact_figure
from synth.problem.spec import Experiment, Problem

__all__ = [
    "COLUMNS",
    "ContactLoop",
    "RunSetup",
    "Simulation",
    "equilibrium",
    "check_cost",
    "implied_steps",
    "integrate",
    "run_setup",
    "static_gain",
    "summarise",
    "without_q",
]

#: columns of ``timeseries.csv`` (SI units)
COLUMNS = (
    "t",
    "contact_force",
    "base_acceleration",
    "x",
    "x_b",
    "x_r",
    "setpoint",
    "command",
    "q_active",
    "in_contact",
)

#: the integrator's relative tolerance (DOP853); the absolute ones scale with the run's positions (``tolerances``)
_RTOL = 1e-9
#: contact transitions at most in one run: a contact that chatters would otherwise never reach the end time
_MAX_EVENTS = 200_000
#: points a step at which a segment's dense output is searched for a contact transition the event search missed
_SCAN_POINTS = 8


@dataclass(frozen=True)
class Simulation:
    """A simulated contact test.

    Attributes
    ----------
    series : dict of ndarray
        One array per name in :data:`COLUMNS`, on a uniform time grid [s].
    summary : dict
        ``settled``, ``force_p2p_last_s`` [N], ``contact_losses``,
        ``steady_force`` [N] and more; see :func:`synth.simulate.contact.simulate`.
    title : str
        Title of the figure.
    marks : tuple of (float, str)
        Times [s] marked on the figure, with their labels.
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
        paths.append(write_bytes_atomic(out / "contact.png", self.figure()))
        paths.append(
            write_text_atomic(out / "summary.json", json.dumps(self.summary, indent=2, allow_nan=False) + "\n")
        )
        return paths

    def figure(self) -> bytes:
        """PNG of the base acceleration and the contact force over time, the marks as dashed lines."""
        return contact_figure(self)


def without_q(design: Design) -> Design:
    """``design`` with ``Q = 1``: the same scheme and servo, no filter sections (a stock design has none: itself)."""
    if isinstance(design, StockDesign):
        return design
    return Design(design.scheme, design.kp, design.kd, (), design.alpha, "none")


def static_gain(num, den) -> float:
    """``num(0)/den(0)`` of a block with no pole at the origin (python-control ``dcgain``)."""
    import control  # heavy optional library

    return float(control.dcgain(control.tf(np.asarray(num, dtype=float), np.asarray(den, dtype=float))))


def equilibrium(
    plant: Plant, modes: np.ndarray, design: Design, setpoint: float, wall_stiffness: float
) -> tuple[float, float]:
    """Static position ``X`` [m] and contact force ``f_w`` [N] with the set-point ``setpoint`` [m].

    In contact ``F = k_w X``, ``X_b = -F sum 1/k_i`` and ``F = H(0) F_e + kp (X_0 - X + X_b)``;
    when that gives no penetration the end-effector rests at the set-point, free.
    The stock law (:class:`synth.model.stock_law.StockDesign`) rests where its spring holds the
    filtered force, ``K (X_r - X_0) = F_e``: ``X = X_0/(1 + k_w (sum 1/k_i + 1/K))``.
    """
    if isinstance(design, StockDesign):
        x = setpoint / (1.0 + wall_stiffness * (float(np.sum(1.0 / modes[:, 2])) + 1.0 / design.stiffness))
        return (float(setpoint), 0.0) if x <= 0.0 else (float(x), float(wall_stiffness * x))
    kp, _ = feedback_gains(plant, design)
    h0 = static_gain(*force_path(plant, design))
    cb = float(np.sum(1.0 / modes[:, 2]))
    k = wall_stiffness
    x = kp * setpoint / (k * (1.0 + h0) + kp * (1.0 + k * cb))
    if x <= 0.0:
        return float(setpoint), 0.0
    return float(x), float(k * x)


class ContactLoop:
    """The plant of :mod:`synth.model.contact_plant` against the experiment's wall, in or out of contact.

    State ``(X, V, x_b1, v_b1, ...)`` [m, m/s]; the force ``F`` [N] is the input.
    The plant's mass is ``plant.mp`` (the law's ``plant.m`` unless ``manipulator.law_mass`` differs).
    """

    def __init__(self, plant: Plant, modes: np.ndarray, exp: Experiment):
        self.m = plant.mp
        self.modes = np.asarray(modes, dtype=float)
        self.nb = len(self.modes)
        self.n_plant = 2 + 2 * self.nb
        self.k, self.b = exp.wall_stiffness, exp.wall_damping

    def wall(self, y, contact: bool):
        """Pushing force of the wall [N] in the given contact mode (columns of states allowed)."""
        return wall_push(y, self.k, self.b) if contact else 0.0 * y[0]

    def rhs(self, y, force, fw):
        """The plant's ``y'`` under the force ``force`` and the wall's push ``fw`` [N]."""
        return plant_rates(y, force, fw, self.m, self.modes)

    def gap(self, y):
        """Event function ``min(X, k_w X + b_w X')``: positive exactly when the wall pushes (columns of states
        allowed)."""
        return np.minimum(y[0], wall_push(y, self.k, self.b))

    def measured(self, y):
        """``(X_r, V_r, X_b)``: the sensor's relative position [m] and velocity [m/s], and the base's position [m]."""
        return measured(y, self.nb)

    def base_acceleration(self, y, force, fw):
        """``X_b''`` [m/s^2]: the sum of the base modes' accelerations."""
        dy = self.rhs(y, force, fw)
        acc = 0.0
        for j in range(3, self.n_plant, 2):
            acc = acc + dy[j]
        return acc

    def plant_state(self, x: float, force: float) -> np.ndarray:
        """The plant at rest at ``X = x`` with the force ``force`` compressing every base mode."""
        y = np.zeros(self.n_plant)
        y[0] = x
        y[2 : self.n_plant : 2] = -force / self.modes[:, 2]
        return y

    def tolerances(self, scale: float) -> np.ndarray:
        """Absolute tolerances of the plant state for positions of size ``scale`` [m]."""
        tol = np.full(self.n_plant, 1e-10 * scale)
        tol[1::2] = 1e-10 * scale * 1e3
        return tol


def integrate(loop: ContactLoop, rhs, y0, t0, t1, contact, t_out, record, tol, final):
    """Integrate from ``t0`` to ``t1`` across contact events; returns (y, contact, losses).

    ``rhs(t, y, contact)`` is the right-hand side in a contact mode;
    ``record(times, states, contact)`` receives the output times in ``[t0, t1)``
    (and ``t1`` itself when ``final``).
    """
    losses = 0
    t, y = t0, np.asarray(y0, dtype=float)
    events = 0
    while t < t1:

        def ev(tt, yy, _c=contact):
            return loop.gap(yy)

        ev.terminal = True
        ev.direction = -1.0 if contact else 1.0
        sol = solve_ivp(
            lambda tt, yy, _c=contact: rhs(tt, yy, _c),
            (t, t1),
            y,
            method="DOP853",
            rtol=_RTOL,
            atol=tol,
            events=ev,
            dense_output=True,
        )
        if sol.status < 0:
            raise RuntimeError(f"simulation: the integrator failed at t = {t:.6g} s ({sol.message})")
        t_end = float(sol.t[-1])
        hit = sol.status == 1 and sol.t_events[0].size > 0
        if hit:
            t_end = float(sol.t_events[0][0])
        missed = _missed_transition(loop, sol, t, t_end, contact)
        if missed is not None:
            t_end, hit = missed, True
        sel = (t_out >= t) & ((t_out < t_end) | (final and not hit and (t_out <= t1)))
        if np.any(sel):
            record(t_out[sel], sol.sol(t_out[sel]), contact)
        if hit:
            y = np.asarray(sol.sol(t_end) if missed is not None else sol.y_events[0][0], dtype=float)
            if contact:
                losses += 1
            contact = not contact
            events += 1
            if events > _MAX_EVENTS:
                raise RuntimeError(
                    f"simulation: more than {_MAX_EVENTS} contact transitions "
                    f"before t = {t_end:.6g} s (chattering contact)"
                )
        else:
            y = np.asarray(sol.y[:, -1], dtype=float)
        t = t_end
    return y, contact, losses


def _missed_transition(loop: ContactLoop, sol, t0: float, t1: float, contact: bool) -> float | None:
    """The first contact transition in ``(t0, t1]`` [s] that the integrator's event search stepped over, or None.

    The event search compares the gap ``min(X, k_w X + b_w X')`` at the integrator's step ends
    only. A segment starts on the contact boundary, and when its first step leaves the boundary
    and comes back (a bounce shorter than one step), or starts a rounding error on the wrong
    side of it, no sign change is seen and the wall would stay in the wrong mode: the arm would
    pass through it, or be pulled by it. So the gap is also read on the dense output,
    :data:`_SCAN_POINTS` points a step, and the first point across the wall from the segment's
    mode is located by bisection (at ``t0`` itself when the segment starts across it).
    """
    from scipy.optimize import brentq

    ends = sol.t[(sol.t > t0) & (sol.t < t1)]
    knots = np.r_[t0, ends, t1]
    times = np.unique(np.concatenate([np.linspace(a, b, _SCAN_POINTS + 1) for a, b in zip(knots[:-1], knots[1:])]))
    if times.size < 2:
        return None
    gap = loop.gap(sol.sol(times))
    across = gap < 0.0 if contact else gap > 0.0
    later = np.flatnonzero(across[1:]) + 1
    if not later.size:
        return None
    j = int(later[0])
    if across[j - 1]:
        return float(times[j - 1])
    return float(brentq(lambda tt: float(loop.gap(sol.sol(tt))), times[j - 1], times[j], xtol=1e-15, rtol=1e-12))


@dataclass(frozen=True)
class RunSetup:
    """Everything a runner needs: the plant, the filters in use over time, the static start and end."""

    problem: Problem
    design: Design
    experiment: Experiment
    plant: Plant
    scenario: int
    use_q: bool
    #: [s] when Q switches on; None: no switch
    q_time: float | None
    #: the designs in use, without Q first when Q switches on
    variants: tuple[Design, ...]
    kp: float
    kd: float
    loop: ContactLoop
    #: static position [m] and wall force [N] at the start, wall force after the step [N]
    x0: float
    f0: float
    f1: float
    #: the recorded times [s]
    t_out: np.ndarray

    def setpoint(self, t: float) -> float:
        """The set-point [m] at ``t`` [s]."""
        exp = self.experiment
        return exp.initial_penetration + (exp.step if t >= exp.step_time else 0.0)

    def active(self, t: float) -> int:
        """Index into :attr:`variants` of the filter in use at ``t`` [s]."""
        return 1 if (len(self.variants) == 2 and t >= self.q_time) else 0

    def q_active(self, i: int) -> int:
        """The ``q_active`` column for variant ``i`` in use: 1 when it is the design with its Q, 0 when Q is off."""
        return int(self.use_q and (len(self.variants) == 1 or i == 1))

    @property
    def scale(self) -> float:
        """[m] Size of the positions, for the integrator's absolute tolerances."""
        exp = self.experiment
        return max(abs(self.x0), abs(exp.step) * 1e-3, exp.initial_penetration * 1e-6)

    @property
    def breaks(self) -> list[float]:
        """Times [s] the integration restarts at: the start, the step, the switch of Q, the end."""
        exp = self.experiment
        inner = (t for t in (exp.step_time, self.q_time) if t is not None and 0.0 < t < exp.duration)
        return sorted({0.0, exp.duration, *inner})

    def summarise(self, rows: list, losses: int, *, sampled: bool) -> Simulation:
        """The :class:`Simulation` of the recorded ``rows`` (:func:`summarise`)."""
        return summarise(
            rows,
            problem=self.problem,
            design=self.design,
            experiment=self.experiment,
            use_q=self.use_q,
            q_time=self.q_time,
            sampled=sampled,
            scenario=self.scenario,
            losses=losses,
            f0=self.f0,
            f1=self.f1,
        )


def implied_steps(setup: RunSetup) -> tuple[float, float, str]:
    """The integrator steps the contact test of ``setup`` will need: ``(steps, rate [rad/s], the field that sets the
    rate)``.

    The explicit integrator resolves the fastest motion of the loop in contact, at
    :data:`synth.limits.SIM_STEPS_PER_PERIOD` steps per period (measured on the seed
    problem): the rate is the largest of ``sqrt(k/m)`` and ``b/m`` of the wall and of the
    servo on the manipulator's mass ``m``, and of every base mode.
    """
    m, exp = setup.loop.m, setup.experiment
    rates = {
        "wall_stiffness": math.sqrt(exp.wall_stiffness / m),
        "wall_damping": exp.wall_damping / m,
        "servo": max(math.sqrt(abs(setup.kp) / m), abs(setup.kd) / m),
    }
    for mass, damping, stiffness in np.asarray(setup.loop.modes, dtype=float):
        rates["base"] = max(rates.get("base", 0.0), math.sqrt(stiffness / mass), damping / mass)
    field_, rate = max(rates.items(), key=lambda kv: kv[1])
    return exp.duration * rate / (2 * math.pi) * limits.SIM_STEPS_PER_PERIOD, rate, field_


def check_cost(setup: RunSetup) -> None:
    """Refuse a contact test whose :func:`implied_steps` exceed :data:`synth.limits.MAX_SIM_STEPS`, before it starts.

    Raises
    ------
    ProblemError
        Naming ``experiment.wall_stiffness`` or ``experiment.wall_damping`` when the wall sets
        the pace, else ``experiment.duration``, with the longest duration allowed.
    """
    steps, rate, source = implied_steps(setup)
    if steps <= limits.MAX_SIM_STEPS:
        return
    exp = setup.experiment
    longest = exp.duration * limits.MAX_SIM_STEPS / steps
    key = f"experiment.{source}" if source.startswith("wall") else "experiment.duration"
    value = {"wall_stiffness": f"{exp.wall_stiffness:g} N/m", "wall_damping": f"{exp.wall_damping:g} N s/m"}.get(
        source, f"{exp.duration:g} s"
    )
    raise ProblemError(
        key,
        f"{value} makes the {exp.duration:g} s contact test need about "
        f"{steps:.2g} integrator steps (its fastest motion is "
        f"{rate:.3g} rad/s, {limits.SIM_STEPS_PER_PERIOD} steps per "
        f"period), more than the {limits.MAX_SIM_STEPS} allowed",
        f"lower it, or shorten the run to at most {longest:.3g} s",
    )


def run_setup(
    problem: Problem,
    design: Design,
    *,
    use_q: bool,
    q_on_time: float | None,
    scenario: int,
    experiment: Experiment | None,
    output_step: float,
) -> RunSetup:
    """The :class:`RunSetup` of a contact test (arguments as :func:`synth.simulate.contact.simulate`)."""
    exp = experiment if experiment is not None else problem.experiment
    plant = plant_of(problem)
    plant = plant.nominal
    if not 0 <= scenario < len(plant.modes):
        raise ValueError(
            f"scenario {scenario} does not exist; the problem has "
            f"{len(plant.modes)} base model(s) (0 to {len(plant.modes) - 1})"
        )
    modes = plant.modes[scenario]
    q_time = None if not use_q else (q_on_time if q_on_time is not None else exp.q_on_time)
    plain = without_q(design)
    variants = (design,) if (use_q and q_time is None) else (plain,) if not use_q else (plain, design)
    kp, kd = feedback_gains(plant, design)
    late = variants[1 if (len(variants) == 2 and exp.duration >= q_time) else 0]
    # static equilibria before and after the step, from H(0) of the filter in use
    x0, f0 = equilibrium(plant, modes, variants[0], exp.initial_penetration, exp.wall_stiffness)
    _, f1 = equilibrium(plant, modes, late, exp.initial_penetration + exp.step, exp.wall_stiffness)
    t_out = np.arange(0.0, exp.duration + 0.5 * output_step, output_step)
    t_out = t_out[t_out <= exp.duration + 1e-12]
    return RunSetup(
        problem,
        design,
        exp,
        plant,
        scenario,
        use_q,
        q_time,
        variants,
        kp,
        kd,
        ContactLoop(plant, modes, exp),
        x0,
        f0,
        f1,
        t_out,
    )


def _series(rows: list) -> dict:
    """The recorded rows as columns, sorted by time, one row per time (the later record of a segment boundary)."""
    rows.sort(key=lambda r: r[0])
    arr = np.array(rows, dtype=float)
    _, last = np.unique(arr[::-1, 0], return_index=True)
    arr = arr[::-1][last]
    return {name: arr[:, i] for i, name in enumerate(COLUMNS)}


def _force_numbers(series: dict, exp: Experiment, f0: float, f1: float) -> dict:
    """The summary's figures of the contact force: settling, peak-to-peak per second, time out of contact."""
    t, fw = series["t"], series["contact_force"]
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
    held_last = bool(np.all(inside[last_s])) if np.any(last_s) else True
    return {
        "settled": bool(p2p_last <= 0.01 * ref and held_last),
        "force_p2p_last_s": p2p_last,
        "steady_force": float(np.mean(fw[last_s])) if np.any(last_s) else float(fw[-1]),
        "expected_steady_force": float(f1),
        "initial_force": float(f0),
        "force_step": float(f1 - f0),
        "settle_tolerance": 0.01 * ref,
        "force_p2p_windows": windows,
        "max_force": float(np.max(fw)),
        "min_force": float(np.min(fw)),
        "time_out_of_contact": float(np.sum(dt[~inside[:-1]])) if t.size > 1 else 0.0,
    }


def _q_mode(use_q: bool, q_time: float | None) -> str:
    if not use_q:
        return "none"
    return "from the start" if q_time is None else f"switched on at {q_time:g} s"


def summarise(
    rows: list,
    *,
    problem: Problem,
    design: Design,
    experiment: Experiment,
    use_q: bool,
    q_time: float | None,
    sampled: bool,
    scenario: int,
    losses: int,
    f0: float,
    f1: float,
) -> Simulation:
    """The :class:`Simulation` of recorded rows (one tuple per time, the values of :data:`COLUMNS`).

    ``losses`` counts the transitions from contact to free; ``f0`` and ``f1`` [N] are the
    static wall forces before and after the step. The summary's keys are those of
    :func:`synth.simulate.contact.simulate`.
    """
    exp = experiment
    series = _series(rows)
    numbers = _force_numbers(series, exp, f0, f1)
    q_mode = _q_mode(use_q, q_time)
    runtime = problem.runtime
    summary = {
        "settled": numbers.pop("settled"),
        "force_p2p_last_s": numbers.pop("force_p2p_last_s"),
        "contact_losses": int(losses),
        **numbers,
        "controller": "sampled" if sampled else "continuous",
        "sample_time": runtime.sample_time if sampled else None,
        "delay_samples": runtime.delay_samples if sampled else None,
        "q": q_mode,
        "limits": (
            {"output_limit": runtime.output_limit, "rate_limit": runtime.rate_limit}
            if sampled
            else "not applied: the continuous law (runtime.output_limit and "
            "rate_limit act on the sampled controller, --sampled)"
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
    title = (
        f"{problem.name}: wall {exp.wall_stiffness:g} N/m, "
        f"{'sampled' if sampled else 'continuous'} controller, Q {q_mode}"
    )
    return Simulation(series, summary, title, tuple(marks))
