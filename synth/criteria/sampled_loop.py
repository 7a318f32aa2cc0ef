"""The sampled contact loop: the controller as it runs against a wall, in discrete time.

The controller is exactly the one :func:`synth.model.law.discrete_law` gives:

    F[k] = H(z) F_e[k] + kp (X_0 - X_r[k]) - kd V_r[k],

sampled every ``Ts`` seconds (``H(z)`` as the second-order sections the
exported runtimes run), with ``X_r = X - X_b`` the measured relative
position [m] and ``V_r`` its measured velocity [m/s] (both sampled, the velocity
is measured, not differenced), applied ``delay_samples`` samples after it was
computed through a zero-order hold. The plant is the manipulator mass ``m``
[kg] on the base modes of one scenario, in contact with a linear wall
``F_e = -k_e X - b_e V`` [N], discretised exactly with a zero-order hold on
``F``. The loop is stable against the wall when every eigenvalue ``z`` of the
closed-loop matrix lies inside the unit circle; it is judged in the
continuous-time equivalent ``sigma = ln|z| / Ts`` [1/s], with a tolerance tied
to ``Ts`` (docs/theory.md section 7): stable when ``sigma < -tol``, ``tol = 1e-7 / Ts``.

:func:`check_sampled` scans a log grid of wall stiffnesses [N/m], refines the
local extremes of the worst ``sigma`` nearest the stability boundary between
grid points (to find narrow windows the grid would miss) and bisects every change of verdict to a relative width of
``1e-7``. A stable window narrower than 0.1 % of its wall stiffness (one the
loop can only hold without any margin on ``k_e``) is not counted as stable.
Realising ``H(z)`` as a cascade of sections (not from its expanded polynomials)
keeps the eigenvalues accurate when ``Ts`` is small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.criteria.criterion import Criterion, Evidence
from synth.model.contact_plant import mass_state_spaces, plant_state_space
from synth.model.design import Design
from synth.model.law import DiscreteLaw, runtime_law
from synth.model.plant import MASS_CHECKS, Plant
from synth.model.sections import sos_state_space
from synth.model.stock_law import StockLaw
from synth.problem.spec import Runtime
from synth.threads import one_blas_thread

__all__ = [
    "SampledReport",
    "SampledScenario",
    "check_sampled",
    "check_required_walls",
    "law_realisation",
    "plant_state_space",
    "discretise_plant",
    "closed_loop_matrix",
    "decay_rate",
    "decay_rates",
    "sigma_tolerance",
    "smoothing_realisation",
    "discrete_responses",
    "discretised_walls",
    "loop_responses",
    "loop_models",
    "MASS_POINTS",
    "sampled_margins",
]

_Z_TOL = 1e-7  # |ln|z|| below this counts as on the unit circle (not asymptotically stable)
_EDGE_RTOL = 1e-7  # relative width to which the edges of stable intervals are bisected
_MIN_WIDTH = 1e-3  # stable windows narrower than this (relative) are not counted: no margin on k_e
_REFINE = 6  # local extremes of the worst sigma refined between grid points, per kind and scenario


def sigma_tolerance(sample_time: float) -> float:
    """Tolerance [1/s] on ``sigma = ln|z|/Ts``: a loop is stable when its worst ``sigma < -tol``."""
    return _Z_TOL / float(sample_time)


def law_realisation(law: DiscreteLaw | StockLaw) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State-space ``(A, B, C, D)`` of the force path as the runtime runs it: the sensor's smoothing, then ``H(z)`` as a
    cascade of second-order sections.

    ``x[k+1] = A x[k] + B F_e[k]``, ``y[k] = C x[k] + D F_e[k]``; shapes
    ``(n, n)``, ``(n, 1)``, ``(1, n)``, ``(1, 1)``; a static ``H`` with no
    smoothing has ``n = 0``. The sections are ``law.sos`` (factored from the
    continuous poles and zeros, :func:`synth.model.discretise.to_sos`) in direct
    form II transposed (:func:`synth.model.discretise.sos_state_space`); a law
    built without them is factored from ``law.num``/``law.den``. With
    ``law.force_filter`` the smoothing (:func:`smoothing_realisation`) comes
    first, its state ``f[k-1]`` ahead of the sections' states.

    A :class:`~synth.model.stock_law.StockLaw` gives its own realisation, with three
    inputs ``(X - X_b, V - V_b, F_e)`` and the servo's force as output.
    """
    if isinstance(law, StockLaw):
        return law.realisation
    sos = getattr(law, "sos", None)
    real = sos_state_space(_sos_of_polys(law) if sos is None else sos)
    c = getattr(law, "force_filter", None)
    return real if c is None else _series(smoothing_realisation(c), real)


def smoothing_realisation(coefficient: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State space of the force sensor's smoothing ``f[k] = f[k-1] + c (F_e[k] - f[k-1])``: ``c z/(z - (1 - c))``, state
    ``f[k-1]``.
    """
    c = float(coefficient)
    return np.array([[1.0 - c]]), np.array([[c]]), np.array([[1.0 - c]]), np.array([[c]])


def _series(first, second):
    """``second`` fed by the output of ``first`` (discrete state spaces ``(A, B, C, D)``), states of ``first`` first."""
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1], a[n1:, :n1], a[n1:, n1:] = a1, b2 @ c1, a2
    b = np.vstack([b1, b2 @ d1])
    c = np.hstack([d2 @ c1, c2])
    return a, b, c, d2 @ d1


def _sos_of_polys(law: DiscreteLaw) -> np.ndarray:
    """Sections of ``law.num/law.den`` (SciPy ``tf2sos``: ``zpk2sos`` of ``tf2zpk``), for a law built
    without its own.
    """
    from scipy.signal import tf2zpk, zpk2sos  # heavy library: imported where it is used

    num = np.trim_zeros(np.asarray(law.num, dtype=float), "f")
    den = np.trim_zeros(np.asarray(law.den, dtype=float), "f")
    num = num if num.size else np.array([0.0])
    if num.size > den.size:
        raise ValueError("H(z) is improper: its numerator has a higher degree than its denominator")
    if den.size == 1:
        return np.array([[num[0] / den[0], 0.0, 0.0, 1.0, 0.0, 0.0]])
    return zpk2sos(*tf2zpk(np.concatenate([np.zeros(den.size - num.size), num]), den))


def discretise_plant(a: np.ndarray, b: np.ndarray, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation ``(Ad, Bd)`` of ``x' = A x + B F`` at ``sample_time`` [s].

    The blocks of ``expm(Ts [[A, B], [0, 0]])``; ``a`` ``(..., n, n)`` and ``b`` ``(..., n, m)``
    may be stacks of systems (broadcast against each other).
    """
    from scipy.linalg import expm  # heavy library: imported where it is used

    a, b = np.asarray(a), np.asarray(b)
    n, m = a.shape[-1], b.shape[-1]
    em = np.zeros(np.broadcast_shapes(a.shape[:-2], b.shape[:-2]) + (n + m, n + m))
    em[..., :n, :n], em[..., :n, n:] = a, b
    ms = expm(sample_time * em)[..., :n, :]
    return ms[..., :n], ms[..., n:]


def closed_loop_matrix(
    plant: Plant,
    modes: np.ndarray,
    law: DiscreteLaw,
    wall_stiffness: float,
    wall_damping: float = 0.0,
    *,
    realisation=None,
) -> np.ndarray:
    """The sampled closed loop ``xi[k+1] = M xi[k]`` against a wall ``k_e`` [N/m], ``b_e`` [N s/m].

    ``xi`` stacks the plant state at the sampling instants, the state of
    ``H(z)`` and the ``delay_samples`` forces computed but not yet applied.
    """
    a, b, c = plant_state_space(plant, modes, wall_stiffness, wall_damping)
    ad, bd = discretise_plant(a, b, law.sample_time)
    return _loop_from_discrete(ad, bd, c, law, realisation)


def discretised_walls(
    plant: Plant, modes: np.ndarray, walls: np.ndarray, sample_time: float
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``(Phi, Gamma, C)`` of the plant against each wall [N/m], zero-order hold at ``sample_time`` [s]
    (:func:`plant_state_space`).

    The discretisation of :func:`discretise_plant`. It does not depend on the design,
    so each is computed once per plant mass, base modes, wall and sample time and
    returned read-only; the walls not yet held are computed together, in one
    stacked exponential (each wall gets the bits it gets on its own).
    """
    modes = np.ascontiguousarray(modes, dtype=float)
    case = (float(plant.mp), modes.tobytes(), modes.shape, float(sample_time))
    stiffnesses = [float(k) for k in np.asarray(walls, dtype=float).ravel()]
    new = sorted({k for k in stiffnesses if case + (k,) not in _HOLDS})
    if new:
        a, b, c = mass_state_spaces(case[0], modes, np.array(new), 0.0)
        phi, gamma = discretise_plant(a, b, sample_time)
        for i, k in enumerate(new):
            held = (phi[i].copy(), gamma[i].copy(), c[i].copy())
            for m in held:
                m.setflags(write=False)
            _HOLDS[case + (k,)] = held
    out = [_HOLDS[case + (k,)] for k in stiffnesses]
    while len(_HOLDS) > _HOLDS_KEPT:
        del _HOLDS[next(iter(_HOLDS))]
    return out


#: the zero-order holds computed so far, oldest first: (mass, modes, shape, sample time, wall) -> (Phi, Gamma, C)
_HOLDS: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
_HOLDS_KEPT = 4096


def decay_rates(
    plant: Plant, modes: np.ndarray, law: DiscreteLaw, walls: np.ndarray, *, realisation=None
) -> np.ndarray:
    """:func:`decay_rate` for many walls [N/m] at once: the discretisations of :func:`discretised_walls`, one stacked
    eigenvalue call.
    """
    real = realisation if realisation is not None else law_realisation(law)
    loops = np.stack(
        [
            _loop_from_discrete(ad, bd, c, law, real)
            for ad, bd, c in discretised_walls(plant, modes, walls, law.sample_time)
        ]
    )
    mag = np.abs(np.linalg.eigvals(loops))
    with np.errstate(divide="ignore"):
        return np.max(np.log(mag), axis=1) / law.sample_time


def discrete_responses(phi: np.ndarray, gamma: np.ndarray, c: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``C (z I - Phi)^-1 Gamma`` at the complex points ``z``: shape ``(outputs, len(z))``."""
    z = np.asarray(z, dtype=complex)
    n = phi.shape[0]
    lhs = z[:, None, None] * np.eye(n)[None] - phi[None]
    x = np.linalg.solve(lhs, np.broadcast_to(gamma.astype(complex), (z.size, n, gamma.shape[1])))
    return np.einsum("on,znb->oz", c, x)


def loop_responses(
    phi: np.ndarray, gamma: np.ndarray, c: np.ndarray, z: np.ndarray, force_filter: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(P_x, P_v, P_f)`` at ``z``: from the held force to the sampled ``X - X_b``, ``V - V_b`` and the force ``H``
    reads.

    ``(phi, gamma, c)`` one entry of :func:`discretised_walls`; ``P_f`` is the
    contact force's response times the sensor's smoothing ``c z/(z - (1 - c))``
    when ``force_filter`` (its coefficient) is given. Design-independent: these
    enter the characteristic value of :func:`synth.model.law.characteristic_value`.
    """
    px, pv, pf = discrete_responses(phi, gamma, c, z)
    if force_filter is not None and force_filter < 1.0:
        z = np.asarray(z, dtype=complex)
        pf = pf * force_filter * z / (z - (1.0 - force_filter))
    return px, pv, pf


def _loop_from_discrete(ad: np.ndarray, bd: np.ndarray, c: np.ndarray, law: DiscreteLaw, realisation) -> np.ndarray:
    ah, bh, ch, dh = realisation if realisation is not None else law_realisation(law)
    n_p, n_h, n_d = ad.shape[0], ah.shape[0], int(law.delay_samples)
    n = n_p + n_h + n_d
    force = np.zeros(n)  # F[k] as a row over xi[k]
    if bh.shape[1] == 3:  # a law of (X - X_b, V - V_b, F_e) with its feedback inside (the stock law)
        force[:n_p] = dh[0] @ c[:3]
        fed = bh @ c[:3]
    else:
        force[:n_p] = dh[0, 0] * c[2] - law.kp * c[0] - law.kd * c[1]
        fed = bh @ c[2][None, :]
    force[n_p : n_p + n_h] = ch[0]
    m = np.zeros((n, n))
    m[:n_p, :n_p] = ad
    m[n_p : n_p + n_h, :n_p] = fed
    m[n_p : n_p + n_h, n_p : n_p + n_h] = ah
    if n_d == 0:
        m[:n_p, :] += bd @ force[None, :]
    else:
        first = n_p + n_h
        m[:n_p, first + n_d - 1] = bd[:, 0]  # the oldest stored force is applied now
        m[first, :] = force  # the force computed now is stored
        for i in range(1, n_d):
            m[first + i, first + i - 1] = 1.0
    return m


def decay_rate(
    plant: Plant,
    modes: np.ndarray,
    law: DiscreteLaw,
    wall_stiffness: float,
    wall_damping: float = 0.0,
    *,
    realisation=None,
) -> float:
    """Worst ``sigma = ln|z| / Ts`` [1/s] over the closed-loop eigenvalues (negative: stable)."""
    if wall_damping == 0.0:
        ad, bd, c = discretised_walls(plant, modes, np.array([wall_stiffness]), law.sample_time)[0]
        ev = np.linalg.eigvals(_loop_from_discrete(ad, bd, c, law, realisation))
    else:
        ev = np.linalg.eigvals(
            closed_loop_matrix(plant, modes, law, wall_stiffness, wall_damping, realisation=realisation)
        )
    mag = np.abs(ev)
    mag = mag[mag > 0.0]
    return float(np.max(np.log(mag)) / law.sample_time) if mag.size else -math.inf


@dataclass(frozen=True)
class SampledScenario:
    """Sampled-loop result for one base scenario: walls [N/m] where the loop is unstable."""

    index: int
    unstable_walls: tuple[tuple[float, float], ...]
    worst_sigma: float


@dataclass(frozen=True)
class SampledReport:
    """What the sampled-loop check established (walls in N/m, times in s, rates in 1/s).

    Attributes
    ----------
    stable_walls : tuple of (min, max)
        Intervals of the checked range where the loop is stable in every scenario.
    stable_wall_range : (min, max) or None
        The stable interval that starts at the softest wall checked; None when
        the loop is unstable already there.
    required : (min, max) or None
        The walls [N/m] the loop must hold: ``runtime.wall_stiffness`` of the runtime checked.
    required_by : str
        The problem key the requirement comes from (``runtime.wall_stiffness``, or
        ``experiment.wall_stiffness`` for the default of :func:`synth.verdict.required_walls`).
    """

    sample_time: float
    delay_samples: int
    method: str
    prewarp: float | None
    wall_range: tuple[float, float]
    points: int
    refined: int
    tolerance: float
    scenarios: tuple[SampledScenario, ...]
    stable_walls: tuple[tuple[float, float], ...]
    required: tuple[float, float] | None = None
    required_by: str = "runtime.wall_stiffness"
    #: :func:`sampled_margins` of the design (None until computed)
    margins: dict | None = None

    @property
    def unstable_walls(self) -> tuple[tuple[float, float], ...]:
        """Union over scenarios of the unstable intervals [N/m]."""
        lo, hi = self.wall_range
        return _complement(self.stable_walls, lo, hi)

    @property
    def holds_everywhere(self) -> bool:
        """True when the loop is stable against every wall in the checked range."""
        return not self.unstable_walls

    @property
    def stable_wall_range(self) -> tuple[float, float] | None:
        lo = self.wall_range[0]
        for a, b in self.stable_walls:
            if a <= lo * (1 + 1e-12):
                return (a, b)
        return None

    @property
    def undecided(self) -> bool:
        """True when no wall is proven stable yet every eigenvalue decays (worst ``sigma`` in ``[-tolerance, 0)``).

        At very short sample times ``|z|`` is so close to 1 that the tolerance on
        ``ln|z|/Ts`` exceeds the loop's slowest decay: the check cannot tell, which is not instability.
        """
        worst = max((s.worst_sigma for s in self.scenarios), default=math.inf)
        return not self.stable_walls and -self.tolerance <= worst < 0.0

    @property
    def required_holds(self) -> bool | None:
        """Whether ``required`` lies inside one stable interval; None without a requirement."""
        if self.required is None:
            return None
        r0, r1 = self.required
        return any(a <= r0 * (1 + 1e-12) and b >= r1 * (1 - 1e-12) for a, b in self.stable_walls)

    def _held_up_to(self) -> float:
        """The stiffest wall [N/m] up to which the loop is stable from the required range's low end (that end when it
        fails there).
        """
        assert self.required is not None  # asked only with a requirement
        r0 = self.required[0]
        return next((b for a, b in self.stable_walls if a <= r0 * (1 + 1e-12) <= b), r0)

    def failures(self) -> list[str]:
        """One line when the required wall range is not held, else nothing."""
        if not self.required_holds and self.required is not None:
            bad = [(a, b) for a, b in self.unstable_walls if b >= self.required[0] and a <= self.required[1]]
            where = ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in bad)
            verdict = (
                "not proven stable (every eigenvalue decays, within the numerical tolerance)"
                if self.undecided
                else "unstable"
            )
            return [
                f"sampled loop: {verdict} against walls {where} N/m inside the walls required by {self.required_by} "
                f"[{self.required[0]:.4g}, {self.required[1]:.4g}] N/m (Ts = {self.sample_time:g} s, "
                f"{self.delay_samples} sample delay); "
                f"held from {self.required[0]:.4g} up to {self._held_up_to():.4g} N/m, worst decay rate "
                f"{max(sc.worst_sigma for sc in self.scenarios):.3g} 1/s over the checked walls "
                f"[{self.wall_range[0]:.4g}, {self.wall_range[1]:.4g}] N/m"
            ]
        return []

    def summary(self) -> str:
        """One line: the walls the sampled loop holds against."""
        lo, hi = self.wall_range
        head = f"Ts = {self.sample_time:g} s, {self.delay_samples} sample delay, H(z) by {self.method}" + (
            f" prewarped at {self.prewarp:.4g} rad/s" if self.prewarp is not None else ""
        )
        if self.holds_everywhere:
            body = f"stable against every wall in [{lo:.4g}, {hi:.4g}] N/m"
        elif not self.stable_walls and self.undecided:
            worst = max(s.worst_sigma for s in self.scenarios)
            body = (
                f"not proven stable against any wall in [{lo:.4g}, {hi:.4g}] N/m: every eigenvalue decays "
                f"(slowest ln|z|/Ts = {worst:.3g} 1/s), but within the tolerance {self.tolerance:.3g} 1/s "
                "the eigenvalues are computed to at this sample time"
            )
        elif not self.stable_walls:
            body = f"unstable against every wall in [{lo:.4g}, {hi:.4g}] N/m"
        else:
            body = (
                "stable for walls "
                + ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in self.stable_walls)
                + " N/m; unstable "
                + ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in self.unstable_walls)
                + f" N/m (checked [{lo:.4g}, {hi:.4g}])"
            )
        if self.required is not None:
            held = "held" if self.required_holds else "NOT held"
            body += f"; required [{self.required[0]:.4g}, {self.required[1]:.4g}] N/m: {held}"
        if self.margins is not None:
            body += "; held for relative changes of " + ", ".join(
                f"{key.replace('_', ' ')} -{100 * v['decrease']:.3g} %/+{100 * v['increase']:.3g} %"
                for key, v in self.margins["changes"].items()
            )
        return f"{head}: {body}"

    def statement(self) -> str:
        """Plain statement of what was checked and how."""
        lo, hi = self.wall_range
        return (
            f"sampled loop, {self.summary()}. How: the plant and a linear wall discretised exactly with a zero-order "
            "hold, "
            f"the controller as it runs (sampled F_e, X - X_b and its measured velocity, {self.delay_samples} sample "
            f"computation delay); closed-loop eigenvalues on a log grid of {self.points} walls over [{lo:.4g}, "
            f"{hi:.4g}] N/m, "
            + (
                f"the {self.refined} local extremes of the worst ln|z|/Ts nearest the boundary refined between grid "
                "points, "
                if self.refined
                else "no local extreme of the worst ln|z|/Ts to refine between grid points, "
            )
            + f"edges bisected to {_EDGE_RTOL:g} relative; stable means ln|z|/Ts < -{self.tolerance:.3g} 1/s for every "
            "eigenvalue, and stable "
            f"windows narrower than {100 * _MIN_WIDTH:g} % are not counted"
        )

    def to_dict(self) -> dict:
        """The ``sampled`` block of ``controller.json`` (infinite values never occur: the range is finite)."""
        iv = lambda pairs: [{"min": float(a), "max": float(b)} for a, b in pairs]  # noqa: E731
        swr = self.stable_wall_range
        return {
            "sample_time": self.sample_time,
            "delay_samples": self.delay_samples,
            "method": self.method,
            "prewarp": self.prewarp,
            "hold": "zero-order",
            "measurements": "sampled F_e, X - X_b and its measured velocity",
            "wall_model": "linear spring k_e on X (no wall damping)",
            "wall_grid": {
                "min": self.wall_range[0],
                "max": self.wall_range[1],
                "points": self.points,
                "spacing": "log",
                "refined_extremes": self.refined,
                "edge_rtol": _EDGE_RTOL,
            },
            "sigma_tolerance": self.tolerance,
            "stable_wall_range": None if swr is None else {"min": float(swr[0]), "max": float(swr[1])},
            "stable_walls": iv(self.stable_walls),
            "unstable_walls": iv(self.unstable_walls),
            "scenarios": [
                {"scenario": s.index, "unstable_walls": iv(s.unstable_walls), "worst_sigma": float(s.worst_sigma)}
                for s in self.scenarios
            ],
            "holds_everywhere": self.holds_everywhere,
            "required": None
            if self.required is None
            else {
                "min": self.required[0],
                "max": self.required[1],
                "holds": bool(self.required_holds),
                "by": self.required_by,
            },
            "margins": self.margins,
            "statement": self.statement(),
        }


def _complement(intervals, lo: float, hi: float) -> tuple[tuple[float, float], ...]:
    if not intervals:  # nothing stable: the whole checked range, a single wall (lo == hi) included
        return ((lo, hi),)
    out = []
    cur = lo
    for a, b in sorted(intervals):
        if a > cur * (1 + 1e-12):
            out.append((cur, a))
        cur = max(cur, b)
    if cur < hi * (1 - 1e-12):
        out.append((cur, hi))
    return tuple(out)


def _scan_scenario(
    f, grid: np.ndarray, tol: float, sig: np.ndarray | None = None
) -> tuple[list[tuple[float, bool]], int, float]:
    """Verdicts on ``grid`` plus refined points between grid points; returns (points, refined count, worst sigma).

    Refined: the :data:`_REFINE` local maxima of the worst ``sigma`` nearest the
    stability boundary where the grid says stable (a narrow unstable window may
    hide between grid points), and as many local minima where it says unstable.
    """
    from scipy.optimize import minimize_scalar  # heavy library: imported where it is used

    sig = np.array([f(k) for k in grid]) if sig is None else sig
    pts = [(float(k), bool(s < -tol)) for k, s in zip(grid, sig)]
    lg = np.log(grid)
    worst = float(np.max(sig))
    inner = np.arange(1, grid.size - 1)
    peaks = [j for j in inner if sig[j] >= sig[j - 1] and sig[j] >= sig[j + 1] and sig[j] < -tol]
    dips = [j for j in inner if sig[j] <= sig[j - 1] and sig[j] <= sig[j + 1] and sig[j] >= -tol]
    picks = [(j, -1.0) for j in sorted(peaks, key=lambda j: -sig[j])[:_REFINE]] + [
        (j, 1.0) for j in sorted(dips, key=lambda j: sig[j])[:_REFINE]
    ]
    for j, sign in picks:

        def signed(x: float, sign: float = sign) -> float:
            return sign * f(math.exp(x))

        found = minimize_scalar(signed, bounds=(lg[j - 1], lg[j + 1]), method="bounded", options={"xatol": 1e-4})
        x, fun = found.x, found.fun
        val = sign * float(fun)
        worst = max(worst, val)
        if (val < -tol) != (sig[j] < -tol):
            pts.append((math.exp(float(x)), bool(val < -tol)))
    pts.sort()
    return pts, len(picks), worst


def _bisect(f, a: float, b: float, stable_a: bool, tol: float) -> float:
    """Edge between ``a`` (verdict ``stable_a``) and ``b`` (the other verdict) [N/m]."""
    while b / a - 1.0 > _EDGE_RTOL:
        mid = math.sqrt(a * b)
        if (f(mid) < -tol) == stable_a:
            a = mid
        else:
            b = mid
    return math.sqrt(a * b)


#: plant masses checked across ``manipulator.mass: {min, max}`` (log-spaced, ends included)
MASS_POINTS = MASS_CHECKS


def loop_models(
    plant: Plant, design: Design, mass_points: int = MASS_POINTS, *, pairs=None
) -> list[tuple[Plant, Design, Plant, np.ndarray]]:
    """The loops the sampled check judges: ``(law plant, design as it runs there, plant of the loop, base modes)``.

    Every base scenario at each ``(law mass, plant mass)`` pair of
    :meth:`synth.model.plant.Plant.check_pairs` (``pairs`` instead when given): an
    arm's check poses, points across a mass range, or the plant itself.
    """
    out: list[tuple[Plant, Design, Plant, np.ndarray]] = []
    for law_m, mp in plant.check_pairs(mass_points) if pairs is None else pairs:
        law_plant = plant.at_masses(law_m, law_m) if plant.mass_models or plant.mass_checks else plant
        dm = design.scaled_gains(plant.gain_scale(law_m))
        loop = law_plant.with_plant_mass(mp)
        out.extend((law_plant, dm, loop, modes) for modes in plant.modes)
    return out


def _laws(models, runtime: Runtime) -> dict:
    """The sampled law and its realisation for each distinct law of ``models`` (:func:`loop_models`),
    keyed by law mass.
    """
    out: dict = {}
    for law_plant, dm, _, _ in models:
        if law_plant.m not in out:
            law = runtime_law(law_plant, dm, runtime)
            out[law_plant.m] = (law, law_realisation(law))
    return out


@one_blas_thread
def check_sampled(plant: Plant, design: Design, runtime: Runtime, *, points_per_decade: int = 40) -> SampledReport:
    """Check the sampled loop of ``design`` against walls over ``runtime.wall_range`` [N/m].

    Parameters
    ----------
    plant : Plant
        Every scenario in ``plant.modes`` is checked, at every mass pair of
        :func:`loop_models` (an arm's check poses; a range of the arm's mass: its ends and points between).
    design : Design
    runtime : Runtime
        ``sample_time`` [s], ``delay_samples``, ``method`` and ``prewarp``
        [rad/s] of the force path (as :func:`synth.model.law.discrete_law`),
        ``wall_range`` [N/m]; ``wall_stiffness`` [N/m], when set, is required to
        lie in one stable interval (the checked range is widened to contain it).
    points_per_decade : int
        Density of the log grid of walls before refinement.

    Returns
    -------
    SampledReport
    """
    models = loop_models(plant, design)
    laws = _laws(models, runtime)
    law = next(iter(laws.values()))[0]
    lo, hi = runtime.wall_range
    if runtime.wall_stiffness is not None:
        lo, hi = min(lo, runtime.wall_stiffness[0]), max(hi, runtime.wall_stiffness[1])
    n = max(2, int(math.ceil(math.log10(hi / lo) * points_per_decade)) + 1) if hi > lo else 1
    grid = np.logspace(math.log10(lo), math.log10(hi), n)
    tol = sigma_tolerance(law.sample_time)
    scen = []
    stable_sets = []
    refined_total = 0
    for i, (law_plant, _, loop, modes) in enumerate(models):
        law_i, real = laws[law_plant.m]

        def f(k, loop=loop, modes=modes, law_i=law_i, real=real):
            return decay_rate(loop, modes, law_i, k, realisation=real)

        pts, refined, worst = _scan_scenario(f, grid, tol, decay_rates(loop, modes, law_i, grid, realisation=real))
        refined_total += refined
        # walk the verdicts, bisecting each change
        stable_iv: list[tuple[float, float]] = []
        unstable_iv: list[tuple[float, float]] = []
        start, verdict = pts[0]
        for (ka, va), (kb, vb) in zip(pts[:-1], pts[1:]):
            if va != vb:
                edge = _bisect(f, ka, kb, va, tol)
                (stable_iv if verdict else unstable_iv).append((start, edge))
                start, verdict = edge, vb
        (stable_iv if verdict else unstable_iv).append((start, float(grid[-1])))
        scen.append(SampledScenario(i, tuple(unstable_iv), worst))
        stable_sets.append(stable_iv)
    # intersection of the scenarios' stable sets, without windows too narrow to rely on
    common = stable_sets[0]
    for other in stable_sets[1:]:
        common = [(max(a, c), min(b, d)) for a, b in common for c, d in other if min(b, d) > max(a, c)]
    # (a window spanning the whole checked range is kept however narrow: a single wall [k, k] can be held)
    whole = [(a, b) for a, b in common if a <= lo * (1 + 1e-12) and b >= hi * (1 - 1e-12)]
    common = [(a, b) for a, b in common if b > a * (1 + _MIN_WIDTH) or (a, b) in whole]
    return SampledReport(
        float(law.sample_time),
        int(law.delay_samples),
        law.method,
        law.prewarp,
        (float(lo), float(hi)),
        int(n),
        refined_total,
        tol,
        tuple(scen),
        tuple(sorted(common)),
        None
        if runtime.wall_stiffness is None
        else (float(runtime.wall_stiffness[0]), float(runtime.wall_stiffness[1])),
    )


def check_required_walls(plant: Plant, design: Design, runtime: Runtime) -> SampledReport:
    """:func:`check_sampled` over exactly the required walls ``runtime.wall_stiffness`` [N/m] (what a status needs)."""
    walls = runtime.wall_stiffness
    if walls is None:
        raise ValueError("check_required_walls: runtime.wall_stiffness is not set; set the walls the loop must hold")
    return check_sampled(plant, design, runtime.model_copy(update={"wall_range": tuple(walls)}))


#: largest relative change :func:`sampled_margins` looks for, and the width it bisects to
_MARGIN_CAP = 0.5
_MARGIN_TOL = 1e-3


def sampled_margins(plant: Plant, design: Design, runtime: Runtime, *, points_per_decade: int = 20) -> dict:
    """The largest relative changes of arm mass, base mass and base stiffness for which the required walls still hold.

    For each quantity and direction, bisection (to ``1e-3``, capped at 50 %) on
    the change ``e``: the arm's mass times ``1 - e`` (from the low end of a mass
    range) or ``1 + e`` (from its high end), every base mode's mass or stiffness
    times ``1 -/+ e``, the law unchanged; a change holds when the loop decays
    (``ln|z|/Ts < -tol``) against every wall of a log grid of ``points_per_decade``
    walls per decade over ``runtime.wall_stiffness`` [N/m], for every base scenario.

    Returns
    -------
    dict
        ``{"changes": {"arm_mass" | "base_mass" | "base_stiffness": {"decrease", "increase"}}, "cap", "tolerance",
        "method"}``,
        changes as fractions.
    """
    assert runtime.wall_stiffness is not None  # margins are of the required walls; callers ask only when they are given
    lo, hi = runtime.wall_stiffness
    n = max(2, int(math.ceil(math.log10(hi / lo) * points_per_decade)) + 1) if hi > lo else 1
    walls = np.logspace(math.log10(lo), math.log10(hi), n)
    tol = sigma_tolerance(runtime.sample_time)
    checked = plant.check_pairs(MASS_POINTS)
    lightest, heaviest = min(checked, key=lambda pr: pr[1]), max(checked, key=lambda pr: pr[1])
    design_models = loop_models(plant, design, pairs=plant.mass_pairs)
    ends = {False: loop_models(plant, design, pairs=(lightest,)), True: loop_models(plant, design, pairs=(heaviest,))}
    laws = _laws(design_models + ends[False] + ends[True], runtime)

    # the wall that failed last is tried first: a change that fails there costs one exponential, not one a wall
    failed = [0]

    def holds(kind: str, factor: float) -> bool:
        for law_plant, _, loop, modes in ends[factor > 1] if kind == "arm_mass" else design_models:
            law, real = laws[law_plant.m]
            mo = np.array(modes, dtype=float)
            if kind == "arm_mass":
                loop = loop.with_plant_mass(loop.mp * factor)
            elif kind == "base_mass":
                mo[:, 0] *= factor
            else:
                mo[:, 2] *= factor
            if decay_rates(loop, mo, law, walls[failed[0] : failed[0] + 1], realisation=real)[0] >= -tol:
                return False
            sig = decay_rates(loop, mo, law, walls, realisation=real)
            if np.max(sig) >= -tol:
                failed[0] = int(np.argmax(sig >= -tol))
                return False
        return True

    out = {}
    for kind in ("arm_mass", "base_mass", "base_stiffness"):
        out[kind] = {
            "decrease": _largest_change(lambda e, kind=kind: holds(kind, 1.0 - e)),
            "increase": _largest_change(lambda e, kind=kind: holds(kind, 1.0 + e)),
        }
    return {
        "changes": out,
        "cap": _MARGIN_CAP,
        "tolerance": _MARGIN_TOL,
        "method": (
            f"bisection on closed-loop eigenvalues against {n} log-spaced walls over [{lo:.4g}, {hi:.4g}] N/m, "
            "law unchanged"
        ),
    }


def _largest_change(holds) -> float:
    """Largest ``e`` in ``[0, cap]`` with ``holds(e)`` (assuming it holds below it), to :data:`_MARGIN_TOL`; 0 when
    ``holds(0)`` fails.
    """
    if not holds(0.0):
        return 0.0
    if holds(_MARGIN_CAP):
        return _MARGIN_CAP
    a, b = 0.0, _MARGIN_CAP
    while b - a > _MARGIN_TOL:
        mid = 0.5 * (a + b)
        a, b = (mid, b) if holds(mid) else (a, mid)
    return a


class SampledLoop(Criterion):
    """The sampled loop, at the runtime's sample time, stable against every required wall.

    Always required by the verdict (:func:`synth.verdict.required_walls` says which walls);
    the exchange imposes it only with ``runtime.wall_stiffness`` (its walls and circle points,
    :mod:`synth.synthesis.exchange`). Judged from :attr:`Evidence.sampled`.
    """

    key = "sampled"
    name = "sampled loop"
    continuous = False

    def holds(self, ev: Evidence) -> bool:
        return ev.sampled is not None and ev.sampled.required_holds is True

    def failures(self, ev: Evidence) -> list[str]:
        return [] if ev.sampled is None else list(ev.sampled.failures())


#: the built-in instance
SAMPLED = SampledLoop()
