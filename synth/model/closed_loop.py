"""The sampled contact loop as a model: the controller as it runs, the plant held between samples, against a wall.

The controller is exactly the one :func:`synth.model.law.discrete_law` gives (or a
:class:`~synth.model.stock_law.StockLaw`):

    F[k] = H(z) F_e[k] + kp (X_0 - X_r[k]) - kd V_r[k],

sampled every ``Ts`` seconds, ``H(z)`` realised as the cascade of second-order
sections the exported runtimes run, ``X_r = X - X_b`` the measured relative
position [m] and ``V_r`` its measured velocity [m/s], the force applied
``delay_samples`` samples after it was computed, through a zero-order hold. The
plant (:mod:`synth.model.contact_plant`) is the manipulator's mass ``m`` [kg] on
the base modes of one scenario against a linear wall ``F_e = -k_e X - b_e V`` [N],
discretised exactly with a zero-order hold on ``F``.

Terms:

- *realisation*: the state space ``(A, B, C, D)`` of the force path in discrete time.
- *closed-loop matrix* ``M``: ``xi[k+1] = M xi[k]``, ``xi`` the plant state at the
  sampling instants, the law's state and the forces computed but not yet applied.
- *decay rate* ``sigma = max ln|z| / Ts`` [1/s] over the eigenvalues ``z`` of ``M``:
  negative when the loop decays. The criterion that judges it, with its
  tolerance, is :mod:`synth.criteria.sampled_loop`.
- *loop models*: the loops one design runs in, one per base scenario and
  ``(law mass, plant mass)`` pair (:meth:`synth.model.plant.Plant.check_pairs`).

Realising ``H(z)`` as sections (not from its expanded polynomials) keeps the
eigenvalues accurate when ``Ts`` is small.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.model.contact_plant import mass_state_spaces, plant_state_space
from synth.model.design import Design
from synth.model.law import DiscreteLaw, runtime_law
from synth.model.plant import MASS_CHECKS, Plant
from synth.model.sections import sos_state_space
from synth.model.stock_law import StockLaw
from synth.problem.spec import Runtime

__all__ = [
    "EDGE_RTOL",
    "MASS_POINTS",
    "WallIntervals",
    "closed_loop_matrix",
    "decay_rate",
    "decay_rates",
    "discrete_responses",
    "discretise_plant",
    "discretised_walls",
    "law_realisation",
    "loop_from_discrete",
    "loop_laws",
    "loop_models",
    "loop_responses",
    "sigma_tolerance",
    "smoothing_realisation",
    "wall_intervals",
]


_Z_TOL = 1e-7  # |ln|z|| below this counts as on the unit circle (not asymptotically stable)
#: relative width to which the edges of stable wall intervals are bisected
EDGE_RTOL = 1e-7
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
    return loop_from_discrete(ad, bd, c, law, realisation)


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
            loop_from_discrete(ad, bd, c, law, real)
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


def loop_from_discrete(ad: np.ndarray, bd: np.ndarray, c: np.ndarray, law: DiscreteLaw, realisation) -> np.ndarray:
    """The closed-loop matrix ``M`` from the held plant ``(ad, bd, c)`` (one entry of :func:`discretised_walls`) and
    the law's ``realisation`` (:func:`law_realisation` of ``law`` when None).
    """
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
        ev = np.linalg.eigvals(loop_from_discrete(ad, bd, c, law, realisation))
    else:
        ev = np.linalg.eigvals(
            closed_loop_matrix(plant, modes, law, wall_stiffness, wall_damping, realisation=realisation)
        )
    mag = np.abs(ev)
    mag = mag[mag > 0.0]
    return float(np.max(np.log(mag)) / law.sample_time) if mag.size else -math.inf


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


def loop_laws(models, runtime: Runtime) -> dict:
    """The sampled law and its realisation for each distinct law of ``models`` (:func:`loop_models`),
    keyed by law mass.
    """
    out: dict = {}
    for law_plant, dm, _, _ in models:
        if law_plant.m not in out:
            law = runtime_law(law_plant, dm, runtime)
            out[law_plant.m] = (law, law_realisation(law))
    return out


@dataclass(frozen=True)
class WallIntervals:
    """The walls [N/m] one loop holds over a checked range: ``stable`` and ``unstable`` intervals (together the
    range), the worst ``sigma`` [1/s] met and how many points between grid points were refined.
    """

    stable: tuple[tuple[float, float], ...]
    unstable: tuple[tuple[float, float], ...]
    worst: float
    refined: int


def wall_intervals(
    loop: Plant, modes: np.ndarray, law: DiscreteLaw, realisation, grid: np.ndarray, tol: float
) -> WallIntervals:
    """The stable and unstable walls of the loop of ``law`` (its ``realisation``) on ``loop`` with base ``modes``,
    over the log ``grid`` of walls [N/m]: stable where ``sigma < -tol`` [1/s].

    The grid's verdicts, with the local extremes of ``sigma`` nearest the boundary
    refined between grid points (:func:`_scan_scenario`), and each change of verdict
    bisected to a relative width of :data:`EDGE_RTOL`.
    """

    def f(k):
        return decay_rate(loop, modes, law, k, realisation=realisation)

    pts, refined, worst = _scan_scenario(f, grid, tol, decay_rates(loop, modes, law, grid, realisation=realisation))
    stable: list[tuple[float, float]] = []
    unstable: list[tuple[float, float]] = []
    start, verdict = pts[0]
    for (ka, va), (kb, vb) in zip(pts[:-1], pts[1:]):
        if va != vb:
            edge = _bisect(f, ka, kb, va, tol)
            (stable if verdict else unstable).append((start, edge))
            start, verdict = edge, vb
    (stable if verdict else unstable).append((start, float(grid[-1])))
    return WallIntervals(tuple(stable), tuple(unstable), worst, refined)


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
    while b / a - 1.0 > EDGE_RTOL:
        mid = math.sqrt(a * b)
        if (f(mid) < -tol) == stable_a:
            a = mid
        else:
            b = mid
    return math.sqrt(a * b)
