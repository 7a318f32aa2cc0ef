"""The exchange: solve, certify, add the frequencies (and walls) where the certificate fails, solve again.

A local solve imposes the robustness criterion at a small set of frequencies
(the slots) and, with ``runtime.wall_stiffness``, the sampled loop against a
small set of walls. After each solve the exact certificate
(:func:`synth.criteria.certify.certify`) and the sampled judge
(:func:`synth.criteria.sampled_loop.check_sampled`) look at every frequency and the
whole wall range; their worst frequencies and walls join the sets, until both
hold. The sampled constraint is centred at each solve's start, so a design
that holds is solved again from its own centre while ``J`` keeps falling.
Frequencies are in rad/s, walls in N/m.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from synth.criteria.certify import Certificate
from synth.model.design import Design
from synth.problem.spec import Problem
from synth.synthesis.backends._wall_rows import SIGMA_MIN, decay_on_walls, remember_angles
from synth.synthesis.backends.base import NO_WALLS, Backend, SampledSlots
from synth.synthesis.budget import expired
from synth.synthesis.context import Context
from synth.synthesis.layout import snap_to_structure
from synth.synthesis.sides import NO_SIDES, axis_excursions, merge_sided

__all__ = [
    "Refined",
    "refine",
    "outcome_rank",
    "walls_short",
    "slots_to_impose",
    "initial_slots",
    "initial_walls",
    "ends_keep_margin",
    "worst_walls",
    "wall_scan",
    "local_peaks",
]

_MAX_EXCHANGES = 8
_WALL_SCAN_PER_DECADE = 40
_NEW_WALLS = 4
#: with the sampled constraint, a design that holds is re-centred and solved again (at most this often) while J falls by
#: more than _POLISH_RTOL
_POLISH_ROUNDS = 4
_POLISH_RTOL = 1e-3
#: a design that holds but misses the decay margin at an end wall is solved again at most this often
_MARGIN_ROUNDS = 2
#: rounds of new frequencies a loop of c over the positive real axis may outlive before it counts as lasting (see
#: :func:`refine`)
_CROSSED_ROUNDS = 1


class Refined(NamedTuple):
    """The outcome of :func:`refine`: the point (log coordinates), its design and certificate, and the exchange rounds
    taken.
    """

    x: np.ndarray
    design: Design
    cert: Certificate
    iterations: int


def local_peaks(w: np.ndarray, v: np.ndarray, above: float, keep: int) -> np.ndarray:
    """The ``keep`` highest interior local maxima of ``v`` above ``above``, as frequencies of ``w``."""
    idx = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]) & (v[1:-1] > above)) + 1
    return w[idx[np.argsort(-v[idx])][:keep]]


def initial_slots(ctx: Context, design: Design, grid: np.ndarray) -> np.ndarray:
    """First constraint frequencies: the grid points nearest each base mode and the start's worst grid points."""
    nat = np.concatenate([np.sqrt(mo[:, 2] / mo[:, 0]) for mo in ctx.plant.modes])
    nat = grid[np.unique(np.abs(np.log(grid)[None, :] - np.log(nat)[:, None]).argmin(axis=1))]
    v = ctx.violation(design, grid)
    extra = [f for crit in ctx.required for f in crit.first_frequencies(ctx.problem, grid)]
    return np.unique(np.concatenate([nat, local_peaks(grid, v, -np.inf, 6), extra]))


def slots_to_impose(slots: np.ndarray, limit: int | None) -> np.ndarray:
    """The criterion frequencies [rad/s] one solve imposes: all of ``slots``, or the last ``limit`` gathered.

    A solver with a fixed number of slots (``Backend.max_slots``) gets the newest:
    those the last certificates failed at (in a sorted list, the highest). Keeping instead those the start violates
    most gave the same designs on the shipped problems, and on a hopeless random
    problem (a mass range with a wall requirement) its exchanges ran all their rounds,
    five times as long, where the newest ones let them end as infeasible.
    """
    slots = np.asarray(slots, dtype=float)
    return slots if limit is None or slots.size <= limit else slots[-limit:]


def _new_frequencies(ctx: Context, design: Design, cert: Certificate) -> np.ndarray:
    """Frequencies to add to the constraint set after a solve: the grid's peaks of violation, each criterion's own."""
    lo, hi = cert.ratio.checked_range
    w = np.logspace(np.log10(lo), np.log10(hi), cert.ratio.points)
    out = list(local_peaks(w, ctx.violation(design, w), 0.0, 6))
    ev = ctx.evidence(cert, design)
    for crit in ctx.required:
        out += crit.new_frequencies(ev)
    return np.unique(np.array(out, dtype=float))


def initial_walls(problem: Problem) -> np.ndarray:
    """First walls [N/m] of the sampled constraint: the ends of ``runtime.wall_stiffness`` and one wall per decade
    between.
    """
    lo, hi = problem.runtime.wall_stiffness
    n = max(2, int(math.ceil(math.log10(hi / lo))) + 1)
    return np.unique(np.r_[np.logspace(math.log10(lo), math.log10(hi), n), lo, hi])


def wall_scan(problem: Problem) -> np.ndarray:
    """The fine scan [N/m] of ``runtime.wall_stiffness`` that picks new walls."""
    lo, hi = problem.runtime.wall_stiffness
    n = max(2, int(math.ceil(math.log10(hi / lo) * _WALL_SCAN_PER_DECADE)) + 1)
    return np.logspace(math.log10(lo), math.log10(hi), n)


def worst_walls(ctx: Context, design: Design, keep: int = _NEW_WALLS, scan: np.ndarray | None = None) -> np.ndarray:
    """The walls [N/m] of a fine scan of the required range (:func:`wall_scan`, or ``scan``) where the sampled loop
    decays slowest (local maxima of sigma above twice the margin).
    """
    k = wall_scan(ctx.problem) if scan is None else scan
    sig = decay_on_walls(ctx, design, k)
    padded = np.r_[-np.inf, sig, -np.inf]
    idx = np.flatnonzero((padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:]) & (sig > 2.0 * SIGMA_MIN))
    return k[idx[np.argsort(-sig[idx])][:keep]]


def ends_keep_margin(ctx: Context, design: Design) -> bool:
    """Whether the sampled loop decays by :data:`SIGMA_MIN` [1/s] against both end walls of ``runtime.wall_stiffness``
    (every model).
    """
    return bool(
        np.all(decay_on_walls(ctx, design, np.asarray(ctx.problem.runtime.wall_stiffness, dtype=float)) <= SIGMA_MIN)
    )


def _start_holds(ctx: Context, x0: np.ndarray):
    """With a wall requirement: ``((misses the end walls' margin, J), Refined)`` of a start that already holds (never
    given up for a worse design), else None.
    """
    design = ctx.design(x0)
    cert0 = ctx.certificate(design)
    if ctx.holds(design, cert0) and ctx.on_target(cert0):
        return (not ends_keep_margin(ctx, design), ctx.objective_of_x(x0)), Refined(x0, design, cert0, 0)
    return None


def refine(
    ctx: Context, x0: np.ndarray, grid: np.ndarray, backend: Backend, *, open_sampled: bool = False, sides: bool = False
) -> Refined:
    """Solve and exchange from ``x0`` until the certificate (and the sampled check) holds.

    The best design that holds is kept (with a wall requirement, the start
    included: relaxing a requirement never raises ``J``). With a wall requirement
    that no iterate holds, the lowest-``J`` one that meets the continuous criterion
    is returned (unverified, its sampled loop failing), not the last. ``open_sampled`` solves
    with the sampled constraint's build, every slot open (the continuous problem of
    a wall continuation: one compiled solver for all its stages).

    When nothing holds and a loop of ``c`` over the positive real axis outlived
    :data:`_CROSSED_ROUNDS` rounds of new frequencies, the exchange runs again from
    ``x0`` with sided slots (``sides``, :mod:`synth.synthesis.sides`), and the better
    of the two outcomes is returned. Sided slots are never the first try: where the
    frequencies alone find a design that holds, they found it with a lower ``J``. A spent
    time limit (:mod:`synth.synthesis.budget`) ends the exchange after its round.
    """
    slots = initial_slots(ctx, ctx.design(x0), grid)
    wall_required = ctx.problem.runtime.wall_stiffness is not None
    sampled = NO_WALLS if open_sampled else None
    if wall_required:
        sampled = SampledSlots(np.unique(np.r_[initial_walls(ctx.problem), worst_walls(ctx, ctx.design(x0))]))
    best = _start_holds(ctx, x0) if wall_required and ctx.layout.n else None
    # with a wall requirement and nothing that holds it: the lowest-J iterate that meets the continuous criterion
    partial: tuple[float, Refined] | None = None
    x, out, infeasible_rounds, polish, margin_rounds = x0, None, 0, 0, 0
    sided, crossed_rounds, lasting_loop = NO_SIDES, 0, False
    for it in range(1, _MAX_EXCHANGES + _POLISH_ROUNDS + 1):
        imposed = slots_to_impose(slots, backend.max_slots)
        sided_kw = {"sided": sided} if sided.w.size else {}
        solved = backend.solve(ctx, x, imposed, sampled=sampled, continues=it > 1, **sided_kw)
        # a solver that finds its constraint set locally infeasible twice running will not be helped by more of it
        infeasible_rounds = infeasible_rounds + 1 if solved.infeasible else 0
        x = snap_to_structure(ctx.layout, solved.x)
        design = ctx.design(x)
        cert = ctx.certificate(design)
        done = ctx.continuous_holds(design, cert) and ctx.on_target(cert)
        sampled, walls_new, walls_held = (
            _exchange_walls(ctx, x, design, sampled) if wall_required else (sampled, np.zeros(0), True)
        )
        done = done and walls_held
        out = Refined(x, design, cert, it)
        if wall_required and not done and ctx.continuous_holds(design, cert):
            j = ctx.objective_of_x(x)
            partial = (j, out) if partial is None or j < partial[0] else partial
        if done:
            best, rank, improved = _kept(ctx, best, out, wall_required)
            if expired():
                break
            if rank[0] and margin_rounds < _MARGIN_ROUNDS:  # the margin at an end wall is missed: solve again
                margin_rounds += 1
                continue
            # the sampled constraint is centred at the start of each solve: a new centre may allow a lower J
            if not (wall_required and improved and polish < _POLISH_ROUNDS):
                break
            polish += 1
            continue
        if infeasible_rounds >= 2 or expired():
            break
        new = _new_frequencies(ctx, design, cert)
        sided, crossed_rounds = _sided_after(ctx, design, cert, backend, sided, crossed_rounds, sides)
        lasting_loop = lasting_loop or crossed_rounds > _CROSSED_ROUNDS
        if new.size == 0 and walls_new.size == 0 and not wall_required:
            break
        slots = np.concatenate([slots[~np.isin(slots, new)], new])
    # the rounds taken are those of the whole exchange, also when an earlier design is kept
    kept = best if best is not None else partial
    result = out if kept is None else kept[1]._replace(iterations=it)
    if best is None and lasting_loop and not sides and not expired():
        again = refine(ctx, x0, grid, backend, open_sampled=open_sampled, sides=True)
        result = again if outcome_rank(ctx, again) < outcome_rank(ctx, result) else result
    return result


def _sided_after(ctx: Context, design: Design, cert: Certificate, backend: Backend, sided, crossed_rounds: int, sides):
    """``(sided slots, rounds a loop of c over the positive real axis has lasted)`` after a round that did not hold.

    (3.55) fails where ``c`` crosses the positive real axis, which frequencies alone cannot always prevent; with
    ``sides``, a loop that outlives :data:`_CROSSED_ROUNDS` rounds of them gets sided slots.
    """
    sided_helps = backend.max_sided and any(c.sided for c in ctx.imposed)
    if not sided_helps or ctx.continuous_holds(design, cert):
        return sided, 0
    crossing = axis_excursions(ctx, design, cert)
    crossed_rounds = crossed_rounds + 1 if crossing.w.size else 0
    if sides and crossed_rounds > _CROSSED_ROUNDS:
        sided = merge_sided(sided, crossing, backend.max_sided)
    return sided, crossed_rounds


def _kept(ctx: Context, best, out: Refined, wall_required: bool):
    """After a solve whose design holds: ``(best, its rank, whether it improved on the previous best by _POLISH_RTOL)``.

    The rank is ``(misses the decay margin at an end wall, J)``: with a wall requirement a design
    that holds may still miss the stated margin there; the eigenvalues that left the disc are
    imposed in the next solve (their angles were remembered).
    """
    rank = (wall_required and not ends_keep_margin(ctx, out.design), ctx.objective_of_x(out.x))
    improved = (
        best is None or rank[0] < best[0][0] or (rank[0] == best[0][0] and rank[1] < best[0][1] * (1.0 - _POLISH_RTOL))
    )
    return ((rank, out) if best is None or rank <= best[0] else best), rank, improved


def outcome_rank(ctx: Context, refined: Refined) -> tuple[bool, bool, float, float]:
    """The order of refined results, lowest best.

    The one that holds; then the one that meets the continuous criterion; then, with
    ``runtime.wall_stiffness``, the one that holds more of the required walls (:func:`walls_short`),
    so that a search that meets no design returns, and diagnoses, the closest it came; then the lower J.
    """
    held = ctx.holds(refined.design, refined.cert)
    fails = not ctx.continuous_holds(refined.design, refined.cert)
    short = 0.0 if held else walls_short(ctx, refined.design)
    return (not held, fails, short, ctx.objective_of_x(refined.x))


def walls_short(ctx: Context, design: Design) -> float:
    """The share of the required walls, in decades of ``runtime.wall_stiffness``, the sampled loop does not hold.

    0 without a wall requirement or when the loop holds it; 1 when it is unstable at the softest required
    wall; otherwise ``log(k_max / k_held) / log(k_max / k_min)``, with ``k_held`` [N/m] the stiffest wall up
    to which the loop is stable from ``k_min``.
    """
    walls = ctx.problem.runtime.wall_stiffness
    if walls is None:
        return 0.0
    report = ctx.sampled_check(design)
    if report.required_holds:
        return 0.0
    k_min, k_max = walls
    held = next((b for a, b in report.stable_walls if a <= k_min * (1 + 1e-12) <= b), None)
    if held is None:
        return 1.0
    return float(np.log(k_max / min(held, k_max)) / np.log(k_max / k_min)) if k_max > k_min else 1.0


def _exchange_walls(
    ctx: Context, x: np.ndarray, design: Design, sampled: SampledSlots
) -> tuple[SampledSlots, np.ndarray, bool]:
    """After a solve: the circle points it left outside join, and unless the judge finds the range held, the worst walls
    join.
    """
    angles = remember_angles(ctx, x, sampled.walls, sampled.angles)
    walls_held = bool(ctx.sampled_check(design).required_holds)
    walls, walls_new = sampled.walls, np.zeros(0)
    if not walls_held:
        walls_new = worst_walls(ctx, design)
        walls_new = walls_new[~np.isin(walls_new, walls)]
        walls = np.unique(np.r_[walls, walls_new])
    return SampledSlots(walls, angles), walls_new, walls_held
