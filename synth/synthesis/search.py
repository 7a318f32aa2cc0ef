"""The search for starts: a quasi-random scan of the box and a multistart over distinct basins.

The scan evaluates ``J`` (on a subsample of the objective frequencies) and the
criterion's violation (on a subsample of the design grid) for 256 points of an
unscrambled Sobol sequence at once, with the model's own functions
(:mod:`synth.model.loop`) on columns of candidates. The best candidates are
refined (:func:`synth.synthesis.exchange.refine`) one by one, skipping those
that a hill-valley test places in the basin of an optimum already found.
Frequencies are in rad/s; points in the layout's log coordinates.

Terms: *exchange*, *criterion*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.model.cplx import jw
from synth.model.loop import (
    Terms,
    cascade_response,
    combine,
    error_factors,
    fidelity_error,
    fidelity_error_abs2,
    terms,
)
from synth.problem.kinds import Scheme
from synth.synthesis.backends.base import Backend
from synth.synthesis.budget import expired
from synth.synthesis.context import Context
from synth.synthesis.exchange import Refined, outcome_rank, refine

__all__ = ["scan", "evaluate", "best_of_starts", "better"]

#: Sobol points of the scan (the table below holds this many)
_SCAN_POINTS = 256
#: where on the segment between a candidate and an optimum the hill-valley test looks for a hill
_HILL_POINTS = (1 / 6, 2 / 6, 3 / 6, 4 / 6, 5 / 6)
#: the best scan points, by merit, that may become starts
_CANDIDATES = 16


#: the first 256 points of the unscrambled 32-dimensional Sobol sequence of SciPy's ``qmc.Sobol``,
#: as integers (30 bits: the point times 2**30), read instead of importing ``scipy.stats``
#: (a second of a first synthesis); ``tests/test_sobol_table.py`` checks them against SciPy
_SOBOL_TABLE = Path(__file__).with_name("sobol_points.npy")


@functools.lru_cache(maxsize=16)
def _sobol(d: int, n: int) -> np.ndarray:
    """The first ``n`` points of the unscrambled ``d``-dimensional Sobol sequence (read-only).

    Each coordinate of an unscrambled Sobol sequence is its own one-dimensional
    sequence, so the first ``d`` columns of the shipped table are the points in
    ``d`` dimensions; a larger request is SciPy's.
    """
    table = np.load(_SOBOL_TABLE, allow_pickle=False)
    if d <= table.shape[1] and n <= table.shape[0]:
        out = table[:n, :d].astype(float) * 2.0**-30
    else:
        from scipy.stats import qmc  # beyond the table: SciPy's generator itself

        out = qmc.Sobol(d=d, scramble=False).random(n)
    out.flags.writeable = False
    return out


def scan(ctx: Context, grid: np.ndarray):
    """Quasi-random candidates of the box (rows, log coordinates), their J and their constraint violation."""
    lb, ub = ctx.layout.bounds()
    x = lb + _sobol(ctx.layout.n, _SCAN_POINTS) * (ub - lb)
    x[:, ctx.layout.n_servo :] = ctx.layout.filt.project(x[:, ctx.layout.n_servo :])
    j, viol = evaluate(ctx, x, grid)
    return x, j, viol


@dataclass(frozen=True)
class _ScanData:
    """What :func:`evaluate` needs that no design changes: subsampled frequencies [rad/s] and, per base model, the
    model's factors.

    The factors are :func:`synth.model.loop.terms` as complex NumPy rows (one
    frequency a column), so that the model's functions run in NumPy's complex
    arithmetic over all candidates at once.
    """

    wb: np.ndarray
    weights: np.ndarray
    wr: np.ndarray
    #: per base model: the terms at ``wb`` and at ``wr``
    terms_b: tuple[Terms, ...]
    terms_r: tuple[Terms, ...]
    #: per base model: :func:`synth.model.loop.error_factors` at ``wb`` (None in the general loop)
    factors: tuple
    #: per model: its plant (:meth:`synth.model.plant.Plant.models`) and the scale of the servo gains there
    models: tuple = ()


def _scan_data(ctx: Context, grid: np.ndarray) -> _ScanData:
    # the scan only ranks candidates, so it takes subsamples (about 150 objective and 300 criterion
    # frequencies) to stay cheap; the starts it picks are refined and certified on the full grids
    pick = np.unique(np.linspace(0, ctx.w_obj.size - 1, min(ctx.w_obj.size, 150)).astype(int))
    wb, weights = ctx.w_obj[pick], ctx.scale_obj[pick] * (ctx.w_obj.size / pick.size)
    wr = grid[:: max(1, grid.size // 300)]
    pl = ctx.plant
    models = pl.models()
    tb = tuple(terms(p, modes, jw(wb[None, :]), general=pl.general).to_complex() for p, modes in models)
    tr = tuple(terms(p, modes, jw(wr[None, :]), general=pl.general).to_complex() for p, modes in models)
    factors = tuple(None if pl.general else error_factors(pl.scheme, t) for t in tb)
    return _ScanData(wb, weights, wr, tb, tr, factors, tuple((p, pl.gain_scale(p.m)) for p, _ in models))


def _violation(ctx: Context, t: Terms, c: np.ndarray, d: np.ndarray, pl) -> np.ndarray:
    """The imposed criteria's violation of one model ``pl`` (complex arrays), the largest of them.

    Each criterion's :meth:`synth.criteria.criterion.Criterion.scan_violation`.
    """
    v = None
    for crit in ctx.imposed:
        part = crit.scan_violation(ctx.problem, pl, t, c, d)
        v = part if v is None else np.maximum(v, part)
    return v


def evaluate(ctx: Context, x: np.ndarray, grid: np.ndarray):
    """J (on a subsample of the objective points) and the criterion's violation (on a subsample of ``grid``) for rows
    ``x``.

    The model's own functions (:func:`synth.model.loop.combine`,
    :func:`synth.model.loop.error_factors`) on complex NumPy arrays shaped
    (candidate, frequency); the objective uses the division-free form
    :func:`synth.model.loop.fidelity_error_abs2` (the closed form
    :func:`synth.model.loop.fidelity_error` in the general loop).
    """
    data = ctx.cache(("scan-data", grid.size, float(grid[0]), float(grid[-1])), lambda: _scan_data(ctx, grid))
    cols = [x[:, i : i + 1] for i in range(ctx.layout.n)]
    kp, kd, _ = ctx.layout.gains(ctx.plant, cols)
    sections = ctx.layout.filt.sections(cols[ctx.layout.n_servo :])
    pl = ctx.plant
    nb, db = cascade_response(sections, data.wb, len(x))
    nr, dr = cascade_response(sections, data.wr, len(x))
    qr = nr / dr
    j = np.zeros(len(x))
    viol = np.zeros(len(x))
    for tb, tr, fac, (p, g) in zip(data.terms_b, data.terms_r, data.factors, data.models):
        kp_, kd_ = (kp, kd) if g == 1.0 else (kp * g, kd * g)
        if fac is None:
            e2 = np.abs(fidelity_error(tb, *combine(pl.scheme, tb, nb / db, kp_, kd_))) ** 2
        else:
            e2 = fidelity_error_abs2(fac, nb, db, kd_ * tb.s + kp_ if pl.scheme == Scheme.POSITION else None)
        e2 = np.broadcast_to(e2, (len(x), data.wb.size))
        j = np.maximum(j, np.sqrt(e2.max(axis=1)) if ctx.obj_kind == "max" else e2 @ data.weights)
        c, d = combine(pl.scheme, tr, qr, kp_, kd_)
        v = np.broadcast_to(_violation(ctx, tr, c, d, p), (len(x), data.wr.size))
        viol = np.maximum(viol, v.max(axis=1))
    return j, viol


def _read_only(arrays: tuple) -> tuple:
    """``arrays`` made read-only (the scan kept in a context's memo, which later syntheses of the problem read)."""
    for a in arrays:
        a.flags.writeable = False
    return arrays


def _merit(j: np.ndarray, viol: np.ndarray) -> np.ndarray:
    """Scan merit: J, with any violation of the criterion ranked far above it."""
    # the penalty scales with 1 + J, so a violation outweighs J at any size of J; among violators the least
    # violating ranks first, a start near the feasible set
    return j + 1e3 * np.maximum(viol, 0.0) * (1.0 + j)


def _basin_mates(ctx: Context, grid: np.ndarray, cands: np.ndarray, m_cands: np.ndarray, xf: np.ndarray) -> np.ndarray:
    """Hill-valley test of every candidate against the optimum ``xf``, in one evaluation.

    True where no point on the segment from the candidate to ``xf`` has a higher
    scan merit than both ends: the candidate is taken to lead to ``xf``.
    """
    t = np.array(_HILL_POINTS)
    pts = cands[:, None, :] + t[None, :, None] * (xf - cands)[:, None, :]
    m = _merit(*evaluate(ctx, np.vstack([xf[None, :], pts.reshape(-1, cands.shape[1])]), grid))
    m_end = np.maximum(m_cands, m[0])
    return np.all(m[1:].reshape(len(cands), t.size) <= m_end[:, None] * (1 + 1e-9), axis=1)


def best_of_starts(
    ctx: Context, grid: np.ndarray, backend: Backend, starts: int, progress=None, *, open_sampled: bool = False
) -> Refined:
    """Refine the best scan candidates that lie in distinct basins (at most ``starts`` of them).

    A candidate whose segment to an already refined optimum shows no hill in the
    scan merit (hill-valley test) is taken to lead to that optimum and skipped.
    ``open_sampled`` is passed to :func:`synth.synthesis.exchange.refine`. Under a
    time limit (:mod:`synth.synthesis.budget`) no start begins after it is spent
    (the first always does).
    """
    if ctx.layout.n == 0:
        # nothing to choose (force scheme, no filter): the one design, certified
        x = np.zeros(0)
        design = ctx.design(x)
        return Refined(x, design, ctx.certificate(design), 0)
    x_scan, j_scan, viol = ctx.cache(
        ("scan", grid.size, float(grid[0]), float(grid[-1])), lambda: _read_only(scan(ctx, grid))
    )
    merit = _merit(j_scan, viol)
    order = np.argsort(merit, kind="stable")[:_CANDIDATES]
    open_ = np.ones(order.size, dtype=bool)
    best = None
    starts = max(1, starts)
    for refined in range(1, starts + 1):
        if not open_.any() or (refined > 1 and expired()):
            break
        i = int(np.flatnonzero(open_)[0])
        open_[i] = False
        out = refine(ctx, x_scan[order[i]], grid, backend, open_sampled=open_sampled)
        if progress is not None:
            progress(refined, starts, "starts refined")
        key = (not ctx.holds(out.design, out.cert), ctx.objective_of_x(out.x))
        if best is None or key < best[0]:
            best = (key, out)
        rest = np.flatnonzero(open_)
        if rest.size and refined < starts:
            open_[rest[_basin_mates(ctx, grid, x_scan[order[rest]], merit[order[rest]], out.x)]] = False
    return best[1]


def better(ctx: Context, best: Refined, other: Refined | None) -> Refined:
    """Of two refined results (``other`` may be None), the one that holds, then the one that meets the continuous
    criterion, then the lower J."""
    if other is None:
        return best
    return other if outcome_rank(ctx, other) < outcome_rank(ctx, best) else best
