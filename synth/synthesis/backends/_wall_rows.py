"""The sampled loop as smooth constraints with exact derivatives (docs/theory.md section 7), for the IPOPT backend.

For a plant model and a wall ``k_e`` [N/m] the zero-order-hold discretisation of
plant and wall does not depend on the design (:func:`synth.model.closed_loop.discretised_walls`,
computed once per model and wall). At a point ``z`` of the circle
``|z| = r = exp(SIGMA_MIN Ts)`` the closed-loop characteristic polynomial
``a(z)`` is, up to the design-independent factor ``(z + 1)^n A(z)`` and a
positive constant, the value :func:`synth.model.law.characteristic_value`: the
continuous ``H`` polynomials at the Tustin point ``s = k (z - 1)/(z + 1)`` (the
same map and prewarp as the certified ``H(z)``, :func:`synth.model.law.tustin_gain`,
:func:`synth.model.law.prewarp_rule`) and the plant's responses at ``z``
(:func:`synth.model.closed_loop.loop_responses`, the sensor's smoothing included).

The constraint at each slot ``(model, wall, theta)`` is

    Re{ a(z) / c(z) } >= FLOOR,     z = r e^{j theta},

with ``c`` the central polynomial: the current iterate's ``a`` with the roots
that lie outside ``|z| < r`` reflected inside (so ``c`` is Schur in that disc).
With ``c`` Schur, ``Re{a conj(c)} > 0`` on the whole circle implies every root of
``a`` lies inside it (Henrion, Sebek, Kucera 2003): the loop decays faster than
``SIGMA_MIN``. Dividing by ``c`` instead of multiplying by ``conj(c)`` keeps each
constraint O(1) (it is 1 at the iterate). The angles are a fixed log grid of
``theta = w Ts`` (``w`` in rad/s, ``0`` and ``pi`` included) and the angles of the
iterate's slowest closed-loop eigenvalues and those the exchange passes in
(:class:`synth.synthesis.backends.base.SampledSlots`); walls are exchanged by
:mod:`synth.synthesis.exchange`. The eigenvalue check of :mod:`synth.criteria.sampled_loop` stays the judge.
"""

from __future__ import annotations

import math

import numpy as np

from synth.model.closed_loop import (
    decay_rates,
    discretised_walls,
    law_realisation,
    loop_from_discrete,
    loop_responses,
)
from synth.model.cplx import Cplx
from synth.model.law import characteristic_value, prewarp_rule, runtime_law, tustin_gain

__all__ = [
    "SIGMA_MIN",
    "FLOOR",
    "SLOTS",
    "N_PARAMS",
    "slot_parameters",
    "models_of",
    "remember_angles",
    "decay_on_walls",
    "open_slots",
    "slot_count",
]

#: the decay rate the constraint imposes on the sampled loop against every constrained wall [1/s]
SIGMA_MIN = -0.05
#: lower bound of ``Re{a/c}`` at every slot (1 at the iterate)
FLOOR = 0.02
#: sampled slots per plant model in the compiled NLP (unused ones are open)
SLOTS = 80
#: reals per slot: s, z^d, P_x, P_v, P_f, 1/c (complex pairs)
N_PARAMS = 12

_GRID_ANGLES = 8
_EIGEN_ANGLES = 6


def models_of(ctx):
    """The plant models the sampled constraint covers: ``(law plant, design factor, plant for the loop, base modes)``
    per model.

    Every base model at each of the design's mass pairs: the plant's mass, both ends and
    the middle of a mass range, an arm's design poses (the judge,
    :func:`synth.criteria.sampled_loop.check_sampled`, also checks points between; one that
    fails there joins through the wall exchange). The design factor scales the servo
    gains where the law follows the mass.
    """
    pl = ctx.plant
    out = []
    for law_m, mp in pl.mass_pairs:
        law = pl.at_masses(law_m, law_m) if pl.mass_models else pl
        out.extend((law, pl.gain_scale(law_m), law.with_plant_mass(mp), modes) for modes in pl.modes)
    return out


def _laws(ctx, design):
    """Per model of :func:`models_of`: ``(law plant, gain scale, plant of the loop, base modes, sampled law, its
    realisation)``, once per design and context.
    """
    key = ("sampled-laws", float(design.kp), float(design.kd), design.sections)

    def make():
        out = []
        for law_plant, scale, loop_plant, modes in models_of(ctx):
            law = runtime_law(law_plant, design.scaled_gains(scale), ctx.problem.runtime)
            out.append((law_plant, scale, loop_plant, modes, law, law_realisation(law)))
        return out

    return ctx.cache(key, make)


def _grid_angles(sample_time: float) -> np.ndarray:
    """``theta = w Ts`` for ``w`` log-spaced from 0.1 rad/s to the Nyquist frequency, with 0 and pi."""
    w = np.logspace(-1.0, math.log10(math.pi / sample_time), _GRID_ANGLES - 1)
    return np.unique(np.r_[0.0, w * sample_time, math.pi].clip(0.0, math.pi))


def _discrete(ctx, loop_plant, modes, wall: float):
    """The plant's zero-order hold against ``wall`` [N/m]; :func:`discretised_walls` computes each once."""
    return discretised_walls(loop_plant, modes, np.array([wall]), ctx.problem.runtime.sample_time)[0]


def _points(ctx, law, real, loop_plant, modes, wall, angles):
    """Angles of one (model, wall) pair (with the exchange's ``angles``) and the iterate's eigenvalues of that loop."""
    rt = ctx.problem.runtime
    phi, gamma, c = _discrete(ctx, loop_plant, modes, wall)
    ev = np.linalg.eigvals(loop_from_discrete(phi, gamma, c, law, real))
    upper = ev[ev.imag >= 0.0]
    slow = upper[np.argsort(-np.abs(upper))][:_EIGEN_ANGLES]
    extra = angles.get(_angle_key(loop_plant, modes, wall), ())
    theta = np.unique(np.r_[_grid_angles(rt.sample_time), np.abs(np.angle(slow)), list(extra)])
    return theta, ev, (phi, gamma, c)


def slot_count(ctx) -> int:
    """Sampled slots of the compiled NLP: :data:`SLOTS` per model of :func:`models_of`."""
    return SLOTS * len(models_of(ctx))


def _angle_key(loop_plant, modes, wall) -> tuple:
    return (loop_plant.mp, modes.tobytes(), float(wall))


def slot_parameters(ctx, x: np.ndarray, walls: np.ndarray, angles) -> tuple[np.ndarray, int]:
    """The ``(slot_count, N_PARAMS)`` parameters of the sampled slots at iterate ``x`` and how many are used.

    Every model of :func:`models_of` is constrained against each of ``walls``
    [N/m], at the fixed angles, the iterate's slowest eigenvalues' and the
    exchange's ``angles`` (:class:`synth.synthesis.backends.base.SampledSlots`).
    When more slots are needed than there are, the ends of the required range
    (``runtime.wall_stiffness``) go in first, so the decay margin :data:`SIGMA_MIN`
    is imposed there in every solve; then the other walls, slowest decaying first,
    while they fit (the judge finds those left out, and the exchange starts afresh).
    """
    rt = ctx.problem.runtime
    ts = rt.sample_time
    design = ctx.design(x)
    r = math.exp(SIGMA_MIN * ts)
    ff = None if rt.force_filter is None else rt.force_filter.coefficient
    ends = () if rt.wall_stiffness is None else tuple(float(v) for v in rt.wall_stiffness)
    blocks = []
    masses = bool(ctx.plant.mass_models)
    for law_plant, scale, loop_plant, modes, law, real in _laws(ctx, design):
        dm = design.scaled_gains(scale)
        k_t = tustin_gain(ts, prewarp_rule(law_plant, ts, rt.method, rt.prewarp))
        for wall in np.asarray(walls, dtype=float):
            theta, ev, disc = _points(ctx, law, real, loop_plant, modes, wall, angles)
            z = r * np.exp(1j * theta)
            px, pv, pf = loop_responses(*disc, z, ff)
            s = k_t * (z - 1.0) / (z + 1.0)
            zd = z**rt.delay_samples
            cur = characteristic_value(
                law_plant, dm.scheme, dm.sections, dm.kp, dm.kd, _c(s), _c(zd), (_c(px), _c(pv), _c(pf))
            ).to_complex()
            central = cur * _reflection(z, ev, r, ts)
            inv = 1.0 / central
            cols = [
                s.real,
                s.imag,
                zd.real,
                zd.imag,
                px.real,
                px.imag,
                pv.real,
                pv.imag,
                pf.real,
                pf.imag,
                inv.real,
                inv.imag,
            ]
            if masses:
                cols += [np.full(z.size, law_plant.m), np.full(z.size, scale)]
            end = any(math.isclose(wall, e, rel_tol=1e-12) for e in ends)
            blocks.append((not end, -float(np.max(np.abs(ev))) if ev.size else 0.0, len(blocks), np.column_stack(cols)))
    n = slot_count(ctx)
    rows, used = [], 0
    for *_, block in sorted(blocks, key=lambda b: b[:3]):
        if used + block.shape[0] <= n:
            rows.append(block)
            used += block.shape[0]
    out = np.vstack(rows) if rows else np.zeros((0, N_PARAMS + 2 * masses))
    return np.vstack([out, open_slots(n, masses)[0][used:]]), used


def open_slots(n: int, masses: bool = False) -> tuple[np.ndarray, int]:
    """Parameters of ``n`` unused slots (finite values; their bounds are open) and 0 used; with ``masses`` each also
    holds a law mass and gain scale of 1.
    """
    fill = np.zeros((n, N_PARAMS + (2 if masses else 0)))
    fill[:, 2] = fill[:, 10] = 1.0
    if masses:
        fill[:, N_PARAMS:] = 1.0
    return fill, 0


def _reflection(z: np.ndarray, ev: np.ndarray, r: float, sample_time: float) -> np.ndarray:
    """``prod (z - p')/(z - p)`` over the eigenvalues ``p`` not inside ``|z| < r``, each ``p'`` its reflection inside.

    ``p' = (r^2/|p|) exp(SIGMA_MIN Ts) e^{j arg p}``: the central polynomial is the
    iterate's with those roots moved inside, so it is Schur in the disc.
    """
    out = np.ones(z.size, dtype=complex)
    for p in ev[np.abs(ev) >= r]:
        q = (r * r / abs(p)) * math.exp(SIGMA_MIN * sample_time) * np.exp(1j * np.angle(p))
        out *= (z - q) / (z - p)
    return out


def _c(v: np.ndarray) -> Cplx:
    return Cplx(np.real(v), np.imag(v))


def remember_angles(ctx, x: np.ndarray, walls: np.ndarray, angles) -> dict:
    """After a solve: ``angles`` with those of the eigenvalues outside ``|z| < r`` at ``walls`` [N/m] joined to those
    walls' (at most 8 a wall).

    Returns a new mapping; ``angles`` is not changed.
    """
    rt = ctx.problem.runtime
    design = ctx.design(x)
    r = math.exp(SIGMA_MIN * rt.sample_time)
    out = dict(angles)
    for _, _, loop_plant, modes, law, real in _laws(ctx, design):
        for wall in np.asarray(walls, dtype=float):
            _, ev, _ = _points(ctx, law, real, loop_plant, modes, wall, out)
            bad = np.abs(np.angle(ev[np.abs(ev) >= r]))
            if bad.size:
                key = _angle_key(loop_plant, modes, wall)
                out[key] = tuple(np.unique(np.r_[out.get(key, ()), bad]))[-8:]
    return out


def decay_on_walls(ctx, design, walls: np.ndarray) -> np.ndarray:
    """Worst ``sigma = ln|z|/Ts`` [1/s] of the sampled loop against each wall [N/m], worst over the models of
    :func:`models_of` (the judge's eigenvalues).
    """
    walls = np.asarray(walls, dtype=float)

    def make():
        out = np.full(walls.size, -np.inf)
        for _, _, loop_plant, modes, law, real in _laws(ctx, design):
            out = np.maximum(out, decay_rates(loop_plant, modes, law, walls, realisation=real))
        return np.where(np.isfinite(out), out, 1e6)

    return ctx.cache(("sampled-decay", float(design.kp), float(design.kd), design.sections, walls.tobytes()), make)
