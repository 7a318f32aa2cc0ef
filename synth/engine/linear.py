"""The rig's sampled loop linearised in MuJoCo: the multibody counterpart of :mod:`synth.criteria.sampled_loop`.

At the contact pose (base at rest) MuJoCo gives the joint-space inertia ``M`` and the tip
Jacobian ``J`` (all joints, base slides included). In contact with a linear wall the
linearised rig is ``M δq'' + D δq' + K δq = B_F F + B_t F_t`` with ``K`` the base springs
plus ``k_e jₙᵀ jₙ`` (``jₙ = nᵀ J``), ``D`` the base dampers plus ``b_e jₙᵀ jₙ``, and
``B_F = J_armᵀ n``, ``B_t = J_armᵀ t`` (one column per tangent) on the arm's joints. It is discretised exactly with
a zero-order hold at ``Ts`` and closed with the controller as it runs: ``H(z)`` as its
sections (:func:`synth.model.closed_loop.law_realisation`), ``F = H F_e − kp X_r − kd V_r``, the
tangential PD, both applied ``delay_samples`` later. Stability is judged as in
:mod:`synth.criteria.sampled_loop`: ``σ = max ln|z| / Ts`` [1/s] below ``−1e−7/Ts``.

The preload's geometric stiffness (``∂(Jᵀ f_0)/∂q``) is left out: the wall's push and the
commanded ``Jᵀ f_0 n`` carry it with opposite signs at the equilibrium.

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from synth.engine.mujoco_rig import build_model
from synth.engine.rig import Rig
from synth.extras import require
from synth.model.closed_loop import law_realisation
from synth.model.design import Design
from synth.model.law import discrete_law
from synth.model.plant import plant_of
from synth.problem.spec import Problem

__all__ = ["multibody_decay_rate", "multibody_limit"]


def _linear_rig(rig: Rig):
    mujoco = require("mujoco")  # heavy optional library

    _, model = build_model(rig, timestep=1e-4)
    data = mujoco.MjData(model)
    nb = len(rig.modes)
    data.qpos[nb:] = rig.pose
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac, None, model.site("tip").id)
    n, t = rig.normal3, rig.tangents
    arm = np.zeros(model.nv)
    arm[nb:] = 1.0
    return mass, n @ jac, (n @ jac) * arm, (t @ jac) * arm, nb


def _plant(rig: Rig, wall: float, ts: float):
    mass, jn, jr, jt, _ = _linear_rig(rig)
    nv = mass.shape[0]
    stiff, damp = np.zeros((nv, nv)), np.zeros((nv, nv))
    for i, (_, b, k) in enumerate(rig.modes):
        stiff[i, i], damp[i, i] = k, b
    stiff += wall * np.outer(jn, jn)
    damp += rig.wall_damping * np.outer(jn, jn)
    minv = np.linalg.inv(mass)
    a = np.block([[np.zeros((nv, nv)), np.eye(nv)], [-minv @ stiff, -minv @ damp]])
    inputs = np.column_stack([jr, *jt])  # F, then F_t per tangent; jr, jt are Jᵀ n, Jᵀ t on the arm
    b = np.vstack([np.zeros_like(inputs), minv @ inputs])
    m = inputs.shape[1]
    em = np.zeros((2 * nv + m, 2 * nv + m))
    em[: 2 * nv, : 2 * nv], em[: 2 * nv, 2 * nv :] = a, b
    phi = expm(em * ts)
    z = np.zeros(nv)
    outputs = {  # rows over the plant state (δq, δq')
        "f_e": np.concatenate([-wall * jn, -rig.wall_damping * jn]),
        "x_r": np.concatenate([jr, z]),
        "v_r": np.concatenate([z, jr]),
        "x_t": np.hstack([jt, np.zeros_like(jt)]),  # one row per tangent
        "v_t": np.hstack([np.zeros_like(jt), jt]),
    }
    return phi[: 2 * nv, : 2 * nv], phi[: 2 * nv, 2 * nv :], outputs


def multibody_decay_rate(rig: Rig, problem: Problem, design: Design, wall: float) -> float:
    """Worst ``σ`` [1/s] of the linearised rig's sampled loop against a wall ``wall`` [N/m] (negative: stable)."""
    rt = problem.runtime
    law = discrete_law(
        plant_of(problem),
        design,
        sample_time=rt.sample_time,
        delay_samples=rt.delay_samples,
        method=rt.method,
        prewarp=rt.prewarp,
    )
    ah, bh, ch, dh = law_realisation(law)
    ad, bd, y = _plant(rig, wall, law.sample_time)
    k_t, d_t = rig.tangential_gains()
    n_p, n_h, delay, m = ad.shape[0], ah.shape[0], int(law.delay_samples), bd.shape[1]
    n = n_p + n_h + m * delay
    commands = np.zeros((m, n))  # rows: F, then F_t per tangent
    commands[0, :n_p] = dh[0, 0] * y["f_e"] - law.kp * y["x_r"] - law.kd * y["v_r"]
    commands[0, n_p : n_p + n_h] = ch[0]
    commands[1:, :n_p] = -k_t[:, None] * y["x_t"] - d_t[:, None] * y["v_t"]
    loop = np.zeros((n, n))
    loop[:n_p, :n_p] = ad
    loop[n_p : n_p + n_h, :n_p] = np.outer(bh[:, 0], y["f_e"])
    loop[n_p : n_p + n_h, n_p : n_p + n_h] = ah
    if delay == 0:
        loop[:n_p, :] += bd @ commands
    else:
        first = n_p + n_h  # buffer: the m commands of each sample, newest first
        loop[:n_p, first + m * (delay - 1) : first + m * delay] = bd
        loop[first : first + m, :] = commands
        for i in range(1, delay):
            loop[first + m * i : first + m * i + m, first + m * (i - 1) : first + m * i] = np.eye(m)
    mag = np.abs(np.linalg.eigvals(loop))
    return float(np.max(np.log(mag[mag > 0])) / law.sample_time)


def multibody_limit(
    rig: Rig, problem: Problem, design: Design, *, lo: float = 1e2, hi: float = 1e7, per_decade: int = 40
) -> float | None:
    """[N/m] top of the linearised rig's stable wall interval that starts at ``lo``, on a log grid refined by
    bisection; None when ``lo`` is unstable."""
    tol = -1e-7 / problem.runtime.sample_time
    walls = np.logspace(math.log10(lo), math.log10(hi), int(math.log10(hi / lo) * per_decade) + 1)
    stable = [multibody_decay_rate(rig, problem, design, k) < tol for k in walls]
    if not stable[0]:
        return None
    if all(stable):
        return float(hi)
    i = stable.index(False)
    a, b = walls[i - 1], walls[i]
    while b / a > 1 + 1e-4:
        mid = math.sqrt(a * b)
        a, b = (mid, b) if multibody_decay_rate(rig, problem, design, mid) < tol else (a, mid)
    return float(a)
