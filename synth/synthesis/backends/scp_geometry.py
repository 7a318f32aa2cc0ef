"""The sets of the cvxpy backend in ``P = 1/Q`` coordinates (docs/theory.md sections 2 and 4), with signed distances and
normals.

:func:`bad_set` is where the (3.55) ratio reaches its target (two convex pieces),
:func:`crossing_set` where ``T`` may cross the negative real axis, and
:func:`passive_set` the two half-planes where ``T`` is not passive; see
:mod:`synth.synthesis.backends.cvxpy_scp` for how the steps use them. Complex
values are those of one frequency [rad/s] each.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["bad_set", "crossing_set", "passive_set"]


def bad_set(P, A, R):
    """Signed distance from ``P`` to the two convex pieces of ``S`` and their outward normals.

    ``S = union_{u >= 0} disk(u A, R |1 - u|)`` is where the (3.55) ratio is
    ``>= rho`` when ``R = gamma |beta| / rho`` (module docstring). Piece 0:
    ``u in [0, 1]``, piece 1: ``u >= 1``.

    Parameters
    ----------
    P, A : complex array_like
        ``1/Q(jw)`` and ``A(jw)`` (broadcast together).
    R : float array_like
        Radius scale ``gamma |beta| / rho``; needs ``R < |A|`` (else ``S`` is the plane).

    Returns
    -------
    h : ndarray, shape (2, ...)
        Signed distance, positive outside the piece (for points inside, minus the
        distance to its boundary).
    n : complex ndarray, shape (2, ...)
        Unit outward normal at the boundary point ``q = P - h n``: the half-plane
        ``Re(conj(n) (X - q)) >= 0`` does not meet the piece.
    """
    P, A, R = np.broadcast_arrays(
        np.asarray(P, dtype=complex), np.asarray(A, dtype=complex), np.asarray(R, dtype=float)
    )
    a = np.abs(A)
    rot = np.conj(A) / a
    pr = P * rot  # A on the positive real axis
    x, yy = pr.real, np.abs(pr.imag)
    sy = np.where(pr.imag < 0, -1.0, 1.0)
    k = np.minimum(R / a, 1.0 - 1e-15)
    s1 = np.sqrt(1.0 - k * k)
    pp = x + 1j * yy
    hs, ns = [], []
    for piece in (0, 1):
        # nearest disk of the family: minimise |P - u A| - R |1 - u| over u (convex), closed form
        if piece == 0:
            u = np.clip((x - k * yy / s1) / a, 0.0, 1.0)
            rad = R * (1.0 - u)
            psi = np.arctan2(yy, x)
            arc = psi >= np.arccos(k)  # nearest boundary on the circle |P| = R, else on the tangent from A
            n_in = np.where(arc, np.exp(1j * psi), k + 1j * s1)
            h_in = np.where(arc, np.abs(pp) - R, x * k + yy * s1 - R)
        else:
            u = np.maximum((x + k * yy / s1) / a, 1.0)
            rad = R * (u - 1.0)
            n_in = (-k + 1j * s1) + 0.0 * x  # the cone's upper edge
            h_in = -(x - a) * k + yy * s1
        dv = pp - u * a
        dist = np.abs(dv)
        h_out = dist - rad
        out = h_out > 0
        n = np.where(out, dv / np.where(dist > 0, dist, 1.0), n_in)
        hs.append(np.where(out, h_out, h_in))
        ns.append(np.conj(rot) * (n.real + 1j * sy * n.imag))
    return np.array(hs), np.array(ns)


def crossing_set(Y, A_plus_beta, margin: float):
    """Signed distance from ``Y = P + beta`` to the cone where ``T`` may cross the negative real axis.

    ``v = (c + delta)/(1 + delta) = (A + beta)/(P + beta)``; the IPOPT backend's
    criterion asks ``min(Re v, Im v + margin |v|) <= 0``, so the bad set of ``Y``
    is the cone of angles ``(arg(A + beta) - pi/2, arg(A + beta) + asin(margin))``.

    Returns
    -------
    h : ndarray, shape (1, ...)
        Signed distance (positive outside).
    n : complex ndarray, shape (1, ...)
        Unit outward normal at ``Y - h n``.
    """
    Y, AB = np.broadcast_arrays(np.asarray(Y, dtype=complex), np.asarray(A_plus_beta, dtype=complex))
    half = 0.5 * (0.5 * math.pi + math.asin(margin))
    mid = np.angle(AB) + math.asin(margin) - half
    rot = np.exp(-1j * mid)
    yr = Y * rot
    x, yy = yr.real, np.abs(yr.imag)
    sy = np.where(yr.imag < 0, -1.0, 1.0)
    edge = np.exp(1j * half)
    n_edge = 1j * edge  # outward normal of the upper edge
    along = x * edge.real + yy * edge.imag
    across = -x * edge.imag + yy * edge.real  # = Re(conj(n_edge) Y')
    inside = np.arctan2(yy, x) <= half
    apex = (~inside) & (along < 0)
    mag = np.abs(x + 1j * yy)
    h = np.where(apex, mag, across)
    n = np.where(apex, (x + 1j * yy) / np.where(mag > 0, mag, 1.0), n_edge)
    n = np.conj(rot) * (n.real + 1j * sy * n.imag)
    return h[None], n[None]


def passive_set(Y, A_plus_beta, margin: float):
    """Signed distances from ``Y = P + beta`` to the two half-planes where ``T`` is not passive.

    With ``s = jw``, ``T = -(P + beta)/(m w^2 (A + beta))``, so
    ``Im T <= -margin |T|`` exactly when ``arg(Y/(A + beta))`` lies in
    ``[asin(margin), pi - asin(margin)]``: a convex cone with apex 0, the
    intersection of two half-planes. The constraint is linear in ``P``; each row
    is exact.

    Returns
    -------
    h : ndarray, shape (2, ...)
        Signed distance to each boundary line (positive on the passive side).
    n : complex ndarray, shape (2, ...)
        Unit normals pointing to the passive side.
    """
    Y, AB = np.broadcast_arrays(np.asarray(Y, dtype=complex), np.asarray(A_plus_beta, dtype=complex))
    e = math.asin(margin)
    base = np.angle(AB)
    n = np.array([np.exp(1j * (base + e + 0.5 * math.pi)), np.exp(1j * (base + math.pi - e - 0.5 * math.pi))])
    return np.real(np.conj(n) * Y[None]), n
