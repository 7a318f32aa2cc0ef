"""The exported controller running the rig in MuJoCo: the seed's contact test (§4.1.3) in the engine.

Every ``Ts`` (the controller's sample time) the loop reads MuJoCo's sensors — the tip's
force sensor (its component along the normal is the wall's push ``f_w``), the tip's
position relative to the plate and the velocities of tip and plate — and steps the
controller :class:`synth.export.runtime.Controller` with ``f_e = -f_w``, ``x_rel = X_r``,
``v_rel = V_r`` and the set-point. The force command ``F`` along the normal and the
tangential PD's ``F_t = -k_t (x_t - x_t0) - d_t v_t`` (one per tangent ``t``: one for a
planar arm, two for a spatial one) become the joint torques ``τ = Jᵀ (F n + Σ F_t t)``
(``J`` at the sampled pose), applied ``delay_samples`` samples
later and held (zero-order hold) over the next ``Ts``. Between samples MuJoCo integrates
``substeps`` physics steps; at each the wall force is set from the tip's penetration
(see :mod:`synth.engine.mujoco_rig`).

The run starts at rest in the static equilibrium of the one-DOF model (which is also the
rig's: the wall's push ``f_0`` balances ``τ = Jᵀ f_0 n`` and compresses each base mode by
``f_0/k_i``); each controller is brought to that equilibrium by stepping it on the
constant measurements. With Q switched on late, the controllers without and with Q run
side by side on the same measurements, as in :func:`synth.simulate.contact.simulate`. Times in s,
forces in N, positions in m.

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from synth.controller.file import discrete_for, discrete_section
from synth.engine.mujoco_rig import build_model
from synth.engine.rig import Rig
from synth.export.runtime import Controller
from synth.export.stock_runtime import StockServo
from synth.extras import require
from synth.model.arm import UrdfArm
from synth.model.design import Design
from synth.model.plant import plant_of
from synth.model.stock_law import StockDesign
from synth.problem.spec import Experiment, Problem
from synth.simulate.shared import Simulation, equilibrium, summarise, without_q

__all__ = ["SUBSTEPS", "EngineRun", "controllers", "engine_run", "static_push"]

#: physics steps per controller sample (``timestep = Ts / SUBSTEPS``)
SUBSTEPS = 10

#: controller steps at most while bringing a controller to the static equilibrium (:func:`_warm_up`): a lag of 10 s
#: at 1 ms settles to rounding (1e-13, about 30 time constants) in some 300 000 steps
_WARMUP_MAX = 400_000


@dataclass(frozen=True)
class EngineRun:
    """A contact test run in MuJoCo: the one-DOF simulator's :class:`~synth.simulate.contact.Simulation` and the
    model."""

    simulation: Simulation
    model_xml: str

    @property
    def summary(self) -> dict:
        return self.simulation.summary

    @property
    def series(self) -> dict:
        return self.simulation.series


def controllers(problem: Problem, design: Design, data: dict | None = None):
    """``(without Q, with Q, discrete section)``: runtimes of the design without and with Q.

    With ``data`` (a ``controller.json``) holding a ``discrete`` section, the design's
    runtime is built from it and the one without Q with its settings (sample time,
    method, prewarp); otherwise both from the problem's ``runtime``.
    """
    if isinstance(design, StockDesign):  # the stock update and the robot's loop; its section: sample time and delay
        rt = problem.runtime
        servo = StockServo(design, output_limit=rt.output_limit, rate_limit=rt.rate_limit)
        return servo, servo, {"sample_time": rt.sample_time, "delay_samples": rt.delay_samples}
    given = (data or {}).get("discrete")
    keys = (
        {}
        if not given
        else {"sample_time": given["sample_time"], "method": given["method"], "prewarp": given.get("prewarp")}
    )

    def of(d: Design) -> dict:
        return {"problem": {"name": problem.name}, "discrete": discrete_section(discrete_for(problem, d, **keys))}

    section = given if given else of(design)["discrete"]
    with_q = Controller.from_dict(data if given else {"problem": {"name": problem.name}, "discrete": section})
    return Controller.from_dict(of(without_q(design))), with_q, section


def _warm_up(ctrl, f_e: float, x_rel: float, x_set: float, mass: dict) -> float:
    """Step ``ctrl`` on constant measurements until its output stops changing; returns it [N]."""
    last = ctrl.step(f_e, x_rel, 0.0, x_set, **mass)
    still = 0
    for _ in range(_WARMUP_MAX):
        out = ctrl.step(f_e, x_rel, 0.0, x_set, **mass)
        still = still + 1 if abs(out - last) <= 1e-13 * max(1.0, abs(out)) else 0
        last = out
        if still >= 50:  # 50 in a row: one step that happens to change less (a turning point) does not end it
            break
    return last


class _Rig:
    """MuJoCo model and data of a rig, with the few ids and readings the loop needs."""

    def __init__(self, rig: Rig, timestep: float):
        mujoco = require("mujoco")  # heavy optional library

        self.mj = mujoco
        self.rig = rig
        self.xml, self.model = build_model(rig, timestep=timestep)
        self.data = mujoco.MjData(self.model)
        self.n = rig.normal3
        self.t = rig.tangents  # rows: the tangents
        self.nb = len(rig.modes)
        self.tip = self.model.site("tip").id
        self.body = self.model.body("sensor").id
        self.sensor = {
            name: self.model.sensor(name).adr[0]
            for name in ("tip_force", "tip_rel", "tip_vel", "plate_vel", "plate_pos", "base_acc")
        }
        self.k, self.b, self.s = rig.wall_stiffness, rig.wall_damping, rig.surface
        self._vel = np.zeros(6)
        self._jac = np.zeros((3, self.model.nv))
        # views into MuJoCo's arrays (fixed memory), read and written in plain floats for speed
        self._pos = self.data.site_xpos[self.tip]
        self._force = self.data.xfrc_applied[self.body]
        self._normal = tuple(float(v) for v in self.n)
        self.contact, self.losses = True, 0  # contact transitions from contact to free, per physics step

    def wall(self) -> float:
        """Set the wall's force on the tip from the current kinematics; returns its push [N]."""
        (nx, ny, nz), pos = self._normal, self._pos
        x = nx * pos[0] + ny * pos[1] + nz * pos[2] - self.s
        push = 0.0
        if x > 0.0:
            v = 0.0
            if self.b:
                self.mj.mj_objectVelocity(self.model, self.data, self.mj.mjtObj.mjOBJ_SITE, self.tip, self._vel, 0)
                v = nx * self._vel[3] + ny * self._vel[4] + nz * self._vel[5]
            push = max(0.0, self.k * x + self.b * v)
        self._force[0] = -push * nx
        self._force[1] = -push * ny
        self._force[2] = -push * nz
        return push

    def _touch(self, now: bool) -> None:
        self.losses += self.contact and not now
        self.contact = now

    def advance(self, substeps: int) -> None:
        """``substeps`` physics steps, the wall set before each; then every derived quantity (sensors) at the new
        state."""
        mj, model, d = self.mj, self.model, self.data
        for _ in range(substeps):
            mj.mj_step1(model, d)
            self._touch(self.wall() > 0.0)
            mj.mj_step2(model, d)
        mj.mj_kinematics(model, d)
        self._touch(self.wall() > 0.0)
        mj.mj_forward(model, d)

    def read(self, name: str, size: int = 3) -> np.ndarray:
        adr = self.sensor[name]
        return self.data.sensordata[adr : adr + size]

    def measure(self) -> dict:
        """Sensor readings at the current state (after ``mj_forward``), projected on normal and tangent."""
        d = self.data
        force = d.site_xmat[self.tip].reshape(3, 3) @ self.read("tip_force")
        rel, vrel = self.read("tip_rel"), self.read("tip_vel") - self.read("plate_vel")
        x_b = float(self.n @ self.read("plate_pos"))
        x_r = float(self.n @ rel) - self.s
        return {
            "f_w": float(self.n @ force),
            "x_r": x_r,
            "v_r": float(self.n @ vrel),
            "x_t": self.t @ rel,
            "v_t": self.t @ vrel,
            "x_b": x_b,
            "x": x_r + x_b,
            "acc": float(self.n @ self.read("base_acc")),
        }

    def settle_at(self, f0: float, x_r: float) -> None:
        """Put the rig at rest in the static equilibrium with the wall's push ``f0`` [N] and relative position
        ``x_r`` [m]."""
        d = self.data
        for i, (_, _, k) in enumerate(self.rig.modes):
            d.qpos[i] = -f0 / k
        d.qpos[self.nb :] = self.rig.joint_angles(x_r)
        d.qvel[:] = 0.0
        self.mj.mj_forward(self.model, d)  # kinematics and Jacobians at the new pose
        self.wall()
        d.ctrl[:] = self.torques(f0, np.zeros(len(self.t)))
        self.mj.mj_forward(self.model, d)

    def normal_mass(self, tangential: str) -> float:
        """The arm's mass along the normal [kg] at the current pose, from MuJoCo's own joint-space inertia and tip
        Jacobian (the arm's joints, the base held).

        ``tangential`` ``free``: ``1/(nᵀ J M⁻¹ Jᵀ n)``; ``held``: ``nᵀ Λ n`` with ``Λ`` the inverse of ``J M⁻¹ Jᵀ`` on
        the span of ``n`` and the tangents (docs/theory.md section 10).
        """
        full = np.zeros((self.model.nv, self.model.nv))
        self.mj.mj_fullM(self.model, self.data, full)
        self.mj.mj_jacSite(self.model, self.data, self._jac, None, self.tip)
        j = self._jac[:, self.nb :]
        plane = np.column_stack([self.n, *self.t])
        mobility = plane.T @ j @ np.linalg.solve(full[self.nb :, self.nb :], j.T) @ plane
        return float(1.0 / mobility[0, 0]) if tangential == "free" else float(np.linalg.inv(mobility)[0, 0])

    def torques(self, force: float, tangential) -> np.ndarray:
        """Joint torques [N m] ``Jᵀ (force n + Σ tangential_i t_i)``, ``J`` MuJoCo's tip Jacobian at the current
        pose; ``tangential`` one force [N] per tangent."""
        self.mj.mj_jacSite(self.model, self.data, self._jac, None, self.tip)
        return self._jac[:, self.nb :].T @ (force * self.n + np.asarray(tangential) @ self.t)


def _variants(design: Design, plain, with_q, use_q: bool, q_time):
    if not use_q:
        return [without_q(design)], [plain]
    if q_time is None:
        return [design], [with_q]
    return [without_q(design), design], [plain, with_q]


def _run_samples(
    r: _Rig,
    ctrls,
    setpoint,
    active,
    *,
    n_samples: int,
    ts: float,
    delay: int,
    substeps: int,
    f0: float,
    tangential,
    law_mass: str | None,
) -> list:
    """Step the controllers every ``ts`` [s] on the rig's sensors for ``n_samples`` samples; returns the recorded rows.

    ``law_mass`` (``free`` or ``held``) when the law takes its mass: each sample it gets the
    arm's mass along the normal at MuJoCo's current pose (:meth:`_Rig.normal_mass`).
    """
    k_t, d_t = tangential
    x_t0 = r.measure()["x_t"]
    held = (r.torques(f0, np.zeros(len(r.t))), f0)
    buffer = [held] * delay
    rows = []
    for k in range(n_samples + 1):
        tk = k * ts
        m = r.measure()
        x_set, i = setpoint(tk), active(tk)
        if k < n_samples:
            mass = {} if law_mass is None else {"mass": r.normal_mass(law_mass)}
            outs = [c.step(-m["f_w"], m["x_r"], m["v_r"], x_set, **mass) for c in ctrls]
            command = (r.torques(outs[i], -k_t * (m["x_t"] - x_t0) - d_t * m["v_t"]), outs[i])
            if delay:
                buffer.append(command)
                held = buffer.pop(0)
            else:
                held = command
        rows.append((tk, m["f_w"], m["acc"], m["x"], m["x_b"], m["x_r"], x_set, held[1], i, r.contact))
        if k == n_samples:
            break
        r.data.ctrl[:] = held[0]
        r.advance(substeps)
    return rows


def engine_run(
    rig: Rig,
    problem: Problem,
    design: Design,
    *,
    controller_data: dict | None = None,
    use_q: bool = True,
    q_on_time: float | None = None,
    experiment: Experiment | None = None,
    substeps: int = SUBSTEPS,
) -> EngineRun:
    """Run the contact test of ``experiment`` (default ``problem.experiment``) on ``rig`` in MuJoCo.

    Parameters
    ----------
    rig : Rig
        Arm, pose, normal, base modes and the wall (its stiffness and damping replace
        the experiment's).
    problem : Problem
        Its ``runtime`` (sample time, delay, discretisation) unless ``controller_data`` has one.
    design : Design
        The design; its version without Q runs for ``use_q=False`` or before ``q_on_time``.
    controller_data : dict, optional
        ``controller.json`` content whose ``discrete`` section the design's runtime runs.
    use_q, q_on_time
        As :func:`synth.simulate.contact.simulate`.
    substeps : int
        Physics steps per controller sample.

    Returns
    -------
    EngineRun
        ``summary`` has the keys of :func:`synth.simulate.contact.simulate` and ``engine``.
    """
    exp = experiment if experiment is not None else problem.experiment
    exp = exp.model_copy(update={"wall_stiffness": rig.wall_stiffness, "wall_damping": rig.wall_damping})
    plant = plant_of(problem)
    modes = np.array(rig.modes, dtype=float).reshape(-1, 3)
    q_time = None if not use_q else (q_on_time if q_on_time is not None else exp.q_on_time)
    plain, with_q, section = controllers(problem, design, controller_data)
    designs, ctrls = _variants(design, plain, with_q, use_q, q_time)
    ts, delay = float(section["sample_time"]), int(section["delay_samples"])

    def setpoint(t):
        return exp.initial_penetration + (exp.step if t >= exp.step_time - 1e-9 * ts else 0.0)

    def active(t):
        return 1 if (len(ctrls) == 2 and t >= q_time - 1e-9 * ts) else 0

    law_mass = str(problem.manipulator.tangential) if ctrls[0].mass_range is not None else None
    plant, designs = _law_at_pose(plant, designs, rig, law_mass)
    r, f0, f1 = _at_rest(rig, ctrls, plant, modes, designs, exp, ts / substeps, law_mass, setpoint(0.0), active)
    tangential = rig.tangential_gains()
    rows = _run_samples(
        r,
        ctrls,
        setpoint,
        active,
        n_samples=round(exp.duration / ts),
        ts=ts,
        delay=delay,
        substeps=substeps,
        f0=f0,
        tangential=tangential,
        law_mass=law_mass,
    )
    sim = summarise(
        rows,
        problem=problem,
        design=design,
        experiment=exp,
        use_q=use_q,
        q_time=q_time,
        sampled=True,
        scenario=0,
        losses=r.losses,
        f0=f0,
        f1=f1,
    )
    return EngineRun(_engine_summary(sim, rig, problem, ts, delay, substeps, tangential), r.xml)


def _at_rest(rig: Rig, ctrls, plant, modes, designs, exp: Experiment, step: float, law_mass, x_set: float, active):
    """``(rig, f0, f1)``: the rig (physics step ``step`` [s]) and its controllers at rest in the static equilibrium of
    the set-point ``x_set`` [m], with the contact force there and after the step [N]."""
    x0, f0 = equilibrium(plant, modes, designs[0], exp.initial_penetration, rig.wall_stiffness)
    _, f1 = equilibrium(
        plant, modes, designs[active(exp.duration)], exp.initial_penetration + exp.step, rig.wall_stiffness
    )
    x_r0 = x0 + f0 * float(np.sum(1.0 / modes[:, 2])) if len(modes) else x0
    r = _Rig(rig, step)
    r.settle_at(f0, x_r0)
    for ctrl in ctrls:
        if isinstance(ctrl, StockServo):  # an integrator: at rest wherever it stops, so put where the rig rests
            ctrl.settle(-f0, x_r0, x_set, f0)
            continue
        _warm_up(ctrl, -f0, x_r0, x_set, {} if law_mass is None else {"mass": r.normal_mass(law_mass)})
    return r, f0, f1


def _law_at_pose(plant, designs, rig: Rig, law_mass: str | None):
    """The plant and designs of the law as it runs at the rig's pose: where it takes the pose's mass, built with
    ``m_n`` there (gains scaled); else the nominal model."""
    if law_mass is None:
        return plant.nominal, designs
    m = rig.normal_mass(law_mass)
    return plant.at_masses(m, m), [d.scaled_gains(plant.gain_scale(m)) for d in designs]


def _engine_summary(
    sim: Simulation, rig: Rig, problem: Problem, ts: float, delay: int, substeps: int, tangential
) -> Simulation:
    mujoco = require("mujoco")  # heavy optional library

    summary = dict(sim.summary)
    summary["sample_time"], summary["delay_samples"] = ts, delay
    summary["controller"] = "sampled (synth.export.runtime.Controller)"
    summary["engine"] = {
        "name": "mujoco",
        "version": mujoco.__version__,
        "integrator": "Euler",
        "timestep": ts / substeps,
        "substeps": int(substeps),
        "pose": list(rig.pose),
        "normal": list(rig.normal),
        "arm": {"urdf": str(rig.arm.urdf), "tip": rig.arm.tip}
        if isinstance(rig.arm, UrdfArm)
        else {"links": len(rig.arm.links)},
        "tangents": rig.tangents.tolist(),
        "normal_mass_held": rig.normal_mass("held"),
        "normal_mass_free": rig.normal_mass("free"),
        "problem_mass": float(plant_of(problem).m),
        "base_modes": [list(m) for m in rig.modes],
        "tangential_pd": {"kp": np.asarray(tangential[0]).tolist(), "kd": np.asarray(tangential[1]).tolist()},
        "wall": "applied force max(0, k_e X + b_e X') for X > 0 on the tip body, set every physics step",
        "gravity": "off (the arm moves in the horizontal plane)"
        if rig.arm.task_dim == 2
        else "off (ideal gravity compensation)",
    }
    title = sim.title.split(":", 1)[-1].replace(
        "sampled controller", f"MuJoCo rig at pose {np.round(rig.pose, 4).tolist()} rad"
    )
    return replace(sim, summary=summary, title=f"{problem.name}:{title}")


def static_push(
    rig: Rig, force: float, *, duration: float = 2.0, sample_time: float = 1e-3, substeps: int = SUBSTEPS
) -> dict:
    """Push the tip into the wall with a constant ``force`` [N] along the normal and read the sensors at the end.

    From rest touching the wall, the torques ``Jᵀ (force n + F_t t)`` (the tangential PD
    holding the tip) are updated every ``sample_time`` [s] for ``duration`` [s]. Returns the
    last readings: ``force`` (the tip force sensor along the normal, N), ``penetration``
    ``X`` [m], ``base`` ``X_b`` [m] and ``stiffness`` = force / penetration [N/m].
    """
    r = _Rig(rig, sample_time / substeps)
    r.settle_at(0.0, 0.0)
    k_t, d_t = rig.tangential_gains()
    x_t0 = r.measure()["x_t"]
    for _ in range(round(duration / sample_time)):
        m = r.measure()
        r.data.ctrl[:] = r.torques(force, -k_t * (m["x_t"] - x_t0) - d_t * m["v_t"])
        r.advance(substeps)
    m = r.measure()
    return {
        "force": m["f_w"],
        "penetration": m["x"],
        "base": m["x_b"],
        "stiffness": m["f_w"] / m["x"] if m["x"] > 0 else 0.0,
    }
