"""The ``manipulator`` section of ``controller.json`` for an arm: its mass along the normal at every pose checked, and
the worst pose of each criterion.

Masses in kg, joint angles in rad, rates in 1/s. The poses are those the *judge* checks, the
exact checks that decide the status (:func:`synth.model.plant.arm_check_list`): the design poses
first, then the check poses of a workspace box. The worst pose of a criterion is the one whose
model is worst in the *certificate*, the exact check of the continuous loop (largest pole real part
of ``T``; largest (3.55) ratio, the seed's robust contact condition, at the certificate's worst
frequency) and in the sampled check (slowest decay).

Terms: *seed*, *criterion*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import numpy as np

from synth.controller.design import json_number, json_numbers
from synth.model.loop import frequency_data
from synth.model.plant import arm_check_list, plant_of
from synth.verdict import certificate_plant

__all__ = ["manipulator_section"]


def manipulator_section(result) -> dict | None:
    """The section of :class:`synth.result.Result` ``result``; None when its manipulator is one mass, not an arm."""
    problem = result.problem
    man = problem.manipulator
    if getattr(man, "arm", None) is None:
        return None
    from synth.model.arm import arm_masses

    am = arm_masses(man)
    poses, masses = arm_check_list(problem)
    n_design = len(plant_of(problem).mass_models)
    out = {
        "law_mass": "pose" if am.law_mass is None else float(am.law_mass),
        "tangential": str(am.tangential),
        "normal": json_numbers(np.asarray(am.normal, dtype=float)),
        "effective_mass": [
            {"pose": json_numbers(q), "mass": json_number(m), "design": i < n_design}
            for i, (q, m) in enumerate(zip(poses, masses))
        ],
        "worst_pose": _worst_poses(result, poses),
    }
    return out


def _per_pose(values: np.ndarray, poses: np.ndarray) -> int | None:
    """The pose of the largest of ``values`` (one a model, pose outermost), or None when they do not divide into
    poses."""
    if values.size == 0 or values.size % len(poses):
        return None
    return int(np.argmax(values.reshape(len(poses), -1).max(axis=1)))


def _worst_poses(result, poses: np.ndarray) -> dict:
    out: dict = {}
    cert, design = result.certificate, result.design
    if cert is not None and design is not None:
        i = _per_pose(np.array([s.max_pole_real for s in cert.scenarios], dtype=float), poses)
        out["stability"] = None if i is None else json_numbers(poses[i])
        fd = frequency_data(certificate_plant(result.problem), design, np.array([cert.ratio.at_frequency]))
        i = _per_pose(fd.ratio[:, 0], poses)
        out["ratio"] = None if i is None else json_numbers(poses[i])
    if result.sampled is not None:
        i = _per_pose(np.array([s.worst_sigma for s in result.sampled.scenarios], dtype=float), poses)
        out["sampled"] = None if i is None else json_numbers(poses[i])
    return out
