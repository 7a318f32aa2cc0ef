"""The sampled loop of the stock law as a smooth constraint (MATH.md section 7), and a feasibility phase.

With the plant, base and wall discretised by zero-order hold (design-independent responses
``P_x, P_v, P_f`` from the held force to the sampled ``X - X_b``, ``V - V_b`` and ``F_e``), the
stock update (:mod:`synth.model.stock_law`) in z is, with ``E = M (z - 1)/Ts + D`` and
``G = kp Ts z + kd (z - 1)``,

    v = z (f - K x)/E,   p = Ts z v/(z - 1),   f = c z F_e/(z - (1 - c)),
    F = [G c z^2 F_e - (G z K + kp (z - 1) E)(z - (1 - c)) x]/D_L - kd v_rel,
    D_L = (z - 1) E (z - (1 - c)),

and the loop's characteristic value is ``a(z) = z^d D_L - N_f P_f - N_x P_x - N_v P_v``
(``N_v = -kd D_L``), the closed-loop polynomial over the plant's. A design whose ``a`` has
``Re{a(z)/a_0(z)} >= FLOOR`` on the circle ``|z| = exp(SIGMA_MIN Ts)``, ``a_0`` the iterate's
(whose loop is stable there), has its roots inside that circle (Henrion, Sebek, Kucera 2003);
the rows are imposed at angles of a fixed grid and at the iterate's eigenvalues, against
exchanged walls. The eigenvalue check (:func:`synth.criteria.sampled_loop.check_sampled`) stays the
judge. When the start holds no wall a Nelder-Mead phase on the worst decay rate over the
required walls looks for a point that does (:func:`feasible_start`). Walls in N/m, rates in 1/s.

Terms:

- *judge*: the exact checks that decide a design's status (the certificate and the sampled loop's
  eigenvalues), as opposed to the optimiser's rows;
- *seed*, *stock*, *exchange*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.criteria.sampled_loop import check_required_walls
from synth.model.closed_loop import decay_rates, discretised_walls, loop_from_discrete, loop_responses, sigma_tolerance
from synth.model.cplx import Cplx
from synth.model.plant import Plant
from synth.model.stock_law import StockDesign, stock_law
from synth.problem.spec import Problem
from synth.synthesis.backends._wall_rows import FLOOR, SIGMA_MIN

__all__ = [
    "SampledRows",
    "characteristic",
    "sampled_rows",
    "sampled_rows_at",
    "worst_walls",
    "sampled_holds",
    "walls_decay",
    "feasible_start",
]

#: fixed angles [rad] of the circle ``|z| = exp(SIGMA_MIN Ts)`` the rows are imposed at, log-spaced up to pi (the
#: iterate's eigenvalue angles are added to them)
_ANGLES = 24


def characteristic(
    z: Cplx, responses, *, mass, damping, stiffness, c, kp: float, kd: float, sample_time: float, delay: int
) -> Cplx:
    """``a(z)`` of the module docstring; ``responses = (P_x, P_v, P_f)`` as :class:`Cplx`; parameters numbers or
    CasADi."""
    px, pv, pf = responses
    ts = sample_time
    e = mass * (z - 1.0) / ts + damping
    g = kp * ts * z + kd * (z - 1.0)
    zc = z - (1.0 - c)
    dl = (z - 1.0) * e * zc
    zd = Cplx.lift(1.0)
    for _ in range(delay):
        zd = zd * z
    nf = g * c * z * z
    nx = -1.0 * ((g * z * stiffness + kp * (z - 1.0) * e) * zc)
    return zd * dl - nf * pf - nx * px + kd * dl * pv


@dataclass(frozen=True)
class SampledRows:
    """Points of the smooth sampled constraint: ``z`` on the circle, the responses there and ``1/a_0`` (complex
    arrays)."""

    z: np.ndarray
    px: np.ndarray
    pv: np.ndarray
    pf: np.ndarray
    inv_a0: np.ndarray
    kp: float
    kd: float
    sample_time: float
    delay: int

    @property
    def count(self) -> int:
        return int(self.z.size)


def _cp(a: np.ndarray) -> Cplx:
    return Cplx(np.real(a), np.imag(a))


def _value(d: StockDesign, z: np.ndarray, px, pv, pf, delay: int) -> np.ndarray:
    v = characteristic(
        _cp(z),
        (_cp(px), _cp(pv), _cp(pf)),
        mass=d.mass,
        damping=d.damping,
        stiffness=d.stiffness,
        c=d.filter_coefficient,
        kp=d.kp,
        kd=d.kd,
        sample_time=d.sample_time,
        delay=delay,
    )
    return v.to_complex()


def sampled_rows_at(problem: Problem, plant: Plant, design: StockDesign, walls: np.ndarray) -> SampledRows | None:
    """The rows at ``walls`` [N/m] for every model, centred on ``design`` (which must hold each of them); None
    without walls."""
    if len(walls) == 0:
        return None
    ts, delay = problem.runtime.sample_time, problem.runtime.delay_samples
    r = math.exp(SIGMA_MIN * ts)
    law = stock_law(design, delay_samples=delay)
    zs, pxs, pvs, pfs, inv = [], [], [], [], []
    base = np.r_[0.0, np.geomspace(0.1 * ts, math.pi, _ANGLES - 2), math.pi]
    for p, modes in plant.models():
        for phi, gam, cm in discretised_walls(p, modes, walls, ts):
            ev = np.linalg.eigvals(loop_from_discrete(phi, gam, cm, law, law.realisation))
            angles = np.unique(np.r_[base, np.abs(np.angle(ev))])
            z = r * np.exp(1j * angles)
            px, pv, pf = loop_responses(phi, gam, cm, z)
            a0 = _value(design, z, px, pv, pf, delay)
            zs.append(z)
            pxs.append(px)
            pvs.append(pv)
            pfs.append(pf)
            inv.append(1.0 / a0)
    cat = np.concatenate
    return SampledRows(cat(zs), cat(pxs), cat(pvs), cat(pfs), cat(inv), design.kp, design.kd, ts, delay)


def sampled_rows(ca, rows: SampledRows, sym: dict):
    """``FLOOR - Re{a/a_0} <= 0`` at every point of ``rows``, over the NLP's symbols (``mass``, ``damping``,
    ``stiffness``, ``c``)."""
    a = characteristic(
        _cp(rows.z),
        (_cp(rows.px), _cp(rows.pv), _cp(rows.pf)),
        mass=sym["mass"],
        damping=sym["damping"],
        stiffness=sym["stiffness"],
        c=sym["c"],
        kp=rows.kp,
        kd=rows.kd,
        sample_time=rows.sample_time,
        delay=rows.delay,
    )
    ratio = a * _cp(rows.inv_a0)
    return FLOOR - ratio.re


def walls_decay(problem: Problem, plant: Plant, design: StockDesign, walls: np.ndarray) -> np.ndarray:
    """Worst ``ln|z|/Ts`` [1/s] per wall over every model (negative: stable)."""
    law = stock_law(design, delay_samples=problem.runtime.delay_samples)
    out = np.full(len(walls), -np.inf)
    for p, modes in plant.models():
        out = np.maximum(out, decay_rates(p, modes, law, np.asarray(walls, dtype=float), realisation=law.realisation))
    return out


def required_walls(problem: Problem, per_decade: int = 4) -> np.ndarray:
    """A log grid over ``runtime.wall_stiffness`` [N/m], ``per_decade`` walls a decade, ends included."""
    lo, hi = problem.runtime.wall_stiffness
    n = max(2, int(math.ceil(math.log10(hi / lo) * per_decade)) + 1) if hi > lo else 1
    return np.geomspace(lo, hi, n)


def sampled_holds(problem: Problem, plant: Plant, design: StockDesign) -> bool:
    """Whether the judge finds ``runtime.wall_stiffness`` held."""
    return bool(check_required_walls(plant, design, problem.runtime).required_holds)


def worst_walls(problem: Problem, plant: Plant, design: StockDesign, keep: int = 4) -> np.ndarray:
    """The walls [N/m] of a dense scan over the requirement where the decay is worst."""
    scan = required_walls(problem, 40)
    sig = walls_decay(problem, plant, design, scan)
    return np.sort(scan[np.argsort(-sig)[:keep]])


def feasible_start(problem: Problem, plant: Plant, design_at, y0: np.ndarray, box) -> np.ndarray:
    """From ``y0`` (log variables), Nelder-Mead on the worst decay over the required walls until it is below
    ``SIGMA_MIN``."""
    from scipy.optimize import minimize

    walls = required_walls(problem, 8)
    tol = sigma_tolerance(problem.runtime.sample_time)
    lo, hi = box

    def worst(y):
        yc = np.clip(y, lo, hi)
        return float(np.max(walls_decay(problem, plant, design_at(yc), walls))) + 1e3 * float(np.sum((y - yc) ** 2))

    res = minimize(
        worst,
        y0,
        method="Nelder-Mead",
        callback=None,
        options={"xatol": 1e-4, "fatol": 1e-6, "maxfev": 800, "initial_simplex": _simplex(y0, lo, hi)},
    )
    y = np.clip(res.x, lo, hi)
    return y if worst(y) < min(SIGMA_MIN, -tol) else y0


def _simplex(y0, lo, hi):
    pts = [np.asarray(y0, dtype=float)]
    for i in range(len(y0)):
        step = np.zeros(len(y0))
        step[i] = 0.5 if y0[i] + 0.5 <= hi[i] else -0.5
        pts.append(np.clip(y0 + step, lo, hi) if hi[i] > lo[i] else y0 + step * 0)
    return np.array(pts)
