"""Optimal robust filter and servo by optimisation, verified over all frequencies.

Stages: the bound no filter can beat (:mod:`synth.criteria.bounds`) -> a vectorised NumPy
scan of deterministic quasi-random candidates -> for the best few, a local solve
(:mod:`synth.synthesis.backends`, IPOPT by default) in log coordinates with the robustness
constraint at a small set of frequencies -> the certificate
(:mod:`synth.criteria.certify`), whose worst frequencies join the set -> solve again,
until the certificate holds. With ``base.ranges`` the worst base model of a fine
grid over the box joins the design models after each round.

With ``runtime.wall_stiffness`` [N/m] the sampled contact loop is a constraint
too, inside the same IPOPT problem with exact derivatives
(:mod:`synth.synthesis.backends._sampled`: the central-polynomial condition on the circle
``|z| = exp(-0.05 Ts)`` against a small set of walls, chosen by exchange like the
frequencies: the ends of the range, one wall per decade, then after each solve
the worst walls of a fine scan), until :func:`synth.criteria.sampled.check_sampled`
finds the range held. The condition is centred at each solve's start, so a
design that holds is solved again from its own centre while J keeps falling.
The start is a continuation from the continuous optimum (the required top wall
raised step by step); the scan's starts follow only when it ends outside the
feasible set. ``backend="sampled"`` (SLSQP with finite-difference eigenvalue
gradients, :mod:`synth.synthesis.backends.sampled_scipy`) remains for comparison.

Frequencies are in rad/s; time constants in s.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from synth.synthesis.backends import load as load_backend
from synth.criteria.bounds import no_filter_bound
from synth.criteria.certify import Certificate, certify
from synth.model.cplx import jw
from synth.model.filters import FilterStructure, structure_of
from synth.model.loop import Design, Plant, c_and_delta, combine, error_factors, fidelity_error, fidelity_error_abs2, filter_response, plant_of, ratio, servo_gains, terms
from synth.problem.spec import Problem, load_problem
from synth.result import Result

__all__ = ["synthesize", "grid_of", "band_of", "objective_value", "score", "design_from_x", "layout_of", "Layout", "Context", "initial_walls", "SAMPLED_BACKEND", "x_of_design"]

_MAX_EXCHANGES = 8
_SCAN_POINTS = 256
_BOX_ROUNDS = 4
#: the SLSQP backend of the sampled loop (finite-difference gradients), for comparison with ``ipopt``
SAMPLED_BACKEND = "sampled"
_WALL_SCAN_PER_DECADE = 40
#: stages per decade of the wall continuation (:func:`_wall_continuation`)
_CONTINUATION_PER_DECADE = 8
_NEW_WALLS = 4
#: with the sampled constraint, a design that holds is re-centred and solved again (at most this often) while J falls by more than _POLISH_RTOL
_POLISH_ROUNDS = 4
_POLISH_RTOL = 1e-3


def grid_of(problem: Problem) -> np.ndarray:
    """The design grid [rad/s]: ``points`` log-spaced frequencies from ``w_min`` to ``w_max``."""
    g = problem.grid
    return np.logspace(math.log10(g.w_min), math.log10(g.w_max), g.points)


def band_of(problem: Problem) -> np.ndarray:
    """Grid frequencies inside the objective band [rad/s] (at least the two nearest the band)."""
    w = grid_of(problem)
    lo, hi = problem.objective.band
    inside = w[(w >= lo * (1 - 1e-12)) & (w <= hi * (1 + 1e-12))]
    if inside.size < 2:
        inside = np.sort(w[np.argsort(np.abs(np.log(w) - 0.5 * math.log(lo * hi)))[:2]])
    return inside


def objective_weights(problem: Problem, plant: Plant) -> tuple[np.ndarray, np.ndarray, str]:
    """Frequencies [rad/s], weights and kind (``sum`` or ``max``) of the objective.

    ``J = sum_i weight_i |T/G_d - 1|^2(w_i)`` (kind ``sum``) or ``max_i |T/G_d - 1|``
    (kind ``max``), worst over base models.
    """
    band = band_of(problem)
    kind = problem.objective.type
    if kind == "band_l2":
        return band, np.full(band.size, 1.0 / band.size), "sum"
    if kind == "band_max":
        return band, np.ones(band.size), "max"
    # step: ISE = (1/pi) int |T - G_d|^2 / w^2 dw = (1/pi) int |G_d|^2 |e|^2 / w^2 dw (trapezoid in w)
    gd2 = 1.0 / np.abs(plant.md * (1j * band) ** 2 + plant.bd * 1j * band + plant.kd) ** 2
    dw = np.diff(band)
    trap = np.zeros(band.size)
    trap[:-1] += dw / 2
    trap[1:] += dw / 2
    return band, trap * gd2 / band**2 / math.pi, "sum"


def objective_value(plant: Plant, design: Design, w: np.ndarray, weights: np.ndarray | None = None, kind: str = "sum") -> float:
    """``J`` of ``design`` at frequencies ``w`` [rad/s], worst over base models.

    With no ``weights`` this is the default objective, the mean of
    ``|T/G_d - 1|^2`` over ``w`` (MATH.md section 5).
    """
    w = np.asarray(w, dtype=float)
    weights = np.full(w.size, 1.0 / w.size) if weights is None else weights
    s = jw(w)
    q = filter_response(design.sections, s)
    worst = 0.0
    for modes in plant.modes:
        t = terms(plant, modes, s)
        c, d = combine(plant.scheme, t, q, design.kp, design.kd)
        e2 = fidelity_error(t, c, d).abs2()
        worst = max(worst, float(np.sqrt(np.max(e2))) if kind == "max" else float(np.dot(weights, e2)))
    return worst


def score(problem: Problem, design: Design, plant: Plant | None = None) -> float:
    """``J`` of ``design`` for the problem's objective (``objective.type``)."""
    plant = plant or plant_of(problem)
    return objective_value(plant, design, *objective_weights(problem, plant))


@dataclass(frozen=True)
class Layout:
    """The optimiser's variables (log coordinates): servo part, then filter parameters.

    ``servo`` is ``none`` (force scheme), ``alpha`` (log alpha) or ``gains``
    (log kp, log kd); a fixed quantity has equal bounds.
    """

    servo: str
    servo_lb: tuple[float, ...]
    servo_ub: tuple[float, ...]
    filt: FilterStructure
    servo_fixed: tuple[float | None, ...] = ()

    @property
    def n_servo(self) -> int:
        return len(self.servo_lb)

    @property
    def n(self) -> int:
        return self.n_servo + self.filt.n_params

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lb, ub = self.filt.bounds()
        return np.r_[self.servo_lb, lb], np.r_[self.servo_ub, ub]

    def gains(self, plant: Plant, x):
        """``(kp, kd, alpha)`` at ``x`` (rows of NumPy arrays allowed)."""
        v = [np.exp(x[i]) if fixed is None else fixed for i, fixed in enumerate(self.servo_fixed)]
        if self.servo == "alpha":
            kp, kd = servo_gains(plant, v[0])
            return kp, kd, v[0]
        if self.servo == "gains":
            return v[0], v[1], None
        return 0.0, 0.0, None


def layout_of(problem: Problem, plant: Plant | None = None) -> Layout:
    """The variable layout of ``problem``."""
    filt = structure_of(problem.filter)
    sv = problem.servo
    if problem.scheme == "force":
        return Layout("none", (), (), filt)
    ranges = (sv.alpha,) if sv.alpha is not None else (sv.kp, sv.kd)
    return Layout(
        "alpha" if sv.alpha is not None else "gains",
        tuple(math.log(r.min) for r in ranges),
        tuple(math.log(r.max) for r in ranges),
        filt,
        tuple(r.min if r.fixed else None for r in ranges),
    )


def design_from_x(problem: Problem, plant: Plant, layout: Layout, x: np.ndarray) -> Design:
    """The :class:`Design` at optimiser point ``x`` (log coordinates)."""
    x = np.asarray(x, dtype=float)
    kp, kd, alpha = layout.gains(plant, x)
    xf = x[layout.n_servo :]
    return Design(
        problem.scheme,
        float(kp),
        float(kd),
        layout.filt.numeric_sections(xf),
        None if alpha is None else float(alpha),
        layout.filt.name,
        {"sections": layout.filt.describe(xf)},
    )


@dataclass
class Context:
    """Everything a backend needs for one synthesis (rebuilt when the base models change)."""

    problem: Problem
    plant: Plant
    layout: Layout
    w_obj: np.ndarray
    scale_obj: np.ndarray
    obj_kind: str
    store: dict = field(default_factory=dict)
    #: walls [N/m] where the sampled loop is constrained (None: no sampled constraint); set by the exchange
    walls: np.ndarray | None = None

    def cache(self, key, make):
        """``make()`` computed once per context (backends keep per-problem data here)."""
        if key not in self.store:
            self.store[key] = make()
        return self.store[key]

    def design(self, x) -> Design:
        return design_from_x(self.problem, self.plant, self.layout, x)

    def objective_of_x(self, x) -> float:
        return objective_value(self.plant, self.design(x), self.w_obj, self.scale_obj, self.obj_kind)


def _context(problem: Problem, plant: Plant) -> Context:
    w, scale, kind = objective_weights(problem, plant)
    return Context(problem, plant, layout_of(problem, plant), w, scale, kind)


# ---- scan ------------------------------------------------------------------------------------

def _crossing_measure(c: np.ndarray, d: np.ndarray):
    """``min(Re w, Im w)/|w|`` for ``w = (c + delta)/(1 + delta)`` (complex arrays): positive where ``T`` may reach the negative real axis."""
    wv = (c + d) / (1.0 + d)
    return np.minimum(wv.real, wv.imag) / np.maximum(np.abs(wv), 1e-300)


def _passive_measure(ms2: np.ndarray, c: np.ndarray, d: np.ndarray):
    """``Im T/|T|`` for ``T = (1 + delta)/(m s^2 (c + delta))`` (complex arrays): positive where ``T`` is not passive (``environment: passive``)."""
    t = (1.0 + d) / (ms2 * (c + d))
    return t.imag / np.maximum(np.abs(t), 1e-300)


@functools.lru_cache(maxsize=16)
def _sobol(d: int, n: int) -> np.ndarray:
    """The first ``n`` points of the unscrambled ``d``-dimensional Sobol sequence (read-only)."""
    from scipy.stats import qmc

    out = qmc.Sobol(d=d, scramble=False).random(n)
    out.flags.writeable = False
    return out


def _scan(ctx: Context, grid: np.ndarray):
    """J and constraint violation for quasi-random candidates, all at once (NumPy)."""
    lb, ub = ctx.layout.bounds()
    x = lb + _sobol(ctx.layout.n, _SCAN_POINTS) * (ub - lb)
    x[:, ctx.layout.n_servo :] = ctx.layout.filt.project(x[:, ctx.layout.n_servo :])
    j, viol = _evaluate(ctx, x, grid)
    return x, j, viol


@dataclass(frozen=True)
class _ScanData:
    """What :func:`_evaluate` needs that no design changes: subsampled frequencies [rad/s] and, per base model, complex factors."""

    wb: np.ndarray
    weights: np.ndarray
    wr: np.ndarray
    #: per base model: the factors of :func:`synth.model.loop.error_factors` at ``wb``
    factors: tuple
    #: per base model: ``(A, B0, m s^2, K G_b)`` at ``wr``, ``B0 = Z_d G_b`` (position) or ``None``
    blocks: tuple


def _scan_data(ctx: Context, grid: np.ndarray) -> _ScanData:
    pick = np.unique(np.linspace(0, ctx.w_obj.size - 1, min(ctx.w_obj.size, 150)).astype(int))
    wb, weights = ctx.w_obj[pick], ctx.scale_obj[pick] * (ctx.w_obj.size / pick.size)
    wr = grid[:: max(1, grid.size // 300)]
    pl = ctx.plant
    factors, blocks = [], []
    for modes in pl.modes:
        fb = error_factors(pl.scheme, terms(pl, modes, jw(wb)))
        factors.append(tuple(None if f is None else f.to_complex()[None, :] for f in fb))
        t = terms(pl, modes, jw(wr))
        zg = (t.zd * t.gb).to_complex() if pl.scheme == "position" else None
        blocks.append(tuple(None if v is None else v[None, :] for v in (t.a.to_complex(), zg, t.ms2.to_complex(), (t.k * t.gb).to_complex())))
    return _ScanData(wb, weights, wr, tuple(factors), tuple(blocks))


def _poly_jw(coeffs, w: np.ndarray, powers: list) -> np.ndarray:
    """A real polynomial (descending coefficients, columns allowed) at ``s = j w``, from real arithmetic.

    ``powers[k]`` is ``w**k``; even powers give the real part, odd ones the
    imaginary part, with the signs of ``j**k``.
    """
    deg = len(coeffs) - 1
    re = im = 0.0
    for i, c in enumerate(coeffs):
        k = deg - i
        term = c * powers[k] if k else c
        sign = -1.0 if k % 4 in (2, 3) else 1.0
        if k % 2:
            im = im + sign * term
        else:
            re = re + sign * term
    out = np.empty(np.broadcast_shapes(np.shape(re), np.shape(im), np.shape(w)), dtype=complex)
    out.real, out.imag = re, im
    return out


def _num_den(sections, w: np.ndarray):
    """Numerator and denominator values of the cascade ``sections`` at ``s = j w`` (broadcasting)."""
    deg = max((max(len(num), len(den)) for num, den in sections), default=1)
    powers = [None, w]
    for _ in range(2, deg):
        powers.append(powers[-1] * w)
    n = d = None
    for num, den in sections:
        pn, pd = _poly_jw(num, w, powers), _poly_jw(den, w, powers)
        n, d = (pn, pd) if n is None else (n * pn, d * pd)
    if n is None:
        n = d = np.ones(np.shape(w), dtype=complex)
    return n, d


def _servo_jw(kp, kd, w: np.ndarray) -> np.ndarray:
    """``G_s(j w) = kp + j kd w`` [N/m] for columns of gains."""
    out = np.empty(np.broadcast_shapes(np.shape(kp), np.shape(w)), dtype=complex)
    out.real, out.imag = kp, kd * w
    return out


def _phase_radius_fast(c: np.ndarray) -> np.ndarray:
    """:func:`synth.model.loop.phase_radius` in real arithmetic, for the scan.

    The perpendicular ``|Im c|/|1 - c|`` to the ray from 1 where ``Re c >= 1``
    (else 1), to the ray from c where ``Re c >= |c|^2`` (else ``|c|``); the same
    numbers to rounding (the certificate keeps the ray form).
    """
    re, im = c.real, c.imag
    mag2 = re * re + im * im
    gap2 = (1.0 - re) ** 2 + im * im
    perp = np.abs(im) / np.sqrt(np.where(gap2 > 0, gap2, 1.0))
    return np.minimum(np.where(re >= 1.0, perp, 1.0), np.where(re >= mag2, perp, np.sqrt(mag2)))


def _evaluate(ctx: Context, x: np.ndarray, grid: np.ndarray):
    """J (on a subsample of the objective points) and the criterion's violation (on a subsample of ``grid``) for rows ``x``.

    Complex NumPy arithmetic throughout; the objective uses the division-free form of
    :func:`synth.model.loop.fidelity_error_abs2`.
    """
    if ctx.plant.general:
        return _evaluate_general(ctx, x, grid)
    data = ctx.cache(("scan-data", grid.size, float(grid[0]), float(grid[-1])), lambda: _scan_data(ctx, grid))
    n = ctx.layout.n
    cols = [x[:, i : i + 1] for i in range(n)]
    kp, kd, _ = ctx.layout.gains(ctx.plant, cols)
    sections = ctx.layout.filt.sections(cols[ctx.layout.n_servo :])
    pl = ctx.plant
    position = pl.scheme == "position"
    wb, wr = data.wb[None, :], data.wr[None, :]
    nb, db = _num_den(sections, wb)
    nr, dr = _num_den(sections, wr)
    qr = nr / dr
    gsb, gsr = (_servo_jw(kp, kd, wb), _servo_jw(kp, kd, wr)) if position else (None, None)
    rob = ctx.problem.robustness
    j = np.zeros(len(x))
    viol = np.zeros(len(x))
    for fac, (a, zg, ms2, kg) in zip(data.factors, data.blocks):
        e2 = fidelity_error_abs2(fac, nb, db, gsb)
        j = np.maximum(j, np.sqrt(e2.max(axis=1)) if ctx.obj_kind == "max" else e2 @ data.weights)
        c = a * qr
        d = qr * (gsr * zg / (ms2 + gsr) if position else kg)
        if rob.phase == "unknown":
            v = pl.gamma * np.abs(d) / np.maximum(_phase_radius_fast(c), 1e-300) - rob.max_ratio
        else:
            v = _crossing_measure(c, d)
        if rob.environment == "passive":
            v = np.maximum(v, _passive_measure(ms2, c, d))
        viol = np.maximum(viol, v.max(axis=1))
    return j, viol


def _evaluate_general(ctx: Context, x: np.ndarray, grid: np.ndarray):
    """:func:`_evaluate` for the general loop (a force filter, a plant mass other than the law's): :func:`synth.model.loop.combine` on columns of candidates."""
    n = ctx.layout.n
    cols = [x[:, i : i + 1] for i in range(n)]
    kp, kd, _ = ctx.layout.gains(ctx.plant, cols)
    sections = ctx.layout.filt.sections(cols[ctx.layout.n_servo :])
    pick = np.unique(np.linspace(0, ctx.w_obj.size - 1, min(ctx.w_obj.size, 150)).astype(int))
    wb, weights = ctx.w_obj[pick], ctx.scale_obj[pick] * (ctx.w_obj.size / pick.size)
    wr = grid[:: max(1, grid.size // 300)]
    rob, pl = ctx.problem.robustness, ctx.plant
    j = np.zeros(len(x))
    viol = np.zeros(len(x))
    for modes in pl.modes:
        tb, tr = terms(pl, modes, jw(wb[None, :])), terms(pl, modes, jw(wr[None, :]))
        cb, db_ = combine(pl.scheme, tb, filter_response(sections, tb.s), kp, kd)
        e2 = fidelity_error(tb, cb, db_).abs2()
        j = np.maximum(j, np.sqrt(e2.max(axis=1)) if ctx.obj_kind == "max" else e2 @ weights)
        c, d = (v.to_complex() for v in combine(pl.scheme, tr, filter_response(sections, tr.s), kp, kd))
        c = np.broadcast_to(c, (len(x), wr.size))
        if rob.phase == "unknown":
            v = pl.gamma * np.abs(d) / np.maximum(_phase_radius_fast(c), 1e-300) - rob.max_ratio
        else:
            v = _crossing_measure(c, d)
        if rob.environment == "passive":
            v = np.maximum(v, _passive_measure(pl.mp * (1j * wr[None, :]) ** 2, c, d))
        viol = np.maximum(viol, v.max(axis=1))
    return j, viol


# ---- exchange --------------------------------------------------------------------------------

def _local_peaks(w: np.ndarray, v: np.ndarray, above: float, keep: int) -> np.ndarray:
    idx = np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:]) & (v[1:-1] > above)) + 1
    return w[idx[np.argsort(-v[idx])][:keep]]


def _measure(ctx: Context, design: Design, w: np.ndarray) -> np.ndarray:
    """The criterion's violation measure on ``w``: ratio - target, or the crossing measure."""
    passive = ctx.problem.robustness.environment == "passive"
    if ctx.problem.robustness.phase == "unknown" and not passive:
        return ratio(ctx.plant, design, w) - ctx.problem.robustness.max_ratio
    s = jw(w)
    q = filter_response(design.sections, s)
    out = ratio(ctx.plant, design, w) - ctx.problem.robustness.max_ratio if ctx.problem.robustness.phase == "unknown" else np.full(w.size, -np.inf)
    for modes in ctx.plant.modes:
        c, d = c_and_delta(ctx.plant, modes, s, q, design.kp, design.kd)
        c, d = c.to_complex(), d.to_complex()
        if ctx.problem.robustness.phase == "known":
            out = np.maximum(out, _crossing_measure(c, d))
        if passive:
            out = np.maximum(out, _passive_measure(ctx.plant.mp * (1j * w) ** 2, c, d))
    return out


def _initial_slots(ctx: Context, design: Design, grid: np.ndarray) -> np.ndarray:
    """First constraint frequencies: the grid points nearest each base mode and the start's worst grid points."""
    nat = np.concatenate([np.sqrt(mo[:, 2] / mo[:, 0]) for mo in ctx.plant.modes])
    nat = grid[np.unique(np.abs(np.log(grid)[None, :] - np.log(nat)[:, None]).argmin(axis=1))]
    v = _measure(ctx, design, grid)
    tail = [grid[-1]] if ctx.problem.robustness.phase == "unknown" else []
    return np.unique(np.concatenate([nat, _local_peaks(grid, v, -np.inf, 6), tail]))


def _violations(ctx: Context, design: Design, cert: Certificate) -> np.ndarray:
    """Frequencies to add to the constraint set after a solve."""
    lo, hi = cert.ratio.checked_range
    w = np.logspace(np.log10(lo), np.log10(hi), cert.ratio.points)
    out = list(_local_peaks(w, _measure(ctx, design, w), 0.0, 6))
    if ctx.problem.robustness.phase == "unknown":
        if cert.ratio.max_ratio > ctx.problem.robustness.max_ratio:
            out.append(cert.ratio.at_frequency)
    out += [cr.w for sc in cert.scenarios for cr in sc.crossings]
    if ctx.problem.robustness.environment == "passive":
        # the exact test's violation intervals: their worst test point and the ends of finite ones
        for sc in cert.scenarios:
            pv = sc.passivity
            if pv is not None and not pv.passive:
                out.append(pv.at_frequency)
                out += [math.sqrt(lo * hi) for lo, hi in pv.violations if lo > 0 and math.isfinite(hi)]
    return np.unique(np.array(out, dtype=float))


def criterion_holds(problem: Problem, cert: Certificate) -> bool:
    """Whether ``cert`` proves the problem's criterion: (3.55) or, with ``phase: known``, no crossing (:func:`synth.verify.continuous_holds`)."""
    from synth.verify import continuous_holds

    return continuous_holds(problem, cert)


def initial_walls(problem: Problem) -> np.ndarray:
    """First walls [N/m] of the sampled constraint: the ends of ``runtime.wall_stiffness`` and one wall per decade between."""
    lo, hi = problem.runtime.wall_stiffness
    n = max(2, int(math.ceil(math.log10(hi / lo))) + 1)
    return np.unique(np.r_[np.logspace(math.log10(lo), math.log10(hi), n), lo, hi])


def _wall_scan(problem: Problem) -> np.ndarray:
    lo, hi = problem.runtime.wall_stiffness
    n = max(2, int(math.ceil(math.log10(hi / lo) * _WALL_SCAN_PER_DECADE)) + 1)
    return np.logspace(math.log10(lo), math.log10(hi), n)


def _worst_walls(ctx: Context, design: Design, keep: int = _NEW_WALLS) -> np.ndarray:
    """The walls [N/m] of a fine scan of the required range where the sampled loop decays slowest (local maxima of sigma above twice the margin)."""
    from synth.synthesis.backends._sampled import SIGMA_MIN, decay_on_walls

    k = _wall_scan(ctx.problem)
    sig = decay_on_walls(ctx, design, k)
    padded = np.r_[-np.inf, sig, -np.inf]
    idx = np.flatnonzero((padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:]) & (sig > 2.0 * SIGMA_MIN))
    return k[idx[np.argsort(-sig[idx])][:keep]]


def _sampled_check(ctx: Context, design: Design):
    """The sampled certificate on the required range only (what the status needs), once per design and context."""
    from synth.criteria.sampled import check_sampled

    rt = ctx.problem.runtime
    key = ("sampled-check", float(design.kp), float(design.kd), design.sections)
    return ctx.cache(key, lambda: check_sampled(ctx.plant, design, rt.model_copy(update={"wall_range": tuple(rt.wall_stiffness)})))


def _refine(ctx: Context, x0: np.ndarray, grid: np.ndarray, backend) -> tuple[np.ndarray, Design, Certificate, int]:
    """Solve and exchange from ``x0`` until the certificate (and the sampled check) holds; the best design that holds is kept (with a wall requirement, the start included)."""
    rng = dict(w_min=ctx.problem.grid.w_min, w_max=ctx.problem.grid.w_max)
    design = ctx.design(x0)
    slots = _initial_slots(ctx, design, grid)
    sampled = ctx.problem.runtime.wall_stiffness is not None
    if sampled:
        ctx.walls = np.unique(np.r_[initial_walls(ctx.problem), _worst_walls(ctx, design)])
        ctx.store.pop("sampled-angles", None)
    x = x0
    rho = ctx.problem.robustness.max_ratio
    it = 0
    infeasible_rounds = 0
    best = None
    polish = 0
    if sampled and ctx.layout.n:
        # a start that already holds is never given up for a worse design (relaxing a requirement never raises J)
        cert0 = certify(ctx.plant, design, **rng)
        if _holds(ctx, design, cert0) and _on_target(ctx, cert0):
            best = (ctx.objective_of_x(x0), (x0, design, cert0, 0))
    out = None
    for it in range(1, _MAX_EXCHANGES + _POLISH_ROUNDS + 1):
        x = backend.solve(ctx, x, slots)
        # a solver that finds its constraint set locally infeasible twice running will not be helped by more of it
        infeasible_rounds = infeasible_rounds + 1 if ctx.store.pop("local_infeasible", False) else 0
        # the solver meets the order conditions (tau1 <= tau2, ...) only to its tolerance: put x exactly on them
        x = np.r_[x[: ctx.layout.n_servo], ctx.layout.filt.project(x[None, ctx.layout.n_servo :])[0]]
        design = ctx.design(x)
        cert = certify(ctx.plant, design, **rng)
        done = criterion_holds(ctx.problem, cert) and _on_target(ctx, cert)
        walls_new = np.zeros(0)
        if sampled:
            from synth.synthesis.backends._sampled import remember_angles

            remember_angles(ctx, x)
            walls_held = bool(_sampled_check(ctx, design).required_holds)
            if not walls_held:
                walls_new = _worst_walls(ctx, design)
                walls_new = walls_new[~np.isin(walls_new, ctx.walls)]
                ctx.walls = np.unique(np.r_[ctx.walls, walls_new])
            done = done and walls_held
        out = (x, design, cert, it)
        if done:
            j = ctx.objective_of_x(x)
            improved = best is None or j < best[0] * (1.0 - _POLISH_RTOL)
            if best is None or j <= best[0]:
                best = (j, out)
            # the sampled constraint is centred at the start of each solve: a new centre may allow a lower J
            if not (sampled and improved and polish < _POLISH_ROUNDS):
                break
            polish += 1
            continue
        if infeasible_rounds >= 2:
            break
        new = _violations(ctx, design, cert)
        if new.size == 0 and walls_new.size == 0 and not sampled:
            break
        slots = np.concatenate([slots[~np.isin(slots, new)], new])
    if best is not None:
        return best[1][0], best[1][1], best[1][2], it
    return out


def _on_target(ctx: Context, cert: Certificate) -> bool:
    """With ``phase: unknown``, the worst (3.55) ratio within the design target (plus the exchange's slack)."""
    return ctx.problem.robustness.phase != "unknown" or cert.ratio.max_ratio <= ctx.problem.robustness.max_ratio + 2e-3


def _holds(ctx: Context, design: Design, cert: Certificate) -> bool:
    """The problem's criterion, and with ``runtime.wall_stiffness`` the sampled loop over that range."""
    if not criterion_holds(ctx.problem, cert):
        return False
    return ctx.problem.runtime.wall_stiffness is None or bool(_sampled_check(ctx, design).required_holds)


def _wall_continuation(problem: Problem, plant: Plant, grid: np.ndarray, backend, starts: int, progress=None):
    """The sampled design reached by raising the required wall stiffness step by step.

    Starts from the continuous optimum (the problem without ``runtime.wall_stiffness``,
    IPOPT) and refines it with the sampled constraint over ``[lo, k]`` for ``k``
    log-spaced (``_CONTINUATION_PER_DECADE`` per decade) from the lowest wall it is
    unstable against up to the required ``hi`` [N/m], each stage starting where the
    previous one ended. Every stage is a small step from a point that holds the
    previous range, which a local solver takes reliably; a start far from the
    sampled-feasible set (as the scan's can be) need not lead there.

    Returns ``(x, design, cert, iterations)`` of the last stage, or None when the
    continuous problem has no verified design to start from.
    """
    free = problem.model_copy(update={"runtime": problem.runtime.model_copy(update={"wall_stiffness": None})})
    ctx0 = _context(free, plant)
    ctx0.walls = np.zeros(0)
    x, design, cert, iters = _best_of_starts(ctx0, grid, load_backend("ipopt"), starts)
    if not criterion_holds(free, cert):
        return None
    lo, hi = problem.runtime.wall_stiffness
    report = _sampled_check(_context(problem, plant), design)
    if report.required_holds:
        return x, design, cert, iters
    first_bad = min(a for a, b in report.unstable_walls if b >= lo and a <= hi)
    k0 = max(lo, first_bad)
    n = max(1, int(math.ceil(math.log10(hi / k0) * _CONTINUATION_PER_DECADE)))
    stages = np.logspace(math.log10(k0), math.log10(hi), n + 1)[1:] if hi > k0 else np.array([hi])
    for i, k in enumerate(stages[:-1], 1):
        x = _stage_step(problem, plant, float(k), x, grid, backend)
        if progress is not None:
            progress(i, stages.size, f"wall continuation to {k:.3g} N/m")
    out = _refine(_context(problem, plant), x, grid, backend)
    if progress is not None:
        progress(stages.size, stages.size, f"wall continuation to {hi:.3g} N/m")
    return out


def _stage_step(problem: Problem, plant: Plant, wall_max: float, x: np.ndarray, grid: np.ndarray, backend) -> np.ndarray:
    """One intermediate stage of :func:`_wall_continuation`: the walls up to ``wall_max`` [N/m], at most two solves, no certificate.

    Only a warm start for the next stage; the last stage is refined and certified in full.
    """
    from synth.synthesis.backends._sampled import SIGMA_MIN, decay_on_walls

    stage = problem.model_copy(update={"runtime": problem.runtime.model_copy(update={"wall_stiffness": (problem.runtime.wall_stiffness[0], wall_max)})})
    ctx = _context(stage, plant)
    slots = _initial_slots(ctx, ctx.design(x), grid)
    ctx.walls = np.unique(np.r_[initial_walls(stage), _worst_walls(ctx, ctx.design(x))])
    for _ in range(2):
        x_new = backend.solve(ctx, x, slots)
        x_new = np.r_[x_new[: ctx.layout.n_servo], ctx.layout.filt.project(x_new[None, ctx.layout.n_servo :])[0]]
        design = ctx.design(x_new)
        if ctx.store.pop("local_infeasible", False):
            return x_new
        x = x_new
        if float(np.max(decay_on_walls(ctx, design, _wall_scan(stage)))) < SIGMA_MIN * 0.5:
            break
        new = _worst_walls(ctx, design)
        ctx.walls = np.unique(np.r_[ctx.walls, new])
        slots = np.unique(np.r_[slots, _local_peaks(grid, _measure(ctx, design, grid), 0.0, 6)])
    return x


def x_of_design(layout: Layout, plant: Plant, design: Design) -> np.ndarray:
    """The optimiser point (log coordinates) of ``design``, a design of ``layout``'s structure (inverse of :func:`design_from_x`).

    Raises
    ------
    synth.errors.DesignError
        When the design's filter is not of the layout's structure.
    """
    from synth.errors import DesignError

    secs = design.params.get("sections") or [{"type": "first_order", "tau1": n[0], "tau2": d[0]} for n, d in design.sections]
    keys = {"first": ("first_order", ("tau1", "tau2")), "notch": ("notch", ("w", "zeta_num", "zeta_den")), "second": ("second_order", ("w_num", "zeta_num", "w_den", "zeta_den"))}
    if len(secs) != len(layout.filt.groups):
        raise DesignError(f"design has {len(secs)} filter sections but the structure {layout.filt.name} has {len(layout.filt.groups)}; give a design of the problem's structure")
    xf = []
    for g, sec in zip(layout.filt.groups, secs):
        kind, names = keys[g]
        if sec.get("type", "first_order") != kind:
            raise DesignError(f"design section {sec.get('type')!r} does not fit the structure {layout.filt.name} (expects {kind}); give a design of the problem's structure")
        xf += [math.log(float(sec[k])) for k in names]
    if layout.servo == "alpha":
        xs = [math.log(design.alpha if design.alpha is not None else design.kp / (plant.m / plant.md * plant.kd))]
    elif layout.servo == "gains":
        xs = [math.log(design.kp), math.log(design.kd)]
    else:
        xs = []
    return np.array(xs + xf)


def synthesize(problem: Problem | dict | str, *, starts: int = 3, backend: str = "ipopt", progress=None, start: Design | None = None) -> Result:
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

    Returns
    -------
    Result
        ``verified`` when the design's certificate holds over all frequencies
        (and, with ``base.ranges``, over a fine grid of the box), ``infeasible``
        when the bound no filter can beat rules the problem out, ``unverified``
        otherwise; ``diagnosis`` says why.
    """
    problem = load_problem(problem)
    plant = plant_of(problem)
    grid = grid_of(problem)
    bound = no_filter_bound(problem, plant)
    if not bound.feasible and problem.robustness.phase == "unknown":
        return Result.infeasible(problem, bound)
    if problem.runtime.wall_stiffness is not None and problem.runtime.method != "tustin" and backend == "ipopt":
        # the exact constraint writes H(z) as H(s) at the Tustin point of z; a zero-order hold on H is no such substitution
        backend = SAMPLED_BACKEND
    solver = load_backend(backend)
    box = plant_of(problem, box_points=5) if problem.base.ranges is not None else None
    ctx = _context(problem, plant)
    best = None
    for _round in range(_BOX_ROUNDS if box is not None else 1):
        if start is not None and ctx.layout.n > 0:
            best = _refine(ctx, np.clip(x_of_design(ctx.layout, plant, start), *ctx.layout.bounds()), grid, solver)
        else:
            best = None
            if problem.runtime.wall_stiffness is not None and box is None:
                best = _wall_continuation(problem, plant, grid, solver, starts, progress)
            if best is None or not _holds(ctx, best[1], best[2]):
                # no continuation, or one that ended outside the feasible set: the scan's starts
                best = _better(ctx, _best_of_starts(ctx, grid, solver, starts, progress), best)
        if box is None:
            break
        design = best[1]
        worst = _worst_model(ctx, design, box)
        if worst is None:
            break
        plant = Plant(plant.scheme, plant.m, plant.md, plant.bd, plant.kd, (*plant.modes, worst), plant.gamma)
        ctx = _context(problem, plant)
    x, design, cert, iters = best
    if box is not None:
        cert = certify(box, design, w_min=problem.grid.w_min, w_max=problem.grid.w_max)
    j = objective_value(ctx.plant if box is None else box, design, ctx.w_obj, ctx.scale_obj, ctx.obj_kind)
    return Result.from_design(problem, design, j, cert, bound, iterations=iters, holds=criterion_holds(problem, cert))


_HILL_POINTS = (1 / 6, 2 / 6, 3 / 6, 4 / 6, 5 / 6)
_CANDIDATES = 16


def _merit(j: np.ndarray, viol: np.ndarray) -> np.ndarray:
    """Scan merit: J, with any violation of the criterion ranked far above it."""
    return j + 1e3 * np.maximum(viol, 0.0) * (1.0 + j)


def _basin_mates(ctx: Context, grid: np.ndarray, cands: np.ndarray, m_cands: np.ndarray, xf: np.ndarray) -> np.ndarray:
    """Hill-valley test of every candidate against the optimum ``xf``, in one evaluation.

    True where no point on the segment from the candidate to ``xf`` has a higher
    scan merit than both ends: the candidate is taken to lead to ``xf``.
    """
    t = np.array(_HILL_POINTS)
    pts = cands[:, None, :] + t[None, :, None] * (xf - cands)[:, None, :]
    m = _merit(*_evaluate(ctx, np.vstack([xf[None, :], pts.reshape(-1, cands.shape[1])]), grid))
    m_end = np.maximum(m_cands, m[0])
    return np.all(m[1:].reshape(len(cands), t.size) <= m_end[:, None] * (1 + 1e-9), axis=1)


def _best_of_starts(ctx: Context, grid: np.ndarray, backend, starts: int, progress=None):
    """Refine the best scan candidates that lie in distinct basins (at most ``starts`` of them).

    A candidate whose segment to an already refined optimum shows no hill in the
    scan merit (hill-valley test) is taken to lead to that optimum and skipped.
    """
    if ctx.layout.n == 0:
        # nothing to choose (force scheme, no filter): the one design, certified
        x = np.zeros(0)
        design = ctx.design(x)
        return x, design, certify(ctx.plant, design, w_min=ctx.problem.grid.w_min, w_max=ctx.problem.grid.w_max), 0
    x_scan, j_scan, viol = _scan(ctx, grid)
    merit = _merit(j_scan, viol)
    order = np.argsort(merit, kind="stable")[:_CANDIDATES]
    open_ = np.ones(order.size, dtype=bool)
    best = None
    starts = max(1, starts)
    for refined in range(1, starts + 1):
        if not open_.any():
            break
        i = int(np.flatnonzero(open_)[0])
        open_[i] = False
        x, design, cert, iters = _refine(ctx, x_scan[order[i]], grid, backend)
        if progress is not None:
            progress(refined, starts, "starts refined")
        j = ctx.objective_of_x(x)
        key = (not _holds(ctx, design, cert), j)
        if best is None or key < best[0]:
            best = (key, (x, design, cert, iters))
        rest = np.flatnonzero(open_)
        if rest.size and refined < starts:
            open_[rest[_basin_mates(ctx, grid, x_scan[order[rest]], merit[order[rest]], x)]] = False
    return best[1]


def _better(ctx: Context, best, other):
    """Of two refined results ``(x, design, cert, iterations)`` (``other`` may be None), the one that holds, then the lower J."""
    if other is None:
        return best
    key = lambda r: (not _holds(ctx, r[1], r[2]), ctx.objective_of_x(r[0]))  # noqa: E731
    return other if key(other) < key(best) else best


def _worst_model(ctx: Context, design: Design, box: Plant) -> np.ndarray | None:
    """The base model of the box grid where the criterion is worst, if it fails there; else None."""
    rng = dict(w_min=ctx.problem.grid.w_min, w_max=ctx.problem.grid.w_max)
    cert = certify(box, design, **rng)
    if criterion_holds(ctx.problem, cert) and (ctx.problem.robustness.phase == "known" or cert.ratio.max_ratio <= ctx.problem.robustness.max_ratio + 2e-3):
        return None
    if ctx.problem.robustness.phase == "known":
        bad = [i for i, sc in enumerate(cert.scenarios) if not sc.stable or sc.crossings]
        return box.modes[bad[0]] if bad else None
    from synth.model.loop import frequency_data

    fd = frequency_data(box, design, np.array([cert.ratio.at_frequency]))
    return box.modes[int(np.argmax(fd.ratio[:, 0]))]
