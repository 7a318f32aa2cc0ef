"""The wall continuation: the sampled design reached by raising the required wall stiffness step by step.

With ``runtime.wall_stiffness`` [N/m] the synthesis starts from the continuous
optimum (the problem without the wall requirement) and refines it with the
sampled constraint over ``[lo, k]`` for ``k`` log-spaced from the lowest wall it
is unstable against up to the required top wall, each stage starting where the
previous one ended. Every stage is a small step from a point that holds the
previous range, which a local solver takes reliably; a start far from the
sampled-feasible set (as the scan's can be) need not lead there. Near the edge of
feasibility the last step, from the last intermediate stage to the required top
wall, can end unverified; the top wall is then taken as one more stage and the
design refined again from there.
"""

from __future__ import annotations

import math

import numpy as np

from synth.model.plant import Plant
from synth.problem.spec import Problem
from synth.synthesis.backends._wall_rows import SIGMA_MIN, decay_on_walls
from synth.synthesis.backends.base import Backend, SampledSlots
from synth.synthesis.backends.ipopt import IpoptBackend
from synth.synthesis.budget import expired
from synth.synthesis.context import context_of
from synth.synthesis.exchange import (
    Refined,
    initial_slots,
    initial_walls,
    local_peaks,
    refine,
    slots_to_impose,
    wall_scan,
    worst_walls,
)
from synth.synthesis.layout import snap_to_structure
from synth.synthesis.search import best_of_starts

__all__ = ["wall_continuation", "filter_continuation"]

#: stages per decade of the wall continuation
_CONTINUATION_PER_DECADE = 8
#: stages of the filter continuation, log-spaced in the smoothing's time constant
_FILTER_STAGES = 6
#: the filter continuation's first time constant, relative to the runtime's
_FILTER_FIRST = 1e-2


def _with_walls(problem: Problem, walls) -> Problem:
    return problem.model_copy(update={"runtime": problem.runtime.model_copy(update={"wall_stiffness": walls})})


def wall_continuation(
    problem: Problem, plant: Plant, grid: np.ndarray, backend: Backend, starts: int, progress=None
) -> Refined | None:
    """The sampled design reached by raising the required wall stiffness step by step (module docstring).

    The continuous optimum is found with IPOPT's continuous NLP (the sampled build with
    every slot open evaluates its rows all the same: with a mass range, 240 of them, it took
    763 of 1 078 s of a run), ``_CONTINUATION_PER_DECADE``
    stages per decade; the stages a stage's design already holds (:func:`_held_to`) are skipped. Returns the last
    stage's :class:`~synth.synthesis.exchange.Refined`, or None when the continuous problem has no verified design to
    start from.
    """
    free = context_of(_with_walls(problem, None), plant)
    x, design, cert, iters = best_of_starts(free, grid, IpoptBackend(), starts)
    if not free.continuous_holds(design, cert):
        return None
    lo, hi = problem.runtime.wall_stiffness
    ctx = context_of(problem, plant)
    report = ctx.sampled_check(design)
    if report.required_holds:
        return Refined(x, design, cert, iters)
    first_bad = min(a for a, b in report.unstable_walls if b >= lo and a <= hi)
    k0 = max(lo, first_bad)
    n = max(1, int(math.ceil(math.log10(hi / k0) * _CONTINUATION_PER_DECADE)))
    stages = np.logspace(math.log10(k0), math.log10(hi), n + 1)[1:] if hi > k0 else np.array([hi])
    i = 0
    while i < stages.size - 1 and not expired():
        x = _stage_step(problem, plant, float(stages[i]), x, grid, backend)
        # a stage's design may hold walls beyond its own: the stages it holds already are skipped
        i = min(stages.size - 1, max(i + 1, int(np.searchsorted(stages, _held_to(ctx, x), side="right"))))
        if progress is not None:
            progress(i, stages.size, f"wall continuation to {stages[i - 1]:.3g} N/m")
    out = refine(ctx, x, grid, backend)
    if not _verified(ctx, out) and not expired():
        # near the edge of feasibility the last step can fail from the last stage and hold after one more: the top wall
        # as a stage, then refine again
        retry = refine(ctx, _stage_step(problem, plant, hi, x, grid, backend), grid, backend)
        out = retry if _verified(ctx, retry) else out
    if progress is not None:
        progress(stages.size, stages.size, f"wall continuation to {hi:.3g} N/m")
    return out


def _verified(ctx, refined: Refined) -> bool:
    """Whether a refined design meets the problem's criterion on target and holds its sampled wall range."""
    return ctx.holds(refined.design, refined.cert) and ctx.on_target(refined.cert)


def _held_to(ctx, x: np.ndarray) -> float:
    """The stiffest wall [N/m] of the required range's scan up to which the design at ``x`` decays as a stage asks
    (its low end when it fails there)."""
    scan = wall_scan(ctx.problem)
    bad = np.flatnonzero(decay_on_walls(ctx, ctx.design(x), scan) >= SIGMA_MIN * 0.5)
    return float(scan[max(bad[0] - 1, 0)] if bad.size else scan[-1])


def _stage_step(
    problem: Problem, plant: Plant, wall_max: float, x: np.ndarray, grid: np.ndarray, backend: Backend
) -> np.ndarray:
    """One intermediate stage: the walls up to ``wall_max`` [N/m], at most two solves, no certificate.

    Only a warm start for the next stage; the last stage is refined and certified in full.
    """
    stage = _with_walls(problem, (problem.runtime.wall_stiffness[0], wall_max))
    ctx = context_of(stage, plant)
    # the required range's scan up to this stage's top: every stage shares its walls (and their zero-order holds)
    full = wall_scan(problem)
    scan = np.r_[full[full < wall_max * (1.0 - 1e-9)], wall_max]
    slots = initial_slots(ctx, ctx.design(x), grid)
    walls = np.unique(np.r_[initial_walls(stage), worst_walls(ctx, ctx.design(x), scan=scan)])
    for round_ in range(2):
        imposed = slots_to_impose(slots, backend.max_slots)
        solved = backend.solve(ctx, x, imposed, sampled=SampledSlots(walls), continues=round_ > 0)
        x_new = snap_to_structure(ctx.layout, solved.x)
        if solved.infeasible:
            return x_new
        x = x_new
        design = ctx.design(x)
        if float(np.max(decay_on_walls(ctx, design, scan))) < SIGMA_MIN * 0.5:
            break
        walls = np.unique(np.r_[walls, worst_walls(ctx, design, scan=scan)])
        slots = np.unique(np.r_[slots, local_peaks(grid, ctx.violation(design, grid), 0.0, 6)])
    return x


def _with_smoothing(problem: Problem, coefficient: float | None) -> Problem:
    ff = None if coefficient is None else {"coefficient": coefficient}
    return problem.model_copy(
        update={
            "runtime": problem.runtime.model_copy(
                update={"force_filter": None if ff is None else type(problem.runtime.force_filter)(**ff)}
            )
        }
    )


def filter_continuation(
    problem: Problem, plant: Plant, grid: np.ndarray, backend: Backend, starts: int, progress=None
) -> Refined | None:
    """The sampled design with the runtime's force smoothing reached by raising the smoothing step by step.

    The smoothing ``c z/(z - (1 - c))`` of ``runtime.force_filter`` can put the sampled
    loop of every design near the continuous optimum far outside the feasible set (the
    wall continuation from there ends unverified). This starts from the design of the
    problem without the smoothing (:func:`wall_continuation`), then refines it with the
    smoothing's time constant ``tau = -Ts/ln(1 - c)`` [s] raised log-spaced from
    :data:`_FILTER_FIRST` times the runtime's to the runtime's in :data:`_FILTER_STAGES`
    stages, each from where the previous one ended. The continuous criteria do not see
    the smoothing (they judge the idealised law), so every stage keeps them.
    Returns None without a smoothing, a wall requirement or a start.
    """
    rt = problem.runtime
    if rt.force_filter is None or rt.force_filter.coefficient >= 1.0 or rt.wall_stiffness is None:
        return None
    start = wall_continuation(_with_smoothing(problem, None), plant, grid, backend, starts, progress)
    if start is None:
        return None
    ts = rt.sample_time
    tau = -ts / math.log1p(-rt.force_filter.coefficient)
    x, out = start.x, start
    for i, t in enumerate(np.geomspace(_FILTER_FIRST * tau, tau, _FILTER_STAGES)):
        if expired():
            break
        stage = problem if i == _FILTER_STAGES - 1 else _with_smoothing(problem, float(-math.expm1(-ts / t)))
        out = refine(context_of(stage, plant), x, grid, backend)
        x = out.x
        if progress is not None:
            progress(i + 1, _FILTER_STAGES, f"force smoothing continuation to tau = {t:.3g} s")
    return out
