"""The plant along the contact normal: the manipulator's mass on the base modes, pushed by a wall.

State ``y = (X, V, x_b1, v_b1, ...)`` [m, m/s]: the end-effector's position and
velocity along the wall normal, then each base mode's displacement and velocity.
With the force ``F`` [N] and the wall's push ``f_w`` [N] (the contact force on the
manipulator is ``F_e = -f_w``)::

    m X'' = F - f_w,    m_i x_bi'' + b_i x_bi' + k_i x_bi = -F,    X_b = sum x_bi,

and the sensor measures ``X_r = X - X_b`` [m] and ``V_r = V - V_b`` [m/s]. A linear
wall pushes ``f_w = k_e X + b_e V``. These equations are written once, in
:func:`plant_rates`, :func:`measured` and :func:`wall_push`; :func:`plant_state_space`
is their linear model, its matrices the rates of the unit states and the unit force.
"""

from __future__ import annotations

import numpy as np

from synth.model.plant import Plant

__all__ = ["mass_state_space", "mass_state_spaces", "measured", "plant_rates", "plant_state_space", "wall_push"]


def wall_push(y, wall_stiffness, wall_damping: float):
    """The linear wall's push ``k_e X + b_e V`` [N] at the state ``y`` (columns of states allowed, each with its own
    ``k_e`` [N/m])."""
    return wall_stiffness * y[0] + wall_damping * y[1]


def plant_rates(y, force, push, mass: float, modes: np.ndarray) -> np.ndarray:
    """``y'`` of the plant of mass ``mass`` [kg] on ``modes`` (rows ``(m_i, b_i, k_i)``) under ``force`` and the
    wall's ``push`` [N]."""
    y = np.asarray(y, dtype=float)
    dy = np.empty_like(y[: 2 + 2 * len(modes)])
    dy[0] = y[1]
    dy[1] = (force - push) / mass
    for i, (mb, bb, kb) in enumerate(modes):
        j = 2 + 2 * i
        dy[j] = y[j + 1]
        dy[j + 1] = (-force - bb * y[j + 1] - kb * y[j]) / mb
    return dy


def measured(y, n_modes: int):
    """``(X_r, V_r, X_b)``: the sensor's relative position [m] and velocity [m/s], and the base's position [m]."""
    n = 2 + 2 * n_modes
    xb = np.sum(y[2:n:2], axis=0)
    vb = np.sum(y[3:n:2], axis=0)
    return y[0] - xb, y[1] - vb, xb


def plant_state_space(
    plant: Plant, modes: np.ndarray, wall_stiffness: float, wall_damping: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant of mass ``plant.mp`` [kg] in contact with a linear wall, ``x' = A x + B F``, ``y = C x``
    (:func:`mass_state_space`)."""
    return mass_state_space(plant.mp, modes, wall_stiffness, wall_damping)


def mass_state_space(
    mass: float, modes: np.ndarray, wall_stiffness: float, wall_damping: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant of mass ``mass`` [kg] on the base ``modes`` in contact with a linear wall, ``x' = A x + B F``, ``y = C
    x``.

    Outputs ``y = (X_r, V_r, F_e)``: measured relative position [m] and velocity
    [m/s], and the contact force ``F_e = -k_e X - b_e V`` [N]. Column ``i`` of ``A``
    (of ``C``) is the rate (the outputs) of the unit state ``e_i``, ``B`` the rate of
    the unit force. One wall of :func:`mass_state_spaces`.
    """
    a, b, c = mass_state_spaces(mass, modes, np.array([wall_stiffness], dtype=float), wall_damping)
    return a[0], b, c[0]


def mass_state_spaces(
    mass: float, modes: np.ndarray, walls: np.ndarray, wall_damping: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`mass_state_space` against each wall of ``walls`` [N/m] at once: ``A`` ``(k, n, n)``, ``B`` ``(n, 1)``,
    ``C`` ``(k, 3, n)``.

    The unit states of every wall side by side, one pass of the equations; each
    wall's matrices are the bits of its own :func:`mass_state_space`.
    """
    modes = np.asarray(modes, dtype=float)
    walls = np.asarray(walls, dtype=float).ravel()
    n, k = 2 + 2 * len(modes), walls.size
    units = np.tile(np.eye(n), k)  # column j n + i: the unit state e_i against wall j
    push = wall_push(units, np.repeat(walls, n), wall_damping)
    a = plant_rates(units, 0.0, push, mass, modes)
    x_r, v_r, _ = measured(units, len(modes))
    c = np.array([x_r, v_r, -push])
    b = plant_rates(np.zeros(n), 1.0, 0.0, mass, modes)[:, None]
    a = np.ascontiguousarray(a.reshape(n, k, n).transpose(1, 0, 2))
    c = np.ascontiguousarray(c.reshape(3, k, n).transpose(1, 0, 2))
    for m in (a, b, c):
        m[m == 0.0] = 0.0  # no negative zeros
    return a, b, c
