"""SLSQP with the sampled contact loop as a constraint (SciPy), for ``runtime.wall_stiffness``.

Backend name ``sampled``, kept for comparison (``--backend sampled``): the
default ``ipopt`` imposes ``runtime.wall_stiffness`` with exact derivatives
(:mod:`synth.synthesis.backends._wall_rows`).
Frequencies are in rad/s, wall stiffnesses in N/m, rates in 1/s; the variables
are the layout's log coordinates (:class:`synth.synthesis.layout.Layout`).

The sampled loop's stability is a function of the closed-loop eigenvalues,
which an algorithmic-differentiation graph does not carry; it is imposed here
as

    sigma(x, k_e) = max ln|z| / Ts  <=  -SIGMA_MARGIN     for each wall k_e of the set,

with ``z`` the eigenvalues of the sampled loop (:func:`synth.model.closed_loop.decay_rates`,
the controller discretised exactly as it runs, :func:`synth.model.law.discrete_law`)
against the walls of a small set that :mod:`synth.synthesis.exchange`
chooses by exchange and passes in: the ends of the range, a few log-spaced walls and, after
each solve, the worst walls of the fine scan of the sampled certificate. The
continuous criterion is imposed beside it: the (3.55) ratio below
``robustness.max_ratio`` (or, with ``phase: known``, the crossing measure) at the
slot frequencies and every fourth design-grid point, and with
``environment: passive`` the passivity measure (:mod:`synth.criteria.passivity`).
Gradients are forward differences (every function is cheap and vectorised:
about 5 ms per point). From a start that violates a constraint, SLSQP first
maximises the smallest constraint (an epigraph variable), then minimises ``J``
from there: started far outside, SLSQP's merit line search otherwise stalls.
Of the start, the phase-1 point and the final point the best is returned, one
meeting every constraint first.
"""

from __future__ import annotations

import numpy as np

from synth.synthesis.backends._wall_rows import decay_on_walls
from synth.synthesis.backends.base import SampledSlots, SidedSlots, SolveResult
from synth.synthesis.context import Context
from synth.synthesis.objective import grid_of

__all__ = ["SampledBackend", "sampled_sigma", "constraint_values", "SIGMA_MARGIN"]

#: the sampled loop must decay at least this fast against every wall of the set [1/s]
SIGMA_MARGIN = 0.05

_GRID_STRIDE = 4
_SURPLUS = 0.05  # phase 1 stops once every constraint holds by this much
_SIGMA_SCALE = 10.0  # [1/s]: sigma constraints are divided by this to be O(1) like the ratio
_FD = 1e-6
_FEAS_TOL = 1e-6


def sampled_sigma(ctx, design, walls: np.ndarray) -> np.ndarray:
    """Worst ``sigma = ln|z|/Ts`` [1/s] of the sampled loop against each wall [N/m], worst over base models."""
    return decay_on_walls(ctx, design, walls)


def _continuous(ctx, design, w: np.ndarray) -> np.ndarray:
    """Continuous constraints at ``w`` (>= 0 holds): each imposed criterion's margined rows, negated.

    :meth:`synth.criteria.criterion.Criterion.constraint`, in the order of the imposed criteria.
    """
    parts = []
    for crit in ctx.imposed:
        parts += [-row for row in crit.constraint(ctx.problem, ctx.plant, design, w)]
    return np.concatenate(parts)


def constraint_values(ctx: Context, x: np.ndarray, slots: np.ndarray, walls: np.ndarray | None = None) -> np.ndarray:
    """Every constraint at ``x`` (>= 0 holds): continuous ones at ``slots`` and the grid, then the sampled loop at
    ``walls`` [N/m].
    """
    design = ctx.design(x)
    grid = grid_of(ctx.problem)
    w = np.unique(np.r_[np.asarray(slots, dtype=float), grid[::_GRID_STRIDE], grid[-1]])
    parts = [_continuous(ctx, design, w)]
    if walls is not None and len(walls):
        parts.append(-(sampled_sigma(ctx, design, np.asarray(walls)) + SIGMA_MARGIN) / _SIGMA_SCALE)
    return np.concatenate(parts)


def _forward_differences(fun, z, f0):
    """Forward-difference Jacobian of ``fun`` at ``z`` (``f0 = fun(z)``), step :data:`_FD`."""
    z = np.asarray(z, dtype=float)
    cols = []
    for i in range(z.size):
        zi = z.copy()
        zi[i] += _FD
        cols.append((np.asarray(fun(zi)) - f0) / _FD)
    return np.array(cols).T


def _phase1(g, z0, bounds, lb, ub):
    """From an infeasible start: maximise the smallest constraint (epigraph ``t``), up to a small surplus."""
    from scipy.optimize import minimize  # imported when a backend solves, so that import synth stays fast

    n_c = g(z0).size
    res1 = minimize(
        lambda v: -v[-1],
        np.r_[z0, float(np.min(g(z0)))],
        jac=lambda v: np.r_[np.zeros(v.size - 1), -1.0],
        method="SLSQP",
        bounds=[*bounds, (None, _SURPLUS)],
        constraints=[
            {
                "type": "ineq",
                "fun": lambda v: g(v[:-1]) - v[-1],
                "jac": lambda v: np.c_[_forward_differences(g, v[:-1], g(v[:-1])), -np.ones(n_c)],
            }
        ],
        options={"maxiter": 60, "ftol": 1e-10},
    )
    return np.clip(res1.x[:-1], lb, ub), int(res1.nit)


class SampledBackend:
    """SLSQP with finite-difference gradients and the sampled loop's decay rate at the walls passed in."""

    name = "sampled"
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
        """One SLSQP solve from ``x0`` with the continuous criterion at ``slots`` [rad/s] and the sampled loop at
        ``sampled.walls`` [N/m].
        """
        from scipy.optimize import minimize  # imported when a backend solves, so that import synth stays fast

        lb, ub = ctx.layout.bounds()
        free = ub > lb
        x_start = np.clip(np.asarray(x0, dtype=float), lb, ub)
        lin = ctx.layout.filt.linear_constraints()
        a_lin = np.zeros((lin.shape[0], ctx.layout.n))
        if lin.size:
            a_lin[:, ctx.layout.n_servo :] = lin
        walls = None if sampled is None else sampled.walls
        memo: dict = {}

        def full(z):
            x = x_start.copy()
            x[free] = z
            return x

        def values(z):
            key = np.asarray(z, dtype=float).tobytes()
            if key not in memo:
                x = full(z)
                memo[key] = (ctx.objective_of_x(x), np.r_[constraint_values(ctx, x, slots, walls), -(a_lin @ x)])
            return memo[key]

        f = lambda z: values(z)[0]  # noqa: E731
        g = lambda z: values(z)[1]  # noqa: E731
        z0 = x_start[free]
        bounds = list(zip(lb[free], ub[free]))
        z_feas, nit = _phase1(g, z0, bounds, lb[free], ub[free]) if float(np.min(g(z0))) < 0.0 else (z0, 0)
        # phase 2: minimise J from the most nearly feasible point
        res = minimize(
            f,
            z_feas,
            jac=lambda z: _forward_differences(f, z, f(z)),
            method="SLSQP",
            bounds=bounds,
            constraints=[{"type": "ineq", "fun": g, "jac": lambda z: _forward_differences(g, z, g(z))}],
            options={"maxiter": 100, "ftol": 1e-10},
        )
        keyed = []
        for z in (z0, z_feas, np.clip(res.x, lb[free], ub[free])):
            j, c = values(z)
            worst = float(np.min(c))
            keyed.append(((worst < -_FEAS_TOL, -worst if worst < -_FEAS_TOL else j), full(z)))
        keyed.sort(key=lambda kv: kv[0])
        return SolveResult(keyed[0][1], str(res.message), nit + int(res.nit))
