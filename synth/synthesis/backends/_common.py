"""Vectorised NumPy evaluation shared by the ``scipy`` and ``cvxpy`` backends.

Candidates are rows of a matrix ``X`` shaped ``(S, n)`` in the layout's log
coordinates (:class:`synth.synthesis.layout.Layout`); frequencies ``w`` are in rad/s.
Responses come back shaped ``(scenario, S, frequency)``, computed with the very
functions of :mod:`synth.model.loop` the certificate uses.
"""

from __future__ import annotations

import numpy as np

from synth.criteria.crossing import CROSSING_MARGIN, crossing_measure, crossing_point
from synth.criteria.passivity import PASSIVE_MARGIN, passivity_measure
from synth.errors import ProblemError
from synth.model.cplx import Cplx, jw
from synth.model.loop import c_and_delta, filter_response, phase_radius
from synth.problem.kinds import Environment, Phase

__all__ = [
    "Responses",
    "responses",
    "objective_rows",
    "ratio_rows",
    "crossing_rows",
    "passive_rows",
    "violation_rows",
    "structure_rows",
    "require_continuous",
    "ratio_smooth",
]


class Responses:
    """``A``, ``beta = delta/Q``, ``P = 1/Q``, ``c`` and ``delta`` of candidates ``X`` at ``w``.

    Attributes
    ----------
    w : ndarray, shape (nw,)
        Frequencies [rad/s].
    A : ndarray, shape (nw,)
        ``A = Z_d/(m s^2)`` (eq. 3.49), the same for every candidate.
    beta : ndarray, shape (n_scen, S, nw)
        ``delta/Q``: ``B A G_b`` (position scheme) or ``K G_b`` (force scheme).
    P : ndarray, shape (S, nw)
        ``1/Q(jw)``.
    """

    def __init__(self, w, A, beta, P):
        self.w, self.A, self.beta, self.P = w, A, beta, P

    @property
    def c(self) -> np.ndarray:
        """``c = A Q``, shape (S, nw)."""
        return self.A[None, :] / self.P

    @property
    def delta(self) -> np.ndarray:
        """``delta = beta Q``, shape (n_scen, S, nw)."""
        return self.beta / self.P[None]


def responses(ctx, X: np.ndarray, w: np.ndarray) -> Responses:
    """Evaluate candidates ``X`` (rows, log coordinates) of context ``ctx`` at ``w`` [rad/s]."""
    X = np.asarray(X, dtype=float).reshape(-1, ctx.layout.n)
    w = np.asarray(w, dtype=float)
    lay, pl = ctx.layout, ctx.plant
    if X.shape[0] == 0:
        empty = np.zeros((0, w.size), dtype=complex)
        return Responses(w, _a_of(pl, w), np.zeros((len(pl.modes), 0, w.size), dtype=complex), empty)
    cols = [X[:, i : i + 1] for i in range(lay.n)]
    kp, kd, _ = lay.gains(pl, cols)
    s = jw(w[None, :])
    q = filter_response(lay.filt.sections(cols[lay.n_servo :]), s).to_complex()
    q = np.broadcast_to(q, (X.shape[0], w.size))
    one = Cplx(np.ones((X.shape[0], w.size)), np.zeros((X.shape[0], w.size)))
    betas = []
    a = None
    for modes in pl.modes:
        c, d = c_and_delta(pl, modes, s, one, kp, kd)
        a = c.to_complex()[0]
        betas.append(np.broadcast_to(d.to_complex(), (X.shape[0], w.size)))
    return Responses(w, a, np.array(betas), 1.0 / q)


def _a_of(plant, w: np.ndarray) -> np.ndarray:
    s = 1j * w
    return (plant.md * s**2 + plant.bd * s + plant.kd) / (plant.m * s**2)


def objective_rows(ctx, X: np.ndarray) -> np.ndarray:
    """``J`` of every candidate (shape ``(S,)``): the problem's objective, worst over base models."""
    r = responses(ctx, X, ctx.w_obj)
    A = r.A[None, None, :]
    e2 = np.abs(A * (r.P[None] + r.beta) / (A + r.beta) - 1.0) ** 2
    if ctx.obj_kind == "max":
        per = np.sqrt(e2.max(axis=2))
    else:
        per = e2 @ ctx.scale_obj
    return per.max(axis=0) if per.shape[1] else np.zeros(0)


def ratio_rows(ctx, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(3.55) ratio ``gamma |delta| / d(c)`` of every candidate at ``w``, worst over base models, shape (S, nw)."""
    r = responses(ctx, X, w)
    rad = phase_radius(r.c)
    g = ctx.plant.gamma * np.abs(r.delta).max(axis=0)
    return g / np.maximum(rad, np.finfo(float).tiny) if g.size else np.zeros((0, w.size))


def crossing_rows(ctx, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """:func:`synth.criteria.crossing.crossing_measure` with :data:`~synth.criteria.crossing.CROSSING_MARGIN`, worst over base models, shape (S, nw).

    Positive where ``T`` may reach the negative real axis.
    """
    r = responses(ctx, X, w)
    return crossing_measure(crossing_point(r.c[None], r.delta), CROSSING_MARGIN).max(axis=0)


def passive_rows(ctx, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """:func:`synth.criteria.passivity.passivity_measure` with :data:`~synth.criteria.passivity.PASSIVE_MARGIN`, worst over base models, shape (S, nw).

    Positive where ``T`` is not passive with that margin. With ``s = jw``,
    ``T = (1 + delta)/(m s^2 (c + delta)) = -(P + beta)/(m w^2 (A + beta))``,
    a positive multiple of ``(P + beta)/(A + beta)`` with the sign changed.
    """
    return passivity_measure(-admittance_scaled(ctx, X, w), PASSIVE_MARGIN).max(axis=0)


def admittance_scaled(ctx, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``-m w^2 T = (P + beta)/(A + beta)`` of every candidate at ``w``, shape (n_scen, S, nw)."""
    r = responses(ctx, X, w)
    return (r.P[None] + r.beta) / (r.A[None, None, :] + r.beta)


def violation_rows(ctx, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The criterion's relative violation at ``w`` (<= 0 holds), shape (S, nw).

    ``phase: unknown``: ``ratio/max_ratio - 1``; ``phase: known``:
    :func:`crossing_rows`; with ``environment: passive`` the larger of that and
    :func:`passive_rows`.
    """
    if ctx.problem.robustness.phase == Phase.UNKNOWN:
        v = ratio_rows(ctx, X, w) / ctx.problem.robustness.max_ratio - 1.0
    else:
        v = crossing_rows(ctx, X, w)
    if ctx.problem.robustness.environment == Environment.PASSIVE:
        v = np.maximum(v, passive_rows(ctx, X, w))
    return v


def ratio_smooth(c: Cplx, g2, rho, *, fmin=np.minimum) -> list:
    """(3.55) as two rows ``<= 0`` that are smooth where the ratio's closed form is not (docs/theory.md section 4).

    For each ray of the bad set, ``(g^2 - rho^2 d^2)/(g^2 + rho^2 d^2)`` with
    ``d^2 = (Im c^2 + min(0, u)^2)/|1 - c|^2``, ``u`` in ``{Re c - 1, Re c - |c|^2}``;
    ``g^2 = gamma^2 |delta|^2`` and ``rho`` the target ``robustness.max_ratio``.
    ``c`` a :class:`Cplx` of NumPy arrays (``|1 - c|^2`` floored at the smallest
    normal float) or of CasADi expressions (with ``fmin=casadi.fmin``).
    """
    rows = []
    for u in (c.re - 1.0, c.re - c.abs2()):
        # |1 - c|^2 formed anew for each ray, as the IPOPT graph always had it: one shared node changes the rounding of its exact derivatives (and the last digits of designs)
        d2 = (c.im * c.im + fmin(0.0, u) ** 2) / _floored((1.0 - c).abs2())
        rows.append((g2 - rho * rho * d2) / (g2 + rho * rho * d2))
    return rows


def _floored(v):
    """``v`` floored at the smallest normal float when it is a NumPy array (a CasADi expression as it is)."""
    return np.maximum(v, np.finfo(float).tiny) if isinstance(v, np.ndarray) else v


def structure_rows(ctx) -> np.ndarray:
    """Rows ``a`` with ``a @ x <= 0`` over the full layout (servo columns zero): the filter's order conditions."""
    lin = ctx.layout.filt.linear_constraints()
    out = np.zeros((lin.shape[0], ctx.layout.n))
    if lin.size:
        out[:, ctx.layout.n_servo :] = lin
    return out


def require_continuous(ctx, backend: str) -> None:
    """Refuse a problem whose sampled-loop constraint (``runtime.wall_stiffness``) or several masses ``backend`` does not impose.

    Raises
    ------
    synth.errors.ProblemError
        Naming the key and the backends that impose it.
    """
    if ctx.problem.runtime.wall_stiffness is not None:
        raise ProblemError(
            "runtime.wall_stiffness",
            f"is a sampled-loop constraint the {backend} backend does not impose",
            "use the default backend (it switches to the sampled one), or remove runtime.wall_stiffness",
        )
    if ctx.plant.mass_models:
        raise ProblemError(
            "manipulator",
            f"several masses (an arm's poses or a mass range) are models the {backend} backend does not design for",
            "use the default backend (ipopt)",
        )
