"""The seed's problems and its lab rig, as chosen here: the chapter-3 example, the rig of section 4.2, the hand design.

The seed's example (chapter 3) is :data:`SEED_EXAMPLE`: a 10 kg arm, desired
impedance ``1 s^2 + 1.4 s + 1``, one base mode ``1/(15 s^2 + 300 s + 37500)``
(50 rad/s, damping ratio 0.2), the position scheme at ``alpha = 20`` and the
hand-designed lag ``Q = (0.01 s + 1)/(0.1 s + 1)``.

The seed's lab rig (section 4.2) is not fully specified: Table 4.1 gives the
base mass 11.97 kg and the text a first mode near 7 Hz. The choice made here
(the same as ``problems/lab-rig.yaml``) is :data:`RIG`: an effective arm mass of
6 kg along the contact normal (with it the experiment's ``k_s = 25148`` is
``alpha (m/m_d) k_d`` at ``alpha`` = 26.5, near the seed's "about 25"), a base
damping ratio of 0.05 (a lightly damped steel structure) and a linear wall of
4e4 N/m, stiff enough that both of the seed's rig controllers lose contact
stability without Q (their no-Q loops are unstable above about 2.1e4 and
2.2e4 N/m), soft enough that both sampled loops with the hand Q hold it at 1 ms.
Masses in kg, damping in N s/m, stiffness in N/m, times in s.

Terms: *seed*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math

from synth.model.design import Design
from synth.problem.kinds import Scheme

__all__ = [
    "HAND_Q",
    "RIG",
    "RIG_WALL",
    "SEED_EXAMPLE",
    "hand_design",
    "rig_experiment",
    "rig_numbers",
    "rig_problem",
    "rig_text",
    "seed_force_example",
]

#: the seed's hand-designed lag ``Q = (tau1 s + 1)/(tau2 s + 1)`` [s]
HAND_Q = (0.01, 0.1)

#: the seed's chapter-3 example (the problem of ``problems/seed-fig3-13.yaml``)
SEED_EXAMPLE = {
    "name": "seed-fig3-13",
    "scheme": "position",
    "manipulator": {"mass": 10.0},
    "desired": {"mass": 1.0, "damping": 1.4, "stiffness": 1.0},
    "base": {
        "scenarios": [{"modes": [{"mass": 15.0, "damping": 300.0, "stiffness": 37500.0}]}],
        "uncertainty_factor": 1.0,
    },
    "servo": {"alpha": {"min": 20.0, "max": 100.0}},
    "filter": {"structure": "lag", "sections": 1, "tau": {"min": 0.001, "max": 10.0}},
    "grid": {"w_min": 0.1, "w_max": 1000.0, "points": 2000},
    "objective": {"band": [0.1, 10.0]},
}

_RIG_MODE_HZ = 7.0
_RIG_BASE_MASS = 11.97
_RIG_ZETA = 0.05
_RIG_K = _RIG_BASE_MASS * (2 * math.pi * _RIG_MODE_HZ) ** 2

#: the rig as chosen here (see the module docstring); masses kg, damping N s/m, stiffness N/m
RIG = {
    "arm_mass": 6.0,
    "base_mass": _RIG_BASE_MASS,
    "base_mode_hz": _RIG_MODE_HZ,
    "base_damping_ratio": _RIG_ZETA,
    "base_stiffness": round(_RIG_K, 1),
    "base_damping": round(2 * _RIG_ZETA * math.sqrt(_RIG_K * _RIG_BASE_MASS), 2),
    "force_desired": {"mass": 50.0, "damping": 439.8, "stiffness": 1974.0},
    "position_desired": {"mass": 25.0, "damping": 439.82, "stiffness": 3947.8},
    "position_servo": {"kp": 25148.0, "kd": 560.3},
}

#: [N/m] the rig's wall in the contact tests of figures 4.5-4.9
RIG_WALL = 4.0e4


def rig_problem(scheme: str, experiment: dict | None = None) -> dict:
    """The problem dictionary of the seed's rig under ``scheme`` ("force" or "position").

    Position: the experiment's servo ``560.3 s + 25148`` and ``m_d = 25``; force:
    ``m_d = 50, b_d = 439.8, k_d = 1974``. Both with the base of :data:`RIG`,
    ``robustness.phase: known`` (the (3.55) bound rules out every Q on the rig,
    so the criterion is the exact no-crossing test) and ``experiment``.
    """
    out = {
        "name": f"lab-rig-{scheme}",
        "scheme": scheme,
        "manipulator": {"mass": RIG["arm_mass"]},
        "desired": dict(RIG[f"{scheme}_desired"]),
        "base": {
            "scenarios": [
                {
                    "modes": [
                        {"mass": RIG["base_mass"], "damping": RIG["base_damping"], "stiffness": RIG["base_stiffness"]}
                    ]
                }
            ]
        },
        "filter": {"structure": "lag", "sections": 1, "tau": {"min": 0.001, "max": 10.0}},
        "grid": {"w_min": 0.1, "w_max": 1000.0, "points": 2000},
        "objective": {"band": [0.1, 12.0]},
        "robustness": {"phase": "known"},
    }
    if scheme == Scheme.POSITION:
        out["servo"] = dict(RIG["position_servo"])
    if experiment is not None:
        out["experiment"] = dict(experiment)
    return out


def hand_design(plant, problem):
    """The seed's hand design for ``problem``: ``Q = (0.01 s + 1)/(0.1 s + 1)`` with the servo at its lowest setting.

    Position scheme: ``alpha`` at its minimum, or the given ``kp`` [N/m] and
    ``kd`` [N s/m] at theirs; force scheme: the filter alone.
    """
    if plant.scheme == Scheme.FORCE:
        return Design.lag("force", [HAND_Q])
    if problem.servo.alpha is not None:
        return Design.from_alpha(plant, problem.servo.alpha.min, [HAND_Q])
    return Design.lag("position", [HAND_Q], kp=problem.servo.kp.min, kd=problem.servo.kd.min)


def rig_experiment(scheme: str) -> dict:
    """The experiment of the rig's contact tests under ``scheme``: the wall :data:`RIG_WALL`, the set-point's start
    and step."""
    if scheme == Scheme.FORCE:
        # touch the wall with a small set-point inside it; the step at 0.2 s is the disturbance that starts the test
        return {
            "wall_stiffness": RIG_WALL,
            "initial_penetration": 0.002,
            "step": 0.001,
            "step_time": 0.2,
            "duration": 5.0,
        }
    # about 17 N at the start (the seed's "initially ... about 17 N"), the step further in at 1 s
    return {
        "wall_stiffness": RIG_WALL,
        "initial_penetration": 0.0054,
        "step": 0.004,
        "step_time": 1.0,
        "duration": 10.0,
    }


def rig_text(problem) -> str:
    """One line naming the rig's problem (scheme, impedance, servo, base, wall, hand Q), for the figures' titles."""
    d = problem.desired
    head = f"m_d = {d.mass:g}, b_d = {d.damping:g}, k_d = {d.stiffness:g}"
    if problem.scheme == Scheme.POSITION:
        head += f", G_s = {problem.servo.kd.min:g} s + {problem.servo.kp.min:g}"
    return (
        f"{problem.scheme}-based, {head}; chosen rig: m = {RIG['arm_mass']:g} kg, "
        f"base {RIG['base_mass']:g} kg at {RIG['base_mode_hz']:g} Hz, "
        f"zeta_b = {RIG['base_damping_ratio']:g}; wall {RIG_WALL:g} N/m; "
        f"Q = ({HAND_Q[0]:g} s + 1)/({HAND_Q[1]:g} s + 1)"
    )


def rig_numbers() -> dict:
    """The seed's stated parameters of section 4.2 and what they imply."""
    out = {"chosen": dict(RIG), "wall_stiffness": RIG_WALL}
    for key, d in (
        ("force_desired", RIG["force_desired"]),
        ("position_desired", RIG["position_desired"]),
        ("position_desired_md20", {**RIG["position_desired"], "mass": 20.0}),
    ):
        wn = math.sqrt(d["stiffness"] / d["mass"])
        out[key] = {
            "natural_frequency_hz": wn / (2 * math.pi),
            "damping_ratio": d["damping"] / (2 * math.sqrt(d["stiffness"] * d["mass"])),
        }
    kp, kd = RIG["position_servo"]["kp"], RIG["position_servo"]["kd"]
    for md in (25.0, 20.0):
        scale = RIG["arm_mass"] / md
        out[f"alpha_md{md:g}"] = {
            "from_kp": kp / (scale * RIG["position_desired"]["stiffness"]),
            "from_kd": kd / (scale * RIG["position_desired"]["damping"]),
        }
    out["servo_ratio_kp_over_kd"] = kp / kd
    out["desired_ratio_kd_over_bd"] = RIG["position_desired"]["stiffness"] / RIG["position_desired"]["damping"]
    out["base_natural_frequency_hz"] = math.sqrt(RIG["base_stiffness"] / RIG["base_mass"]) / (2 * math.pi)
    return out


def seed_force_example() -> dict:
    """The chapter-3 example under the force scheme (no servo), named ``seed-force``."""
    return {**{k: v for k, v in SEED_EXAMPLE.items() if k != "servo"}, "name": "seed-force", "scheme": "force"}
