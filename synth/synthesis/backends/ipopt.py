"""IPOPT through CasADi with exact derivatives, built once per problem structure.

All numbers (plant, frequencies, weights, constraint frequencies) are NLP
parameters, so one compiled solver serves every problem of the same structure.
Constraint frequencies occupy a fixed number of slots; unused slots get an
infinite upper bound.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from synth.criteria.crossing import CROSSING_MARGIN, crossing_measure, crossing_point
from synth.criteria.passivity import PASSIVE_MARGIN, passivity_measure
from synth.model.cplx import Cplx, jw
from synth.model.filters import FilterStructure
from synth.model.law import characteristic_value
from synth.model.loop import Plant, Terms, combine, error_factors, fidelity_error, fidelity_error_abs2, filter_response, poly_eval, terms
from synth.problem.kinds import Environment, Phase, Scheme
from synth.synthesis.backends._common import ratio_smooth
from synth.synthesis.backends._sampled import FLOOR, N_PARAMS, open_slots, slot_count, slot_parameters
from synth.synthesis.backends.base import SampledSlots, SolveResult
from synth.synthesis.backends.solver_cache import cached_solver
from synth.synthesis.context import Context

__all__ = ["IpoptBackend", "SLOTS"]

#: constraint frequencies of the compiled NLP (unused ones get an infinite upper bound)
SLOTS = 16


_N_TERMS = 10  # per frequency: w, K, Z_d, m s^2 (real), A, G_b (complex ones as two reals)


_N_GENERAL = 3  # the general loop adds L (complex) and m_p s^2 (real)

_HEAD = 7  # scalars: m, m_d, b_d, k_d, gamma, max_ratio, crossing margin
_HEAD_MASSES = 8  # with several masses: and the scale of given servo gains at the model's law mass


def _n_terms(general: bool) -> int:
    return _N_TERMS + (_N_GENERAL if general else 0)


def _pack(plant, modes, w: np.ndarray, general: bool | None = None) -> np.ndarray:
    """The design-independent factors at ``w`` [rad/s] as a (10, n) real array, (13, n) in the general loop (see :func:`_unpack`)."""
    t = terms(plant, modes, jw(np.asarray(w, dtype=float)), general=general)
    rows = [w, t.k.re, t.k.im, t.zd.re, t.zd.im, t.ms2.re, t.a.re, t.a.im, t.gb.re, t.gb.im]
    if t.lag is not None:
        rows += [t.lag.re, t.lag.im, t.ms2p.re]
    return np.vstack(rows)


def _unpack(v, ratio=None) -> Terms:
    general = () if v.numel() == _N_TERMS else (Cplx(v[10], v[11]), Cplx(v[12], 0.0), ratio)
    return Terms(Cplx(0.0, v[0]), Cplx(v[1], v[2]), Cplx(v[3], v[4]), Cplx(v[5], 0.0), Cplx(v[6], v[7]), Cplx(v[8], v[9]), *general)


def _n_obj_terms(scheme: str) -> int:
    """Reals per objective frequency: ``w`` and the factors of :func:`synth.model.loop.error_factors`."""
    return 9 if scheme == Scheme.POSITION else 7


def _pack_objective(plant, modes, w: np.ndarray, general: bool | None = None) -> np.ndarray:
    """``w`` [rad/s] and the factors ``(X, A, R, S)`` at ``w`` as a (9, n) real array ((7, n) without ``X``)."""
    w = np.asarray(w, dtype=float)
    x, a, r, s = error_factors(plant.scheme, terms(plant, modes, jw(w), general=general))
    rows = [w] + ([x.re, x.im] if x is not None else []) + [a.re, a.im, r.re, r.im, s.re, s.im]
    return np.vstack(rows)


def _unpack_objective(v):
    s = Cplx(0.0, v[0])
    c = [Cplx(v[i], v[i + 1]) for i in range(1, v.numel(), 2)]
    return s, (None, *c) if len(c) == 3 else tuple(c)


def _objective_functions(ca, scheme: str, sections, kp, kd, xs, head, n_ot: int):
    """``(e2(u, v), u(x, head))``: ``|T/G_d - 1|^2`` at one objective frequency, and its design values.

    ``u`` holds the servo gains and the symbolic filter coefficients, computed once
    per evaluation rather than at every frequency; constant coefficients stay numbers
    so that ``d - n`` cancels what it can. ``v`` is one column of :func:`_pack_objective`.
    Together they give a shorter exact Hessian than the closed form of
    :func:`synth.model.loop.fidelity_error`.
    """
    values, syms = [], []

    def slot(c):
        if not isinstance(c, ca.SX) or c.is_constant():
            return float(c)
        syms.append(ca.SX.sym(f"u{len(syms)}"))
        values.append(c)
        return syms[-1]

    secs = tuple((tuple(slot(c) for c in num), tuple(slot(c) for c in den)) for num, den in sections)
    gains = (slot(kp), slot(kd)) if scheme == Scheme.POSITION else None
    v = ca.SX.sym("v", n_ot)
    s, factors = _unpack_objective(v)
    n = d = Cplx(1.0, 0.0)
    for num, den in secs:
        n, d = n * poly_eval(num, s), d * poly_eval(den, s)
    gs = None if gains is None else gains[1] * s + gains[0]
    e2 = fidelity_error_abs2(factors, n, d, gs)
    u = ca.vertcat(*syms)
    return ca.Function("e2", [u, v], [e2]), ca.Function("u", [xs, head], [ca.vertcat(*values)])


def _sampled_function(ca, scheme: str, sections, kp, kdv, xs, hs_, masses: bool = False):
    """``Re{a(z)/c(z)}`` at one sampled slot as an SX function of (design, scalars, that slot's parameters) (:mod:`synth.synthesis.backends._sampled`).

    With ``masses`` each slot also carries its law's mass [kg] and the scale of the servo gains there.
    """
    sv = ca.SX.sym("samp", N_PARAMS + (2 if masses else 0))
    pair = [Cplx(sv[i], sv[i + 1]) for i in range(0, N_PARAMS, 2)]
    law_plant = Plant(scheme, sv[N_PARAMS] if masses else hs_[0], hs_[1], hs_[2], hs_[3], (), 1.0)
    if masses:
        kp, kdv = kp * sv[N_PARAMS + 1], kdv * sv[N_PARAMS + 1]
    a = characteristic_value(law_plant, scheme, sections, kp, kdv, pair[0], pair[1], tuple(pair[2:5]))
    return ca.Function("sampled", [xs, hs_, sv], [(a * pair[5]).re])


def _general_objective(ca, scheme: str, sections, kp, kdv, xs, hs_, tv):
    """``|T/G_d - 1|^2`` at one frequency of the general loop, from :func:`synth.model.loop.combine` and :func:`synth.model.loop.fidelity_error` (``tv`` one column of :func:`_pack`)."""
    t = _unpack(tv, hs_[0] / hs_[1])
    c, d = combine(scheme, t, filter_response(sections, t.s), kp, kdv)
    return ca.Function("e2", [xs, hs_, tv], [fidelity_error(t, c, d).abs2()])


def _servo_of(ca, servo: str, xs, hs_):
    """``(kp, kd)`` [N/m, N s/m] of the layout's servo part at ``xs`` (log coordinates).

    A head of :data:`_HEAD_MASSES` entries ends with the scale of given gains at this model's law mass.
    """
    m, md, bd, kd = (hs_[i] for i in range(4))
    if servo == "alpha":
        scale = ca.exp(xs[0]) * m / md
        return scale * kd, scale * bd
    if servo == "gains":
        if hs_.numel() == _HEAD_MASSES:
            return ca.exp(xs[0]) * hs_[7], ca.exp(xs[1]) * hs_[7]
        return ca.exp(xs[0]), ca.exp(xs[1])
    return 0.0, 0.0


def _criterion_rows(ca, t: Terms, c: Cplx, d: Cplx, hs_, phase: str, environment: str) -> list:
    """The criterion at one slot frequency as rows ``<= 0``: (3.55) by its two rays, or no crossing; and passivity."""
    gamma, rho, eps = hs_[4], hs_[5], hs_[6]
    if phase == Phase.UNKNOWN:
        h = ratio_smooth(c, gamma * gamma * d.abs2(), rho, fmin=ca.fmin)
    else:
        # no crossing: v = (c + delta)/(1 + delta) stays off the first quadrant, by eps |v| below its edge
        h = [crossing_measure(crossing_point(c, d), eps, fmin=ca.fmin, sqrt=ca.sqrt)]
    if environment == Environment.PASSIVE:
        # T = (1 + delta)/(m s^2 (c + delta)); m s^2 < 0 on the jw axis
        h.append(passivity_measure((1.0 + d) / ((t.ms2 if t.ms2p is None else t.ms2p) * (c + d)), PASSIVE_MARGIN, sqrt=ca.sqrt))
    return h


@dataclass(frozen=True)
class _Shape:
    """What fixes the compiled NLP: the problem's structure and sizes, no numbers."""

    scheme: str
    servo: str
    filt_key: tuple
    n_scen: int
    n_obj: int
    obj_kind: str
    phase: str
    environment: str = "rigid"
    n_sampled: int = 0
    general: bool = False
    #: several law or plant masses: each model carries its law mass and gain scale
    masses: bool = False

    @property
    def n_head(self) -> int:
        return _HEAD_MASSES if self.masses else _HEAD

    @property
    def n_slot(self) -> int:
        """Reals per sampled slot."""
        return N_PARAMS + (2 if self.masses else 0)

    @property
    def n_dec(self) -> int:
        return {"none": 0, "alpha": 1, "gains": 2}[self.servo] + FilterStructure.from_key(self.filt_key).n_params

    @property
    def epigraph(self) -> bool:
        return self.n_scen > 1 or self.obj_kind == "max"

    @property
    def n_ot(self) -> int:
        return _n_terms(self.general) if self.general else _n_obj_terms(self.scheme)

    @property
    def n_params(self) -> int:
        per = self.n_ot * self.n_obj + _n_terms(self.general) * SLOTS + (2 if self.masses else 0)
        return self.n_head + self.n_scen * per + self.n_obj + self.n_sampled * self.n_slot


def _point_functions(ca, sh: _Shape):
    """One frequency as SX functions of (decision variables, scalars, that frequency's factors): ``(e2, u, h, sampled)``."""
    filt = FilterStructure.from_key(sh.filt_key)
    n_servo = sh.n_dec - filt.n_params
    xs, hs_, tv = ca.SX.sym("xs", sh.n_dec), ca.SX.sym("head", sh.n_head), ca.SX.sym("terms", _n_terms(sh.general))
    kp, kdv = _servo_of(ca, sh.servo, xs, hs_)
    t = _unpack(tv, hs_[0] / hs_[1])
    sections = filt.sections(xs[n_servo:])
    c, d = combine(sh.scheme, t, filter_response(sections, t.s), kp, kdv)
    h = _criterion_rows(ca, t, c, d, hs_, sh.phase, sh.environment)
    if sh.general:
        f_e2, f_u = _general_objective(ca, sh.scheme, sections, kp, kdv, xs, hs_, ca.SX.sym("v", sh.n_ot)), None
    else:
        f_e2, f_u = _objective_functions(ca, sh.scheme, sections, kp, kdv, xs, hs_, sh.n_ot)
    f_h = ca.Function("h", [xs, hs_, tv], [ca.vertcat(*h)]).map(SLOTS)
    f_s = _sampled_function(ca, sh.scheme, sections, kp, kdv, xs, hs_, sh.masses).map(sh.n_sampled) if sh.n_sampled else None
    return f_e2.map(sh.n_obj), f_u, f_h, f_s


def _nlp_rows(ca, sh: _Shape, x, p, fns):
    """Objective terms, epigraph rows and criterion rows of every base model."""
    f_e2, f_u, f_h, _ = fns
    n_t = _n_terms(sh.general)
    xd, head = x[: sh.n_dec], p[: sh.n_head]
    n_sp = sh.n_sampled * sh.n_slot
    scale_obj = p[sh.n_params - n_sp - sh.n_obj : sh.n_params - n_sp]
    objs, epi, cons = [], [], []
    u_x = None if f_u is None or sh.masses else f_u(xd, head)
    off = sh.n_head
    for _ in range(sh.n_scen):
        if sh.masses:
            # this model's law mass and gain scale in the head
            head = ca.vertcat(p[off], p[1:7], p[off + 1])
            off += 2
            u_x = None if f_u is None else f_u(xd, head)
        t_obj = ca.reshape(p[off : off + sh.n_ot * sh.n_obj], sh.n_ot, sh.n_obj)
        off += sh.n_ot * sh.n_obj
        t_slot = ca.reshape(p[off : off + n_t * SLOTS], n_t, SLOTS)
        off += n_t * SLOTS
        vals = (f_e2(xd, head, t_obj) if sh.general else f_e2(u_x, t_obj)).T
        if sh.obj_kind == "max":
            epi.append(vals - x[-1])
        else:
            objs.append(ca.dot(scale_obj, vals))
        cons.append(ca.vec(f_h(xd, head, t_slot)))
    if sh.epigraph and sh.obj_kind != "max":
        epi = [ca.vertcat(*objs) - x[-1]]
    return objs, epi, cons


_IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-10,
    "ipopt.acceptable_tol": 1e-7,
    "ipopt.mu_strategy": "adaptive",
}


@functools.lru_cache(maxsize=32)
def _build(sh: _Shape):
    """The compiled IPOPT solver of one NLP shape and the sizes of its constraint blocks (kept on disk: :mod:`.solver_cache`)."""
    lin = FilterStructure.from_key(sh.filt_key).linear_constraints()
    opts = {**_IPOPT_OPTIONS, "ipopt.max_iter": 150 if sh.n_sampled else 300}
    make = functools.partial(_compile, sh, opts)
    # a stored SX solver reads back slower than it builds (its derivatives are ~10^6 instructions); an MX one 2-3x faster
    solver, sizes = cached_solver(repr(sh), opts, make) if _mx_graph(sh) else make()
    n_lin = lin.shape[0] if lin.size else 0
    per_slot = (2 if sh.phase == Phase.UNKNOWN else 1) + int(sh.environment == Environment.PASSIVE)
    return solver, n_lin, sizes["n_epi"], per_slot


def _mx_graph(sh: _Shape) -> bool:
    """Whether the NLP of ``sh`` is an MX graph of the mapped functions (many scenarios) rather than one SX graph."""
    return sh.n_scen > 2


def _compile(sh: _Shape, opts: dict):
    """``(solver, {"n_epi": rows})``: the NLP of ``sh`` built and handed to IPOPT."""
    import casadi as ca  # heavy optional library: imported where the NLP is built

    filt = FilterStructure.from_key(sh.filt_key)
    n_servo = sh.n_dec - filt.n_params
    fns = _point_functions(ca, sh)
    # the NLP: an SX graph evaluates several times faster; an MX graph of the mapped
    # functions builds far faster when there are many scenarios
    sym = ca.MX.sym if _mx_graph(sh) else ca.SX.sym
    x = sym("x", sh.n_dec + int(sh.epigraph))
    p = sym("p", sh.n_params)
    objs, epi, cons = _nlp_rows(ca, sh, x, p, fns)
    f = x[-1] if sh.epigraph else objs[0]
    lin = filt.linear_constraints()
    g_lin = []
    if lin.size:
        a = np.zeros((lin.shape[0], sh.n_dec))
        a[:, n_servo:] = lin
        g_lin = [ca.mtimes(ca.DM(a), x[: sh.n_dec])]
    if fns[3] is not None:
        n_sp = sh.n_sampled * sh.n_slot
        cons.append(ca.vec(fns[3](x[: sh.n_dec], p[: sh.n_head], ca.reshape(p[sh.n_params - n_sp :], sh.n_slot, sh.n_sampled))))
    g = ca.vertcat(*g_lin, *epi, *cons)
    solver = ca.nlpsol("synth", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
    return solver, {"n_epi": int(sum(e.numel() for e in epi))}


def _parameters(ctx: Context, slot_w: np.ndarray) -> list:
    """Scalars, then per model (its law mass and gain scale with several masses) the objective factors and the slot factors, then the objective weights."""
    pl = ctx.plant
    masses = bool(pl.mass_models)
    parts = [[pl.m, pl.md, pl.bd, pl.kd, pl.gamma, ctx.problem.robustness.max_ratio, CROSSING_MARGIN] + ([1.0] if masses else [])]
    for i, (p, mo) in enumerate(pl.models()):
        pack = _pack if pl.general else _pack_objective
        if masses:
            parts.append([p.m, pl.gain_scale(p.m)])
        parts.append(ctx.cache(("ipopt-terms", i, id(mo)), lambda mo=mo, pack=pack, p=p: pack(p, mo, ctx.w_obj, pl.general).ravel(order="F")))
        parts.append(_pack(p, mo, slot_w, pl.general).ravel(order="F"))
    parts.append(ctx.scale_obj)
    return parts


class IpoptBackend:
    """IPOPT through CasADi with exact derivatives (the default backend)."""

    name = "ipopt"

    def solve(self, ctx: Context, x0: np.ndarray, slots: np.ndarray, *, sampled: SampledSlots | None = None, continues: bool = False) -> SolveResult:
        """One IPOPT solve from ``x0`` with the robustness constraint at ``slots`` [rad/s].

        With ``sampled`` (``runtime.wall_stiffness``) the sampled loop is constrained
        against its walls [N/m] too (:mod:`synth.synthesis.backends._sampled`), its
        central polynomial taken at ``x0``; an empty wall set still uses that build
        (all its slots open), one compiled solver for a whole wall continuation.
        """
        n_sampled = slot_count(ctx) if sampled is not None else 0
        rob = ctx.problem.robustness
        shape = _Shape(ctx.problem.scheme, ctx.layout.servo, ctx.layout.filt.key, ctx.plant.n_models, ctx.w_obj.size, ctx.obj_kind, rob.phase, rob.environment, n_sampled, ctx.plant.general, bool(ctx.plant.mass_models))
        solver, n_lin, n_epi, per_slot = _build(shape)
        active = np.asarray(slots, dtype=float)[-SLOTS:]
        slot_w = np.concatenate([active, np.full(SLOTS - active.size, active[-1])])
        open_ = np.where(np.arange(SLOTS) < active.size, 0.0, np.inf)
        ubg = np.concatenate([np.zeros(n_lin), np.zeros(n_epi), np.tile(np.repeat(open_, per_slot), ctx.plant.n_models)])
        lbg = np.full(ubg.size, -np.inf)
        parts = _parameters(ctx, slot_w)
        lb, ub = ctx.layout.bounds()
        x0 = np.clip(np.asarray(x0, dtype=float), lb, ub)
        if sampled is not None:
            rows, used = slot_parameters(ctx, x0, sampled.walls, sampled.angles) if len(sampled.walls) else open_slots(n_sampled, shape.masses)
            parts.append(rows.T.ravel(order="F"))
            lbg = np.r_[lbg, np.where(np.arange(n_sampled) < used, FLOOR, -np.inf)]
            ubg = np.r_[ubg, np.full(n_sampled, np.inf)]
        if shape.epigraph:
            j0 = ctx.objective_of_x(x0)
            x0 = np.r_[x0, j0 if ctx.obj_kind != "max" else j0**2]
            lb, ub = np.r_[lb, -np.inf], np.r_[ub, np.inf]
        sol = solver(x0=x0, p=np.concatenate(parts), lbx=lb, ubx=ub, lbg=lbg, ubg=ubg)
        st = solver.stats()
        status = str(st.get("return_status", ""))
        x = np.clip(np.asarray(sol["x"]).ravel()[: ctx.layout.n], ctx.layout.bounds()[0], ctx.layout.bounds()[1])
        return SolveResult(x, status, int(st.get("iter_count", 0)), status == "Infeasible_Problem_Detected")
