"""Sequential convex programming with cvxpy: each step a second-order cone program.

Backend name ``cvxpy``. Frequencies are in rad/s; the variables are the
layout's log coordinates (:class:`synth.synthesis.layout.Layout`).

The convex structure (docs/theory.md sections 2 and 4)
-----------------------------------------------
Write ``P = 1/Q`` and ``beta = delta/Q`` (``B A G_b`` for the position scheme,
``K G_b`` for the force scheme; ``beta`` depends on the servo, not on Q). Then
``T/G_d = A (1 + delta)/(c + delta) = A (P + beta)/(A + beta)``, which is
*affine* in ``P``. For a section ``i`` of Q's cascade,
``P = D_i(s) * [prod_{j != i} D_j(s) / N(s)]`` is linear in the coefficients of
that section's denominator ``D_i`` when everything else is held. So with the
servo, the numerator (the zeros) and the other sections held, the objective
``sum_k w_k |T/G_d - 1|^2`` is a convex quadratic in those coefficients, exactly.

(3.55) in P-coordinates: with ``R = gamma |beta| / rho`` (``rho`` the target
``robustness.max_ratio``), the ratio is ``>= rho`` at ``w`` exactly when ``P``
lies in

    S(w) = union over u >= 0 of the closed disks centred u A with radius R |1 - u|.

(From ``d(c)``: the ratio is ``>= rho`` iff some ``p`` on the line through 1 and
``c = A/P`` outside the open segment, ``p = 1 + t (c - 1)`` with ``t <= 0`` or
``t >= 1``, has ``|p| <= gamma |beta| / (rho |P|)``; multiplying by ``P`` gives
``|(1 - t) P + t A| <= R``, i.e. ``|P - u A| <= R |1 - u|`` with ``u = t/(t - 1)``.)
``S`` is the union of two convex pieces: ``u in [0, 1]`` (the convex hull of the
disk ``|P| <= R`` and the point ``A``) and ``u >= 1`` (a cone with apex ``A``
and half-angle ``asin(R/|A|)``); :func:`~synth.synthesis.backends.scp_geometry.bad_set` gives the signed distance to
each and an outward normal. A convex inner approximation of the complement
around the current ``P_k`` is the intersection of two half-planes, each
bounded by the supporting line of one piece at the point nearest ``P_k``.
Where ``R >= |A|`` the set is the whole plane: no Q reaches ``rho`` there
(the bound of docs/theory.md section 4); those frequencies get no constraint rows and
stay counted as violated.

With ``phase: known`` the criterion is no crossing per base model: the bad set
of ``P + beta`` is a convex cone with apex 0 (:func:`~synth.synthesis.backends.scp_geometry.crossing_set`), one piece.
With ``environment: passive``, ``Im T <= -eps |T|`` confines ``P + beta`` to a
convex cone per base model (:func:`~synth.synthesis.backends.scp_geometry.passive_set`): two exact linear rows.

The steps
---------
Each step picks one section's denominator as the exact block (cycling over
sections) and solves, with cvxpy (CLARABEL, else ECOS if installed, else SCS), a convex
problem in the relative change ``zeta`` of those coefficients and, unless
``hold``, a step ``dtheta`` of every other variable (servo, numerator zeros,
the other sections), which enters through a first-order expansion:

- objective: ``sum_k w_k |e_k + E_zeta zeta + E_theta dtheta|^2`` (``cp.sum_squares``
  on its QR factor), or an epigraph over base models / for ``band_max``;
- (3.55) rows at every constraint frequency (the slots plus every point of the
  design grid; rows that no step inside the trust region can reach are left
  out, which is exact for the ``zeta`` part since ``|n . dP| <= |dP|``);
- the structure's bounds and order conditions as linear rows that imply them
  (:func:`~synth.synthesis.backends.scp_structure.structure_linear`: exact where only the block's coefficient enters,
  else tangents and chords);
- a trust region: ``|zeta| <= 1/2`` (keeps every coefficient positive, so every
  denominator stays Hurwitz: first-order sections and second-order ones with
  positive coefficients) and ``|dtheta| <= r_theta``, adapted.

A step is accepted only after an exact evaluation: at every constraint
frequency the ratio stays ``<= rho`` (to a relative ``1e-7``) and ``J`` does
not increase. With ``dtheta = 0`` the model is exact in the objective and an
inner approximation in the constraint, so a pure block step is feasible by
construction. A step that also moves the other variables and lands outside the
constraint is corrected by up to three pure block steps at its new values; if it
is still outside, or not better, it is rejected and ``r_theta`` shrinks (to 0,
which leaves the pure block step). Hence every accepted iterate is feasible at
the constraint frequencies once one is. An infeasible start (an exchange round
adds the frequencies where the previous design failed) is first restored: a
penalised slack on the violated rows, the largest violation decreasing at every
accepted step. The iteration stops when the model predicts, or a step achieves,
a relative improvement of ``J`` below ``1e-6`` (on every block in turn).

With ``phase: unknown`` the sets ``S`` grow with ``R``, so at each frequency
only the base model with the largest ``|beta|`` matters (the same one for every
design, since the servo and Q scale all models alike): two rows per frequency.

Mapping back: the coefficients are those of the structure's own sections
(``tau s + 1``; ``s^2/w^2 + 2 zeta s/w + 1``), so every accepted point is a point
of the layout: a ``lag`` keeps real roots section by section, and its bounds and
``tau1 <= tau2`` hold by the constraints above. Nothing needs re-fitting.

With ``hold=True`` (:func:`scp`) only the denominators move: the fixed-numerator,
fixed-servo programme, every iterate feasible by construction.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass

import numpy as np

from synth.criteria.criterion import CriterionFormError
from synth.criteria.crossing import CROSSING_MARGIN
from synth.criteria.passivity import PASSIVE_MARGIN
from synth.extras import require
from synth.model.cplx import jw
from synth.model.loop import poly_eval
from synth.synthesis.backends._common import objective_rows, require_continuous, responses, violation_rows
from synth.synthesis.backends.base import SampledSlots, SidedSlots, SolveResult
from synth.synthesis.backends.scp_geometry import bad_set, crossing_set, passive_set
from synth.synthesis.backends.scp_structure import (
    Block,
    StructureRows,
    block_structure_rows,
    blocks_of,
    structure_linear,
)
from synth.synthesis.context import Context
from synth.synthesis.objective import grid_of

__all__ = ["CvxpyBackend", "scp", "ScpRun", "ScpStep", "bad_set", "crossing_set", "passive_set", "SOLVERS"]

#: solvers tried in order (those that ship with cvxpy)
SOLVERS = ("CLARABEL", "ECOS", "SCS")

_FD = 1e-5  # central-difference step in log coordinates
_R_ZETA = 0.5  # trust region on the relative change of the free coefficients
_R_THETA0, _R_THETA_MIN, _R_THETA_MAX = 0.5, 1e-4, 2.0  # trust region on the other variables (log units)
_R_THETA_STATIONARY = 1e-2  # no predicted decrease within this radius (or with hold) ends the iteration
_MAX_ITER = 80
_TOL = 1e-6  # relative improvement of J that ends the iteration
_FEAS_TOL = 1e-7  # relative tolerance of the constraint in the acceptance test
_MARGIN = 1e-6  # rows ask for this relative clearance, so the solver's tolerance cannot break them
_PENALTY = 1e2  # weight of the restoration slack against J/J_k
_SLACK_FLOOR = 1e-3  # the slack variable spans at least this relative violation
_ROW_BLOCK = 256  # row capacity of a compiled problem: this times a power of two


@functools.lru_cache(maxsize=64)
def _program(n_d: int, n: int, n_scen: int, kind: str, n_band: int, cap: int, n_struct: int):
    """The parametrised cvxpy problem of one block structure (DPP: compiled once, re-solved with new data).

    The variable is ``v`` in the unit box, ``z = (zeta, dtheta) = mid + half * v``
    (so a pinned entry has ``half = 0`` and no box degenerates), and the slack is
    ``cap * t`` with ``t`` in ``[0, 1]``; every datum is a parameter. All
    constraints are linear but the objective's second-order cones (exponential
    cones, which an exact ``log`` would need, stall CLARABEL).
    """
    cp = require("cvxpy")  # heavy optional library: imported where the program is built

    nz = n_d + n
    v = cp.Variable(nz)
    t = cp.Variable()
    par = {
        "G": cp.Parameter((cap, nz)),
        "rhs": cp.Parameter(cap),
        "mcap": cp.Parameter(cap, nonneg=True),
        "pen": cp.Parameter(nonneg=True),
    }
    cons = [par["G"] @ v + cp.multiply(par["mcap"], t) >= par["rhs"], v >= -1.0, v <= 1.0, t >= 0.0, t <= 1.0]
    if n_struct:
        par["A_s"] = cp.Parameter((n_struct, nz))
        par["b_s"] = cp.Parameter(n_struct)
        cons.append(par["A_s"] @ v <= par["b_s"])
    if kind == "max":
        par["Er"] = cp.Parameter((n_scen * n_band, nz))
        par["Ei"] = cp.Parameter((n_scen * n_band, nz))
        par["er"] = cp.Parameter(n_scen * n_band)
        par["ei"] = cp.Parameter(n_scen * n_band)
        tau = cp.Variable()
        cons.append(cp.norm(cp.vstack([par["Er"] @ v + par["er"], par["Ei"] @ v + par["ei"]]), 2, axis=0) <= tau)
        fit = tau
    else:
        quads = []
        for sc in range(n_scen):
            par[f"R{sc}"] = cp.Parameter((nz, nz))
            par[f"r{sc}"] = cp.Parameter(nz)
            par[f"c{sc}"] = cp.Parameter()
            quads.append(cp.sum_squares(par[f"R{sc}"] @ v + par[f"r{sc}"]) + par[f"c{sc}"])
        if n_scen == 1:
            fit = quads[0]
        else:
            tau = cp.Variable()
            cons += [q <= tau for q in quads]
            fit = tau
    prob = cp.Problem(cp.Minimize(fit + par["pen"] * t), cons)
    return prob, v, fit, par


@functools.lru_cache(maxsize=1)
def _installed() -> tuple[str, ...]:
    cp = require("cvxpy")  # heavy optional library

    have = cp.installed_solvers()
    return tuple(s for s in SOLVERS if s in have)


def _solve_program(prob, solver: str | None):
    cp = require("cvxpy")  # heavy optional library

    names = (solver,) if solver else _installed()
    for name in names:
        try:
            prob.solve(solver=name)
        except cp.error.SolverError:
            continue
        if prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            return name
    return None


# ---- evaluation ------------------------------------------------------------------------------


def _crossing_sets(ev: "_Eval", r, add) -> None:
    """No crossing: one cone per base model (:func:`~synth.synthesis.backends.scp_geometry.crossing_set`)."""
    tiny = np.finfo(float).tiny
    for b in r.beta:
        Y = r.P + b
        add(*crossing_set(Y, r.A[None, :] + b, CROSSING_MARGIN), np.maximum(np.abs(Y), tiny))


def _ratio_sets(ev: "_Eval", r, add) -> None:
    """(3.55): the bad set of the base model of largest ``|beta|`` (:func:`.scp_geometry.bad_set`)."""
    # the sets S grow with R, and the base model of largest |beta| is the same for every
    # candidate (|beta| = |B A| |G_b| or |K| |G_b|), so that model alone decides
    R = ev.ctx.plant.gamma * np.abs(r.beta).max(axis=0) / ev.rho  # (S, nw)
    Aa = np.abs(r.A)[None, :]
    impossible = R >= Aa * (1.0 - 1e-12)
    add(*bad_set(r.P, r.A[None, :], np.minimum(R, Aa * (1.0 - 1e-12))), np.maximum(np.abs(r.P), R), impossible)


def _passive_sets(ev: "_Eval", r, add) -> None:
    """Passivity: two half-planes per base model (:func:`~synth.synthesis.backends.scp_geometry.passive_set`)."""
    for b in r.beta:
        add(*passive_set(r.P + b, r.A[None, :] + b, PASSIVE_MARGIN), np.abs(r.P) + np.abs(b))


#: the criteria this backend imposes, by key (:attr:`synth.criteria.criterion.Criterion.key`), and their linear rows
_SETS = {"no_crossing": _crossing_sets, "ratio": _ratio_sets, "passivity": _passive_sets}


class _Eval:
    """Exact evaluation of candidates at the constraint frequencies and the band."""

    def __init__(self, ctx, w_con: np.ndarray):
        self.ctx = ctx
        self.w_con = w_con
        self.rho = ctx.problem.robustness.max_ratio
        self.criteria = ctx.imposed
        for crit in self.criteria:
            if crit.key not in _SETS:
                raise CriterionFormError(
                    f"criterion '{crit.key}' has no convex sets in the cvxpy backend; use the default backend (ipopt)"
                )

    def rows(self, X):
        """Signed distances, unit normals, scales and the mask of frequencies no Q can meet,
        each shaped (S, K, nw) with K constraint rows per frequency; and the responses."""
        r = responses(self.ctx, X, self.w_con)
        hs, ns, scs, imps = [], [], [], []

        def add(h, n, scale, impossible=None):
            for k in range(h.shape[0]):
                hs.append(h[k])
                ns.append(n[k])
                scs.append(scale)
                imps.append(np.zeros(h[k].shape, dtype=bool) if impossible is None else impossible)

        for crit in self.criteria:
            _SETS[crit.key](self, r, add)
        return np.stack(hs, axis=1), np.stack(ns, axis=1), np.stack(scs, axis=1), np.stack(imps, axis=1), r

    def violation(self, X) -> np.ndarray:
        """Largest relative violation at the constraint frequencies (<= 0 holds), per candidate."""
        return violation_rows(self.ctx, X, self.w_con).max(axis=1)

    def errors(self, X):
        """``T/G_d - 1`` at the objective frequencies, (S, scen, nb), and ``de/dP`` (S, scen, nb)."""
        r = responses(self.ctx, X, self.ctx.w_obj)
        A = r.A[None, None, :]
        beta = np.swapaxes(r.beta, 0, 1)
        dedp = A / (A + beta)
        return dedp * (r.P[:, None, :] + beta) - 1.0, dedp

    def objective(self, X) -> np.ndarray:
        return objective_rows(self.ctx, X)


def _section_den(ctx, x: np.ndarray, section: int, w: np.ndarray) -> np.ndarray:
    """Denominator of section ``section`` of Q at ``x``, evaluated at ``j w``."""
    secs = ctx.layout.filt.numeric_sections(x[ctx.layout.n_servo :])
    return poly_eval(secs[section][1], jw(w)).to_complex()


# ---- the iteration ----------------------------------------------------------------------------


@dataclass(frozen=True)
class ScpStep:
    """One accepted iterate of :func:`scp`.

    Attributes
    ----------
    x : tuple of float
        The point (log coordinates).
    J : float
        Its objective.
    violation : float
        Largest relative violation of the criterion at the constraint frequencies
        (``ratio/rho - 1``, or the crossing measure); ``<= 1e-7`` counts as met.
    block : int or None
        The section whose denominator was the exact block of the step (None for the start).
    r_theta : float
        Trust radius of the other variables after the step [log units].
    restoring : bool
        Whether the step was taken from a point that did not meet the criterion.
    """

    x: tuple[float, ...]
    J: float
    violation: float
    block: int | None
    r_theta: float
    restoring: bool


@dataclass(frozen=True)
class ScpRun:
    """What :func:`scp` did.

    Attributes
    ----------
    x : ndarray
        The last accepted iterate (log coordinates).
    steps : tuple of ScpStep
        Every accepted iterate, the start first.
    w_con : ndarray
        The constraint frequencies [rad/s] (slots and design grid).
    rejected : int
        Steps whose exact evaluation failed the acceptance test.
    solves : int
        Convex programs solved.
    seconds : float
        Wall time.
    solver : str or None
        The last solver that succeeded.
    """

    x: np.ndarray
    steps: tuple[ScpStep, ...]
    w_con: np.ndarray
    rejected: int
    solves: int
    seconds: float
    solver: str | None

    @property
    def J(self) -> float:
        return self.steps[-1].J

    @property
    def feasible(self) -> bool:
        """Whether the last iterate meets the constraint at every constraint frequency."""
        return self.steps[-1].violation <= _FEAS_TOL


def _linear_model(ev: _Eval, x: np.ndarray, block: Block | None, free: np.ndarray, r_theta: float, keep_w: np.ndarray):
    """Rows and objective of the convex step at ``x`` (see the module docstring)."""
    ctx = ev.ctx
    n = ctx.layout.n
    n_d = len(block.powers) if block is not None else 0
    dirs = np.flatnonzero(free) if r_theta > 0 else np.array([], dtype=int)
    # candidates: x, then x +/- FD along each free direction (the block's coefficients held)
    X = [x]
    for i in dirs:
        for sgn in (1.0, -1.0):
            xt = x.copy()
            xt[i] += sgn * _FD
            X.append(block.x_of(xt, block.coeffs(x)) if block is not None else xt)
    X = np.array(X)
    h, nrm, scale, impossible, resp = ev.rows(X)
    h0, n0, sc0, imp0 = h[0], nrm[0], scale[0], impossible[0]
    hn = h0 / sc0
    dh = np.zeros(h0.shape + (n,))
    for m, i in enumerate(dirs):
        dh[..., i] = (h[1 + 2 * m] - h[2 + 2 * m]) / (2 * _FD) / sc0
    # the exact part: dP = rest * sum_k d_k zeta_k (jw)^p_k
    if block is not None:
        d = block.coeffs(x)
        w = ev.w_con
        rest = resp.P[0] / _section_den(ctx, x, block.section, w)
        dP = np.array([rest * d[k] * (1j * w) ** p for k, p in enumerate(block.powers)])  # (n_d, nw)
        gz = np.real(np.conj(n0)[:, None, :] * dP[None]) / sc0[:, None, :]  # (K, n_d, nw)
        gz = np.moveaxis(gz, 1, -1)
    else:
        gz = np.zeros(h0.shape + (0,))
    # rows that a step inside the trust region may reach (exact for the zeta part), and the slots
    reach = np.abs(gz).sum(axis=-1) * _R_ZETA + 2.0 * np.abs(dh).sum(axis=-1) * r_theta  # first-order part doubled
    keep = ((hn <= reach + 10.0 * _MARGIN) | keep_w[None, :]) & ~imp0
    G = np.concatenate([gz[keep], dh[keep]], axis=1)
    hk = hn[keep]
    # clearance _MARGIN where there is room; rows already inside it may not get worse; violated rows get the slack
    rhs = np.where((hk >= 0.0) & (hk < _MARGIN), 0.0, _MARGIN - hk)
    mask = (hk < 0.0).astype(float)
    # objective: e = e0 + E_zeta zeta + E_theta dtheta, per base model
    e, dedp = ev.errors(X)
    e0 = e[0]
    if block is not None:
        wb = ctx.w_obj
        resp_b = responses(ctx, x[None], wb)
        rest_b = resp_b.P[0] / _section_den(ctx, x, block.section, wb)
        dPb = np.array([rest_b * d[k] * (1j * wb) ** p for k, p in enumerate(block.powers)])
        ez = dedp[0][:, None, :] * dPb[None]  # (scen, n_d, nb)
        ez = np.moveaxis(ez, 1, -1)
    else:
        ez = np.zeros(e0.shape + (0,))
    et = np.zeros(e0.shape + (n,), dtype=complex)
    for m, i in enumerate(dirs):
        et[..., i] = (e[1 + 2 * m] - e[2 + 2 * m]) / (2 * _FD)
    return G, rhs, mask, e0, np.concatenate([ez, et], axis=-1), n_d


def _fill(par, ctx, G, rhs, mask, e0, Ez, J0, rows: StructureRows, x, lo, hi, cap, n_d):
    """Set the parameters of :func:`_program` for a step with ``lo <= z <= hi``."""
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    nz = mid.size
    m = G.shape[0]
    Gp = np.zeros((cap, nz))
    Gp[:m] = G * half
    rp = np.full(cap, -1.0)
    rp[:m] = rhs - G @ mid
    # z = 0 needs the slack at the largest violation; a floor on its scale keeps the program well conditioned
    slack = max(float(rhs[mask > 0].max()), _SLACK_FLOOR) if mask.any() else 0.0
    mp = np.zeros(cap)
    mp[:m] = mask * slack
    par["G"].value, par["rhs"].value, par["mcap"].value = Gp, rp, mp
    par["pen"].value = (
        _PENALTY if slack > 0 else 1.0
    )  # a large weight on an idle slack stalls the interior point (CLARABEL)
    if rows.gamma.shape[0]:
        A_lin, b_lin = structure_linear(rows, x, n_d, np.maximum(np.abs(lo), np.abs(hi)))
        par["A_s"].value = A_lin * half
        par["b_s"].value = b_lin - A_lin @ mid
    scale = max(J0, 1e-300)
    if ctx.obj_kind == "max":
        Er = Ez.reshape(-1, nz) / scale
        er = e0.reshape(-1) / scale + Er @ mid
        Er = Er * half
        par["Er"].value, par["Ei"].value = Er.real, Er.imag
        par["er"].value, par["ei"].value = er.real, er.imag
    else:
        sw = np.sqrt(ctx.scale_obj)[:, None] / math.sqrt(scale)
        for sc in range(e0.shape[0]):
            M = np.concatenate([(Ez[sc] * sw).real, (Ez[sc] * sw).imag])
            m0 = np.concatenate([(e0[sc] * sw[:, 0]).real, (e0[sc] * sw[:, 0]).imag]) + M @ mid
            q, r = np.linalg.qr(M * half)
            qt = q.T @ m0
            par[f"R{sc}"].value = r
            par[f"r{sc}"].value = qt
            par[f"c{sc}"].value = float(max(m0 @ m0 - qt @ qt, 0.0))


class _Stepper:
    """Builds and solves the convex step of one block at a point (module docstring)."""

    def __init__(self, ctx, ev: _Eval, keep_w: np.ndarray, solver: str | None):
        self.ctx, self.ev, self.keep_w, self.solver = ctx, ev, keep_w, solver
        self.lb, self.ub = ctx.layout.bounds()
        self.rows: dict[int, StructureRows] = {}
        self.solves = 0
        self.used: str | None = None

    def __call__(self, x: np.ndarray, J: float, block: Block | None, r_theta: float):
        """``(x_new, predicted J, largest |dtheta|)`` of one convex step, or None when no solver succeeds."""
        ctx, lb, ub = self.ctx, self.lb, self.ub
        n = ctx.layout.n
        key = block.section if block is not None else -1
        if key not in self.rows:
            self.rows[key] = block_structure_rows(ctx, block)
        rows = self.rows[key]
        free = ub > lb
        if block is not None:
            free[list(block.idx)] = False
        G, rhs, mask, e0, Ez, n_d = _linear_model(self.ev, x, block, free, r_theta, self.keep_w)
        cap = _ROW_BLOCK * 2 ** max(0, math.ceil(math.log2(max(1.0, G.shape[0] / _ROW_BLOCK))))
        n_scen = len(ctx.plant.modes)
        prob, v, fit, par = _program(n_d, n, n_scen, ctx.obj_kind, ctx.w_obj.size, cap, 3 * rows.gamma.shape[0])
        lo = np.concatenate(
            [np.full(n_d, -_R_ZETA), np.where(free, np.minimum(0.0, np.maximum(lb - x, -r_theta)), 0.0)]
        )
        hi = np.concatenate([np.full(n_d, _R_ZETA), np.where(free, np.maximum(0.0, np.minimum(ub - x, r_theta)), 0.0)])
        _fill(par, ctx, G, rhs, mask, e0, Ez, J, rows, x, lo, hi, cap, n_d)
        self.solves += 1
        name = _solve_program(prob, self.solver)
        if name is None:
            return None
        self.used = name
        zv = 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.clip(np.asarray(v.value, dtype=float), -1.0, 1.0)
        zeta, dth = np.clip(zv[:n_d], -_R_ZETA, _R_ZETA), np.where(free, zv[n_d:], 0.0)
        xt = np.clip(x + dth, lb, ub)
        x_new = block.x_of(xt, block.coeffs(x) * (1.0 + zeta)) if block is not None else xt
        return np.clip(x_new, lb, ub), float(fit.value) * J, float(np.max(np.abs(dth))) if dth.size else 0.0


@dataclass
class _Iterate:
    """The state of :func:`scp` between steps."""

    x: np.ndarray
    J: float
    viol: float
    r_theta: float
    bi: int = 0
    quiet: int = 0
    rejected: int = 0


def _trial(it: _Iterate, step: _Stepper, measure, block: Block | None, hold: bool):
    """One convex step from ``it`` (corrected along the exact block when it leaves the constraint).

    Returns ``(x_new, J_new, v_new, predicted, moved)``, ``"stationary"`` when the
    model sees no decrease inside the trust region, or None when no solver succeeds.
    """
    trial = step(it.x, it.J, block, it.r_theta)
    if trial is None:
        return None
    x_new, predicted, moved = trial
    if (
        it.viol <= _FEAS_TOL
        and it.J - predicted <= _TOL * it.J
        and (hold or it.r_theta >= _R_THETA_STATIONARY or block is None)
    ):
        return "stationary"
    J_new, v_new = measure(x_new)
    if it.viol <= _FEAS_TOL and v_new > _FEAS_TOL and moved > 0 and block is not None:
        for _c in range(3):  # correction along the exact block at the new held values
            corr = step(x_new, J_new, block, 0.0)
            if corr is None:
                break
            x_new = corr[0]
            J_new, v_new = measure(x_new)
            if v_new <= _FEAS_TOL:
                break
    return x_new, J_new, v_new, predicted, moved


def _accept(it: _Iterate, trial, block: Block | None, hold: bool, steps: list) -> None:
    """Move ``it`` to an accepted trial, adapting the trust radius."""
    x_new, J_new, v_new, predicted, moved = trial
    gain = (it.J - J_new) / max(it.J, 1e-300)
    was_feasible = it.viol <= _FEAS_TOL
    if (
        it.r_theta > 0
        and it.J - predicted > 0
        and (it.J - J_new) >= 0.75 * (it.J - predicted)
        and moved >= 0.9 * it.r_theta
    ):
        it.r_theta = min(2.0 * it.r_theta, _R_THETA_MAX)
    elif it.r_theta == 0.0 and not hold:
        it.r_theta = 4.0 * _R_THETA_MIN
    it.x, it.J, it.viol = x_new, J_new, v_new
    steps.append(
        ScpStep(tuple(it.x), it.J, it.viol, None if block is None else block.section, it.r_theta, not was_feasible)
    )
    it.bi += 1
    it.quiet = it.quiet + 1 if (was_feasible and gain <= _TOL) else 0


def scp(
    ctx: Context,
    x0: np.ndarray,
    slots: np.ndarray,
    *,
    hold: bool = False,
    max_iter: int = _MAX_ITER,
    solver: str | None = None,
) -> ScpRun:
    """Sequential convex programming from ``x0`` with the constraint at ``slots`` and the design grid.

    A step that moves the held variables and lands outside the constraint is
    corrected by up to three pure block steps at its new held values (each
    restores feasibility along the exact block), then accepted only if feasible
    with a lower ``J``; otherwise the trust region of the held variables shrinks.

    Parameters
    ----------
    ctx : synth.synthesis.context.Context
        The synthesis context.
    x0 : ndarray
        Start (log coordinates); clipped to the layout's bounds.
    slots : ndarray
        Frequencies [rad/s] where the constraint must hold besides every design-grid point.
    hold : bool
        Keep the servo and Q's numerator (and, while one section moves, the others)
        at ``x0``: only the denominators move, each step exact in the objective and
        feasible by construction.
    max_iter : int
        Largest number of steps.
    solver : str, optional
        One cvxpy solver; default: the first of :data:`SOLVERS` that succeeds.

    Returns
    -------
    ScpRun
        The iterates (accepted ones) and the last point.
    """
    t0 = time.perf_counter()
    lb, ub = ctx.layout.bounds()
    x = np.clip(np.asarray(x0, dtype=float), lb, ub)
    slots = np.asarray(slots, dtype=float).ravel()
    w_con = np.unique(np.concatenate([grid_of(ctx.problem), slots]))
    ev = _Eval(ctx, w_con)
    step = _Stepper(ctx, ev, np.isin(w_con, slots), solver)
    blocks = blocks_of(ctx.layout)

    def measure(xc):
        return float(ev.objective(xc[None])[0]), float(ev.violation(xc[None])[0])

    j0, v0 = measure(x)
    it = _Iterate(x, j0, v0, 0.0 if hold else _R_THETA0)
    steps = [ScpStep(tuple(x), it.J, it.viol, None, 0.0, it.viol > _FEAS_TOL)]
    if hold and not blocks:
        return ScpRun(x, tuple(steps), w_con, 0, 0, time.perf_counter() - t0, None)
    for _ in range(max_iter):
        block = blocks[it.bi % len(blocks)] if blocks else None
        trial = _trial(it, step, measure, block, hold)
        if isinstance(trial, str):
            # stationary: the model sees no decrease inside the trust region; try the next block
            it.quiet += 1
            it.bi += 1
            if it.quiet >= max(1, len(blocks)):
                break
            continue
        accepted = trial is not None and (
            (trial[2] <= _FEAS_TOL and trial[1] <= it.J)
            if it.viol <= _FEAS_TOL
            else (trial[2] < it.viol - 1e-12 or trial[2] <= _FEAS_TOL)
        )
        if accepted:
            _accept(it, trial, block, hold, steps)
            if it.quiet >= max(1, len(blocks)):
                break
        else:
            it.rejected += 1
            if it.r_theta <= 0:
                break
            it.r_theta = it.r_theta / 4.0 if it.r_theta / 4.0 >= _R_THETA_MIN else 0.0
    return ScpRun(it.x, tuple(steps), w_con, it.rejected, step.solves, time.perf_counter() - t0, step.used)


class CvxpyBackend:
    """Sequential convex programming with cvxpy (second-order cone steps)."""

    name = "cvxpy"
    max_slots = None
    max_sided = 0

    def solve(
        self,
        ctx: Context,
        x0: np.ndarray,
        slots: np.ndarray,
        *,
        sampled: SampledSlots | None = None,
        continues: bool = False,
        sided: SidedSlots | None = None,
    ) -> SolveResult:
        """One SCP solve from ``x0`` with the constraint at ``slots`` [rad/s] and every design-grid point.

        Returns the last accepted iterate (log coordinates), its sections in the layout's order.
        """
        require_continuous(ctx, "cvxpy")
        run = scp(ctx, x0, slots)
        lay = ctx.layout
        x = np.r_[run.x[: lay.n_servo], lay.filt.project(run.x[None, lay.n_servo :])[0]]
        return SolveResult(
            x, "feasible" if run.feasible else "infeasible at the constraint frequencies", len(run.steps) - 1
        )
