"""Differential evolution over the whole box, then an SLSQP polish (SciPy).

Backend name ``scipy``. Frequencies are in rad/s; the variables are the
layout's log coordinates (:class:`synth.synthesis.layout.Layout`).

1. Global search, once per synthesis context (in its memo):
   :func:`scipy.optimize.differential_evolution` over the layout's box on the
   objective ``J``, with the criterion as a vectorised ``NonlinearConstraint``
   (its largest violation on every fourth design-grid point: the (3.55) ratio
   over ``robustness.max_ratio`` minus one, or with ``phase: known`` the crossing
   measure; with ``environment: passive`` also the passivity measure) and
   the structure's order conditions as a ``LinearConstraint``. Fixed ``seed``,
   ``polish=False``, ``workers=1``, the whole population evaluated in one NumPy
   call: deterministic.
2. Local polish: :func:`scipy.optimize.minimize` with ``method="SLSQP"`` on the
   same ``J``, the criterion at the slot frequencies and every design-grid point
   in the smooth form the IPOPT backend uses, the order conditions and the
   bounds; gradients by central differences, all perturbed points in one call.

A fresh start (a scan point from :mod:`synth.synthesis.search`) is replaced by the
global optimum of step 1; a start where this backend's previous solve ended (an
exchange round, ``continues=True``) is polished from where it is. The better of the start and the polished
point is returned, a point meeting the constraint first.
"""

from __future__ import annotations

import numpy as np

from synth.synthesis.backends._common import (
    objective_rows,
    require_continuous,
    responses,
    structure_rows,
    violation_rows,
)
from synth.synthesis.backends.base import SampledSlots, SidedSlots, SolveResult
from synth.synthesis.context import Context
from synth.synthesis.objective import grid_of

__all__ = ["ScipyBackend", "global_search", "polish", "SEED", "POPSIZE", "MAXITER"]

#: seed of the differential evolution
SEED = 20240531
#: population size multiplier (population = POPSIZE * free variables)
POPSIZE = 15
#: largest number of generations
MAXITER = 300

_FD = 1e-6  # central-difference step in log coordinates
_FEAS_TOL = 1e-7
#: the global search checks the criterion on every this-many-th design-grid point (it only has to find
#: the basin; the polish imposes the criterion on every point)
_DE_STRIDE = 4


def _grid(ctx) -> np.ndarray:
    return grid_of(ctx.problem)


def _free(ctx):
    lb, ub = ctx.layout.bounds()
    return lb, ub, ub > lb


def global_search(ctx: Context) -> np.ndarray:
    """The differential-evolution optimum over the whole box (log coordinates), computed once per context.

    The search varies the free variables only (a fixed quantity has equal bounds).
    """
    return ctx.cache(("scipy-global",), lambda: _global_search(ctx)).copy()


def _global_search(ctx: Context) -> np.ndarray:
    from scipy.optimize import (
        Bounds,
        LinearConstraint,
        NonlinearConstraint,
        differential_evolution,
    )  # imported when a backend solves, so that import synth stays fast

    lb, ub, free = _free(ctx)
    grid = _grid(ctx)
    w = np.unique(np.r_[grid[::_DE_STRIDE], grid[-1]])

    def full(Z):  # (n_free, S) -> (S, n)
        X = np.tile(lb, (Z.shape[1], 1))
        X[:, free] = Z.T
        return X

    def energy(Z):
        Z = np.asarray(Z, dtype=float).reshape(int(free.sum()), -1)
        return objective_rows(ctx, full(Z))

    def worst(Z):  # (n_free, S) -> (1, S); a single point (n_free,) -> (1,)
        Z = np.asarray(Z, dtype=float)
        out = violation_rows(ctx, full(Z.reshape(int(free.sum()), -1)), w).max(axis=1)[None, :]
        return out[:, 0] if Z.ndim == 1 else out

    cons = [NonlinearConstraint(worst, -np.inf, 0.0)]
    rows = structure_rows(ctx)
    if rows.size:
        # a @ x <= 0 on the full x; fixed entries move to the right-hand side
        rhs = -(rows[:, ~free] @ lb[~free])
        keep = np.any(rows[:, free] != 0.0, axis=1)
        if keep.any():
            cons.append(LinearConstraint(rows[keep][:, free], -np.inf, rhs[keep]))
    x = lb.copy()
    if free.any():
        res = differential_evolution(
            energy,
            Bounds(lb[free], ub[free]),
            constraints=cons,
            seed=SEED,
            popsize=POPSIZE,
            maxiter=MAXITER,
            tol=1e-3,
            polish=False,
            workers=1,
            vectorized=True,
            updating="deferred",
            init="latinhypercube",
        )
        x[free] = res.x
    x.flags.writeable = False
    return x


def _smooth_constraint(ctx, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Criterion rows ``<= 0`` holds, shape (S, m), smooth where the ratio's closed form is not.

    The imposed criteria's :meth:`~synth.criteria.criterion.Criterion.candidate_rows` in order:
    ``phase: unknown``: :func:`synth.criteria.ratio.ratio_smooth` (the form the IPOPT backend
    imposes); ``phase: known``: the crossing measure; with ``environment: passive`` also
    ``(Im T + eps |T|)/|T|`` per base model.
    """
    S = X.shape[0]
    parts = []
    for crit in ctx.imposed:
        parts += crit.candidate_rows(ctx.problem, ctx.plant.gamma, responses(ctx, X, w))
    return np.concatenate([np.moveaxis(p, 1, 0).reshape(S, -1) for p in parts], axis=1)


def polish(ctx: Context, x0: np.ndarray, slots: np.ndarray) -> tuple[np.ndarray, str, int]:
    """SLSQP from ``x0`` with the criterion at ``slots`` [rad/s] and every design-grid point: the point (log
    coordinates), SciPy's message and its iterations.
    """
    from scipy.optimize import minimize  # imported when a backend solves, so that import synth stays fast

    lb, ub, free = _free(ctx)
    w = np.unique(np.concatenate([_grid(ctx), np.asarray(slots, dtype=float).ravel()]))
    nf = int(free.sum())
    x0 = np.clip(np.asarray(x0, dtype=float), lb, ub)
    if nf == 0:
        return x0, "no free variable", 0

    def full(z):
        X = np.tile(x0, (z.shape[0], 1))
        X[:, free] = z
        return X

    steps = np.concatenate([np.zeros((1, nf)), _FD * np.eye(nf), -_FD * np.eye(nf)])
    j_scale = max(float(objective_rows(ctx, x0[None])[0]), 1e-300)  # SLSQP's ftol is absolute: work on J/J(x0)

    memo = {}

    def evaluate(z):
        key = z.tobytes()
        if key not in memo:
            Z = np.clip(z[None, :] + steps, lb[free], ub[free])
            X = full(Z)
            J = objective_rows(ctx, X) / j_scale
            H = _smooth_constraint(ctx, X, w)
            h = np.diag(Z[1 : 1 + nf]) - np.diag(Z[1 + nf :])  # actual central widths (the bounds clip)
            memo.clear()
            memo[key] = (
                J[0],
                (J[1 : 1 + nf] - J[1 + nf :]) / h,
                -H[0],
                -((H[1 : 1 + nf] - H[1 + nf :]) / h[:, None]).T,
            )
        return memo[key]

    cons = [{"type": "ineq", "fun": lambda z: evaluate(z)[2], "jac": lambda z: evaluate(z)[3]}]
    rows = structure_rows(ctx)
    if rows.size:
        rhs = rows[:, ~free] @ x0[~free]
        a = rows[:, free]
        keep = np.any(a != 0.0, axis=1)
        if keep.any():
            cons.append({"type": "ineq", "fun": lambda z: -(a[keep] @ z + rhs[keep]), "jac": lambda z: -a[keep]})
    res = minimize(
        lambda z: evaluate(z)[0],
        x0[free],
        jac=lambda z: evaluate(z)[1],
        method="SLSQP",
        bounds=list(zip(lb[free], ub[free])),
        constraints=cons,
        options={"maxiter": 200, "ftol": 1e-12},
    )
    x = x0.copy()
    x[free] = np.clip(res.x, lb[free], ub[free])
    return x, str(res.message), int(res.nit)


def _key(ctx, x: np.ndarray, w: np.ndarray) -> tuple[bool, float]:
    """Sort key: meeting the criterion at ``w`` first, then lower ``J``."""
    v = float(violation_rows(ctx, x[None], w).max())
    return (v > _FEAS_TOL, v if v > _FEAS_TOL else float(objective_rows(ctx, x[None])[0]))


class ScipyBackend:
    """Differential evolution (once per context) and an SLSQP polish."""

    name = "scipy"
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
        """Global search (unless ``continues``) and an SLSQP polish with the criterion at ``slots`` [rad/s].

        Returns the better of the start and the polished point (log coordinates), one meeting the criterion first.
        """
        require_continuous(ctx, "scipy")
        lb, ub, _ = _free(ctx)
        x0 = np.clip(np.asarray(x0, dtype=float), lb, ub)
        start = x0 if continues else global_search(ctx)
        x, status, nit = polish(ctx, start, slots)
        w = np.unique(np.concatenate([_grid(ctx), np.asarray(slots, dtype=float).ravel()]))
        best = min((x, start), key=lambda p: _key(ctx, p, w))
        return SolveResult(best.copy(), status, nit)
