"""Vectorised NumPy evaluation shared by the ``scipy`` and ``cvxpy`` backends.

Candidates are rows of a matrix ``X`` shaped ``(S, n)`` in the layout's log
coordinates (:class:`synth.synthesis.layout.Layout`); frequencies ``w`` are in rad/s.
Responses come back shaped ``(scenario, S, frequency)``, computed with the very
functions of :mod:`synth.model.loop` the certificate uses.
"""

from __future__ import annotations

import numpy as np

from synth.criteria.ratio import ratio_smooth
from synth.errors import ProblemError
from synth.model.cplx import Cplx, jw
from synth.model.loop import c_and_delta, filter_response

__all__ = [
    "Responses",
    "responses",
    "objective_rows",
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


def violation_rows(ctx, X: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The imposed criteria's relative violation at ``w`` (<= 0 holds), the largest of them, shape (S, nw).

    Each criterion's :meth:`~synth.criteria.criterion.Criterion.candidate_violation`
    (``phase: unknown``: ``ratio/max_ratio - 1``; ``phase: known``: the crossing measure;
    with ``environment: passive`` also the passivity measure).
    """
    v = None
    for crit in ctx.imposed:
        part = crit.candidate_violation(ctx.problem, ctx.plant.gamma, responses(ctx, X, w))
        v = part if v is None else np.maximum(v, part)
    return v


def structure_rows(ctx) -> np.ndarray:
    """Rows ``a`` with ``a @ x <= 0`` over the full layout (servo columns zero): the filter's order conditions."""
    lin = ctx.layout.filt.linear_constraints()
    out = np.zeros((lin.shape[0], ctx.layout.n))
    if lin.size:
        out[:, ctx.layout.n_servo :] = lin
    return out


def require_continuous(ctx, backend: str) -> None:
    """Refuse a problem whose sampled-loop constraint (``runtime.wall_stiffness``) or several masses ``backend`` does
    not impose.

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
