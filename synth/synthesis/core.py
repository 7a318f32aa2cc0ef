"""Optimal robust filter and servo by optimisation, verified over all frequencies.

Stages: the bound no filter can beat (:mod:`synth.criteria.bounds`) -> a scan
of deterministic quasi-random candidates (:mod:`synth.synthesis.search`) -> for
the best few, a local solve (:mod:`synth.synthesis.backends`, IPOPT by default)
in log coordinates (:mod:`synth.synthesis.layout`) with the robustness
constraint at a small set of frequencies -> the certificate
(:mod:`synth.criteria.certify`), whose worst frequencies join the set -> solve
again, until the certificate holds (:mod:`synth.synthesis.exchange`). With
``base.ranges`` the worst base model of a fine grid over the box joins the
design models after each round; so does the worst mass model across a mass range or an
arm's workspace.

With ``runtime.wall_stiffness`` [N/m] the sampled contact loop is a constraint
too, inside the same IPOPT problem with exact derivatives
(:mod:`synth.synthesis.backends._wall_rows`), against walls chosen by exchange
like the frequencies, until :func:`synth.criteria.sampled_loop.check_sampled` finds
the range held. The start is a continuation from the continuous optimum
(:mod:`synth.synthesis.continuation`); the scan's starts follow only when it
ends outside the feasible set. ``backend="sampled"`` (SLSQP with
finite-difference eigenvalue gradients,
:mod:`synth.synthesis.backends.sampled_scipy`) remains for comparison.

Frequencies are in rad/s; time constants in s.
"""

from __future__ import annotations

import functools
from dataclasses import replace

import numpy as np

from synth.criteria.bounds import no_filter_bound
from synth.criteria.registry import registered
from synth.errors import ProblemError
from synth.model.design import Design
from synth.model.plant import Plant, check_plant, plant_of
from synth.model.stock_law import LAW
from synth.problem.kinds import Method
from synth.problem.spec import Problem, load_problem
from synth.result import Result
from synth.synthesis.backends import load as load_backend
from synth.synthesis.backends.base import Backend
from synth.synthesis.budget import check_seconds, expired
from synth.synthesis.budget import time_limit as budget_of
from synth.synthesis.context import Context, context_of
from synth.synthesis.continuation import filter_continuation, wall_continuation
from synth.synthesis.exchange import Refined, initial_walls, refine
from synth.synthesis.layout import Layout, design_from_x, layout_of, x_of_design
from synth.synthesis.objective import band_of, grid_of, objective_value, objective_weights, score
from synth.synthesis.search import best_of_starts, better
from synth.synthesis.stock import synthesize_stock
from synth.threads import one_blas_thread
from synth.verdict import VERIFIED, required_walls

__all__ = [
    "synthesize",
    "grid_of",
    "band_of",
    "objective_value",
    "objective_weights",
    "score",
    "design_from_x",
    "layout_of",
    "Layout",
    "Context",
    "initial_walls",
    "SAMPLED_BACKEND",
    "x_of_design",
]

_BOX_ROUNDS = 4
#: the SLSQP backend of the sampled loop (finite-difference gradients), for comparison with ``ipopt``
SAMPLED_BACKEND = "sampled"


@one_blas_thread
def synthesize(
    problem: Problem | dict | str,
    *,
    starts: int = 3,
    backend: str = "ipopt",
    progress=None,
    start: Design | None = None,
    time_limit: float | None = None,
) -> Result:
    """Design the optimal robust controller of ``problem``.

    Parameters
    ----------
    problem : Problem, dict or path
        Anything :func:`synth.load_problem` accepts.
    starts : int
        How many of the best scan candidates the local solver starts from.
    backend : str
        One of :data:`synth.synthesis.backends.BACKENDS` (default ``ipopt``, which also
        imposes ``runtime.wall_stiffness`` with exact derivatives);
        :data:`SAMPLED_BACKEND` is the SLSQP one, kept for comparison.
    progress : callable, optional
        Called as ``progress(done, total, note)`` after each start is refined (:mod:`synth.progress`).
    start : Design, optional
        Refine from this design of the problem's structure only, instead of the
        scan and its multi-start (a continuation, e.g. along a trade-off curve).
    time_limit : float, optional
        Wall-clock seconds [s] for the search (:mod:`synth.synthesis.budget`); None
        (the default) lets it run to its end. A limit that stops the search says
        so in ``diagnosis`` (``Result.stopped_at``) and makes the design depend
        on the machine's speed; what it returns is certified like any design.

    Returns
    -------
    Result
        ``verified`` when the design's certificate holds over all frequencies
        (and, with ``base.ranges``, over a fine grid of the box), ``infeasible``
        when the bound no filter can beat rules the problem out, ``unverified``
        otherwise; ``diagnosis`` says why.
    """
    seconds = check_seconds(time_limit)
    problem = load_problem(problem)
    with budget_of(seconds) as spent:
        if problem.law == LAW:
            result = synthesize_stock(problem, starts=starts, progress=progress)
        else:
            result = _synthesize(problem, starts, backend, progress, start)
    return result if spent is None or not spent.stopped else replace(result, stopped_at=spent.seconds)


def _synthesize(problem: Problem, starts: int, backend: str, progress, start: Design | None) -> Result:
    steps = [0]

    def first(done: int, total: int, note: str = "") -> None:
        steps[0] = total
        progress(done, total, note)

    def then(done: int, total: int, note: str = "") -> None:  # the second design's steps follow the first's
        progress(steps[0] + done, steps[0] + total, note)

    result = _synthesize_once(problem, starts, backend, progress and first, start)
    if result.misses_default_walls and not expired():
        return _with_default_walls(result, starts, backend, progress and then, start)
    return result


def _with_default_walls(result: Result, starts: int, backend: str, progress, start: Design | None) -> Result:
    """Design again with the default walls of :func:`synth.verdict.required_walls` imposed; the better of the two.

    A problem whose design cost is beyond the limit of a sampled design keeps the first
    result, whose diagnosis says which walls were not held and why it was not designed again.
    """
    problem = result.problem
    walls, _ = required_walls(problem)
    raw = problem.model_dump(mode="json")
    raw["runtime"] = {**raw["runtime"], "wall_stiffness": list(walls)}
    try:
        walled = load_problem(raw)
    except ProblemError as err:
        note = f"not designed again with the walls {walls[0]:g}-{walls[1]:g} N/m imposed: {err}"
        return replace(result, search_note=note)
    second = _synthesize_once(walled, starts, backend, progress, start)
    if second.design is None:
        return result
    again = Result.from_design(
        problem, second.design, second.objective, second.certificate, result.bound, iterations=second.iterations
    )
    return again if again.status == VERIFIED or again.holds_stiffer_walls(result) else result


def _synthesize_once(problem: Problem, starts: int, backend: str, progress, start: Design | None) -> Result:
    first = _first_context(problem)
    plant = first.plant
    bound = first.cache(("no-filter-bound",), lambda: no_filter_bound(problem, plant))
    if not bound.feasible and any(crit.filter_bound for crit in first.required):
        return Result.infeasible(problem, bound)
    if problem.runtime.wall_stiffness is not None and problem.runtime.method != Method.TUSTIN and backend == "ipopt":
        # the exact constraint writes H(z) as H(s) at the Tustin point of z; a zero-order hold on H is no such
        # substitution
        backend = SAMPLED_BACKEND
    box = check_plant(problem, plant)
    ctx, best = _box_rounds(first, box, load_backend(backend), starts, progress, start)
    cert = best.cert
    if box is not None:
        cert = ctx.certificate(best.design, box)
    j = objective_value(ctx.plant if box is None else box, best.design, ctx.w_obj, ctx.scale_obj, ctx.obj_kind)
    return Result.from_design(
        problem,
        best.design,
        j,
        cert,
        bound,
        iterations=best.iterations,
        holds=ctx.continuous_holds(best.design, cert),
    )


def _first_context(problem: Problem) -> Context:
    """The context of ``problem`` with the models of :func:`synth.model.loop.plant_of`, one per problem in a process.

    Its memo (the scan, the packed model factors: functions of the problem alone)
    then serves every later synthesis of an equal problem; a problem that does not
    hash gets a new context.
    """
    try:
        return _context_of_problem(problem, registered())
    except TypeError:
        return context_of(problem, plant_of(problem))


@functools.lru_cache(maxsize=4)
def _context_of_problem(problem: Problem, added: tuple) -> Context:
    """``added``: the registered criteria, part of the key because the context holds the required ones."""
    return context_of(problem, plant_of(problem))


def _box_rounds(
    ctx: Context, box: Plant | None, solver: Backend, starts: int, progress, start: Design | None
) -> tuple[Context, Refined]:
    """The design of the base models in ``ctx``; with a box, its worst model joins them and the design is made again (at
    most ``_BOX_ROUNDS`` times).
    """
    problem, plant = ctx.problem, ctx.plant
    grid = grid_of(problem)
    for _round in range(_BOX_ROUNDS if box is not None else 1):
        # a box's later rounds add one model each to a design already made: the scan's starts, no continuation
        continuation = problem.base.ranges is None or _round == 0
        best = _design_once(ctx, grid, solver, starts, progress, start, continuation=continuation)
        if box is None or expired():
            break
        worst = _worst_model(ctx, best.design, box)
        grown = None if worst is None else plant.with_model(*worst)
        if grown is None:
            break
        plant = grown
        ctx = context_of(problem, plant)
    return ctx, best


def _design_once(
    ctx: Context, grid: np.ndarray, solver: Backend, starts: int, progress, start: Design | None, *, continuation: bool
) -> Refined:
    """One design of ``ctx``: refined from ``start``, or the wall continuation and, when it ends outside the feasible
    set, the scan's starts.
    """
    if start is not None and ctx.layout.n > 0:
        return refine(ctx, np.clip(x_of_design(ctx.layout, ctx.plant, start), *ctx.layout.bounds()), grid, solver)
    best = None
    if ctx.problem.runtime.wall_stiffness is not None and continuation:
        best = _from_centre_model(ctx, grid, solver, starts, progress)
    if best is None and ctx.problem.runtime.wall_stiffness is not None and continuation:
        # with the runtime's force smoothing, first from the unsmoothed design; then from the continuous optimum
        best = filter_continuation(ctx.problem, ctx.plant, grid, solver, starts, progress)
        if best is None or not (ctx.holds(best.design, best.cert) or expired()):
            walls = wall_continuation(ctx.problem, ctx.plant, grid, solver, starts, progress)
            best = walls if best is None else better(ctx, best, walls)
    if best is None or not (ctx.holds(best.design, best.cert) or expired()):
        # no continuation, or one that ended outside the feasible set (with time left): the scan's starts
        best = better(ctx, best_of_starts(ctx, grid, solver, starts, progress), best)
    return best


def _from_centre_model(ctx: Context, grid: np.ndarray, solver: Backend, starts: int, progress) -> Refined | None:
    """With several models and a wall requirement: the middle model's design refined on them all; None unless verified.

    A continuation in the models: the one-model problem (the middle mass pair, a mass
    range's law against its own mass; the middle base scenario) is designed as a nominal
    one is, with one model's cost per iteration, and the exchange of all the models
    starts from its design. On the seed's +-5 % mass range this took a quarter of the
    direct path's CPU time and ended at the same J (docs/robust-cost.md). When it does
    not end verified, the caller designs the models together from the continuous optimum
    as before.
    """
    plant = ctx.plant
    if plant.n_models < 2 or ctx.layout.n == 0 or expired():
        return None
    if plant.mass_models:
        # the judge of the one-model problem checks that model only (no range to draw points from)
        plant = replace(plant.at_masses(*plant.mass_models[len(plant.mass_models) // 2]), mass_range=None)
    # a box's models start with its centre; scenarios are taken in their middle
    middle = 0 if ctx.problem.base.ranges is not None else len(plant.modes) // 2
    centre = context_of(ctx.problem, replace(plant, modes=(plant.modes[middle],)))
    first = _design_once(centre, grid, solver, starts, progress, None, continuation=True)
    if expired():
        return None
    out = refine(ctx, first.x, grid, solver)
    return out if ctx.holds(out.design, out.cert) and ctx.on_target(out.cert) else None


def _worst_model(ctx: Context, design: Design, box: Plant) -> tuple[tuple[float, float], np.ndarray] | None:
    """The model of the judge's grid (mass pair, base modes) where the criterion is worst, if it fails
    there; else None.
    """
    cert = ctx.certificate(design, box)
    if ctx.continuous_holds(design, cert) and ctx.on_target(cert):
        return None
    ev = ctx.evidence(cert, design, box)
    i = next((k for k in (crit.worst_model(ev) for crit in ctx.imposed) if k is not None), None)
    if i is None:
        return None
    p, modes = box.models()[i]
    return (p.m, p.mp), modes
