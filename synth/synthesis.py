"""Optimal robust filter and servo scale by IPOPT (CasADi, exact derivatives).

Stages: the bound no filter can beat (:mod:`synth.bounds`) -> a vectorised NumPy
scan of deterministic quasi-random candidates -> for the best few, IPOPT on
log coordinates with the (3.55) constraint at a small set of frequencies ->
the dense certificate, whose worst frequencies join the set -> solve again,
until the certificate holds. The solver is built once per problem structure
and reused (all numbers enter as parameters).

Frequencies are in rad/s; time constants in s.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from synth.bounds import no_filter_bound
from synth.certify import Certificate, certify
from synth.cplx import Cplx, jw
from synth.filters import FilterStructure, structure_of
from synth.model import Design, Plant, c_and_delta, filter_response, plant_of, servo_gains
from synth.problem import Problem, load_problem
from synth.result import Result

__all__ = ["synthesize", "grid_of", "band_of", "objective_value", "design_from_x", "Layout"]

_SLOTS = 16          # constraint frequencies per scenario in one NLP
_MAX_EXCHANGES = 8
_SCAN_POINTS = 256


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
        inside = w[np.argsort(np.abs(np.log(w) - 0.5 * math.log(lo * hi)))[:2]]
        inside.sort()
    return inside


def objective_value(plant: Plant, design: Design, band: np.ndarray) -> float:
    """``J = max over scenarios of mean over band of |T/G_d - 1|^2`` (MATH.md section 5)."""
    s = jw(band)
    q = filter_response(design.sections, s)
    worst = 0.0
    for modes in plant.modes:
        c, d = c_and_delta(plant, modes, s, q, design.kp, design.kd)
        e = _fidelity_error(plant, s, c, d)
        worst = max(worst, float(np.mean(e.abs2())))
    return worst


def _fidelity_error(plant: Plant, s: Cplx, c: Cplx, d: Cplx) -> Cplx:
    # T/G_d - 1 = A (1 + delta) / (c + delta) - 1, with A = Z_d/(m s^2)
    s2 = s * s
    a = (plant.md * s2 + plant.bd * s + plant.kd) / (plant.m * s2)
    return a * (1.0 + d) / (c + d) - 1.0


@dataclass(frozen=True)
class Layout:
    """Where each quantity sits in the optimiser's variable vector (log coordinates)."""

    alpha_free: bool
    alpha_bounds: tuple[float, float] | None
    fixed_gains: tuple[float, float]
    filt: FilterStructure

    @property
    def n(self) -> int:
        return int(self.alpha_free) + self.filt.n_params

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lb, ub = self.filt.bounds()
        if self.alpha_free:
            a0, a1 = self.alpha_bounds
            lb, ub = np.r_[math.log(a0), lb], np.r_[math.log(a1), ub]
        return lb, ub

    def split(self, x):
        """(log alpha or None, filter parameters)."""
        if self.alpha_free:
            return x[0], x[1:]
        return None, x


def layout_of(problem: Problem, plant: Plant) -> Layout:
    filt = structure_of(problem.filter)
    if problem.scheme == "force":
        return Layout(False, None, (0.0, 0.0), filt)
    sv = problem.servo
    if sv.alpha is None:
        return Layout(False, None, (sv.kp, sv.kd), filt)
    if sv.alpha.fixed:
        return Layout(False, None, servo_gains(plant, sv.alpha.min), filt)
    return Layout(True, (sv.alpha.min, sv.alpha.max), (0.0, 0.0), filt)


def design_from_x(problem: Problem, plant: Plant, layout: Layout, x: np.ndarray) -> Design:
    """The :class:`Design` at optimiser point ``x`` (log coordinates)."""
    la, xf = layout.split(np.asarray(x, dtype=float))
    taus = [(d["tau1"], d["tau2"]) for d in layout.filt.describe(xf)]
    if problem.scheme == "force":
        d = Design.lag("force", taus)
    elif la is not None:
        d = Design.from_alpha(plant, float(np.exp(la)), taus)
    else:
        alpha = problem.servo.alpha.min if problem.servo.alpha is not None else None
        kp, kd = layout.fixed_gains
        d = Design.lag("position", taus, kp=kp, kd=kd, alpha=alpha)
    return Design(d.scheme, d.kp, d.kd, d.sections, d.alpha, layout.filt.name)


# ---- the NLP, built once per structure -----------------------------------------------------

def _gains_expr(plant_sym, layout: Layout, x, fixed):
    la, _ = layout.split(x)
    if la is None:
        return fixed[0], fixed[1]
    import casadi as ca

    m, md, bd, kd = plant_sym[:4]
    scale = ca.exp(la) * m / md
    return scale * kd, scale * bd


class _Plant:
    """Plant whose numbers are CasADi symbols (same attribute names as :class:`Plant`)."""

    def __init__(self, scheme, m, md, bd, kd):
        self.scheme, self.m, self.md, self.bd, self.kd = scheme, m, md, bd, kd


@functools.lru_cache(maxsize=16)
def _solver(scheme: str, alpha_free: bool, filt_key: tuple, modes_per_scenario: tuple[int, ...], n_band: int):
    """Build the IPOPT solver for one problem structure; numbers are parameters."""
    import casadi as ca

    from synth.problem import FilterSpec, Range

    filt = FilterStructure(FilterSpec(structure=filt_key[0], sections=max(filt_key[1], 1), tau=Range(min=1.0, max=1.0)))
    filt.n_sections = filt_key[1]
    layout = Layout(alpha_free, (1.0, 1.0) if alpha_free else None, (0.0, 0.0), filt)
    n_scen = len(modes_per_scenario)
    x = ca.SX.sym("x", layout.n + (1 if n_scen > 1 else 0))
    xs = x[: layout.n]
    # parameters: m, md, bd, kd, gamma, rho, kp_fixed, kd_fixed, modes..., band w, slot w
    n_modes = sum(modes_per_scenario)
    n_p = 8 + 3 * n_modes + n_band + _SLOTS
    p = ca.SX.sym("p", n_p)
    m, md, bd, kd, gamma, rho, kp_f, kd_f = (p[i] for i in range(8))
    plant = _Plant(scheme, m, md, bd, kd)
    kp, kdv = _gains_expr((m, md, bd, kd), layout, xs, (kp_f, kd_f))
    _, xf = layout.split(xs)
    sections = filt.sections(xf)
    mode_p = p[8 : 8 + 3 * n_modes]
    band_w = p[8 + 3 * n_modes : 8 + 3 * n_modes + n_band]
    slot_w = p[8 + 3 * n_modes + n_band :]

    # per-frequency functions, mapped over the band and the slots
    wsym = ca.SX.sym("w")
    s = Cplx(0.0, wsym)
    q = filter_response(sections, s)
    objs, cons = [], []
    offset = 0
    for n_m in modes_per_scenario:
        modes = [[mode_p[3 * (offset + i) + j] for j in range(3)] for i in range(n_m)]
        offset += n_m
        c, d = c_and_delta(plant, modes, s, q, kp, kdv)
        e = _fidelity_error(plant, s, c, d)
        f_obj = ca.Function("e2", [xs, p, wsym], [e.abs2()])
        objs.append(ca.sum2(f_obj.map(n_band)(xs, p, band_w.T)) / n_band)
        # (3.55) as g^2 < rho^2 d^2 with d^2 = (Im c^2 + min(0, u)^2)/|1-c|^2, u in {Re c - 1, Re c - |c|^2}
        g2 = gamma * gamma * d.abs2()
        one_c = (1.0 - c).abs2()
        hs = []
        for u in (c.re - 1.0, c.re - c.abs2()):
            d2 = (c.im * c.im + ca.fmin(0.0, u) ** 2) / one_c
            hs.append((g2 - rho * rho * d2) / (g2 + rho * rho * d2))
        f_con = ca.Function("h", [xs, p, wsym], [ca.vertcat(*hs)])
        cons.append(ca.vec(f_con.map(_SLOTS)(xs, p, slot_w.T)))
    lin = filt.linear_constraints()
    g_lin = []
    if lin.size:
        a = np.zeros((lin.shape[0], layout.n))
        a[:, int(alpha_free):] = lin
        g_lin = [ca.mtimes(ca.DM(a), xs)]
    if n_scen > 1:
        t = x[-1]
        f = t
        g_obj = [ca.vertcat(*objs) - t]
    else:
        f = objs[0]
        g_obj = []
    g = ca.vertcat(*g_lin, *g_obj, *cons)
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-10,
        "ipopt.acceptable_tol": 1e-7,
        "ipopt.max_iter": 300,
        "ipopt.mu_strategy": "adaptive",
    }
    solver = ca.nlpsol("synth", "ipopt", {"x": x, "p": p, "f": f, "g": g}, opts)
    sizes = (len(g_lin) and lin.shape[0], len(g_obj) and n_scen, 2 * _SLOTS * n_scen)
    return solver, sizes


def _params(plant: Plant, problem: Problem, layout: Layout, band: np.ndarray, slots: np.ndarray) -> np.ndarray:
    modes = np.concatenate([mo.ravel() for mo in plant.modes])
    return np.concatenate(
        [
            [plant.m, plant.md, plant.bd, plant.kd, plant.gamma, problem.robustness.max_ratio, *layout.fixed_gains],
            modes,
            band,
            slots,
        ]
    )


# ---- scan ------------------------------------------------------------------------------------

def _scan(problem: Problem, plant: Plant, layout: Layout, band: np.ndarray, grid: np.ndarray):
    """Evaluate J and the worst (3.55) ratio for quasi-random candidates at once (NumPy)."""
    from scipy.stats import qmc

    lb, ub = layout.bounds()
    n = layout.n
    if n == 0:
        return np.zeros((1, 0)), np.zeros(1), np.zeros(1)
    unit = qmc.Sobol(d=n, scramble=False).random(_SCAN_POINTS)
    x = lb + unit * (ub - lb)
    x = _project_linear(layout, x)
    wb = band[:: max(1, band.size // 150)]
    wr = grid[:: max(1, grid.size // 600)]
    cols = [x[:, i : i + 1] for i in range(n)]
    la, xf = layout.split(cols)
    if problem.scheme == "force":
        kp = kd = 0.0
    elif la is not None:
        kp, kd = servo_gains(plant, np.exp(la))
    else:
        kp, kd = layout.fixed_gains
    sections = layout.filt.sections(xf)
    j = np.zeros(len(x))
    r = np.zeros(len(x))
    from synth.model import phase_radius

    for w, which in ((wb, "obj"), (wr, "ratio")):
        s = jw(w[None, :])
        q = filter_response(sections, s)
        for modes in plant.modes:
            c, d = c_and_delta(plant, modes, s, q, kp, kd)
            if which == "obj":
                j = np.maximum(j, np.mean(_fidelity_error(plant, s, c, d).abs2(), axis=1))
            else:
                rad = phase_radius(c.to_complex())
                rr = plant.gamma * np.sqrt(d.abs2()) / np.maximum(rad, 1e-300)
                r = np.maximum(r, rr.max(axis=1))
    return x, j, r


def _project_linear(layout: Layout, x: np.ndarray) -> np.ndarray:
    """Make scan points meet the filter's ordering constraints (sort pairs, sort sections)."""
    if layout.filt.n_sections == 0:
        return x
    off = int(layout.alpha_free)
    out = x.copy()
    k = layout.filt.n_sections
    pairs = out[:, off : off + 2 * k].reshape(len(x), k, 2)
    if layout.filt.name == "lag":
        pairs = np.sort(pairs, axis=2)
    order = np.argsort(pairs[:, :, 1], axis=1, kind="stable")
    pairs = np.take_along_axis(pairs, order[:, :, None], axis=1)
    out[:, off : off + 2 * k] = pairs.reshape(len(x), 2 * k)
    return out


# ---- the loop --------------------------------------------------------------------------------

def _initial_slots(plant: Plant, grid: np.ndarray, ratio_fn) -> np.ndarray:
    """Starting constraint frequencies: base natural frequencies and the worst points of the start."""
    nat = np.concatenate([np.sqrt(mo[:, 2] / mo[:, 0]) for mo in plant.modes])
    r = ratio_fn(grid)
    peaks = np.flatnonzero((r[1:-1] >= r[:-2]) & (r[1:-1] >= r[2:])) + 1
    peaks = peaks[np.argsort(-r[peaks])][: _SLOTS // 2]
    return np.unique(np.concatenate([nat, grid[peaks], [grid[-1]]]))


def synthesize(problem: Problem | dict | str, *, starts: int = 3) -> Result:
    """Design the optimal robust controller of ``problem``.

    Parameters
    ----------
    problem : Problem, dict or path
        The problem; anything :func:`synth.load_problem` accepts.
    starts : int
        How many of the best scan candidates IPOPT starts from (deterministic).

    Returns
    -------
    Result
        ``status`` is ``verified`` when the design's certificate holds over all
        frequencies, ``infeasible`` when the bound no filter can beat rules the
        problem out, ``unverified`` otherwise; ``diagnosis`` says why.
    """
    import casadi as ca

    problem = load_problem(problem)
    plant = plant_of(problem)
    grid = grid_of(problem)
    band = band_of(problem)
    layout = layout_of(problem, plant)
    cert_range = dict(w_min=problem.grid.w_min, w_max=problem.grid.w_max)

    bound = no_filter_bound(problem, plant)
    if not bound.feasible:
        return Result.infeasible(problem, bound)

    x_scan, j_scan, r_scan = _scan(problem, plant, layout, band, grid)
    rho = problem.robustness.max_ratio
    feasible = r_scan <= rho
    order = np.lexsort((j_scan, ~feasible)) if feasible.any() else np.argsort(r_scan)
    picks = order[: max(1, starts)]

    if layout.n == 0:
        design = design_from_x(problem, plant, layout, np.zeros(0))
        cert = certify(plant, design, **cert_range)
        return Result.from_design(problem, design, objective_value(plant, design, band), cert, bound, iterations=0)

    lb, ub = layout.bounds()
    n_scen = len(plant.modes)
    solver, (n_lin, n_obj, n_con) = _solver(
        problem.scheme,
        layout.alpha_free,
        (layout.filt.name, layout.filt.n_sections),
        tuple(len(mo) for mo in plant.modes),
        band.size,
    )
    extra = 1 if n_scen > 1 else 0
    best: tuple | None = None
    for k in picks:
        x0 = x_scan[k]
        design = design_from_x(problem, plant, layout, x0)
        from synth.model import ratio as ratio_at

        slots = _initial_slots(plant, grid, lambda w: ratio_at(plant, design, w))
        x = x0
        cert: Certificate | None = None
        for it in range(_MAX_EXCHANGES):
            active = slots[-_SLOTS:]
            slot_w = np.concatenate([active, np.full(_SLOTS - active.size, active[-1])])
            ubg_con = np.where(np.arange(_SLOTS) < active.size, 0.0, np.inf)
            ubg = np.concatenate([np.zeros(n_lin), np.zeros(n_obj), np.tile(np.repeat(ubg_con, 2), n_scen)])
            xx0 = np.r_[x, j_scan[k] * 1.1] if extra else x
            sol = solver(
                x0=xx0,
                p=_params(plant, problem, layout, band, slot_w),
                lbx=np.r_[lb, -np.inf] if extra else lb,
                ubx=np.r_[ub, np.inf] if extra else ub,
                lbg=-np.inf,
                ubg=ubg,
            )
            x = np.clip(np.asarray(sol["x"]).ravel()[: layout.n], lb, ub)
            design = design_from_x(problem, plant, layout, x)
            cert = certify(plant, design, **cert_range)
            worst = cert.ratio.max_ratio
            if cert.ratio.holds and worst <= rho + 2e-3:
                break
            new = _violating(plant, design, cert, rho)
            if new.size == 0:
                break
            slots = np.concatenate([slots[~np.isin(slots, new)], new])
        j = objective_value(plant, design, band)
        key = (not cert.holds, j)
        if best is None or key < best[0]:
            best = (key, design, j, cert, it + 1)
    del ca
    _, design, j, cert, iters = best
    return Result.from_design(problem, design, j, cert, bound, iterations=iters)


def _violating(plant: Plant, design: Design, cert: Certificate, rho: float) -> np.ndarray:
    """Frequencies to add to the constraint set: the certificate's worst point and local peaks above ``rho``."""
    from synth.model import ratio as ratio_at

    lo, hi = cert.ratio.checked_range
    w = np.logspace(np.log10(lo), np.log10(hi), cert.ratio.points)
    r = ratio_at(plant, design, w)
    peaks = np.flatnonzero((r[1:-1] >= r[:-2]) & (r[1:-1] >= r[2:]) & (r[1:-1] > rho)) + 1
    out = list(w[peaks])
    if cert.ratio.max_ratio > rho:
        out.append(cert.ratio.at_frequency)
    return np.unique(np.array(out, dtype=float))
