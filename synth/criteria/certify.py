"""Certificates of a design, over all frequencies ``w > 0`` [rad/s].

- stability of ``T`` from the roots of its (unreduced) denominator;
- the exact negative-real-axis crossing test of docs/theory.md section 3 (roots of a
  polynomial, no grid), and the wall-stiffness intervals that are unstable;
- the (3.55) ratio over all ``w``: a dense log grid reaching three decades past
  every pole and zero of the model, a bounded refinement around every peak, and
  the limits ``w -> 0`` and ``w -> inf`` from leading coefficients;
- passivity of the contact (contact stable with any passive environment):
  ``Im T(jw) <= 0`` for every ``w > 0``, from the sign of the odd polynomial
  ``Im N(jw) D(-jw)`` between its positive real roots (no grid);
- realisability of the controller's blocks from their poles: ``Q`` stable and
  biproper, ``Q^-1`` stable (Q minimum-phase), ``G_f`` (position scheme) or the
  force feed-forward ``(m/m_d)/Q - 1`` (force scheme) stable, and the force path
  ``H`` as it runs (:mod:`synth.model.law`) stable.

This module shares the model equations with the optimiser but none of its
constraint code.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from synth.model.design import Design
from synth.model.loop import (
    CertificatePolys,
    certificate_polys,
    frequency_data,
    mass_groups,
    ratio,
)
from synth.model.plant import Plant
from synth.model.stock_law import StockDesign
from synth.problem.kinds import Scheme

__all__ = [
    "BlockCheck",
    "block_checks",
    "Crossing",
    "ScenarioCertificate",
    "RatioCertificate",
    "Certificate",
    "certify",
    "crossings",
    "unstable_walls",
    "ratio_certificate",
    "c_axis_frequencies",
    "is_stable",
    "PassivityCheck",
    "passivity",
]

_STABILITY_TOL = 1e-9


@dataclass(frozen=True)
class Crossing:
    """A crossing of the negative real axis by ``T(j w)`` at ``w`` [rad/s], ``T = value`` [m/N]."""

    w: float
    value: float

    @property
    def wall_stiffness(self) -> float:
        """Wall stiffness ``k_e = -1/T`` [N/m] at which a closed-loop pole sits at ``j w``."""
        return -1.0 / self.value


@dataclass(frozen=True)
class PassivityCheck:
    """Where ``Im T(jw) > 0`` for one base model, found exactly (no grid).

    ``violations`` are the frequency intervals [rad/s] on which ``Im T > 0``
    (an upper end ``inf`` when it stays positive); ``worst`` the largest
    ``Im T/|T|`` found at the test points (one per interval between roots) and
    ``at_frequency`` [rad/s] where.
    """

    violations: tuple[tuple[float, float], ...]
    worst: float
    at_frequency: float
    roots: int

    @property
    def passive(self) -> bool:
        """``Im T(jw) <= 0`` for every ``w > 0``."""
        return not self.violations


@dataclass(frozen=True)
class ScenarioCertificate:
    """Exact results for one base scenario (``passivity``: the passive-environment test)."""

    stable: bool
    max_pole_real: float
    crossings: tuple[Crossing, ...]
    unstable_walls: tuple[tuple[float, float], ...]
    passivity: PassivityCheck | None = None


@dataclass(frozen=True)
class RatioCertificate:
    """Worst (3.55) ratio over all ``w > 0`` and how it was established."""

    max_ratio: float
    at_frequency: float
    limit_low: float
    limit_high: float
    checked_range: tuple[float, float]
    points: int
    peaks_refined: int
    settled: bool
    violations: tuple[tuple[float, float], ...]

    @property
    def holds(self) -> bool:
        """True when the ratio stays below 1 at every frequency, tails included."""
        return self.settled and self.max_ratio < 1.0 and self.limit_high < 1.0 and self.limit_low < 1.0

    @property
    def method(self) -> str:
        """Plain statement of how the worst ratio was found."""
        lo, hi = self.checked_range
        return (
            f"dense log grid of {self.points} points over [{lo:.3g}, {hi:.3g}] rad/s (three decades past every "
            f"pole and zero), {self.peaks_refined} peaks refined by bounded search; limits from leading "
            f"coefficients: {self.limit_low:.4g} as w->0, {self.limit_high:.4g} as w->inf"
            + ("" if self.settled else "; the ratio had NOT settled to its limits at the ends of the range")
        )


@dataclass(frozen=True)
class BlockCheck:
    """Stability of one block of the controller from the roots of its denominator.

    ``name`` is ``Q``, ``Q^-1``, ``G_f``, ``force feed-forward`` or ``H``;
    ``max_pole_real`` [1/s] is the largest real part of its poles (``-inf``
    for a static block); ``proper`` says the numerator degree does not exceed
    the denominator's (for ``Q``: both degrees are equal, Q biproper).
    """

    name: str
    stable: bool
    max_pole_real: float
    proper: bool

    @property
    def holds(self) -> bool:
        return self.stable and self.proper


@dataclass(frozen=True)
class Certificate:
    """Everything proven about a design on a problem."""

    scenarios: tuple[ScenarioCertificate, ...]
    ratio: RatioCertificate
    notes: tuple[str, ...] = field(default=())
    blocks: tuple[BlockCheck, ...] = field(default=())

    @property
    def stable(self) -> bool:
        return all(s.stable for s in self.scenarios)

    @property
    def no_crossing(self) -> bool:
        return all(not s.crossings for s in self.scenarios)

    @property
    def passive(self) -> bool:
        """``T`` stable and ``Im T(jw) <= 0`` for all ``w > 0`` in every scenario: contact stable with any passive
        environment.
        """
        return self.stable and all(s.passivity is not None and s.passivity.passive for s in self.scenarios)

    @property
    def realisable(self) -> bool:
        """Every controller block is stable and proper (``Q`` biproper)."""
        return all(b.holds for b in self.blocks)

    @property
    def holds(self) -> bool:
        """Stable, no crossing in any scenario, realisable blocks, and (3.55) over all frequencies."""
        return self.stable and self.no_crossing and self.realisable and self.ratio.holds

    def statement(self, *, ratio_required: bool = True) -> list[str]:
        """Plain statement of what was proven and how, one line per claim.

        ``ratio_required=False`` (the problem does not require (3.55), :mod:`synth.criteria.registry`)
        states the (3.55) result as information only.
        """
        out = []
        n = len(self.scenarios)
        for i, sc in enumerate(self.scenarios):
            who = f"scenario {i}" if n > 1 else "the base model"
            if sc.stable:
                out.append(
                    f"{who}: T is stable (largest pole real part {sc.max_pole_real:.4g} 1/s, roots of its unreduced "
                    "denominator)"
                )
            else:
                out.append(f"{who}: T is NOT stable (a pole with real part {sc.max_pole_real:.4g} 1/s)")
            if not sc.stable:
                continue
            if not sc.crossings:
                out.append(
                    f"{who}: T(jw) never crosses the negative real axis for w > 0 (exact: no positive real root of "
                    f"Im N(jw)D(-jw) with Re T < 0), so contact is stable against every wall k_e > 0"
                )
            else:
                xs = ", ".join(f"{c.w:.4g} rad/s (T = {c.value:.4g} m/N)" for c in sc.crossings)
                walls = (
                    ", ".join(
                        f"[{lo:.4g}, {'inf' if not np.isfinite(hi) else f'{hi:.4g}'}]" for lo, hi in sc.unstable_walls
                    )
                    or "none"
                )
                out.append(
                    f"{who}: T(jw) crosses the negative real axis at {xs}; contact is unstable for walls {walls} N/m "
                    "(roots of D + k_e N) and stable otherwise"
                )
        for i, sc in enumerate(self.scenarios):
            pv = sc.passivity
            if pv is None or not sc.stable:
                continue
            who = f"scenario {i}" if n > 1 else "the base model"
            if pv.passive:
                out.append(
                    f"{who}: Im T(jw) <= 0 for every w > 0 (exact: the sign of Im N(jw)D(-jw) on each of the intervals "
                    f"between its {pv.roots} positive real roots), so contact is stable with any passive environment"
                )
            else:
                out.append(
                    f"{who}: Im T(jw) > 0 on "
                    + ", ".join(f"[{lo:.4g}, {hi:.4g}]" for lo, hi in pv.violations)
                    + " rad/s: some passive environment destabilises the contact"
                )
        for b in self.blocks:
            what = "stable" if b.stable else f"NOT stable (pole real part {b.max_pole_real:.4g} 1/s)"
            if b.name == "Q":
                extra = ", biproper" if b.proper else ", NOT biproper"
            else:
                extra = "" if b.proper else ", NOT proper"
            out.append(f"block {b.name}: {what}{extra}")
        r = self.ratio
        tag = "" if ratio_required else " (information only: phase known)"
        if r.holds:
            out.append(
                f"(3.55) holds for every w > 0{tag}: worst ratio {r.max_ratio:.6g} at {r.at_frequency:.6g} rad/s; "
                f"{r.method}"
            )
        else:
            out.append(
                f"(3.55) is NOT proven{tag}: worst ratio {r.max_ratio:.6g} at {r.at_frequency:.6g} rad/s; {r.method}"
            )
        return out

    def failures(self) -> list[str]:
        """One line per condition that fails, naming the frequency band."""
        out = []
        for b in self.blocks:
            if not b.stable:
                out.append(f"realisability: block {b.name} has a pole with real part {b.max_pole_real:.3g} 1/s")
            if not b.proper:
                out.append(f"realisability: block {b.name} is not {'biproper' if b.name == 'Q' else 'proper'}")
        for i, sc in enumerate(self.scenarios):
            if not sc.stable:
                out.append(f"stability: T of scenario {i} has a pole with real part {sc.max_pole_real:.3g} 1/s")
            for cr in sc.crossings:
                out.append(
                    f"no-crossing: T of scenario {i} crosses the negative real axis at {cr.w:.4g} rad/s "
                    f"(T = {cr.value:.3g} m/N, wall {cr.wall_stiffness:.3g} N/m)"
                )
            pv = sc.passivity
            if pv is not None and not pv.passive:
                where = ", ".join(
                    f"[{lo:.4g}, {'inf' if not np.isfinite(hi) else f'{hi:.4g}'}]" for lo, hi in pv.violations
                )
                out.append(
                    f"passivity: Im T of scenario {i} > 0 on {where} rad/s (largest Im T/|T| {pv.worst:.3g} at "
                    f"{pv.at_frequency:.4g} rad/s): not stable with every passive environment"
                )
        r = self.ratio
        for lo, hi in r.violations:
            out.append(
                f"(3.55): ratio >= 1 on [{lo:.4g}, {hi:.4g}] rad/s (worst {r.max_ratio:.4g} at {r.at_frequency:.4g} "
                "rad/s)"
            )
        if r.limit_high >= 1.0:
            out.append(f"(3.55): ratio tends to {r.limit_high:.4g} >= 1 as w -> inf")
        if r.limit_low >= 1.0:
            out.append(f"(3.55): ratio tends to {r.limit_low:.4g} >= 1 as w -> 0")
        if not r.settled:
            out.append("(3.55): ratio not settled at the ends of the checked range; tails unproven")
        return out


def is_stable(den: np.ndarray) -> tuple[bool, float]:
    """Whether all roots of ``den`` lie in the open left half-plane, and the largest real part [1/s]."""
    roots = np.roots(den)
    if roots.size == 0:
        return True, -np.inf
    worst = float(np.max(roots.real))
    scale = max(1.0, float(np.max(np.abs(roots))))
    return worst < -_STABILITY_TOL * scale, worst


def _scaled(p: np.ndarray, w0: float) -> np.ndarray:
    """Coefficients of ``p(w0 * x)`` (descending), normalised to unit max magnitude."""
    deg = p.size - 1
    q = p * w0 ** np.arange(deg, -1, -1)
    return q / np.max(np.abs(q))


def c_axis_frequencies(plant: Plant, c: tuple) -> np.ndarray:
    """Frequencies [rad/s] where ``c(jw) = A Q`` meets the real axis, or passes near it.

    ``d(c)`` vanishes where ``c`` is real and positive, so the (3.55) ratio has a
    spike there that a grid can step over. ``Im c(jw)`` has the sign of
    ``Im N_c(jw) N_d(-jw)`` (``c = N_c/N_d``); the positive real roots of that
    polynomial are where ``c`` is real, and its complex roots near the positive real
    axis are near misses. Returned: the real parts of the roots with positive real
    part and an imaginary part below 5 % of their magnitude. ``c``: :func:`synth.model.loop.c_polys` of the
    design on ``plant``.
    """
    cn, cd = c
    cn, cd = np.trim_zeros(cn, "f"), np.trim_zeros(cd, "f")
    w0 = plant.first_mode
    im_poly = _im_of_product(cn, cd, w0)
    nz = np.flatnonzero(im_poly)
    im_poly = im_poly[: nz[-1] + 1] if nz.size else im_poly  # divide out the remaining roots at w = 0
    if im_poly.size <= 1:
        return np.zeros(0)
    r = np.roots(im_poly)
    near = (r.real > 0) & (np.abs(r.imag) <= 0.05 * np.abs(r))
    return np.unique(r.real[near] * w0)


def _characteristic_frequencies(polys: CertificatePolys) -> np.ndarray:
    mags: list[float] = []
    for (num, den), (nb, db) in zip(polys.admittance, polys.base):
        for p in (num, den, nb, db):
            r = np.roots(p) if p.size > 1 else np.array([])
            mags.extend(np.abs(r[np.abs(r) > 0]))
    nq, dq = polys.q
    for p in (nq, dq):
        if p.size > 1:
            mags.extend(np.abs(np.roots(p)))
    values = np.asarray(mags, dtype=float)
    return values[np.isfinite(values) & (values > 0)]


def crossings(plant: Plant, modes: np.ndarray, design: Design, t_polys: tuple) -> tuple[Crossing, ...]:
    """All crossings of the negative real axis by ``T(j w)``, ``w > 0``, found exactly.

    ``T(jw)`` is real where ``Im N(jw) D(-jw) = 0``: the positive roots of an even
    polynomial in ``w`` (after dividing by ``w``), formed in scaled frequency.
    Each root is polished on the closed-form ``T``; those with ``Re T < 0`` and a
    sign change of ``Im T`` are crossings. ``t_polys``: :func:`synth.model.loop.admittance_polys`
    of this model.
    """
    im_poly, w0 = _im_polynomial(plant, t_polys)
    if im_poly.size <= 1:
        return ()
    roots = np.roots(im_poly)
    cand = sorted({float(r.real) for r in roots if r.real > 0 and abs(r.imag) <= 1e-6 * abs(r)})
    out = []

    def im_t(x):
        t = _t_at(plant, modes, design, np.array([x * w0]))
        return float(t.imag[0])

    for x in cand:
        # polish: bracket the sign change of Im T around the polynomial root
        lo, hi = x * (1 - 1e-6), x * (1 + 1e-6)
        a, b = im_t(lo), im_t(hi)
        if a == 0.0 or b == 0.0 or np.sign(a) != np.sign(b):
            from scipy.optimize import brentq

            xr = brentq(im_t, lo, hi, xtol=1e-15 * x, rtol=4 * np.finfo(float).eps) if a * b < 0 else x
        else:
            continue  # a tangency: Im T does not change sign, the plot touches but does not cross
        t = _t_at(plant, modes, design, np.array([xr * w0]))[0]
        if t.real < 0:
            out.append(Crossing(float(xr * w0), float(t.real)))
    return tuple(out)


def _im_polynomial(plant: Plant, t_polys: tuple) -> tuple[np.ndarray, float]:
    """``Im N(jx w0) D(-jx w0) / x`` as a polynomial in scaled frequency ``x = w/w0`` (descending), and
    ``w0`` [rad/s].
    """
    num, den = t_polys
    w0 = plant.first_mode
    return _im_of_product(num, den, w0), w0


def _im_of_product(num: np.ndarray, den: np.ndarray, w0: float) -> np.ndarray:
    """``Im N(jx w0) D(-jx w0) / x`` as a polynomial in scaled frequency ``x = w/w0`` (descending).

    Its sign is that of ``Im N(jw)/D(jw)``; its positive real roots are where that ratio is real.
    """
    ns, ds = _scaled(num, w0), _scaled(den, w0)
    dm = ds * (-1.0) ** (np.arange(ds.size - 1, -1, -1))  # D(-x)
    m = np.polymul(ns, dm)  # M(x) = N(x) D(-x), descending
    powers = np.arange(m.size - 1, -1, -1)
    # Im M(j w) = sum over odd k of M_k w^k (-1)^((k-1)/2); as a polynomial in w (descending)
    im_poly = np.where(powers % 2 == 1, m * (-1.0) ** ((powers - 1) // 2), 0.0)
    return np.trim_zeros(im_poly[:-1], "f")  # divided by w (its constant term is zero)


def passivity(plant: Plant, modes: np.ndarray, design: Design, t_polys: tuple) -> PassivityCheck:
    """Where ``Im T(jw) > 0`` for ``w > 0`` [rad/s], exactly: no grid.

    ``Im T(jw) = Im(N(jw) D(-jw)) / |D(jw)|^2`` has the sign of the odd
    polynomial ``Im N(jw) D(-jw)``, so its sign is constant between consecutive
    positive real roots of that polynomial. Every positive real part of a root
    (real or nearly real: extra split points cost nothing and guard against a
    double root split into a complex pair) splits ``(0, inf)``; on each piece the
    sign is read at its geometric midpoint (beyond the ends: a decade out) from
    the closed-form ``T``. Pieces with ``Im T > 0`` are reported, adjacent ones merged.
    ``t_polys``: :func:`synth.model.loop.admittance_polys` of this model.
    """
    im_poly, w0 = _im_polynomial(plant, t_polys)
    if im_poly.size <= 1:
        splits = np.zeros(0)
    else:
        r = np.roots(im_poly)
        splits = np.unique(
            np.concatenate([r.real[r.real > 0], np.abs(r[(r.real > 0) & (np.abs(r.imag) <= 1e-3 * np.abs(r))])])
        )
        splits = splits[splits > 1e-9]  # roots at w = 0 (Im T vanishes there) split nothing
    edges = np.r_[0.0, splits, np.inf]
    if splits.size:
        tests = np.r_[splits[0] / 10.0, np.sqrt(splits[:-1] * splits[1:]), splits[-1] * 10.0]
    else:
        tests = np.array([1.0])
    t = _t_at(plant, modes, design, tests * w0)
    rel = t.imag / np.maximum(np.abs(t), np.finfo(float).tiny)
    bad: list[tuple[float, float]] = []
    for lo, hi, v in zip(edges[:-1], edges[1:], rel):
        if v > 0.0:
            if bad and bad[-1][1] == lo * w0:
                bad[-1] = (bad[-1][0], float(hi * w0))
            else:
                bad.append((float(lo * w0), float(hi * w0)))
    k = int(np.argmax(rel))
    n_real = (
        int(np.sum((np.abs(np.roots(im_poly).imag) <= 1e-6 * np.abs(np.roots(im_poly))) & (np.roots(im_poly).real > 0)))
        if im_poly.size > 1
        else 0
    )
    return PassivityCheck(tuple(bad), float(rel[k]), float(tests[k] * w0), n_real)


def _t_at(plant: Plant, modes: np.ndarray, design: Design, w: np.ndarray) -> np.ndarray:
    single = replace(plant, modes=(modes,))
    return frequency_data(single, design, w).T[0]


def unstable_walls(cross: tuple[Crossing, ...], t_polys: tuple) -> tuple[tuple[float, float], ...]:
    """Intervals of wall stiffness ``k_e`` [N/m] for which ``D + k_e N`` has a root in the right half-plane.

    The boundaries are the crossing stiffnesses; each interval between them is
    tested at its geometric midpoint from the roots of ``D + k_e N`` (``t_polys``: ``(N, D)``,
    :func:`synth.model.loop.admittance_polys`).
    """
    num, den = t_polys
    edges = sorted({c.wall_stiffness for c in cross if c.wall_stiffness > 0})
    bounds = [0.0, *edges, np.inf]
    out: list[tuple[float, float]] = []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        if lo == 0.0:
            k = hi / 10.0 if np.isfinite(hi) else 1.0
        elif not np.isfinite(hi):
            k = lo * 10.0
        else:
            k = float(np.sqrt(lo * hi))
        if not is_stable(np.polyadd(den, k * num))[0]:
            if out and out[-1][1] == lo:
                out[-1] = (out[-1][0], hi)
            else:
                out.append((lo, hi))
    return tuple(out)


def _tail_limits(plant: Plant, design: Design, polys: CertificatePolys) -> tuple[float, float]:
    """Limits of the (3.55) ratio as ``w -> 0`` and ``w -> inf`` from leading coefficients."""
    # c = A Q = (m_d s^2 + b_d s + k_d) nq / (m s^2 dq) = c0 + c1/s + ...
    cn, cd = polys.c
    c0 = cn[0] / cd[0]
    c1 = (cn[1] - c0 * cd[1]) / cd[0]
    lim_hi = 0.0
    lim_lo = 0.0
    for dn, dd in polys.delta:
        rel = dd.size - dn.size  # delta ~ (dn0/dd0) / s^rel
        if rel >= 1 and (plant.general or isinstance(design, StockDesign)) and abs(c0 - 1.0) <= 1e-12:
            # a force filter (or the stock law, c - 1 ~ kd/(m s)): c -> 1 like 1/s, so d(c) -> 1 while delta -> 0
            lim = 0.0
        elif rel == 1:
            d1 = abs(dn[0] / dd[0])
            lim = np.inf if c1 == 0 or c0 == 1 else plant.gamma * d1 * abs(1 - c0) / abs(c1)
        elif rel > 1:
            lim = 0.0
        else:
            lim = np.inf
        lim_hi = max(lim_hi, lim)
        delta0 = abs(dn[-1] / dd[-1]) if dd[-1] != 0 else np.inf
        lim_lo = max(lim_lo, plant.gamma * delta0)
    return float(lim_lo), float(lim_hi)


def ratio_certificate(
    plant: Plant,
    design: Design,
    *,
    w_min: float,
    w_max: float,
    points_per_decade: int = 400,
    polys: CertificatePolys,
) -> RatioCertificate:
    """Worst (3.55) ratio over all ``w > 0`` [rad/s], with its frequency and how it was established.

    Parameters
    ----------
    w_min, w_max : float
        The design grid's range [rad/s]; the check always reaches beyond it.
    points_per_decade : int
        Density of the dense log grid before refinement.
    polys : CertificatePolys
        :func:`synth.model.loop.certificate_polys` of ``design`` on ``plant``.
    """
    from scipy.optimize import minimize_scalar  # heavy library: imported where it is used

    char = _characteristic_frequencies(polys)
    lo = min(w_min, char.min() if char.size else w_min) / 1e3
    hi = max(w_max, char.max() if char.size else w_max) * 1e3
    n = int(np.ceil(np.log10(hi / lo) * points_per_decade)) + 1
    w = np.logspace(np.log10(lo), np.log10(hi), n)
    r = ratio(plant, design, w)
    # local maxima of the sampled ratio, refined between neighbours on log w
    interior = np.flatnonzero((r[1:-1] >= r[:-2]) & (r[1:-1] >= r[2:])) + 1
    best_w, best_r = float(w[np.argmax(r)]), float(np.max(r))
    peaks = 0
    for i in interior:
        if r[i] < 0.5 * best_r and r[i] < 0.5:
            continue
        peaks += 1
        found = minimize_scalar(
            lambda lw: -float(ratio(plant, design, np.array([np.exp(lw)]))[0]),
            bounds=(np.log(w[i - 1]), np.log(w[i + 1])),
            method="bounded",
            options={"xatol": 1e-10},
        )
        x, fun = found.x, found.fun
        val = -float(fun)
        if val > best_r:
            best_r, best_w = val, float(np.exp(x))
    # d(c) = 0 where c is real and positive: spikes of the ratio narrower than any grid
    spikes = []
    for wc in c_axis_frequencies(plant, polys.c):
        if not lo <= wc <= hi:
            continue
        wl = np.exp(np.log(wc) + np.linspace(-1e-3, 1e-3, 201))
        rl = ratio(plant, design, np.r_[wc, wl])
        k = int(np.argmax(rl))
        val, at = float(rl[k]), float(np.r_[wc, wl][k])
        peaks += 1
        if val >= 1.0:
            spikes.append((at, at))
        if val > best_r:
            best_r, best_w = val, at
    lim_lo, lim_hi = _tail_limits(plant, design, polys)
    settle = lambda v, lim: abs(v - lim) <= 1e-2 * max(lim, 1e-3) + 1e-6  # noqa: E731
    high = settle(r[-1], lim_hi)
    if not high and isinstance(design, StockDesign) and lim_hi == 0.0:
        # the stock law's ratio falls like 1/w (delta ~ kd G_b s, c - 1 ~ kd/(m s)): settled once it falls
        # monotonically, far below 1
        high = r[-1] <= 1e-3 and bool(np.all(np.diff(r[-points_per_decade:]) <= 0.0))
    settled = high and settle(r[0], lim_lo)
    viol = _violations(w, r, best_w, best_r, spikes)
    return RatioCertificate(
        best_r, best_w, lim_lo, lim_hi, (float(lo), float(hi)), n, peaks, bool(settled), tuple(viol)
    )


def _violations(w: np.ndarray, r: np.ndarray, best_w: float, best_r: float, spikes: list) -> list:
    """The frequency intervals [rad/s] where the (3.55) ratio ``r`` on ``w`` is >= 1, the spikes merged into them."""
    bad = r >= 1.0
    viol = []
    if bad.any():
        edges = np.flatnonzero(np.diff(np.concatenate(([0], bad.astype(int), [0]))))
        viol = [(float(w[a]), float(w[b - 1])) for a, b in zip(edges[::2], edges[1::2])]
    elif best_r >= 1.0 and not spikes:
        viol = [(best_w, best_w)]
    for sp, _ in sorted(spikes):
        if any(a * (1 - 1e-2) <= sp <= b * (1 + 1e-2) for a, b in viol):
            viol = [(min(a, sp), max(b, sp)) if a * (1 - 1e-2) <= sp <= b * (1 + 1e-2) else (a, b) for a, b in viol]
        else:
            viol.append((sp, sp))
    return sorted(viol)


def block_checks(design: Design, polys: CertificatePolys) -> tuple[BlockCheck, ...]:
    """Stability (and properness) of ``Q``, ``Q^-1``, ``G_f`` or the force feed-forward, and ``H``.

    A stock design (:class:`synth.model.stock_law.StockDesign`) has two blocks instead: the
    smoothing's equivalent ``F_f = 1/(tau s + 1)`` and the admittance ``1/(M s^2 + D s + K)``.
    ``polys``: :func:`synth.model.loop.certificate_polys` of ``design``.
    """
    if isinstance(design, StockDesign):
        ff = np.array([design.tau, 1.0]) if design.tau > 0 else np.array([1.0])
        return (
            BlockCheck("F_f", *is_stable(ff), True),
            BlockCheck("1/Z", *is_stable(np.array([design.mass, design.damping, design.stiffness])), True),
        )
    if polys.prefilter is None or polys.force_path is None:
        raise ValueError("block_checks: the polynomials were made for a stock design, not for this design's law")
    nq, dq = polys.q
    nq, dq = np.trim_zeros(nq, "f"), np.trim_zeros(dq, "f")
    out = [
        BlockCheck("Q", *is_stable(dq), nq.size == dq.size),
        BlockCheck("Q^-1", *is_stable(nq), nq.size == dq.size),
    ]
    pn, pd = polys.prefilter
    out.append(
        BlockCheck(
            "G_f" if design.scheme == Scheme.POSITION else "force feed-forward",
            *is_stable(pd),
            np.trim_zeros(pn, "f").size <= np.trim_zeros(pd, "f").size,
        )
    )
    hn, hd = polys.force_path
    out.append(BlockCheck("H", *is_stable(hd), np.trim_zeros(hn, "f").size <= np.trim_zeros(hd, "f").size))
    return tuple(out)


def certify(plant: Plant, design: Design, *, w_min: float, w_max: float, points_per_decade: int = 400) -> Certificate:
    """Run every exact and dense check on ``design``; see the module docstring.

    With several mass models (:attr:`synth.model.plant.Plant.mass_models`: an arm's
    poses, a mass range) each is certified with every base model and the results
    joined: scenarios mass pair outermost, the worst (3.55) ratio, every block at every law mass.
    """
    if plant.mass_models:
        parts = [
            certify(p, d, w_min=w_min, w_max=w_max, points_per_decade=points_per_decade)
            for p, d in mass_groups(plant, design)
        ]
        return _joined(parts)
    scen = []
    polys = certificate_polys(plant, design)  # every polynomial of the model, fetched once
    for modes, t_polys in zip(plant.modes, polys.admittance):
        stable, worst = is_stable(t_polys[1])
        cr = crossings(plant, modes, design, t_polys)
        walls = unstable_walls(cr, t_polys) if stable else ((0.0, float("inf")),)
        scen.append(ScenarioCertificate(stable, worst, cr, walls, passivity(plant, modes, design, t_polys)))
    rc = ratio_certificate(plant, design, w_min=w_min, w_max=w_max, points_per_decade=points_per_decade, polys=polys)
    return Certificate(tuple(scen), rc, blocks=block_checks(design, polys))


def _joined(parts: list[Certificate]) -> Certificate:
    """One certificate of several mass models: all their scenarios, the worst ratio, each block at its
    worst law mass.
    """
    ratio_ = max((c.ratio for c in parts), key=lambda r: (not r.holds, max(r.max_ratio, r.limit_low, r.limit_high)))
    blocks = []
    for i in range(len(parts[0].blocks)):
        same = [c.blocks[i] for c in parts]
        blocks.append(max(same, key=lambda x: (not x.holds, x.max_pole_real)))
    notes = tuple(dict.fromkeys(n for c in parts for n in c.notes))
    return Certificate(tuple(sc for c in parts for sc in c.scenarios), ratio_, notes, tuple(blocks))
