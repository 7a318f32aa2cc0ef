"""Synthesis of the stock admittance_controller's parameters (``law: admittance_controller``).

The variables are the designed ones of ``admittance`` (mass M [kg], damping ratio zeta,
stiffness K [N/m]) as logarithms, and the smoothing as the log of its continuous time
constant ``tau = -Ts/ln(1 - c)`` [s]. The objective is the problem's (``J`` against
``desired``, worst over the design models, :mod:`synth.synthesis.objective`); the
continuous criterion ((3.55) by its two smooth rays, or no crossing with ``phase: known``)
is imposed at exchanged frequencies in one IPOPT problem with exact derivatives (CasADi),
over the continuous equivalent of :mod:`synth.model.stock_law`; after each solve the
certificate (:func:`synth.criteria.certify.certify`) names the frequencies to add. With
``runtime.wall_stiffness`` [N/m] the sampled loop (the stock update exactly) is a further
constraint at exchanged walls (:mod:`synth.synthesis.stock_sampled`). Starts: the desired
impedance (M = m_d, zeta = b_d/(2 sqrt(m_d k_d)), K = k_d) and a deterministic scan.
Frequencies in rad/s.

Terms: *seed*, *(3.55)*, *certificate*, *stock*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from synth.criteria.bounds import no_filter_bound
from synth.criteria.certify import Certificate, certify
from synth.criteria.criterion import Criterion, Evidence, NlpSlot
from synth.criteria.crossing import CROSSING_MARGIN
from synth.criteria.registry import imposed_criteria, required_criteria
from synth.model.cplx import Cplx
from synth.model.loop import admittance_polys, base_response, frequency_data
from synth.model.plant import Plant, plant_of
from synth.model.stock_law import StockDesign, stock_c_delta
from synth.problem.admittance import Admittance
from synth.problem.spec import Problem
from synth.result import Result
from synth.synthesis.backends._wall_rows import FLOOR
from synth.synthesis.exchange import local_peaks
from synth.synthesis.objective import grid_of, objective_value, objective_weights
from synth.synthesis.search import _sobol
from synth.synthesis.stock_sampled import SampledRows, feasible_start, sampled_holds, sampled_rows_at, worst_walls
from synth.verdict import continuous_holds

__all__ = ["KEYS", "StockContext", "stock_context", "naive_design", "stock_design", "synthesize_stock"]

#: the designed parameters in the layout's order
KEYS = ("mass", "damping_ratio", "stiffness", "filter_coefficient")
#: exchange rounds (solve, certify, add frequencies and walls) of one start at most
_ROUNDS = 12
#: scan points of the stock parameters' box
_SCAN = 256
#: default number of starts
_STARTS = 3
_TAU_FLOOR = 1e-3  # smallest tau in units of Ts: c = 1 - exp(-1000) is 1 to the bit


def stock_design(problem: Problem, values: dict) -> StockDesign:
    """The :class:`StockDesign` of ``values`` (``mass``, ``damping_ratio``, ``stiffness``, ``filter_coefficient``) on
    ``problem``."""
    sv = problem.servo
    return StockDesign(
        values["mass"],
        values["damping_ratio"],
        values["stiffness"],
        values["filter_coefficient"],
        sample_time=problem.runtime.sample_time,
        kp=sv.kp.min,
        kd=sv.kd.min,
    )


def naive_design(problem: Problem, coefficient: float = 0.05) -> StockDesign:
    """The desired impedance put straight into the stock controller, smoothing ``coefficient``."""
    d = problem.desired
    return stock_design(
        problem,
        {
            "mass": d.mass,
            "damping_ratio": d.damping / (2 * math.sqrt(d.mass * d.stiffness)),
            "stiffness": d.stiffness,
            "filter_coefficient": coefficient,
        },
    )


def _box(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the log variables ``(log M, log zeta, log K, log tau)``."""
    spec = problem.admittance or Admittance()
    ts = problem.runtime.sample_time
    lo, hi = [], []
    for key in KEYS[:3]:
        b = getattr(spec, key)
        lo.append(math.log(b.min))
        hi.append(math.log(b.max))
    fc = spec.filter_coefficient
    tau = lambda c: ts * _TAU_FLOOR if c >= 1.0 else -ts / math.log1p(-c)  # noqa: E731
    lo.append(math.log(tau(fc.max)))
    hi.append(math.log(tau(fc.min)))
    return np.array(lo), np.array(hi)


@dataclass(frozen=True)
class StockContext:
    """One stock synthesis's data, and its one door to the judge.

    ``box``: the bounds of the log variables; ``w_obj``, ``weights``, ``kind``: the objective's points
    (:func:`synth.synthesis.objective.objective_weights`); ``required`` and ``imposed``: the criteria the
    problem requires and the optimiser imposes, computed once.
    """

    problem: Problem
    plant: Plant
    box: tuple[np.ndarray, np.ndarray]
    w_obj: np.ndarray
    weights: np.ndarray
    kind: str
    required: tuple[Criterion, ...]
    imposed: tuple[Criterion, ...]
    #: the sampled verdict of each design judged so far, by its four parameters
    held: dict = field(default_factory=dict, compare=False, repr=False)

    def design_at(self, y: np.ndarray) -> StockDesign:
        """The design of the log variables ``y`` (clipped to the box; fixed parameters at their value)."""
        problem = self.problem
        ts = problem.runtime.sample_time
        lo, hi = self.box
        y = np.clip(np.asarray(y, dtype=float), lo, hi)
        c = -math.expm1(-ts / math.exp(y[3]))
        spec = problem.admittance or Admittance()
        fc = spec.filter_coefficient
        c = fc.max if fc.fixed else min(max(c, fc.min), 1.0)
        vals = {k: (getattr(spec, k).min if getattr(spec, k).fixed else math.exp(v)) for k, v in zip(KEYS[:3], y[:3])}
        return stock_design(problem, {**vals, "filter_coefficient": c})

    def y_of(self, d: StockDesign) -> np.ndarray:
        """The log variables of ``d``, clipped to the box."""
        lo, hi = self.box
        tau = d.tau if d.tau > 0 else self.problem.runtime.sample_time * _TAU_FLOOR
        return np.clip(np.log([d.mass, d.damping_ratio, d.stiffness, tau]), lo, hi)

    def objective(self, design: StockDesign) -> float:
        """``J`` of ``design`` (:func:`synth.synthesis.objective.objective_value`)."""
        return objective_value(self.plant, design, self.w_obj, self.weights, self.kind)

    def certificate(self, design: StockDesign) -> Certificate:
        """The certificate of ``design`` over the models, reaching past the grid's band."""
        g = self.problem.grid
        return certify(self.plant, design, w_min=g.w_min, w_max=g.w_max)

    def holds(self, design: StockDesign, cert: Certificate) -> bool:
        """The continuous criterion, and with ``runtime.wall_stiffness`` the sampled loop over that range."""
        if not continuous_holds(self.problem, cert, design, criteria=self.required):
            return False
        return self.problem.runtime.wall_stiffness is None or self.sampled_holds(design)

    def sampled_holds(self, design: StockDesign) -> bool:
        """Whether the judge finds ``runtime.wall_stiffness`` held (once per design)."""
        key = (design.mass, design.damping_ratio, design.stiffness, design.filter_coefficient)
        if key not in self.held:
            self.held[key] = sampled_holds(self.problem, self.plant, design)
        return self.held[key]

    def violation(self, design: StockDesign, w: np.ndarray) -> np.ndarray:
        """The imposed criteria's violation at ``w`` [rad/s], worst over models (``<= 0`` holds).

        Each criterion's :meth:`synth.criteria.criterion.Criterion.stock_violation`:
        ``ratio/max_ratio - 1``, or the crossing measure with ``phase: known``; with passivity the larger.
        """
        fd = frequency_data(self.plant, design, w)
        v = None
        for crit in self.imposed:
            part = crit.stock_violation(self.problem, fd)
            v = part if v is None else np.maximum(v, part)
        return v

    def scan_violation(self, design: StockDesign, w: np.ndarray) -> float:
        """The worst violation on ``w``, or 1 plus the largest real part [1/s] of T's poles where T is unstable."""
        worst_pole = max(
            float(np.max(np.roots(admittance_polys(p, modes, design)[1]).real)) for p, modes in self.plant.models()
        )
        if worst_pole >= 0.0:
            return 1.0 + worst_pole
        return float(np.max(self.violation(design, w)))


def stock_context(problem: Problem) -> StockContext:
    """The :class:`StockContext` of ``problem``, its models those of :func:`synth.model.plant.plant_of`."""
    plant = plant_of(problem)
    w_obj, weights, kind = objective_weights(problem, plant)
    return StockContext(
        problem, plant, _box(problem), w_obj, weights, kind, required_criteria(problem), imposed_criteria(problem)
    )


def _symbols(ca, problem: Problem, y):
    ts = problem.runtime.sample_time
    m_, zeta, k_, tau = ca.exp(y[0]), ca.exp(y[1]), ca.exp(y[2]), ca.exp(y[3])
    return {"mass": m_, "damping": 2 * zeta * ca.sqrt(m_ * k_), "stiffness": k_, "tau": tau, "c": 1 - ca.exp(-ts / tau)}


#: criterion slots (model, frequency) and sampled points of the compiled NLP; unused ones are open
_SLOTS = 96
_SAMPLED = 384


def _point_cd(ca, design: StockDesign, sym: dict, v):
    """``(c, delta, s, m_p)`` at one point ``v = (w, Re G_b, Im G_b, m_p)``."""
    s = Cplx(0.0, v[0])
    c, d = stock_c_delta(
        design,
        v[3],
        Cplx(v[1], v[2]),
        s,
        mass=sym["mass"],
        damping=sym["damping"],
        stiffness=sym["stiffness"],
        tau=sym["tau"],
    )
    return c, d, s, v[3]


class _Solver:
    """IPOPT over the log variables and the epigraph ``t`` of J, built once per problem: every number a parameter.

    Parameters: the objective's points (per design model and band frequency: ``w``, ``G_b``,
    ``m_p``, weight), :data:`_SLOTS` criterion slots (the same with ``gamma``, ``rho``) and
    :data:`_SAMPLED` sampled points (:class:`synth.synthesis.stock_sampled.SampledRows`).
    """

    def __init__(self, st: StockContext):
        import casadi as ca

        problem = st.problem
        self.st = st
        self.models = st.plant.models()
        base = naive_design(problem)
        y, v = ca.SX.sym("y", 4), ca.SX.sym("v", 5)
        sym = _symbols(ca, problem, y)
        c, d, s, mp = _point_cd(ca, base, sym, v)
        dz = problem.desired
        e = ((dz.mass * s + dz.damping) * s + dz.stiffness) / (mp * s * s) * (1.0 + d) / (c + d) - 1.0
        obj = ca.Function("obj", [y, v], [v[4] * e.abs2()])
        slot = NlpSlot(ca, s, c, d, s * s * mp, v[4], problem.robustness.max_ratio, CROSSING_MARGIN)
        rows = [row for crit in st.imposed for row in crit.nlp_rows(slot)]
        crit = ca.Function("crit", [y, v], [ca.vertcat(*rows)])
        zp = ca.SX.sym("z", 10)
        cp = lambda i: Cplx(zp[i], zp[i + 1])  # noqa: E731
        rt = problem.runtime
        from synth.synthesis.stock_sampled import characteristic

        a = characteristic(
            cp(0),
            (cp(2), cp(4), cp(6)),
            mass=sym["mass"],
            damping=sym["damping"],
            stiffness=sym["stiffness"],
            c=sym["c"],
            kp=base.kp,
            kd=base.kd,
            sample_time=rt.sample_time,
            delay=rt.delay_samples,
        )
        samp = ca.Function("samp", [y, zp], [FLOOR - (a * cp(8)).re])
        n_obj = st.w_obj.size
        yy, tt = ca.MX.sym("y", 4), ca.MX.sym("t")
        p_obj = ca.MX.sym("po", 5, n_obj * len(self.models))
        p_crit = ca.MX.sym("pc", 5, _SLOTS)
        self.n_sampled = _SAMPLED if problem.runtime.wall_stiffness is not None else 0
        p_samp = ca.MX.sym("ps", 10, self.n_sampled)
        terms = obj.map(n_obj * len(self.models))(yy, p_obj)
        per_model = ca.reshape(terms, n_obj, len(self.models))
        if st.kind == "max":
            g_obj = ca.vec(per_model) - tt * tt
        else:
            g_obj = ca.transpose(ca.sum1(per_model)) - tt
        g = ca.vertcat(
            g_obj,
            ca.vec(crit.map(_SLOTS)(yy, p_crit)),
            ca.vec(samp.map(self.n_sampled)(yy, p_samp)) if self.n_sampled else ca.MX(0, 1),
        )
        self.n_rows = len(rows)
        self.n_g_obj = int(g_obj.shape[0])
        nlp = {"x": ca.vertcat(yy, tt), "f": tt, "g": g, "p": ca.vertcat(ca.vec(p_obj), ca.vec(p_crit), ca.vec(p_samp))}
        opts = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": 300,
            "ipopt.tol": 1e-9,
            "expand": True,
        }
        self.solver = ca.nlpsol("stock", "ipopt", nlp, opts)
        self.p_obj = self._points(st.w_obj, np.tile(st.weights, 1))

    def _points(self, w: np.ndarray, last) -> np.ndarray:
        """``(5, models x len(w))``: per model, per frequency ``(w, Re G_b, Im G_b, m_p, last)``."""
        s = Cplx(np.zeros_like(w), w)
        cols = []
        for p, modes in self.models:
            gb = base_response(modes, s)
            cols.append(np.vstack([w, gb.re, gb.im, np.full(w.size, p.mp), np.broadcast_to(last, w.shape)]))
        return np.hstack(cols)

    def solve(self, y0: np.ndarray, slots: np.ndarray, sampled: SampledRows | None) -> np.ndarray:
        """One solve from ``y0`` with the criterion at the newest ``slots`` [rad/s] that fit and the sampled rows."""
        st = self.st
        per = max(1, _SLOTS // len(self.models))
        w = np.asarray(slots, dtype=float)[-per:]
        pc = np.tile(np.array([[1.0], [0.0], [0.0], [1.0], [1.0]]), _SLOTS)
        ubg_c = np.full((self.n_rows, _SLOTS), np.inf)
        if w.size:
            pts = self._points(w, st.plant.gamma)
            pc[:, : pts.shape[1]] = pts
            ubg_c[:, : pts.shape[1]] = 0.0
        ps = np.tile(np.array([[0.5], [0], [0], [0], [0], [0], [0], [0], [1.0], [0]]), self.n_sampled)
        ubg_s = np.full(self.n_sampled, np.inf)
        if sampled is not None and self.n_sampled:
            k = min(sampled.count, self.n_sampled)
            for i, arr in enumerate((sampled.z, sampled.px, sampled.pv, sampled.pf, sampled.inv_a0)):
                ps[2 * i, :k], ps[2 * i + 1, :k] = np.real(arr[:k]), np.imag(arr[:k])
            ubg_s[:k] = 0.0
        lo, hi = st.box
        spec = st.problem.admittance or Admittance()
        fixed = [getattr(spec, key).fixed for key in KEYS]
        lbx = [float(y0[i]) if f else lo[i] for i, f in enumerate(fixed)] + [0.0]
        ubx = [float(y0[i]) if f else hi[i] for i, f in enumerate(fixed)] + [np.inf]
        j0 = st.objective(st.design_at(y0))
        t0 = math.sqrt(j0) if st.kind == "max" else j0
        p = np.r_[self.p_obj.ravel(order="F"), pc.ravel(order="F"), ps.ravel(order="F")]
        ubg = np.r_[np.zeros(self.n_g_obj), ubg_c.ravel(order="F"), ubg_s]
        res = self.solver(x0=np.r_[y0, t0], lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=ubg, p=p)
        return np.clip(np.asarray(res["x"]).ravel()[:4], lo, hi)


def _new_frequencies(st: StockContext, design: StockDesign, cert) -> list[float]:
    lo, hi = cert.ratio.checked_range
    w = np.logspace(np.log10(lo), np.log10(hi), cert.ratio.points)
    out = list(local_peaks(w, st.violation(design, w), 0.0, 6))
    ev = Evidence(st.problem, design, cert, plant=st.plant, criteria=st.required)
    # the imposed criteria's frequencies first: the solver keeps the newest slots
    for crit in st.imposed + tuple(c for c in st.required if c not in st.imposed):
        out += crit.new_frequencies(ev)
    return [float(v) for v in out if math.isfinite(v) and v > 0]


def _refine(st: StockContext, solver: "_Solver", y0: np.ndarray, grid: np.ndarray):
    """The exchange from ``y0``: ``(design, certificate, rounds)`` of the best design that holds (else the last one)."""
    problem, plant = st.problem, st.plant
    wall_req = problem.runtime.wall_stiffness is not None
    if st.scan_violation(st.design_at(y0), grid) > 0.0:
        y0 = _feasible_continuous(st, y0, grid)
    start = st.design_at(y0)
    if wall_req and not st.sampled_holds(start):
        y0 = feasible_start(problem, plant, st.design_at, y0, st.box)
        start = st.design_at(y0)
    slots = list(local_peaks(grid, st.violation(start, grid), 0.0, 8))
    ref = start if wall_req and st.sampled_holds(start) else None
    walls: list[float] = list(worst_walls(problem, plant, start)) if ref is not None else []
    y, best, last = y0, None, None
    cert0 = st.certificate(start)
    if st.holds(start, cert0):  # the start itself is a candidate: a solve may leave the feasible set
        best = (start, cert0, 0, st.objective(start))
    for rounds in range(1, _ROUNDS + 1):
        rows = sampled_rows_at(problem, plant, ref, np.array(walls)) if ref is not None and walls else None
        y = solver.solve(y, np.array(slots, dtype=float), rows)
        design = st.design_at(y)
        cert = st.certificate(design)
        last = (design, cert, rounds)
        ok = st.holds(design, cert)
        if ok:
            j = st.objective(design)
            if best is None or j < best[3] * (1 - 1e-9):
                best = (design, cert, rounds, j)
            elif best[2] > 0:
                break  # a round that holds and is no better than an earlier round: the exchange has settled
            if wall_req:
                ref = design
        new = _new_frequencies(st, design, cert)
        new_walls = [] if not wall_req or ok else list(worst_walls(problem, plant, design))
        if ok and not new:
            break
        slots += new
        walls += new_walls
        if new_walls and ref is not None:
            y = st.y_of(ref)  # start again from the last design that held the walls
    return best[:3] if best is not None else last


def _feasible_continuous(st: StockContext, y0: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """From ``y0``, Nelder-Mead on the worst violation of the criterion (and T's stability) on a coarse grid; ``y0``
    if none is found."""
    from scipy.optimize import minimize

    from synth.synthesis.stock_sampled import _simplex

    lo, hi = st.box
    w = np.geomspace(grid[0], grid[-1], 300)

    def worst(y):
        yc = np.clip(y, lo, hi)
        return st.scan_violation(st.design_at(yc), w) + 1e3 * float(np.sum((y - yc) ** 2))

    res = minimize(
        worst,
        y0,
        method="Nelder-Mead",
        options={"xatol": 1e-4, "fatol": 1e-6, "maxfev": 600, "initial_simplex": _simplex(y0, lo, hi)},
    )
    y = np.clip(res.x, lo, hi)
    return y if worst(y) < worst(y0) else y0


def _starts(st: StockContext, grid: np.ndarray, count: int) -> list[np.ndarray]:
    """The naive setting, then the best of a deterministic Sobol scan of the box (least violation, then lowest J)."""
    lo, hi = st.box
    pts = [st.y_of(naive_design(st.problem))]
    pts += list(lo + (hi - lo) * _sobol(4, _SCAN)[1:])
    w = np.geomspace(grid[0], grid[-1], 300)
    ranked = []
    for i, y in enumerate(pts):
        d = st.design_at(y)
        v = st.scan_violation(d, w)
        ranked.append((max(v, 0.0), st.objective(d), i))
    ranked.sort()
    chosen = [pts[i] for _, _, i in ranked[:count]]
    return chosen if any(np.array_equal(pts[0], c) for c in chosen) else [pts[0], *chosen[: count - 1]]


def synthesize_stock(problem: Problem, *, starts: int = _STARTS, progress=None) -> Result:
    """Design the stock controller's parameters of ``problem`` (``law: admittance_controller``).

    Returns
    -------
    Result
        ``verified`` when the continuous certificate (and with ``runtime.wall_stiffness``
        the sampled check) holds, else ``unverified`` with the diagnosis; never
        ``infeasible`` (no bound independent of the stock parameters is known).
    """
    st = stock_context(problem)
    grid = grid_of(problem)
    outcomes = []
    begins = _starts(st, grid, max(1, starts))
    solver = _Solver(st)
    for i, y0 in enumerate(begins):
        design, cert, rounds = _refine(st, solver, y0, grid)
        ok = st.holds(design, cert)
        # a design that holds by its J; one that does not by how far it is from holding
        rank = st.objective(design) if ok else float(np.max(st.violation(design, grid)))
        outcomes.append((not ok, rank, i, design, cert, rounds))
        if progress is not None:
            progress(i + 1, len(begins), "stock parameters refined")
    outcomes.sort(key=lambda o: o[:3])
    _, _, _, design, cert, rounds = outcomes[0]
    return Result.from_design(
        problem,
        design,
        st.objective(design),
        cert,
        no_filter_bound(problem, st.plant),
        iterations=rounds,
        holds=continuous_holds(problem, cert, design, criteria=st.required),
    )
