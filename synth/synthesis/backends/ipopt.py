"""IPOPT through CasADi with exact derivatives, built once per problem structure.

All numbers (plant, frequencies, weights, constraint frequencies) are NLP
parameters, so one compiled solver serves every problem of the same structure.
Constraint frequencies occupy a fixed number of slots; unused slots get an
infinite upper bound.
"""

from __future__ import annotations

import functools

import numpy as np

from synth.model.cplx import Cplx, jw
from synth.model.filters import FilterStructure
from synth.model.loop import Terms, combine, error_factors, fidelity_error, fidelity_error_abs2, filter_response, poly_eval, terms

__all__ = ["solve", "SLOTS", "CROSSING_MARGIN", "PASSIVE_MARGIN"]

SLOTS = 16
#: with ``phase: known``, where Re w > 0 the optimiser keeps Im w <= -CROSSING_MARGIN |w|
CROSSING_MARGIN = 1e-3
#: with ``environment: passive``, at every slot the optimiser keeps Im T <= -PASSIVE_MARGIN |T|
PASSIVE_MARGIN = 1e-3


_N_TERMS = 10  # per frequency: w, K, Z_d, m s^2 (real), A, G_b (complex ones as two reals)


_N_GENERAL = 3  # the general loop adds L (complex) and m_p s^2 (real)


def _n_terms(general: bool) -> int:
    return _N_TERMS + (_N_GENERAL if general else 0)


def _pack(plant, modes, w: np.ndarray) -> np.ndarray:
    """The design-independent factors at ``w`` [rad/s] as a (10, n) real array, (13, n) in the general loop (see :func:`_unpack`)."""
    t = terms(plant, modes, jw(np.asarray(w, dtype=float)))
    rows = [w, t.k.re, t.k.im, t.zd.re, t.zd.im, t.ms2.re, t.a.re, t.a.im, t.gb.re, t.gb.im]
    if t.lag is not None:
        rows += [t.lag.re, t.lag.im, t.ms2p.re]
    return np.vstack(rows)


def _unpack(v, ratio=None) -> Terms:
    general = () if v.numel() == _N_TERMS else (Cplx(v[10], v[11]), Cplx(v[12], 0.0), ratio)
    return Terms(Cplx(0.0, v[0]), Cplx(v[1], v[2]), Cplx(v[3], v[4]), Cplx(v[5], 0.0), Cplx(v[6], v[7]), Cplx(v[8], v[9]), *general)


def _n_obj_terms(scheme: str) -> int:
    """Reals per objective frequency: ``w`` and the factors of :func:`synth.model.loop.error_factors`."""
    return 9 if scheme == "position" else 7


def _pack_objective(plant, modes, w: np.ndarray) -> np.ndarray:
    """``w`` [rad/s] and the factors ``(X, A, R, S)`` at ``w`` as a (9, n) real array ((7, n) without ``X``)."""
    w = np.asarray(w, dtype=float)
    x, a, r, s = error_factors(plant.scheme, terms(plant, modes, jw(w)))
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
    gains = (slot(kp), slot(kd)) if scheme == "position" else None
    v = ca.SX.sym("v", n_ot)
    s, factors = _unpack_objective(v)
    n = d = Cplx(1.0, 0.0)
    for num, den in secs:
        n, d = n * poly_eval(num, s), d * poly_eval(den, s)
    gs = None if gains is None else gains[1] * s + gains[0]
    e2 = fidelity_error_abs2(factors, n, d, gs)
    u = ca.vertcat(*syms)
    return ca.Function("e2", [u, v], [e2]), ca.Function("u", [xs, head], [ca.vertcat(*values)])


def _sampled_function(ca, scheme: str, sections, kp, kdv, xs, hs_):
    """``Re{a(z)/c(z)}`` at one sampled slot as an SX function of (design, scalars, that slot's parameters) (:mod:`synth.synthesis.backends._sampled`)."""
    from synth.model.law import characteristic_value
    from synth.model.loop import Plant

    from synth.synthesis.backends._sampled import N_PARAMS

    sv = ca.SX.sym("samp", N_PARAMS)
    pair = [Cplx(sv[i], sv[i + 1]) for i in range(0, N_PARAMS, 2)]
    law_plant = Plant(scheme, hs_[0], hs_[1], hs_[2], hs_[3], (), 1.0)
    a = characteristic_value(law_plant, scheme, sections, kp, kdv, pair[0], pair[1], tuple(pair[2:5]))
    return ca.Function("sampled", [xs, hs_, sv], [(a * pair[5]).re])


def _general_objective(ca, scheme: str, sections, kp, kdv, xs, hs_, tv):
    """``|T/G_d - 1|^2`` at one frequency of the general loop, from :func:`synth.model.loop.combine` and :func:`synth.model.loop.fidelity_error` (``tv`` one column of :func:`_pack`)."""
    t = _unpack(tv, hs_[0] / hs_[1])
    c, d = combine(scheme, t, filter_response(sections, t.s), kp, kdv)
    return ca.Function("e2", [xs, hs_, tv], [fidelity_error(t, c, d).abs2()])


@functools.lru_cache(maxsize=32)
def _build(
    scheme: str, servo: str, filt_key: tuple, n_scen: int, n_obj: int, obj_kind: str, phase: str, environment: str = "rigid", n_sampled: int = 0, general: bool = False
):
    import casadi as ca

    filt = FilterStructure.from_key(filt_key)
    n_servo = {"none": 0, "alpha": 1, "gains": 2}[servo]
    n_dec = n_servo + filt.n_params
    epigraph = n_scen > 1 or obj_kind == "max"
    n_t = _n_terms(general)
    n_ot = n_t if general else _n_obj_terms(scheme)
    n_p = 7 + n_scen * (n_ot * n_obj + n_t * SLOTS) + n_obj + n_sampled * _n_sampled_params()

    # one frequency as SX functions of (decision variables, scalars, that frequency's factors)
    xs, hs_, tv = ca.SX.sym("xs", n_dec), ca.SX.sym("head", 7), ca.SX.sym("terms", n_t)
    m, md, bd, kd, gamma, rho, eps = (hs_[i] for i in range(7))
    if servo == "alpha":
        scale = ca.exp(xs[0]) * m / md
        kp, kdv = scale * kd, scale * bd
    elif servo == "gains":
        kp, kdv = ca.exp(xs[0]), ca.exp(xs[1])
    else:
        kp = kdv = 0.0
    t = _unpack(tv, m / md)
    sections = filt.sections(xs[n_servo:])
    q = filter_response(sections, t.s)
    c, d = combine(scheme, t, q, kp, kdv)
    if phase == "unknown":
        # (3.55): g^2 < rho^2 d^2, d^2 = (Im c^2 + min(0, u)^2)/|1-c|^2 for u in {Re c - 1, Re c - |c|^2}
        g2 = gamma * gamma * d.abs2()
        h = []
        for u in (c.re - 1.0, c.re - c.abs2()):
            d2 = (c.im * c.im + ca.fmin(0.0, u) ** 2) / (1.0 - c).abs2()
            h.append((g2 - rho * rho * d2) / (g2 + rho * rho * d2))
    else:
        # no crossing: w = (c + delta)/(1 + delta) stays off the first quadrant, by eps |w| below its edge
        wv = (c + d) / (1.0 + d)
        mag = ca.sqrt(wv.abs2())
        h = [ca.fmin(wv.re, wv.im + eps * mag) / mag]
    if environment == "passive":
        # passive environments: Im T <= -eps |T|, T = (1 + delta)/(m s^2 (c + delta)); m s^2 < 0 on the jw axis
        tv_ = (1.0 + d) / ((t.ms2 if t.ms2p is None else t.ms2p) * (c + d))
        h.append((tv_.im + PASSIVE_MARGIN * ca.sqrt(tv_.abs2())) / ca.sqrt(tv_.abs2()))
    if general:
        f_e2, f_u = _general_objective(ca, scheme, sections, kp, kdv, xs, hs_, ca.SX.sym("v", n_ot)), None
    else:
        f_e2, f_u = _objective_functions(ca, scheme, sections, kp, kdv, xs, hs_, n_ot)
    f_e2 = f_e2.map(n_obj)
    f_h = ca.Function("h", [xs, hs_, tv], [ca.vertcat(*h)]).map(SLOTS)
    f_s = _sampled_function(ca, scheme, sections, kp, kdv, xs, hs_).map(n_sampled) if n_sampled else None

    # the NLP: an SX graph evaluates several times faster; an MX graph of the mapped
    # functions builds far faster when there are many scenarios
    sym = ca.SX.sym if n_scen <= 2 else ca.MX.sym
    x = sym("x", n_dec + int(epigraph))
    p = sym("p", n_p)
    xd, head = x[:n_dec], p[:7]
    n_sp = n_sampled * _n_sampled_params()
    scale_obj = p[n_p - n_sp - n_obj : n_p - n_sp]
    objs, epi, cons = [], [], []
    u_x = None if f_u is None else f_u(xd, head)
    off = 7
    for _ in range(n_scen):
        t_obj = ca.reshape(p[off : off + n_ot * n_obj], n_ot, n_obj)
        off += n_ot * n_obj
        t_slot = ca.reshape(p[off : off + n_t * SLOTS], n_t, SLOTS)
        off += n_t * SLOTS
        vals = (f_e2(xd, head, t_obj) if general else f_e2(u_x, t_obj)).T
        if obj_kind == "max":
            epi.append(vals - x[-1])
        else:
            objs.append(ca.dot(scale_obj, vals))
        cons.append(ca.vec(f_h(xd, head, t_slot)))
    if epigraph and obj_kind != "max":
        epi = [ca.vertcat(*objs) - x[-1]]
    f = x[-1] if epigraph else objs[0]
    lin = filt.linear_constraints()
    g_lin = []
    if lin.size:
        a = np.zeros((lin.shape[0], n_dec))
        a[:, n_servo:] = lin
        g_lin = [ca.mtimes(ca.DM(a), xd)]
    if f_s is not None:
        cons.append(ca.vec(f_s(xd, head, ca.reshape(p[n_p - n_sp :], _n_sampled_params(), n_sampled))))
    g = ca.vertcat(*g_lin, *epi, *cons)
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-10,
        "ipopt.acceptable_tol": 1e-7,
        "ipopt.max_iter": 150 if n_sampled else 300,
        "ipopt.mu_strategy": "adaptive",
    }
    solver = ca.nlpsol("synth", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
    n_lin = lin.shape[0] if lin.size else 0
    n_epi = int(sum(e.numel() for e in epi))
    per_slot = (2 if phase == "unknown" else 1) + int(environment == "passive")
    return solver, n_lin, n_epi, per_slot, epigraph


def _n_sampled_params() -> int:
    from synth.synthesis.backends._sampled import N_PARAMS

    return N_PARAMS


def solve(ctx, x0: np.ndarray, slots: np.ndarray) -> np.ndarray:
    """One IPOPT solve from ``x0`` with the robustness constraint at ``slots`` [rad/s].

    ``ctx`` is the synthesis context (:class:`synth.synthesis.core.Context`). With
    ``ctx.walls`` set (``runtime.wall_stiffness``), the sampled loop is
    constrained against those walls [N/m] too (:mod:`synth.synthesis.backends._sampled`),
    its central polynomial taken at ``x0``.
    """
    from synth.synthesis.backends import _sampled

    # an empty wall set still uses the sampled build (all its slots open): one compiled solver for a wall continuation
    sampled = getattr(ctx, "walls", None) is not None
    n_sampled = _sampled.slot_count(ctx) if sampled else 0
    solver, n_lin, n_epi, per_slot, epigraph = _build(
        ctx.problem.scheme,
        ctx.layout.servo,
        ctx.layout.filt.key,
        len(ctx.plant.modes),
        ctx.w_obj.size,
        ctx.obj_kind,
        ctx.problem.robustness.phase,
        ctx.problem.robustness.environment,
        n_sampled,
        ctx.plant.general,
    )
    active = np.asarray(slots, dtype=float)[-SLOTS:]
    slot_w = np.concatenate([active, np.full(SLOTS - active.size, active[-1])])
    open_ = np.where(np.arange(SLOTS) < active.size, 0.0, np.inf)
    n_scen = len(ctx.plant.modes)
    ubg = np.concatenate([np.zeros(n_lin), np.zeros(n_epi), np.tile(np.repeat(open_, per_slot), n_scen)])
    lbg = np.full(ubg.size, -np.inf)
    pl = ctx.plant
    parts = [[pl.m, pl.md, pl.bd, pl.kd, pl.gamma, ctx.problem.robustness.max_ratio, CROSSING_MARGIN]]
    for mo in pl.modes:
        pack = _pack if pl.general else _pack_objective
        parts.append(ctx.cache(("ipopt-terms", id(mo)), lambda mo=mo, pack=pack: pack(pl, mo, ctx.w_obj).ravel(order="F")))
        parts.append(_pack(pl, mo, slot_w).ravel(order="F"))
    parts.append(ctx.scale_obj)
    lb, ub = ctx.layout.bounds()
    x0 = np.clip(np.asarray(x0, dtype=float), lb, ub)
    if sampled:
        rows, used = _sampled.slot_parameters(ctx, x0) if len(ctx.walls) else _sampled.open_slots(n_sampled)
        parts.append(rows.T.ravel(order="F"))
        lbg = np.r_[lbg, np.where(np.arange(n_sampled) < used, _sampled.FLOOR, -np.inf)]
        ubg = np.r_[ubg, np.full(n_sampled, np.inf)]
    p = np.concatenate(parts)
    if epigraph:
        j0 = ctx.objective_of_x(x0)
        x0 = np.r_[x0, j0 if ctx.obj_kind != "max" else j0**2]
        lb, ub = np.r_[lb, -np.inf], np.r_[ub, np.inf]
    sol = solver(x0=x0, p=p, lbx=lb, ubx=ub, lbg=lbg, ubg=ubg)
    st = solver.stats()
    ctx.store["local_infeasible"] = st.get("return_status") == "Infeasible_Problem_Detected"
    return np.clip(np.asarray(sol["x"]).ravel()[: ctx.layout.n], ctx.layout.bounds()[0], ctx.layout.bounds()[1])
