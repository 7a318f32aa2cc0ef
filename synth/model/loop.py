"""The one-DOF contact model of a manipulator on a flexible base (docs/theory.md sections 1-4).

Notation (the seed's): ``m`` manipulator mass, ``Z_d = m_d s^2 + K``,
``K = b_d s + k_d``, ``G_d = 1/Z_d``, base compliance ``G_b = sum 1/(m_i s^2 + b_i s + k_i)``,
servo ``G_s = kd s + kp``, filter ``Q``. The contact admittance is

    T = X/F_e = (1/(m s^2)) (1 + delta)/(c + delta),   c = A Q,
    delta = B A Q G_b (position scheme) or K Q G_b (force scheme).

Frequencies are in rad/s; arrays of frequency responses are shaped
``(scenario, frequency)``. The frequency-response functions take the Laplace
variable as a :class:`synth.model.cplx.Cplx`, so the same equations run on NumPy
arrays and on CasADi expressions.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from synth.model.cplx import Cplx, jw
from synth.model.design import Design
from synth.model.plant import Plant, box_models, plant_of, servo_gains
from synth.model.stock_law import StockDesign, stock_c_delta, stock_polys
from synth.problem.kinds import Scheme

__all__ = [
    "Design",
    "Plant",
    "plant_of",
    "poly_eval",
    "poly_text",
    "filter_response",
    "cascade_response",
    "base_response",
    "c_and_delta",
    "first_model_c",
    "general_error_factors",
    "general_error_abs2",
    "delta_over_c",
    "c_polys",
    "delta_polys",
    "base_polys",
    "box_models",
    "servo_gains",
    "Terms",
    "terms",
    "model_designs",
    "mass_groups",
    "combine",
    "fidelity_error",
    "error_factors",
    "fidelity_error_abs2",
    "admittance",
    "admittance_from_blocks",
    "phase_radius",
    "ratio",
    "frequency_data",
    "admittance_polys",
    "CertificatePolys",
    "certificate_polys",
    "filter_polys",
    "prefilter_polys",
    "force_path_polys",
    "feedback_polys",
    "general_polys",
]


def poly_eval(coeffs, s: Cplx) -> Cplx:
    """Evaluate a polynomial (descending coefficients, numbers or CasADi) at ``s`` by Horner's rule."""
    out = Cplx.lift(coeffs[0]) * 1.0
    for c in coeffs[1:]:
        out = out * s + c
    return out


def poly_text(p) -> str:
    """``0.001 s + 1`` for ``(0.001, 1)``: a polynomial in descending powers of s, 6 significant digits."""
    out = []
    deg = len(p) - 1
    for i, c in enumerate(p):
        k = deg - i
        power = f" s^{k}" if k > 1 else " s" if k == 1 else ""
        out.append(f"{float(c):.6g}{power}")
    return " + ".join(out).replace("+ -", "- ")


def filter_response(sections, s: Cplx) -> Cplx:
    """Frequency response of a cascade of sections ``(num, den)`` at ``s``."""
    out = Cplx(1.0 + 0.0 * s.im, 0.0 * s.im)
    for num, den in sections:
        out = out * (poly_eval(num, s) / poly_eval(den, s))
    return out


def cascade_response(sections, w: np.ndarray, rows: int) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the cascade ``sections`` at ``s = j w`` [rad/s], complex arrays (candidate,
    frequency).

    The coefficients of each section are numbers or columns of ``rows`` candidates (one candidate a row); a cascade of
    no section is 1.
    """
    s = 1j * w[None, :]
    n: np.ndarray | None = None
    d: np.ndarray | None = None
    for num, den in sections:
        pn, pd = _horner(num, s), _horner(den, s)
        n, d = (pn, pd) if n is None or d is None else (n * pn, d * pd)
    if n is None or d is None:
        n = d = np.ones((rows, w.size), dtype=complex)
    return np.broadcast_to(n, (rows, w.size)), np.broadcast_to(d, (rows, w.size))


def _horner(coeffs, s: np.ndarray) -> np.ndarray:
    """A polynomial (descending coefficients, numbers or candidate columns) at complex ``s`` by Horner's rule.

    The NumPy complex form of :func:`poly_eval` (which works on :class:`~synth.model.cplx.Cplx` pairs for CasADi): a
    dozen times faster over all candidates than the pair form or :func:`numpy.polyval` on stacked columns.
    """
    if len(coeffs) == 1:
        return coeffs[0] + 0.0 * s
    out = coeffs[0] * s + coeffs[1]
    for c in coeffs[2:]:
        out = out * s + c
    return out


def base_response(modes: np.ndarray, s: Cplx) -> Cplx:
    """Base compliance ``G_b(s) = sum_i 1/(m_i s^2 + b_i s + k_i)`` [m/N]."""
    out = Cplx(0.0 * s.im, 0.0 * s.im)
    for mb, bb, kb in modes:
        out = out + 1.0 / poly_eval((mb, bb, kb), s)
    return out


@dataclass(frozen=True)
class Terms:
    """The design-independent factors of the model at ``s = j w`` for one base model.

    ``s`` the Laplace variable, ``k = K(s)``, ``zd = Z_d(s)``, ``ms2 = m s^2``,
    ``a = A(s) = Z_d/(m s^2)``, ``gb = G_b(s)``; all :class:`Cplx`.
    """

    s: Cplx
    k: Cplx
    zd: Cplx
    ms2: Cplx
    a: Cplx
    gb: Cplx
    #: the general loop (:attr:`Plant.general`): the force filter's ``L(s)``, the plant's ``m_p s^2`` and ``m/m_d`` of
    #: the law; None in the nominal loop
    lag: Cplx | None = None
    ms2p: Cplx | None = None
    ratio: object = None

    def to_complex(self) -> "Terms":
        """The same terms with every :class:`Cplx` field as a complex NumPy array (NumPy's complex arithmetic then runs
        the model's functions on them, over many candidates at once)."""
        return replace(
            self,
            **{
                f.name: getattr(self, f.name).to_complex()
                for f in fields(self)
                if isinstance(getattr(self, f.name), Cplx)
            },
        )


def mass_groups(plant: Plant, design: Design) -> list[tuple[Plant, Design]]:
    """One ``(plant, design)`` a mass pair of ``plant``, each with every base model and the law as it runs at that mass.

    A plant without :attr:`Plant.mass_models` is its own one group. When the law
    follows the mass its servo gains scale with the pair's law mass (:meth:`Plant.gain_scale`).
    """
    if not plant.mass_models:
        return [(plant, design)]
    return [(plant.at_masses(law, mp), design.scaled_gains(plant.gain_scale(law))) for law, mp in plant.mass_models]


def model_designs(plant: Plant, design: Design) -> list[tuple[Plant, np.ndarray, Design]]:
    """Every design model of ``plant`` (:meth:`Plant.models`) with ``design`` as its law runs there.

    When the law follows the mass (``manipulator.law_mass: pose``) its servo gains
    scale with that model's law mass (:meth:`Plant.gain_scale`).
    """
    return [(p, modes, design.scaled_gains(plant.gain_scale(p.m))) for p, modes in plant.models()]


def terms(plant: Plant, modes, s: Cplx, *, general: bool | None = None) -> Terms:
    """Evaluate the design-independent factors at ``s`` (see :class:`Terms`).

    ``ms2`` is the law's ``m s^2``; ``a = Z_d/(m_p s^2)`` uses the plant's mass.
    ``general`` asks for the general loop's factors even where the plant's own are
    nominal (one model among others that are general); default :attr:`Plant.general`.
    """
    s2 = s * s
    k = plant.bd * s + plant.kd
    zd = plant.md * s2 + k
    ms2 = plant.m * s2
    if not (plant.general if general is None else general):
        return Terms(s, k, zd, ms2, zd / ms2, base_response(modes, s))
    ms2p = plant.mp * s2
    lag = 1.0 / (plant.tau_f * s + 1.0)
    return Terms(s, k, zd, ms2, zd / ms2p, base_response(modes, s), lag, ms2p, plant.m / plant.md)


def combine(scheme: str, t: Terms, q: Cplx, kp, kd) -> tuple[Cplx, Cplx]:
    """``(c, delta)`` from the factors ``t``, the filter response ``q`` and the servo gains.

    The general loop (a force filter ``L``, a plant mass ``m_p`` other than the
    law's ``m``): with ``H`` the law's force path and ``G_s`` its feedback
    (``kd s + kp``, or ``(m/m_d) K`` for the force scheme),

        ``c = (1 + G_s/(m_p s^2))/(1 + H L)``,  ``delta = G_s G_b/(1 + H L)``,

    which are ``A Q`` and ``B A Q G_b`` (or ``K Q G_b``) when ``L = 1``, ``m_p = m``.
    """
    if t.lag is not None:
        return _combine_general(scheme, t, q, kp, kd)
    c = t.a * q
    if scheme == Scheme.POSITION:
        gs = kd * t.s + kp
        delta = gs * t.zd / (t.ms2 + gs) * q * t.gb
    else:
        delta = t.k * q * t.gb
    return c, delta


def _combine_general(scheme: str, t: Terms, q: Cplx, kp, kd) -> tuple[Cplx, Cplx]:
    if scheme == Scheme.POSITION:
        gs = kd * t.s + kp
        one_h = (t.ms2 + gs) / (t.zd * q)  # 1 + H
    else:
        gs = t.ratio * t.k
        one_h = t.ratio / q
    a = 1.0 + (one_h - 1.0) * t.lag
    return (1.0 + gs / t.ms2p) / a, gs * t.gb / a


def fidelity_error(t: Terms, c: Cplx, delta: Cplx) -> Cplx:
    """``T/G_d - 1 = A (1 + delta)/(c + delta) - 1``: the relative deviation from the desired admittance."""
    return t.a * (1.0 + delta) / (c + delta) - 1.0


def error_factors(scheme: str, t: Terms) -> tuple[Cplx | None, Cplx, Cplx, Cplx]:
    """The design-independent factors ``(X, A, R, S)`` of :func:`fidelity_error_abs2`.

    With ``P = Z_d G_b`` and ``X = Z_d`` (position scheme), or ``P = K G_b`` and no
    ``X`` (force scheme, returned as ``None``): ``R = (A - 1) P`` and ``S = A + P``.
    """
    if scheme == Scheme.POSITION:
        x, p = t.zd, t.zd * t.gb
    else:
        x, p = None, t.k * t.gb
    return x, t.a, (t.a - 1.0) * p, t.a + p


def fidelity_error_abs2(factors, n: Cplx, d: Cplx, gs: Cplx | None):
    """``|T/G_d - 1|^2`` from :func:`error_factors`, ``Q = n/d`` and ``G_s = gs``, without a complex division.

    Clearing the denominators of :func:`fidelity_error` gives, with ``g = G_s``
    (position scheme) or ``g = 1`` and ``X = 0`` (force scheme),

        ``T/G_d - 1 = ((d - n)(X + A g) + R g n) / (n (X + S g))``.

    The same value as ``fidelity_error(...).abs2()`` in fewer operations, which is
    what the optimiser's exact Hessian is evaluated from.
    """
    x, a, r, s = factors
    if x is None:
        top, bottom = (d - n) * a + r * n, s
    else:
        top, bottom = (d - n) * (x + a * gs) + r * gs * n, x + s * gs
    return _abs2(top) / (_abs2(n) * _abs2(bottom))


def general_error_factors(scheme: str, t: Terms) -> tuple[Cplx, ...]:
    """The design-independent factors of :func:`general_error_abs2` in the general loop (``t.lag`` set).

    With the law's ``m s^2``, the plant's ``P = m_p s^2``, the force filter's ``L`` and
    ``mu = 1 + P G_b``: for the position scheme ``(alpha, beta, gamma, L, P, mu)`` with
    ``alpha = Z_d (1 - L) - P``, ``beta = G_b (Z_d - P) - 1``, ``gamma = L m s^2``; for
    the force scheme, whose feedback ``g = (m/m_d) K`` holds no design value,
    ``(alpha, gamma, beta)`` with ``alpha = Z_d (1 - L + g G_b) - P - g mu``,
    ``gamma = (m/m_d) Z_d L``, ``beta = P + g mu``.
    """
    lag, p = t.lag, t.ms2p
    assert lag is not None and p is not None  # set in the general loop
    mu = 1.0 + p * t.gb
    if scheme == Scheme.POSITION:
        return t.zd * (1.0 - lag) - p, t.gb * (t.zd - p) - 1.0, lag * t.ms2, lag, p, mu
    g = t.ratio * t.k
    return t.zd * (1.0 - lag + g * t.gb) - p - g * mu, t.ratio * t.zd * lag, p + g * mu


def general_error_abs2(factors, n: Cplx, d: Cplx, gs: Cplx | None):
    """``|T/G_d - 1|^2`` of the general loop from :func:`general_error_factors`, ``Q = n/d`` and ``G_s = gs``.

    Clearing the denominators of :func:`combine` and :func:`fidelity_error` gives,
    for the position scheme,

        ``T/G_d - 1 = (n (alpha + beta g) + d (gamma + L g)) / (n (P + mu g))``,

    and for the force scheme ``(n alpha + d gamma) / (n beta)``: the same value as
    ``fidelity_error(...).abs2()`` in fewer operations, linear in the design's
    ``n``, ``d`` and ``g``.
    """
    if gs is None:
        alpha, gamma, beta = factors
        top, bottom = n * alpha + d * gamma, beta
    else:
        alpha, beta, gamma, lag, p, mu = factors
        top, bottom = n * (alpha + beta * gs) + d * (gamma + lag * gs), p + mu * gs
    return _abs2(top) / (_abs2(n) * _abs2(bottom))


def _abs2(z):
    """``|z|^2`` of a :class:`Cplx` or a complex NumPy array."""
    return z.abs2() if isinstance(z, Cplx) else z.real * z.real + z.imag * z.imag


def c_and_delta(plant: Plant, modes: np.ndarray, s: Cplx, q: Cplx, kp, kd) -> tuple[Cplx, Cplx]:
    """The pair ``(c, delta)`` of docs/theory.md section 2 at ``s`` for one scenario.

    ``q`` is ``Q(s)``; ``kp``, ``kd`` are the servo gains (ignored by the force scheme).
    """
    return combine(plant.scheme, terms(plant, modes, s), q, kp, kd)


def first_model_c(plant: Plant, design: Design, w: np.ndarray) -> np.ndarray:
    """``c(jw)`` of ``design`` in the first design model of ``plant`` at ``w`` [rad/s] (complex array)."""
    p, modes, dm = model_designs(plant, design)[0]
    s = jw(w)
    return c_and_delta(p, modes, s, filter_response(design.sections, s), dm.kp, dm.kd)[0].to_complex()


def delta_over_c(plant: Plant, modes: np.ndarray, s: Cplx, kp, kd) -> Cplx:
    """``delta/c`` at ``s`` for one scenario, which does not depend on Q (docs/theory.md section 4).

    Position: ``B G_b = G_s m s^2/(m s^2 + G_s) G_b``; force: ``K G_b/A = K G_b m s^2/Z_d``.
    With a plant mass ``m_p`` other than the law's (docs/theory.md section 9) ``m`` becomes
    ``m_p`` there, and the force scheme's feedback is ``G_s = (m/m_d) K``:
    ``delta/c = G_s G_b m_p s^2/(m_p s^2 + G_s)`` in both schemes.
    ``kp``, ``kd`` are the servo gains (ignored by the force scheme).
    """
    gb = base_response(modes, s)
    s2 = s * s
    if plant.scheme == Scheme.POSITION:
        gs = kd * s + kp
        return gs * plant.mp * s2 / (plant.mp * s2 + gs) * gb
    k = plant.bd * s + plant.kd
    if plant.mp != plant.m:
        gs = plant.m / plant.md * k
        return gs * gb * plant.mp * s2 / (plant.mp * s2 + gs)
    return k * gb * plant.m * s2 / (plant.md * s2 + k)


def admittance(plant: Plant, s: Cplx, c: Cplx, delta: Cplx) -> Cplx:
    """Contact admittance ``T = (1/(m_p s^2)) (1 + delta)/(c + delta)`` [m/N] (eq. 3.59; ``m_p`` the plant's mass)."""
    return (1.0 + delta) / (plant.mp * s * s * (c + delta))


def admittance_from_blocks(plant: Plant, modes: np.ndarray, design: Design, w: np.ndarray) -> np.ndarray:
    """``T(j w)`` solved from the block diagram of the chosen scheme (eq. 3.44 or the force law).

    An independent route to :func:`admittance`: it writes the loop equations
    ``m s^2 X = F + F_e``, ``X_b = -G_b F`` and the control law with the actual
    blocks (``G_f`` or the force feed-forward) and solves them at each frequency.
    """
    s = 1j * np.asarray(w, dtype=float)
    q = filter_response(design.sections, Cplx(0.0 * w, w)).to_complex()
    gb = base_response(modes, Cplx(0.0 * w, w)).to_complex()
    k = plant.bd * s + plant.kd
    gd = 1.0 / (plant.md * s**2 + k)
    gm = 1.0 / (plant.m * s**2)  # what the law believes
    gm_p = 1.0 / (plant.mp * s**2)  # the plant
    lag = 1.0 / (plant.tau_f * s + 1.0)  # the force sensor's smoothing
    out = np.empty_like(s)
    for i in range(s.size):
        # unknowns (X, X_b, F) for F_e = 1
        if plant.scheme == Scheme.POSITION:
            gs = design.kd * s[i] + design.kp
            gf = (1 + gs * gm[i]) / (gs * gm[i]) * gd[i] / q[i] - 1 / gs
            law = [gs, -gs, 1.0]  # F + G_s X - G_s X_b = G_s G_f L F_e
            rhs_law = gs * gf * lag[i]
        else:
            gain = plant.m / plant.md * k[i]
            law = [gain, -gain, 1.0]  # F + (m/m_d) K (X - X_b) = ((m/m_d)/Q - 1) L F_e
            rhs_law = (plant.m / plant.md / q[i] - 1.0) * lag[i]
        mat = np.array([[1.0 / gm_p[i], 0.0, -1.0], [0.0, 1.0, gb[i]], law], dtype=complex)
        rhs = np.array([1.0, 0.0, rhs_law], dtype=complex)
        out[i] = np.linalg.solve(mat, rhs)[0]
    return out


def phase_radius(c):
    """Largest admissible ``|delta|`` at each frequency for (3.55), ``d(c)`` of docs/theory.md section 4.

    ``(c + delta)/(1 + delta)`` is a positive real number exactly when ``-delta``
    lies on the line through 1 and c outside the segment between them; ``d`` is
    the distance from the origin to that set. ``c`` is a complex NumPy array.

    The set is two rays, from 1 away from c and from c away from 1; ``d`` is the
    smaller distance from the origin to them.
    """
    c = np.asarray(c, dtype=complex)

    def ray_distance(p, v):
        vv = np.abs(v) ** 2
        t = np.maximum(0.0, -np.real(p * np.conj(v)) / np.where(vv > 0, vv, 1.0))
        return np.abs(p + t * v)

    return np.minimum(ray_distance(np.ones_like(c), 1.0 - c), ray_distance(c, c - 1.0))


@dataclass(frozen=True)
class FrequencyData:
    """Frequency responses of a design on a grid ``w`` [rad/s], arrays shaped (scenario, frequency)."""

    w: np.ndarray
    c: np.ndarray
    delta: np.ndarray
    T: np.ndarray
    Gd: np.ndarray
    ratio: np.ndarray

    @property
    def worst_ratio(self) -> np.ndarray:
        """(3.55) ratio ``gamma max_i |delta_i| / d(c)`` over scenarios, per frequency."""
        return self.ratio.max(axis=0)


def frequency_data(plant: Plant, design: Design, w) -> FrequencyData:
    """Evaluate ``c``, ``delta``, ``T``, ``G_d`` and the (3.55) ratio of ``design`` at ``w`` [rad/s]."""
    w = np.asarray(w, dtype=float)
    s = jw(w)
    q = filter_response(design.sections, s)
    cs, ds, ts = [], [], []
    for p, modes, dm in model_designs(plant, design):
        if isinstance(dm, StockDesign):
            c, d = stock_c_delta(dm, p.mp, base_response(modes, s), s)
        else:
            c, d = c_and_delta(p, modes, s, q, dm.kp, dm.kd)
        cs.append(c.to_complex())
        ds.append(d.to_complex())
        ts.append(admittance(p, s, c, d).to_complex())
    c_all = np.array(cs)
    delta = np.array(ds)
    gd = 1.0 / (plant.md * (1j * w) ** 2 + plant.bd * 1j * w + plant.kd)
    # each model's |delta| against its own c (c depends on the mass model, not on the base)
    rad = phase_radius(c_all) if plant.mass_models else phase_radius(c_all[0])
    ratio_ = plant.gamma * np.abs(delta) / np.where(rad > 0, rad, np.finfo(float).tiny)
    return FrequencyData(w, c_all, delta, np.array(ts), gd, ratio_)


def ratio(plant: Plant, design: Design, w) -> np.ndarray:
    """Worst (3.55) ratio over scenarios at each frequency ``w`` [rad/s]; below 1 is robust."""
    return frequency_data(plant, design, w).worst_ratio


# ---- polynomial forms (descending powers of s), for the exact tests -------------------------


def _lead_trimmed(p: np.ndarray) -> np.ndarray:
    nz = np.flatnonzero(p)
    return p[nz[0] :] if nz.size else np.zeros(1)


def _pmul(*polys):
    """Product of polynomials; the same numbers as chained ``np.polymul`` (which trims leading zeros), without its
    ``poly1d`` objects.
    """
    out = np.array([1.0])
    for p in polys:
        out = np.convolve(_lead_trimmed(out), _lead_trimmed(np.asarray(p, dtype=float)))
    return out


def _padd(*polys):
    out = np.array([0.0])
    for p in polys:
        out = np.polyadd(out, np.asarray(p, dtype=float))
    return out


def filter_polys(design: Design) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of Q (descending powers of s)."""
    num = _pmul(*[n for n, _ in design.sections]) if design.sections else np.array([1.0])
    den = _pmul(*[d for _, d in design.sections]) if design.sections else np.array([1.0])
    return num, den


def base_polys(modes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of ``G_b`` for one scenario."""
    dens = [np.array([mb, bb, kb]) for mb, bb, kb in modes]
    num = _padd(*[_pmul(*[d for j, d in enumerate(dens) if j != i]) for i in range(len(dens))])
    return num, _pmul(*dens)


def _force_path_parts(plant: Plant, design: Design) -> tuple[np.ndarray, tuple[np.ndarray, ...], np.ndarray | None]:
    """``H = N/D`` in factors: ``(N, the factors of D, G_s)`` (``G_s`` None for the force scheme).

    Position: ``N = (m s^2 + G_s) dq - Z_d nq``, ``D = Z_d nq``; force: ``N = (m/m_d) dq - nq``, ``D = nq``.
    ``G_f = H/G_s`` (position) shares ``N`` and ``D``'s factors.
    """
    nq, dq = filter_polys(design)
    if design.scheme == Scheme.POSITION:
        gs = np.array([design.kd, design.kp])
        zd = np.array([plant.md, plant.bd, plant.kd])
        num: np.ndarray = np.polysub(np.polymul(np.polyadd([plant.m, 0.0, 0.0], gs), dq), np.polymul(zd, nq))
        return np.asarray(num, dtype=float), (zd, nq), gs
    return np.asarray(np.polysub(plant.m / plant.md * dq, nq), dtype=float), (np.asarray(nq, dtype=float),), None


def force_path_polys(plant: Plant, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of the law's biproper force-path block ``H(s)`` (built with the law's mass ``m``).

    Position: ``H = G_s G_f = [(m s^2 + G_s) dq - Z_d nq]/(Z_d nq)``; force: ``H = [(m/m_d) dq - nq]/nq``.
    """
    num, factors, _ = _force_path_parts(plant, design)
    den = np.polymul(*factors) if len(factors) > 1 else factors[0]
    return num, np.asarray(den, dtype=float)


def feedback_polys(plant: Plant, design: Design) -> np.ndarray:
    """``G_s`` of the loop as a polynomial: ``kd s + kp`` (position), ``(m/m_d)(b_d s + k_d)`` (force)."""
    if design.scheme == Scheme.POSITION:
        return np.array([design.kd, design.kp], dtype=float)
    return plant.m / plant.md * np.array([plant.bd, plant.kd])


def general_polys(plant: Plant, modes: np.ndarray, design: Design) -> dict:
    """Polynomials of the general loop (a force filter, a plant mass ``m_p``; docs/theory.md section 9).

    With ``H = N_H/D_H`` (:func:`force_path_polys`), ``L = 1/(tau_f s + 1)``,
    ``G_s`` (:func:`feedback_polys`), ``G_b = nb/db`` and ``E = D_H (tau_f s + 1)``:
    ``T = [(E + N_H) db + G_s nb E] / ([m_p s^2 (db + G_s nb) + G_s db] E)``,
    ``c = (m_p s^2 + G_s) E/(m_p s^2 (E + N_H))``, ``delta = G_s nb E/(db (E + N_H))``.
    Keys ``T``, ``c``, ``delta``: ``(num, den)`` pairs, descending powers of s.
    """
    hn, hd = force_path_polys(plant, design)
    gs = feedback_polys(plant, design)
    nb, db = base_polys(modes)
    e = _pmul(hd, [plant.tau_f, 1.0]) if plant.tau_f > 0 else _lead_trimmed(hd)
    ms2 = np.array([plant.mp, 0.0, 0.0])
    a = _padd(e, hn)
    t_num = _padd(_pmul(a, db), _pmul(gs, nb, e))
    t_den = _pmul(_padd(_pmul(ms2, _padd(db, _pmul(gs, nb))), _pmul(gs, db)), e)
    return {
        "T": (np.trim_zeros(t_num, "f"), np.trim_zeros(t_den, "f")),
        "c": (_pmul(_padd(ms2, gs), e), _pmul(ms2, a)),
        "delta": (_pmul(gs, nb, e), _pmul(db, a)),
    }


def c_polys(plant: Plant, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """``c = A Q = Z_d nq/(m s^2 dq)`` as ``(num, den)``; in the general loop :func:`general_polys` (``c`` does not
    depend on the base).
    """
    if isinstance(design, StockDesign):
        return stock_polys(design, plant.mp, *base_polys(plant.modes[0]))["c"]
    if plant.general:
        return general_polys(plant, plant.modes[0], design)["c"]
    nq, dq = filter_polys(design)
    return np.polymul([plant.md, plant.bd, plant.kd], nq), np.polymul([plant.m, 0.0, 0.0], dq)


def delta_polys(plant: Plant, modes: np.ndarray, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """``delta`` for one scenario as ``(num, den)``, leading zeros trimmed; in the general loop :func:`general_polys`.

    Position: ``delta = B A Q G_b = G_s Z_d nq nb/((m s^2 + G_s) dq db)``; force:
    ``delta = K Q G_b = K nq nb/(dq db)`` (the polynomial form of :func:`combine`).
    """
    if isinstance(design, StockDesign):
        return stock_polys(design, plant.mp, *base_polys(modes))["delta"]
    nq, dq = filter_polys(design)
    nb, db = base_polys(modes)
    if plant.general:
        dn, dd = general_polys(plant, modes, design)["delta"]
    elif plant.scheme == Scheme.POSITION:
        gs = np.array([design.kd, design.kp])
        zd = np.array([plant.md, plant.bd, plant.kd])
        dn = np.polymul(np.polymul(np.polymul(gs, zd), nq), nb)
        dd = np.polymul(np.polymul(np.polyadd([plant.m, 0.0, 0.0], gs), dq), db)
    else:
        dn = np.polymul(np.polymul([plant.bd, plant.kd], nq), nb)
        dd = np.polymul(dq, db)
    return np.trim_zeros(dn, "f"), np.trim_zeros(dd, "f")


def admittance_polys(plant: Plant, modes: np.ndarray, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """``T = N/D`` for one scenario as polynomials (descending powers of s), not reduced.

    Position: ``N = P dq db + G_s Z_d nq nb``, ``D = Z_d nq (P db + m s^2 G_s nb)``
    with ``P = m s^2 + G_s``; force: ``N = dq db + K nq nb``,
    ``D = nq (Z_d db + m s^2 K nb)``.
    """
    if isinstance(design, StockDesign):
        return stock_polys(design, plant.mp, *base_polys(modes))["T"]
    if plant.general:
        return general_polys(plant, modes, design)["T"]
    nq, dq = filter_polys(design)
    nb, db = base_polys(modes)
    zd = np.array([plant.md, plant.bd, plant.kd])
    ms2 = np.array([plant.m, 0.0, 0.0])
    if plant.scheme == Scheme.POSITION:
        gs = np.array([design.kd, design.kp])
        p = _padd(ms2, gs)
        num = _padd(_pmul(p, dq, db), _pmul(gs, zd, nq, nb))
        den = _pmul(zd, nq, _padd(_pmul(p, db), _pmul(ms2, gs, nb)))
    else:
        k = np.array([plant.bd, plant.kd])
        num = _padd(_pmul(dq, db), _pmul(k, nq, nb))
        den = _pmul(nq, _padd(_pmul(zd, db), _pmul(ms2, k, nb)))
    return np.trim_zeros(num, "f"), np.trim_zeros(den, "f")


def prefilter_polys(plant: Plant, design: Design) -> tuple[np.ndarray, np.ndarray]:
    """The force-path block as polynomials (descending powers of s).

    Position scheme: ``G_f = (1 + G_s G_m)/(G_s G_m) G_d Q^-1 - G_s^-1 = H/G_s``
    = ``[(m s^2 + G_s) dq - Z_d nq] / (G_s Z_d nq)``.
    Force scheme: the feed-forward ``(m/m_d) Q^-1 - 1 = H`` = ``[(m/m_d) dq - nq] / nq``.
    Both from :func:`force_path_polys`'s factors; numerator coefficients below
    ``1e-14`` of the largest are taken as zero.
    """
    num, factors, gs = _force_path_parts(plant, design)
    den = factors[0] if gs is None else _pmul(gs, *factors)
    num = np.trim_zeros(np.where(np.abs(num) <= 1e-14 * np.max(np.abs(num)), 0.0, num), "f")
    return (num if num.size else np.array([0.0])), den


@dataclass(frozen=True)
class CertificatePolys:
    """The polynomials the exact certificate reads of one design on one plant (descending powers of s).

    Attributes
    ----------
    admittance : tuple of (num, den)
        ``T = N/D`` per base model (:func:`admittance_polys`), not reduced.
    base : tuple of (num, den)
        ``G_b`` per base model (:func:`base_polys`).
    delta : tuple of (num, den)
        ``delta`` per base model (:func:`delta_polys`).
    c : (num, den)
        ``c`` (:func:`c_polys`), the same for every base model.
    q : (num, den)
        ``Q`` (:func:`filter_polys`).
    prefilter, force_path : (num, den) or None
        ``G_f`` or the force feed-forward (:func:`prefilter_polys`) and the law's ``H``
        (:func:`force_path_polys`); None for a stock design, which has neither block.
    """

    admittance: tuple
    base: tuple
    delta: tuple
    c: tuple
    q: tuple
    prefilter: tuple | None
    force_path: tuple | None


def certificate_polys(plant: Plant, design: Design) -> CertificatePolys:
    """Every polynomial :func:`synth.criteria.certify.certify` needs of ``design`` on ``plant`` (one mass model)."""
    stock = isinstance(design, StockDesign)
    return CertificatePolys(
        tuple(admittance_polys(plant, modes, design) for modes in plant.modes),
        tuple(base_polys(modes) for modes in plant.modes),
        tuple(delta_polys(plant, modes, design) for modes in plant.modes),
        c_polys(plant, design),
        filter_polys(design),
        None if stock else prefilter_polys(plant, design),
        None if stock else force_path_polys(plant, design),
    )
