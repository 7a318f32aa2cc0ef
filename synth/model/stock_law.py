"""The stock ros2_control ``admittance_controller`` law along the contact axis (MATH.md section 11).

Read from ros2-controls/ros2_controllers at commit
``94e74de35f9d04f313aca8f29df66c3a76004aa7``:
``admittance_controller/include/admittance_controller/admittance_rule_impl.hpp``
(``AdmittanceRule::calculate_admittance_rule``, ``process_wrench_measurements``,
``apply_parameters_update``) and ``admittance_controller/src/admittance_controller.cpp``
(``update_and_write_commands``); the filter is control_toolbox's
``filters::exponentialSmoothing`` (ros-controls/control_toolbox
``e274281b41eb1c3f4817b2226c4ddbc6863b5d66``, ``control_toolbox/include/control_toolbox/filters.hpp``).
Per update, at the period ``Ts`` [s], along one selected axis:

    f[k] = c F_e[k] + (1 - c) f[k-1]                   exponentialSmoothing(raw, last, c)
    a[k] = (1/M) (f[k] - D v[k-1] - K x[k])             X_ddot = M_inv (F - D X_dot - K X)
    v[k] = v[k-1] + a[k] Ts,   p[k] = p[k-1] + v[k] Ts   joint_vel += joint_acc dt; joint_pos += joint_vel dt
    D    = 2 zeta sqrt(M K)                             damping = damping_ratio 2 sqrt(mass stiffness)

``x[k]`` is the tool's *measured* displacement from its reference (the source takes it
from the current joint positions, ``desired_trans_base_ft - ref_trans_base_ft``), relative
to the robot's base; ``v[k-1]`` is the admittance velocity the previous update left
(``admittance_state.admittance_velocity``), not a measured one; ``joint_damping`` is taken
0 (it subtracts ``joint_damping * joint_vel[k-1]`` from the acceleration). Two details of
the source beyond the usual summary: the law multiplies by ``M_inv = 1/M`` rather than
dividing by ``M`` (followed here, for the runtimes' bits), and gravity compensation is
subtracted before the smoothing (along the contact axis of this model there is no weight).
The controller writes ``reference + p`` and ``reference + v`` to the robot's own position
loop, modelled as ``F = kp (p - x_rel) + kd (v - v_rel)`` with the robot's fixed ``servo``
gains, computed at the same instant and applied ``delay_samples`` later through a
zero-order hold.

The continuous equivalent (``docs/stock.md``): ``A = M s^2 + D s``, ``Z = A + K``,
``F_f = 1/(tau s + 1)``, ``tau = -Ts/ln(1 - c)``, ``G_s = kd s + kp``,

    F = G_s (F_f F_e - Z X_rel)/A,
    T = [A + G_s Z G_b + G_s F_f] / [m s^2 (A + G_s Z G_b) + G_s Z],

the form ``T = (1/(m s^2)) (1 + delta)/(c + delta)`` with ``delta = G_s Z G_b/(A + G_s F_f)``,
``c = (m s^2 A + G_s Z)/(m s^2 (A + G_s F_f))`` (``m`` the plant's mass). Units SI; frequencies
in rad/s; polynomials in descending powers of s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.errors import DesignError
from synth.model.cplx import Cplx
from synth.model.design import Design
from synth.problem.kinds import Scheme

__all__ = [
    "LAW",
    "SOURCE_COMMIT",
    "StockDesign",
    "stock_c_delta",
    "stock_polys",
    "StockLaw",
    "stock_law",
    "stock_update_matrices",
]

#: the problem's ``law`` value of this law
LAW = "admittance_controller"
#: the ros2_controllers commit the law was read at
SOURCE_COMMIT = "94e74de35f9d04f313aca8f29df66c3a76004aa7"


@dataclass(frozen=True, init=False)
class StockDesign(Design):
    """The stock controller's parameters along the contact axis, and the robot's fixed position loop.

    ``mass`` M [kg], ``damping_ratio`` zeta [-], ``stiffness`` K [N/m] (> 0),
    ``filter_coefficient`` c in (0, 1] [-], ``sample_time`` Ts [s] of the update;
    ``kp`` [N/m] and ``kd`` [N s/m] the robot's servo. ``scheme`` is ``position``
    (the law commands a position), ``sections`` empty (there is no Q).
    """

    # defaults only to follow the base class's fields: __init__ sets and checks every one
    mass: float = math.nan
    damping_ratio: float = math.nan
    stiffness: float = math.nan
    filter_coefficient: float = math.nan
    sample_time: float = math.nan

    def __init__(
        self,
        mass: float,
        damping_ratio: float,
        stiffness: float,
        filter_coefficient: float,
        *,
        sample_time: float,
        kp: float,
        kd: float,
    ):
        super().__init__(Scheme.POSITION, float(kp), float(kd), (), None, LAW)
        values = (
            ("mass", mass),
            ("damping_ratio", damping_ratio),
            ("stiffness", stiffness),
            ("filter_coefficient", filter_coefficient),
            ("sample_time", sample_time),
        )
        for name, value in values:
            object.__setattr__(self, name, float(value))
        if not (
            self.mass > 0
            and self.damping_ratio >= 0
            and self.stiffness > 0
            and 0 < self.filter_coefficient <= 1
            and self.sample_time > 0
            and all(math.isfinite(v) for _, v in values)
        ):
            raise DesignError(
                f"admittance mass {mass!r} kg, damping_ratio {damping_ratio!r}, stiffness {stiffness!r} N/m, "
                f"filter_coefficient {filter_coefficient!r}: give mass > 0, damping_ratio >= 0, stiffness > 0 "
                "(with 0 the stock law has no damping, D = 2 zeta sqrt(M K) = 0) and a coefficient in (0, 1]"
            )

    @property
    def damping(self) -> float:
        """``D = 2 zeta sqrt(M K)`` [N s/m], as the stock controller computes it."""
        return self.damping_ratio * 2 * math.sqrt(self.mass * self.stiffness)

    @property
    def tau(self) -> float:
        """``tau = -Ts/ln(1 - c)`` [s] of the smoothing's continuous equivalent ``1/(tau s + 1)`` (0 for c = 1)."""
        c = self.filter_coefficient
        return 0.0 if c >= 1.0 else -self.sample_time / math.log1p(-c)

    def scaled_gains(self, factor: float) -> "StockDesign":
        """The robot's servo does not follow the law's mass: the same design."""
        return self

    def admittance(self) -> dict:
        """The ``admittance`` block of ``controller.json`` (SI; ``damping`` in N s/m)."""
        return {
            "mass": self.mass,
            "damping_ratio": self.damping_ratio,
            "stiffness": self.stiffness,
            "damping": self.damping,
            "filter_coefficient": self.filter_coefficient,
        }


def stock_c_delta(
    design: StockDesign, mp: float, gb: Cplx, s: Cplx, *, mass=None, damping=None, stiffness=None, tau=None
):
    """``(c, delta)`` of the stock law's continuous equivalent at ``s`` (:class:`Cplx`), plant mass ``mp`` [kg].

    ``mass``, ``damping`` [N s/m], ``stiffness``, ``tau`` [s] replace the design's
    (numbers or CasADi expressions, for the optimiser); ``gb`` is ``G_b(s)``.
    """
    m_ = design.mass if mass is None else mass
    d_ = design.damping if damping is None else damping
    k_ = design.stiffness if stiffness is None else stiffness
    t_ = design.tau if tau is None else tau
    gs = design.kd * s + design.kp
    a = (m_ * s + d_) * s
    z = a + k_
    ms2 = mp * s * s
    den = a + gs / (t_ * s + 1.0)
    return (ms2 * a + gs * z) / (ms2 * den), gs * z * gb / den


def stock_polys(design: StockDesign, mp: float, nb: np.ndarray, db: np.ndarray) -> dict:
    """``T``, ``c`` and ``delta`` of the continuous equivalent as ``(num, den)`` pairs (descending powers of s).

    With ``f = tau s + 1`` and ``G_b = nb/db``:
    ``T = (A f db + G_s Z nb f + G_s db)/(f [m s^2 (A db + G_s Z nb) + G_s Z db])``,
    ``c = f (m s^2 A + G_s Z)/(m s^2 (A f + G_s))``, ``delta = G_s Z nb f/(db (A f + G_s))``.
    """
    pm = np.polymul
    a = np.array([design.mass, design.damping, 0.0])
    z = np.array([design.mass, design.damping, design.stiffness])
    gs = np.array([design.kd, design.kp])
    f = np.array([design.tau, 1.0]) if design.tau > 0 else np.array([1.0])
    ms2 = np.array([mp, 0.0, 0.0])
    gsz = pm(gs, z)
    af_gs = np.polyadd(pm(a, f), gs)
    t_num = np.polyadd(np.polyadd(pm(pm(a, f), db), pm(pm(gsz, nb), f)), pm(gs, db))
    t_den = pm(f, np.polyadd(pm(ms2, np.polyadd(pm(a, db), pm(gsz, nb))), pm(gsz, db)))
    trim = lambda p: np.trim_zeros(np.asarray(p, dtype=float), "f")  # noqa: E731
    return {
        "T": (trim(t_num), trim(t_den)),
        "c": (trim(pm(f, np.polyadd(pm(ms2, a), gsz))), trim(pm(ms2, af_gs))),
        "delta": (trim(pm(pm(gsz, nb), f)), trim(pm(db, af_gs))),
    }


def stock_update_matrices(design: StockDesign) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The stock update and the servo as one discrete state space ``(A, B, C, D)``.

    State ``(f[k-1], v[k-1], p[k-1])``; inputs ``(x_rel[k], v_rel[k], F_e[k])`` (the
    measured relative position [m] and velocity [m/s] and the contact force [N]);
    output the servo's force ``F[k] = kp (p[k] - x_rel[k]) + kd (v[k] - v_rel[k])`` [N].
    The reference is 0 (the loop about its equilibrium).
    """
    c, ts, m_inv = design.filter_coefficient, design.sample_time, 1.0 / design.mass
    d_, k_ = design.damping, design.stiffness
    # f = (1-c) f' + c Fe;  a = m_inv (f - D v' - K x);  v = v' + Ts a;  p = p' + Ts v
    f_row = np.array([1.0 - c, 0.0, 0.0]), np.array([0.0, 0.0, c])
    a_row = m_inv * (f_row[0] - np.array([0.0, d_, 0.0])), m_inv * (f_row[1] - np.array([k_, 0.0, 0.0]))
    v_row = np.array([0.0, 1.0, 0.0]) + ts * a_row[0], ts * a_row[1]
    p_row = np.array([0.0, 0.0, 1.0]) + ts * v_row[0], ts * v_row[1]
    a = np.vstack([f_row[0], v_row[0], p_row[0]])
    b = np.vstack([f_row[1], v_row[1], p_row[1]])
    cm = (design.kp * p_row[0] + design.kd * v_row[0])[None, :]
    dm = (design.kp * (p_row[1] - np.array([1.0, 0.0, 0.0])) + design.kd * (v_row[1] - np.array([0.0, 1.0, 0.0])))[
        None, :
    ]
    return a, b, cm, dm


@dataclass(frozen=True)
class StockLaw:
    """The stock update as it runs at ``sample_time`` [s], the servo's force applied ``delay_samples`` later.

    :meth:`step` is the update operation for operation as the source writes it;
    :attr:`realisation` the same map as a state space (:func:`stock_update_matrices`).
    """

    design: StockDesign
    sample_time: float
    delay_samples: int
    method: str = "stock"
    prewarp: float | None = None
    kp: float = 0.0
    kd: float = 0.0

    @property
    def realisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:func:`stock_update_matrices` of the design."""
        return stock_update_matrices(self.design)

    def step(
        self, state: tuple[float, float, float], x: float, v_rel: float, force: float
    ) -> tuple[tuple[float, float, float], float]:
        """One update: ``state = (f, v, p)`` of the last one, ``x`` the measured displacement [m], ``v_rel`` [m/s],
        ``force`` F_e [N].

        Returns the new state and the servo's force ``kp (p - x) + kd (v - v_rel)`` [N].
        """
        d = self.design
        c, ts = d.filter_coefficient, self.sample_time
        f = c * force + (1 - c) * state[0]
        acc = (1.0 / d.mass) * (f - d.damping * state[1] - d.stiffness * x)
        v = state[1] + acc * ts
        p = state[2] + v * ts
        return (f, v, p), self.kp * (p - x) + self.kd * (v - v_rel)


def stock_law(design: StockDesign, *, delay_samples: int) -> StockLaw:
    """The :class:`StockLaw` of ``design`` at its own sample time."""
    return StockLaw(design, design.sample_time, int(delay_samples), kp=design.kp, kd=design.kd)
