"""IPOPT through CasADi with exact derivatives, built once per problem structure.

All numbers (plant, frequencies, weights, constraint frequencies) are NLP
parameters, so one compiled solver serves every problem of the same structure.
Constraint frequencies occupy a fixed number of slots; unused slots get an
infinite upper bound.

The NLP is an MX graph of point functions (one objective frequency, one
constraint slot, one sampled slot) over their points, in SX blocks of
:data:`_BLOCK` points (:class:`_OverPoints`). IPOPT gets the Hessian of the
Lagrangian as those functions' Hessians, each derived once, weighted by the
multipliers and summed over the points (:func:`_lagrangian_hessian`), and the
objective's gradient summed the same way (:func:`_objective_gradient`):
building them takes milliseconds, where CasADi's Hessian of the whole graph took
about a second, and they evaluate as fast. Shapes with the sampled wall
constraint keep CasADi's derivatives (:func:`_own_hessian`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from synth.criteria.criterion import NlpSlot
from synth.criteria.crossing import CROSSING_MARGIN
from synth.model.cplx import Cplx, jw
from synth.model.filters import FilterStructure
from synth.model.law import characteristic_value
from synth.model.loop import (
    Terms,
    combine,
    error_factors,
    fidelity_error_abs2,
    filter_response,
    general_error_abs2,
    general_error_factors,
    poly_eval,
    terms,
)
from synth.model.plant import Plant
from synth.problem.kinds import Scheme
from synth.synthesis.backends._wall_rows import FLOOR, N_PARAMS, open_slots, slot_count, slot_parameters
from synth.synthesis.backends.base import SampledSlots, SidedSlots, SolveResult
from synth.synthesis.budget import active as active_budget
from synth.synthesis.budget import expired
from synth.synthesis.context import Context
from synth.synthesis.objective import error_profile

__all__ = ["IpoptBackend", "SLOTS", "SIDED", "SIDED_MARGIN", "OBJECTIVE_SLOTS"]

#: constraint frequencies of the compiled NLP (unused ones get an infinite upper bound)
SLOTS = 16
#: sided slots (:class:`synth.synthesis.backends.base.SidedSlots`) of the NLP that has them
SIDED = 8
#: a sided slot keeps ``Re(c conj(u)) <= -SIDED_MARGIN |c|``
SIDED_MARGIN = 1e-2
#: objective frequencies of an exchanged epigraph (``band_max`` over a larger band: :func:`_exchanged_objective`)
OBJECTIVE_SLOTS = 48
#: an exchanged epigraph is done when no frequency's error exceeds the imposed bound by more than this (relative, on
#: |e|^2)
_OBJECTIVE_RTOL = 1e-6
#: solves of one exchanged-epigraph solve at most
_OBJECTIVE_ROUNDS = 3


_N_TERMS = 10  # per frequency: w, K, Z_d, m s^2 (real), A, G_b (complex ones as two reals)


_N_GENERAL = 3  # the general loop adds L (complex) and m_p s^2 (real)

_HEAD = 7  # scalars: m, m_d, b_d, k_d, gamma, max_ratio, crossing margin
_HEAD_MASSES = 8  # with several masses: and the scale of given servo gains at the model's law mass


def _n_terms(general: bool) -> int:
    return _N_TERMS + (_N_GENERAL if general else 0)


def _pack(plant, modes, w: np.ndarray, general: bool | None = None) -> np.ndarray:
    """The design-independent factors at ``w`` [rad/s] as a (10, n) real array, (13, n) in the general loop (see
    :func:`_unpack`).
    """
    t = terms(plant, modes, jw(np.asarray(w, dtype=float)), general=general)
    rows = [w, t.k.re, t.k.im, t.zd.re, t.zd.im, t.ms2.re, t.a.re, t.a.im, t.gb.re, t.gb.im]
    if t.lag is not None:
        rows += [t.lag.re, t.lag.im, t.ms2p.re]
    return np.vstack(rows)


def _unpack(v, ratio=None) -> Terms:
    general = () if v.numel() == _N_TERMS else (Cplx(v[10], v[11]), Cplx(v[12], 0.0), ratio)
    return Terms(
        Cplx(0.0, v[0]),
        Cplx(v[1], v[2]),
        Cplx(v[3], v[4]),
        Cplx(v[5], 0.0),
        Cplx(v[6], v[7]),
        Cplx(v[8], v[9]),
        *general,
    )


def _n_obj_terms(scheme: str, general: bool = False) -> int:
    """Reals per objective frequency: ``w`` and the factors of :func:`synth.model.loop.error_factors`.

    In the general loop, those of :func:`synth.model.loop.general_error_factors`.
    """
    if general:
        return 13 if scheme == Scheme.POSITION else 7
    return 9 if scheme == Scheme.POSITION else 7


def _pack_objective(plant, modes, w: np.ndarray, general: bool | None = None) -> np.ndarray:
    """``w`` [rad/s] and the factors ``(X, A, R, S)`` at ``w`` as a (9, n) real array ((7, n) without ``X``).

    In the general loop, the factors of :func:`synth.model.loop.general_error_factors`
    ((13, n), (7, n) for the force scheme).
    """
    w = np.asarray(w, dtype=float)
    t = terms(plant, modes, jw(w), general=general)
    if t.lag is not None:
        return np.vstack([w] + [part for f in general_error_factors(plant.scheme, t) for part in (f.re, f.im)])
    x, a, r, s = error_factors(plant.scheme, t)
    rows = [w] + ([x.re, x.im] if x is not None else []) + [a.re, a.im, r.re, r.im, s.re, s.im]
    return np.vstack(rows)


def _unpack_objective(v, general: bool = False):
    s = Cplx(0.0, v[0])
    c = [Cplx(v[i], v[i + 1]) for i in range(1, v.numel(), 2)]
    return s, (None, *c) if len(c) == 3 and not general else tuple(c)


def _objective_functions(ca, scheme: str, sections, kp, kd, xs, head, n_ot: int, general: bool = False):
    """``(e2(u, v), u(x, head))``: ``|T/G_d - 1|^2`` at one objective frequency, and its design values.

    ``u`` holds the servo gains and the symbolic filter coefficients, computed once
    per evaluation rather than at every frequency; constant coefficients stay numbers
    so that ``d - n`` cancels what it can. ``v`` is one column of :func:`_pack_objective`.
    Together they give a shorter exact Hessian than the closed form of
    :func:`synth.model.loop.fidelity_error` (in the ``general`` loop,
    :func:`synth.model.loop.general_error_abs2`).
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
    s, factors = _unpack_objective(v, general)
    n = d = Cplx(1.0, 0.0)
    for num, den in secs:
        n, d = n * poly_eval(num, s), d * poly_eval(den, s)
    gs = None if gains is None else gains[1] * s + gains[0]
    e2 = (general_error_abs2 if general else fidelity_error_abs2)(factors, n, d, gs)
    u = ca.vertcat(*syms)
    return ca.Function("e2", [u, v], [e2]), ca.Function("u", [xs, head], [ca.vertcat(*values)])


def _sampled_function(ca, scheme: str, sections, kp, kdv, xs, hs_, masses: bool = False):
    """``Re{a(z)/c(z)}`` at one sampled slot as an SX function of (design, scalars, that slot's parameters)
    (:mod:`synth.synthesis.backends._wall_rows`).

    With ``masses`` each slot also carries its law's mass [kg] and the scale of the servo gains there.
    """
    sv = ca.SX.sym("samp", N_PARAMS + (2 if masses else 0))
    pair = [Cplx(sv[i], sv[i + 1]) for i in range(0, N_PARAMS, 2)]
    law_plant = Plant(scheme, sv[N_PARAMS] if masses else hs_[0], hs_[1], hs_[2], hs_[3], (), 1.0)
    if masses:
        kp, kdv = kp * sv[N_PARAMS + 1], kdv * sv[N_PARAMS + 1]
    a = characteristic_value(law_plant, scheme, sections, kp, kdv, pair[0], pair[1], tuple(pair[2:5]))
    return ca.Function("sampled", [xs, hs_, sv], [(a * pair[5]).re])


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


def _criterion_rows(ca, t: Terms, c: Cplx, d: Cplx, hs_, criteria: tuple) -> list:
    """The imposed criteria at one slot frequency as rows ``<= 0`` (:meth:`Criterion.nlp_rows`, in their order)."""
    slot = NlpSlot(ca, t.s, c, d, t.ms2 if t.ms2p is None else t.ms2p, hs_[4], hs_[5], hs_[6])
    return [row for crit in criteria for row in crit.nlp_rows(slot)]


@dataclass(frozen=True)
class _Shape:
    """What fixes the compiled NLP: the problem's structure and sizes, no numbers."""

    scheme: str
    servo: str
    filt_key: tuple
    n_scen: int
    n_obj: int
    obj_kind: str
    #: the imposed criteria (:func:`synth.criteria.registry.imposed_criteria`), their rows in this order
    criteria: tuple = ()
    n_sampled: int = 0
    general: bool = False
    #: several law or plant masses: each model carries its law mass and gain scale
    masses: bool = False
    #: sided slots on the first model's ``c`` (0, or :data:`SIDED` once an exchange needs them)
    n_sided: int = 0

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
    def rows_per_slot(self) -> int:
        """Criterion rows at one slot, summed over the imposed criteria."""
        return sum(crit.rows_per_slot for crit in self.criteria)

    @property
    def n_ot(self) -> int:
        return _n_obj_terms(self.scheme, self.general)

    @property
    def n_sided_params(self) -> int:
        """Reals of the sided slots, last in ``p``: their slot factors, then their directions ``u``."""
        return (_n_terms(self.general) + 2) * self.n_sided

    @property
    def n_params(self) -> int:
        per = self.n_ot * self.n_obj + _n_terms(self.general) * SLOTS + (2 if self.masses else 0)
        return self.n_head + self.n_scen * per + self.n_obj + self.n_sampled * self.n_slot + self.n_sided_params


def _point_functions(ca, sh: _Shape):
    """One frequency as SX functions of (decision variables, scalars, that frequency's factors): ``(e2, u, h,
    sampled)``.
    """
    filt = FilterStructure.from_key(sh.filt_key)
    n_servo = sh.n_dec - filt.n_params
    xs, hs_, tv = ca.SX.sym("xs", sh.n_dec), ca.SX.sym("head", sh.n_head), ca.SX.sym("terms", _n_terms(sh.general))
    kp, kdv = _servo_of(ca, sh.servo, xs, hs_)
    t = _unpack(tv, hs_[0] / hs_[1])
    sections = filt.sections(xs[n_servo:])
    c, d = combine(sh.scheme, t, filter_response(sections, t.s), kp, kdv)
    h = _criterion_rows(ca, t, c, d, hs_, sh.criteria)
    f_e2, f_u = _objective_functions(ca, sh.scheme, sections, kp, kdv, xs, hs_, sh.n_ot, sh.general)
    h_one = ca.Function("h", [xs, hs_, tv], [ca.vertcat(*h)])
    s_one = _sampled_function(ca, sh.scheme, sections, kp, kdv, xs, hs_, sh.masses) if sh.n_sampled else None
    sd_one = _sided_function(ca, c, xs, hs_, tv) if sh.n_sided else None
    return _Points(ca, f_e2, f_u, h_one, s_one, sh, sd_one)


def _sided_function(ca, c: Cplx, xs, hs_, tv):
    """``(Re(c conj(u)) + SIDED_MARGIN |c|)/|c|`` at one sided slot, ``<= 0`` holds
    (:class:`synth.synthesis.backends.base.SidedSlots`).
    """
    uv = ca.SX.sym("u", 2)
    mag = ca.sqrt(c.abs2())
    return ca.Function("sided", [xs, hs_, tv, uv], [(c.re * uv[0] + c.im * uv[1] + SIDED_MARGIN * mag) / mag])


#: points per SX block of the mapped point functions: a block is one SX function (no
#: call per point), and its derivatives are the per-point ones inlined, so building stays cheap
_BLOCK = 50


class _OverPoints:
    """``fn`` over ``n`` points: SX blocks of :data:`_BLOCK` points mapped, then the remaining points.

    Inputs in ``shared`` are the same at every point; the outputs in ``summed`` are
    added over the points, the others placed side by side (one column a point).
    Called with MX arguments (the point inputs one column a point), it returns
    the list of outputs.
    """

    def __init__(self, ca, fn, n: int, shared: tuple = (), summed: tuple = ()):
        self.ca, self.fn, self.shared, self.summed = ca, fn, tuple(shared), tuple(summed)
        k = min(_BLOCK, n)
        self.k, self.m, self.r = k, n // k, n % k
        self.full = self._block(k).map(fn.name() + "_blocks", "serial", self.m, list(self.shared), list(self.summed))
        self.rest = self._block(self.r) if self.r else None

    def _block(self, k: int):
        ca = self.ca
        ins = [
            x if i in self.shared else ca.SX.sym(self.fn.name_in(i), x.size1(), x.size2() * k)
            for i, x in enumerate(self.fn.sx_in())
        ]
        outs = self.fn.map(self.fn.name() + f"_{k}", "serial", k, list(self.shared), list(self.summed))(*ins)
        outs = outs if isinstance(outs, (list, tuple)) else [outs]
        return ca.Function(self.fn.name() + f"_block{k}", ins, list(outs))

    def __call__(self, *args) -> list:
        cut = self.k * self.m
        head = [a if i in self.shared else a[:, :cut] for i, a in enumerate(args)]
        out = self.full(*head)
        out = list(out) if isinstance(out, (list, tuple)) else [out]
        if self.rest is not None:
            tail = self.rest(*[a if i in self.shared else a[:, cut:] for i, a in enumerate(args)])
            tail = list(tail) if isinstance(tail, (list, tuple)) else [tail]
            out = [o + t if j in self.summed else self.ca.horzcat(o, t) for j, (o, t) in enumerate(zip(out, tail))]
        return out


class _Points:
    """The NLP's functions at one point: an objective frequency ``e2``, a slot ``h``, a sampled slot ``s``.

    ``e2`` is ``e2(u, v)`` with the design values ``u(x, head)``; ``h(x, head, v)`` and
    ``s(x, head, slot)``. Mapped over their points they give the NLP's rows
    (in SX blocks, :class:`_OverPoints`, where the solver takes the summed Hessian);
    their Hessians, mapped and summed, the Hessian of its Lagrangian.
    """

    def __init__(self, ca, e2, u, h, s, sh: _Shape, sd=None):
        self.ca, self.e2, self.u, self.h, self.s, self.sd = ca, e2, u, h, s, sd
        self.blocked = _own_hessian(sh)
        self.e2_shared = (0,)
        self._e2_map = self.over(e2, sh.n_obj, self.e2_shared)
        self._h_map = self.over(h, SLOTS, (0, 1))
        self._s_map = self.over(s, sh.n_sampled, (0, 1)) if s is not None else None
        self._sd_map = self.over(sd, sh.n_sided, (0, 1)) if sd is not None else None

    def over(self, fn, n: int, shared: tuple, summed: tuple = ()):
        """``fn`` over ``n`` points: in blocks, or (CasADi's Hessian of the whole graph) one plain map."""
        if self.blocked or summed:
            return _OverPoints(self.ca, fn, n, shared, summed)
        plain = fn.map(n)
        return lambda *args: [plain(*args)]

    def e2_map(self, *args):
        return self._e2_map(*args)[0]

    def h_map(self, *args):
        return self._h_map(*args)[0]

    @property
    def sampled(self) -> bool:
        return self._s_map is not None

    def s_map(self, *args):
        return self._s_map(*args)[0]

    def sd_map(self, *args):
        return self._sd_map(*args)[0]


def _models(ca, sh: _Shape, p):
    """Per base model: ``(head, objective factors (n_ot, n_obj), slot factors (terms, SLOTS))`` sliced from ``p``."""
    n_t = _n_terms(sh.general)
    head, off = p[: sh.n_head], sh.n_head
    for _ in range(sh.n_scen):
        if sh.masses:
            # this model's law mass and gain scale in the head
            head = ca.vertcat(p[off], p[1:7], p[off + 1])
            off += 2
        t_obj = ca.reshape(p[off : off + sh.n_ot * sh.n_obj], sh.n_ot, sh.n_obj)
        off += sh.n_ot * sh.n_obj
        yield head, t_obj, ca.reshape(p[off : off + n_t * SLOTS], n_t, SLOTS)
        off += n_t * SLOTS


def _objective_scale(sh: _Shape, p):
    """The objective weights: the ``n_obj`` parameters before the sampled slots."""
    n_sp, end = sh.n_sampled * sh.n_slot, sh.n_params - sh.n_sided_params
    return p[end - n_sp - sh.n_obj : end - n_sp]


def _sampled_slots(ca, sh: _Shape, p):
    """The sampled slots' parameters, one column a slot."""
    n_sp, end = sh.n_sampled * sh.n_slot, sh.n_params - sh.n_sided_params
    return ca.reshape(p[end - n_sp : end], sh.n_slot, sh.n_sampled)


def _sided_slots(ca, sh: _Shape, p):
    """The sided slots' parameters: ``(slot factors (terms, n_sided), directions (2, n_sided))``."""
    n_t, start = _n_terms(sh.general), sh.n_params - sh.n_sided_params
    t = ca.reshape(p[start : start + n_t * sh.n_sided], n_t, sh.n_sided)
    return t, ca.reshape(p[start + n_t * sh.n_sided :], 2, sh.n_sided)


def _first_head(ca, sh: _Shape, p):
    """The scalars of the first model (its law mass and gain scale with several masses)."""
    return next(_models(ca, sh, p))[0]


def _nlp_rows(ca, sh: _Shape, x, p, fns: _Points):
    """Objective terms, epigraph rows and criterion rows of every base model."""
    xd = x[: sh.n_dec]
    scale_obj = _objective_scale(sh, p)
    objs, epi, cons = [], [], []
    # the design values once, unless each model's law mass changes them
    u_x = None if sh.masses else fns.u(xd, p[: sh.n_head])
    for head, t_obj, t_slot in _models(ca, sh, p):
        vals = fns.e2_map(fns.u(xd, head) if u_x is None else u_x, t_obj).T
        if sh.obj_kind == "max":
            epi.append(vals - x[-1])
        else:
            objs.append(ca.dot(scale_obj, vals))
        cons.append(ca.vec(fns.h_map(xd, head, t_slot)))
    if sh.epigraph and sh.obj_kind != "max":
        epi = [ca.vertcat(*objs) - x[-1]]
    return objs, epi, cons


def _weighted_hessian(ca, fn, wrt: int = 0):
    """``fn``'s inputs and weights ``mu`` -> ``(H, g)``: Hessian and gradient of ``mu' fn`` in input ``wrt``."""
    ins = fn.sx_in()
    out = ca.vec(fn(*ins))
    mu = ca.SX.sym("mu", out.numel())
    lag = ca.dot(mu, out)
    hess, grad = ca.hessian(lag, ins[wrt])
    return ca.Function(fn.name() + "_hess", [*ins, mu], [hess, grad])


def _weighted_gradient(ca, fn, wrt: int = 0):
    """``fn``'s inputs and weights ``mu`` -> ``(mu' fn, its gradient in input wrt)`` for a scalar ``fn``."""
    ins = fn.sx_in()
    mu = ca.SX.sym("mu")
    val = mu * fn(*ins)
    return ca.Function(fn.name() + "_grad", [*ins, mu], [val, ca.gradient(val, ins[wrt])])


def _objective_gradient(ca, sh: _Shape, fns: _Points):
    """``(x, p) -> (f, grad f)`` of a one-model NLP without epigraph, summed from the objective frequencies' gradients
    (through ``u(x)`` by the chain rule).

    CasADi's reverse sweep through the mapped graph costs about twice this sum.
    """
    x, p = ca.MX.sym("x", sh.n_dec), ca.MX.sym("p", sh.n_params)
    head, t_obj, _ = next(_models(ca, sh, p))
    w = _objective_scale(sh, p).T
    xs, hs = fns.u.sx_in()
    jac = ca.Function("u_jac", [xs, hs], [ca.jacobian(fns.u(xs, hs), xs)])
    val, g_u = fns.over(_weighted_gradient(ca, fns.e2), sh.n_obj, (0,), (0, 1))(fns.u(x, head), t_obj, w)
    grad = ca.mtimes(jac(x, head).T, g_u)
    return ca.Function("grad_f", [x, p], [val, grad], ["x", "p"], ["f", "grad_f_x"])


def _lagrangian_hessian(ca, sh: _Shape, fns: _Points, n_lin: int, n_epi: int, n_g: int):
    """The Hessian of the NLP's Lagrangian (upper triangle) as mapped sums of per-point Hessians.

    Differentiating each point's function once and summing its weighted Hessians
    over the points builds in milliseconds, where CasADi's Hessian of the whole
    graph (some 10^5 instructions for 10^3 frequencies) takes about a second; the
    layout of ``x``, ``p`` and ``g`` (``n_g`` rows) is the one :func:`_nlp` builds.
    """
    n_x = sh.n_dec + int(sh.epigraph)
    x, p = ca.MX.sym("x", n_x), ca.MX.sym("p", sh.n_params)
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n_g)
    xd = x[: sh.n_dec]
    scale_obj = _objective_scale(sh, p)
    h_obj = fns.over(_weighted_hessian(ca, fns.e2), sh.n_obj, fns.e2_shared, (0, 1))
    h_slot = fns.over(_weighted_hessian(ca, fns.h), SLOTS, (0, 1), (0, 1))
    chain = _chain_rule(ca, sh, fns)
    hess = ca.MX(sh.n_dec, sh.n_dec)
    row = n_lin + n_epi
    for k, (head, t_obj, t_slot) in enumerate(_models(ca, sh, p)):
        if not sh.epigraph:
            w = lam_f * scale_obj.T
        elif sh.obj_kind == "max":
            w = lam_g[n_lin + k * sh.n_obj : n_lin + (k + 1) * sh.n_obj].T
        else:
            w = lam_g[n_lin + k] * scale_obj.T
        if chain is not None:
            h_uu, g_u = h_obj(fns.u(xd, head), t_obj, w)
            hess += chain(xd, head, h_uu, g_u)
        mu = ca.reshape(lam_g[row : row + sh.rows_per_slot * SLOTS], sh.rows_per_slot, SLOTS)
        hess += h_slot(xd, head, t_slot, mu)[0]
        row += sh.rows_per_slot * SLOTS
    if fns.sampled:
        h_s = fns.over(_weighted_hessian(ca, fns.s), sh.n_sampled, (0, 1), (0, 1))
        hess += h_s(xd, p[: sh.n_head], _sampled_slots(ca, sh, p), lam_g[row : row + sh.n_sampled].T)[0]
        row += sh.n_sampled
    if sh.n_sided:
        h_sd = fns.over(_weighted_hessian(ca, fns.sd), sh.n_sided, (0, 1), (0, 1))
        hess += h_sd(xd, _first_head(ca, sh, p), *_sided_slots(ca, sh, p), lam_g[row:].T)[0]
    full = ca.diagcat(hess, ca.MX(n_x - sh.n_dec, n_x - sh.n_dec))
    return ca.Function(
        "hess_lag", [x, p, lam_f, lam_g], [ca.triu(full)], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
    )


def _chain_rule(ca, sh: _Shape, fns: _Points):
    """``(x, head, H_uu, g_u) -> J' H_uu J + sum_i g_u[i] d2u_i/dx2``: the Hessian in ``x`` of a sum over the design
    values ``u(x, head)``; None when ``u`` is empty.
    """
    xs, head = fns.u.sx_in()
    u = fns.u(xs, head)
    if u.numel() == 0:
        return None
    h_uu, g_u = ca.SX.sym("h_uu", u.numel(), u.numel()), ca.SX.sym("g_u", u.numel())
    jac = ca.jacobian(u, xs)
    hess = ca.mtimes([jac.T, h_uu, jac])
    for i in range(u.numel()):
        hess += g_u[i] * ca.hessian(u[i], xs)[0]
    return ca.Function("chain", [xs, head, h_uu, g_u], [hess])


_IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-10,
    "ipopt.acceptable_tol": 1e-7,
    "ipopt.mu_strategy": "adaptive",
}


@functools.lru_cache(maxsize=32)
def _build(sh: _Shape, stoppable: bool = False):
    """The compiled IPOPT solver of one NLP shape and the sizes of its constraint blocks (kept for the process).

    ``stoppable``: the solver that stops at the calling thread's time limit
    (:mod:`synth.synthesis.budget`), through an iteration callback; the same NLP and
    options, so the same iterates until it stops. The
    last entry keeps that Python callback alive as long as the solver (CasADi holds no
    reference to it); None for the other solver.
    """
    lin = FilterStructure.from_key(sh.filt_key).linear_constraints()
    opts = {**_IPOPT_OPTIONS, "ipopt.max_iter": 150 if sh.n_sampled else 300}
    solver, sizes = _compile(sh, opts, stoppable)
    n_lin = lin.shape[0] if lin.size else 0
    return solver, n_lin, sizes["n_epi"], sh.rows_per_slot, getattr(solver, "_deadline_callback", None)


def _compile(sh: _Shape, opts: dict, stoppable: bool = False):
    """``(solver, {"n_epi": rows})``: the NLP of ``sh`` built and handed to IPOPT (with the deadline callback when
    ``stoppable``).
    """
    import casadi as ca  # heavy optional library: imported where the NLP is built

    nlp, derivatives, n_epi = _nlp(ca, sh)
    extra = {}
    if stoppable:
        extra["iteration_callback"] = _deadline_callback(ca, nlp["x"].numel(), nlp["g"].numel(), nlp["p"].numel())
    solver = ca.nlpsol("synth", "ipopt", nlp, {**opts, **derivatives, **extra})
    if stoppable:
        solver._deadline_callback = extra["iteration_callback"]  # kept with the solver: CasADi holds no reference
    return solver, {"n_epi": n_epi}


def _deadline_callback(ca, n_x: int, n_g: int, n_p: int):
    """A CasADi iteration callback that asks IPOPT to stop once the calling thread's time limit is spent."""

    class _Deadline(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("deadline", {})

        def get_n_in(self):
            return ca.nlpsol_n_out()

        def get_n_out(self):
            return 1

        def get_name_in(self, i):
            return ca.nlpsol_out(i)

        def get_name_out(self, i):
            return "ret"

        def get_sparsity_in(self, i):
            name = ca.nlpsol_out(i)
            n = {"x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "p": n_p, "lam_p": n_p, "f": 1}.get(name, 0)
            return ca.Sparsity.dense(n, 1) if n else ca.Sparsity(0, 0)

        def eval(self, arg):
            return [1.0 if expired() else 0.0]

    return _Deadline()


def _own_hessian(sh: _Shape) -> bool:
    """Whether the solver of ``sh`` takes the Hessian summed from the points' (:func:`_lagrangian_hessian`) rather than
    CasADi's of the whole graph.

    The sampled wall constraint of one model keeps CasADi's: its re-centred solves
    (:mod:`synth.synthesis.exchange`) end, on problems near the edge of
    feasibility, at designs that differ with the last bits of the Hessian, and
    its runs take seconds, where building that Hessian costs about one. Up to
    :data:`_SX_MODELS` models it is derived from one SX graph (three mass models:
    14 ms an evaluation, where the MX graph's took 105 and the summed one 13);
    beyond, building that graph and its Hessian costs more than it saves, and the
    Hessian is the summed one.
    """
    return sh.n_sampled == 0 or sh.n_scen > _SX_MODELS


#: models up to which the NLP with the sampled constraint is one SX graph with CasADi's Hessian (:func:`_own_hessian`)
_SX_MODELS = 4


def _mx_graph(sh: _Shape) -> bool:
    """Whether the NLP of ``sh`` is an MX graph of the mapped point functions rather than one SX graph (whose CasADi
    Hessian evaluates faster).
    """
    return _own_hessian(sh)


def _nlp(ca, sh: _Shape):
    """``(nlp, derivatives, n_epi)``: the NLP of ``sh`` (``x``, ``p``, ``f``, ``g``), the ``nlpsol`` options that hand
    it the Hessian of its Lagrangian and the objective's gradient (empty where CasADi derives them) and its epigraph
    rows.
    """
    filt = FilterStructure.from_key(sh.filt_key)
    n_servo = sh.n_dec - filt.n_params
    fns = _point_functions(ca, sh)
    # an MX graph of the mapped point functions, with the Hessian of its Lagrangian
    # summed from theirs, builds in milliseconds and evaluates as fast as one SX graph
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
    if fns.sampled:
        cons.append(ca.vec(fns.s_map(x[: sh.n_dec], p[: sh.n_head], _sampled_slots(ca, sh, p))))
    if sh.n_sided:
        cons.append(ca.vec(fns.sd_map(x[: sh.n_dec], _first_head(ca, sh, p), *_sided_slots(ca, sh, p))))
    g = ca.vertcat(*g_lin, *epi, *cons)
    n_epi = int(sum(e.numel() for e in epi))
    derivatives = {}
    if _own_hessian(sh):
        derivatives["hess_lag"] = _lagrangian_hessian(ca, sh, fns, lin.shape[0] if lin.size else 0, n_epi, g.numel())
        if not sh.epigraph:
            derivatives["grad_f"] = _objective_gradient(ca, sh, fns)
    return {"x": x, "p": p, "f": f, "g": g}, derivatives, n_epi


def _parameters(ctx: Context, slot_w: np.ndarray, w_obj: np.ndarray | None = None) -> list:
    """Scalars, then per model (its law mass and gain scale with several masses) the objective factors and the slot
    factors, then the objective weights.

    ``w_obj`` [rad/s]: the objective frequencies of an exchanged epigraph (:func:`_exchanged_objective`), else the
    context's.
    """
    pl = ctx.plant
    masses = bool(pl.mass_models)
    parts = [
        [pl.m, pl.md, pl.bd, pl.kd, pl.gamma, ctx.problem.robustness.max_ratio, CROSSING_MARGIN]
        + ([1.0] if masses else [])
    ]
    for i, (p, mo) in enumerate(pl.models()):
        pack = _pack_objective
        if masses:
            parts.append([p.m, pl.gain_scale(p.m)])
        if w_obj is None:
            parts.append(
                ctx.cache(
                    ("ipopt-terms", i, id(mo)),
                    lambda mo=mo, pack=pack, p=p: pack(p, mo, ctx.w_obj, pl.general).ravel(order="F"),
                )
            )
        else:
            parts.append(pack(p, mo, w_obj, pl.general).ravel(order="F"))
        parts.append(_pack(p, mo, slot_w, pl.general).ravel(order="F"))
    parts.append(ctx.scale_obj if w_obj is None else np.ones(w_obj.size))
    return parts


def _shape_of(ctx: Context, n_sampled: int = 0, n_sided: int = 0, n_obj: int | None = None) -> _Shape:
    """The NLP shape of ``ctx``'s problem, with ``n_sampled`` sampled slots and ``n_sided`` sided ones (``n_obj``
    objective frequencies: the context's by default).
    """
    n_obj = ctx.w_obj.size if n_obj is None else n_obj
    return _Shape(
        ctx.problem.scheme,
        ctx.layout.servo,
        ctx.layout.filt.key,
        ctx.plant.n_models,
        n_obj,
        ctx.obj_kind,
        ctx.imposed,
        n_sampled,
        ctx.plant.general,
        bool(ctx.plant.mass_models),
        n_sided,
    )


class IpoptBackend:
    """IPOPT through CasADi with exact derivatives (the default backend)."""

    name = "ipopt"
    max_slots = SLOTS
    max_sided = SIDED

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
        """One IPOPT solve from ``x0`` with the robustness constraint at ``slots`` [rad/s].

        With ``sampled`` (``runtime.wall_stiffness``) the sampled loop is constrained
        against its walls [N/m] too (:mod:`synth.synthesis.backends._wall_rows`), its
        central polynomial taken at ``x0``; an empty wall set still uses that build
        (all its slots open), one compiled solver for a whole wall continuation.
        With ``sided`` (at most :data:`SIDED`) the solve is that of the NLP with sided slots.
        An epigraph objective over more than :data:`OBJECTIVE_SLOTS` frequencies
        (``band_max``) is exchanged as the criteria are (:func:`_exchanged_objective`).
        """
        if _exchanges_objective(ctx):
            return _exchanged_objective(ctx, x0, slots, sampled, sided)
        return _solve_once(ctx, x0, slots, sampled, sided)


def _exchanges_objective(ctx: Context) -> bool:
    """Whether the objective of ``ctx`` is an epigraph over more frequencies than the NLP's objective slots."""
    return ctx.obj_kind == "max" and ctx.w_obj.size > OBJECTIVE_SLOTS


def _worst_frequencies(w: np.ndarray, e: np.ndarray, above: float, keep: int) -> np.ndarray:
    """The ``keep`` frequencies [rad/s] of ``w`` where ``e`` has its highest local maxima (the band's ends count) above
    ``above``.
    """
    padded = np.r_[-np.inf, e, -np.inf]
    idx = np.flatnonzero((padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:]) & (e > above))
    return w[idx[np.argsort(-e[idx])][:keep]]


def _exchanged_objective(ctx: Context, x0: np.ndarray, slots: np.ndarray, sampled, sided) -> SolveResult:
    """A ``band_max`` solve with its epigraph exchanged: impose the near-worst frequencies, check all.

    The epigraph of ``max |T/G_d - 1|^2`` over the whole band (one row per frequency and
    model: thousands, whose dense rows made IPOPT's linear algebra fill in) is imposed at
    :data:`OBJECTIVE_SLOTS` frequencies at most: a log-spaced sample of the band and the
    start's local maxima. After each solve the error is evaluated at every frequency; the
    local maxima above the solve's bound join (the lowest errors make room), and the
    solve is repeated from its result, until no frequency exceeds the bound by more
    than :data:`_OBJECTIVE_RTOL` or after :data:`_OBJECTIVE_ROUNDS` solves.
    """
    w = ctx.w_obj
    n_base = OBJECTIVE_SLOTS // 2
    base = w[np.unique(np.linspace(0, w.size - 1, n_base).round().astype(int))]
    e = error_profile(ctx.plant, ctx.design(x0), ctx.w_obj)
    chosen = np.unique(np.r_[base, _worst_frequencies(w, e, -np.inf, OBJECTIVE_SLOTS - base.size)])
    x, iters, status, infeasible = np.asarray(x0, dtype=float), 0, "", False
    for _ in range(_OBJECTIVE_ROUNDS):
        solved = _solve_once(ctx, x, slots, sampled, sided, chosen)
        x, iters, status, infeasible = solved.x, iters + solved.iterations, solved.status, solved.infeasible
        if infeasible or expired():
            break
        e = error_profile(ctx.plant, ctx.design(x), ctx.w_obj)
        bound = float(np.max(e[np.isin(w, chosen)]))
        new = _worst_frequencies(w, e, bound * (1.0 + _OBJECTIVE_RTOL), OBJECTIVE_SLOTS)
        new = new[~np.isin(new, chosen)]
        if new.size == 0:
            break
        room = OBJECTIVE_SLOTS - new.size
        keep = chosen[np.argsort(-e[np.searchsorted(w, chosen)])][: max(room, 0)]
        chosen = np.unique(np.r_[keep, new[:OBJECTIVE_SLOTS]])
    return SolveResult(x, status, iters, infeasible)


def _solve_once(
    ctx: Context,
    x0: np.ndarray,
    slots: np.ndarray,
    sampled: SampledSlots | None,
    sided: SidedSlots | None,
    w_obj: np.ndarray | None = None,
) -> SolveResult:
    """One IPOPT solve (:meth:`IpoptBackend.solve`); ``w_obj`` [rad/s] the epigraph's frequencies when it
    is exchanged.
    """
    n_sampled = slot_count(ctx) if sampled is not None else 0
    n_side = 0 if sided is None else sided.w.size
    if n_side > SIDED:
        raise ValueError(f"{n_side} sided slots given, the compiled NLP has {SIDED}")
    shape = _shape_of(ctx, n_sampled, SIDED if n_side else 0, None if w_obj is None else OBJECTIVE_SLOTS)
    solver, n_lin, n_epi, per_slot, _ = _build(shape, active_budget() is not None)
    active = np.asarray(slots, dtype=float)
    if active.size > SLOTS:
        raise ValueError(f"{active.size} criterion frequencies given, the compiled NLP has {SLOTS} slots")
    slot_w = np.concatenate([active, np.full(SLOTS - active.size, active[-1])])
    open_ = np.where(np.arange(SLOTS) < active.size, 0.0, np.inf)
    epi_ub = np.zeros(n_epi)
    if w_obj is not None:
        # the exchanged epigraph: unused objective slots repeat the last frequency, their rows open
        epi_ub = np.tile(np.where(np.arange(OBJECTIVE_SLOTS) < w_obj.size, 0.0, np.inf), ctx.plant.n_models)
        w_obj = np.r_[w_obj, np.full(OBJECTIVE_SLOTS - w_obj.size, w_obj[-1])]
    ubg = np.concatenate([np.zeros(n_lin), epi_ub, np.tile(np.repeat(open_, per_slot), ctx.plant.n_models)])
    lbg = np.full(ubg.size, -np.inf)
    parts = _parameters(ctx, slot_w, w_obj)
    lb, ub = ctx.layout.bounds()
    x0 = np.clip(np.asarray(x0, dtype=float), lb, ub)
    if sampled is not None:
        rows, used = (
            slot_parameters(ctx, x0, sampled.walls, sampled.angles)
            if len(sampled.walls)
            else open_slots(n_sampled, shape.masses)
        )
        parts.append(rows.T.ravel(order="F"))
        lbg = np.r_[lbg, np.where(np.arange(n_sampled) < used, FLOOR, -np.inf)]
        ubg = np.r_[ubg, np.full(n_sampled, np.inf)]
    if n_side:
        assert sided is not None  # n_side > 0 only with sided slots
        w_side = np.r_[sided.w, np.full(SIDED - n_side, sided.w[-1])]
        u_side = np.r_[sided.u, np.zeros(SIDED - n_side)]
        p0, mo0 = ctx.plant.models()[0]
        parts += [
            _pack(p0, mo0, w_side, ctx.plant.general).ravel(order="F"),
            np.vstack([u_side.real, u_side.imag]).ravel(order="F"),
        ]
        lbg = np.r_[lbg, np.full(SIDED, -np.inf)]
        ubg = np.r_[ubg, np.where(np.arange(SIDED) < n_side, 0.0, np.inf)]
    if shape.epigraph:
        j0 = ctx.objective_of_x(x0)
        x0 = np.r_[x0, j0 if ctx.obj_kind != "max" else j0**2]
        lb, ub = np.r_[lb, -np.inf], np.r_[ub, np.inf]
    sol = solver(x0=x0, p=np.concatenate(parts), lbx=lb, ubx=ub, lbg=lbg, ubg=ubg)
    st = solver.stats()
    status = str(st.get("return_status", ""))
    x = np.clip(np.asarray(sol["x"]).ravel()[: ctx.layout.n], ctx.layout.bounds()[0], ctx.layout.bounds()[1])
    return SolveResult(x, status, int(st.get("iter_count", 0)), status == "Infeasible_Problem_Detected")
