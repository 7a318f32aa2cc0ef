"""The seed's rig over its workspace: the mass along the normal, the best design and its wall limit at each pose, and
two designs tried at every pose.

``python -m synth.studies.workspace results/workspace`` runs, for each scheme, the problems
``problems/rig-arm-{scheme}.yaml`` (the contact pose) and
``problems/rig-arm-workspace-{scheme}.yaml`` (a box of joint angles around it) and, at a
3 x 3 grid of poses of that box (its corners, edge midpoints and centre):

- ``m_n`` [kg], the arm's mass along the normal (:func:`synth.model.arm.pose_masses`);
- the design made for that pose alone: its ``J`` and wall limit (the stiffest wall [N/m]
  of the sampled loop's stable interval from the lowest wall checked);
- the contact pose's design and the workspace design, each tried at that pose as a
  one-pose problem (its law at that pose's mass, :func:`tried_at`): the status the
  verdict gives there and the wall limit.

It writes ``workspace.json`` and ``workspace.md`` (the tables of ``results/README.md``).
Masses in kg, walls in N/m, joint angles in rad.

Terms: *seed*, *rig*, *scheme*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from synth.atomic import write_text_atomic
from synth.model.arm import pose_masses
from synth.model.design import Design
from synth.model.plant import plant_of
from synth.problem.spec import Problem, load_problem
from synth.synthesis.core import synthesize
from synth.verdict import assess

__all__ = ["at_pose", "tried_at", "workspace_study", "main"]

ROOT = Path(__file__).resolve().parents[2]


def at_pose(problem: Problem, pose) -> Problem:
    """``problem`` with its arm at the one pose ``pose`` [rad]."""
    data = problem.model_dump(mode="python")
    data["manipulator"]["arm"]["joints"] = [float(q) for q in pose]
    return load_problem(data)


def tried_at(problem: Problem, design: Design, pose) -> tuple[str, float | None]:
    """The verdict's status and the wall limit [N/m] of ``design`` (made for ``problem``) run at the one pose ``pose``
    [rad].

    Where the law follows the pose its servo gains scale with the mass there, as the exported
    law does at run time (``kp = m kp_a``).
    """
    one = at_pose(problem, pose)
    scale = plant_of(problem).gain_scale(plant_of(one).m)
    verdict = assess(one, design.scaled_gains(scale))
    return verdict.status, _wall_limit(verdict.sampled)


def _wall_limit(sampled) -> float | None:
    walls = None if sampled is None else sampled.stable_wall_range
    return None if walls is None else float(walls[1])


def _grid(problem: Problem) -> np.ndarray:
    joints = problem.manipulator.arm.joints
    lo, hi = np.array(joints.min, dtype=float), np.array(joints.max, dtype=float)
    axes = [np.linspace(a, b, 3) for a, b in zip(lo, hi)]
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(len(axes), -1).T


def _scheme_rows(scheme: str) -> dict:
    contact = load_problem(ROOT / "problems" / f"rig-arm-{scheme}.yaml")
    box = load_problem(ROOT / "problems" / f"rig-arm-workspace-{scheme}.yaml")
    at_contact, over_box = synthesize(contact), synthesize(box)
    poses = _grid(box)
    masses = pose_masses(box.manipulator, poses)
    rows = []
    for q, m in zip(poses, masses):
        own = synthesize(at_pose(box, q))
        rows.append(
            {
                "pose": [float(v) for v in q],
                "mass": float(m),
                "own": {"status": own.status, "J": own.objective, "wall_max": _wall_limit(own.sampled)},
                "contact_design": dict(zip(("status", "wall_max"), tried_at(contact, at_contact.design, q))),
                "workspace_design": dict(zip(("status", "wall_max"), tried_at(box, over_box.design, q))),
            }
        )
    return {
        "contact": {"problem": contact.name, "status": at_contact.status, "J": at_contact.objective},
        "workspace": {"problem": box.name, "status": over_box.status, "J": over_box.objective},
        "poses": rows,
    }


def workspace_study() -> dict:
    """Both schemes' tables (see the module docstring)."""
    return {scheme: _scheme_rows(scheme) for scheme in ("position", "force")}


def _number(v, fmt: str) -> str:
    return "—" if v is None else format(v, fmt)


def markdown(study: dict) -> str:
    """The tables of ``study`` as Markdown, one a scheme."""
    out = []
    for scheme, s in study.items():
        out.append(
            f"### {scheme}-based: contact-pose design J = {s['contact']['J']:.4g} ({s['contact']['status']}), "
            f"workspace design J = {s['workspace']['J']:.4g} ({s['workspace']['status']})\n"
        )
        out.append(
            "| pose q [rad] | m_n [kg] | own design J | own wall limit [N/m] | "
            "contact-pose design there | workspace design there |"
        )
        out.append("|---|---|---|---|---|---|")
        for r in s["poses"]:
            c, w = r["contact_design"], r["workspace_design"]
            out.append(
                f"| ({r['pose'][0]:.4f}, {r['pose'][1]:.4f}) | {r['mass']:.3f} | "
                f"{_number(r['own']['J'], '.4g')} | {_number(r['own']['wall_max'], '.3g')} "
                f"| {c['status']}, walls to {_number(c['wall_max'], '.3g')} | "
                f"{w['status']}, walls to {_number(w['wall_max'], '.3g')} |"
            )
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Write ``workspace.json`` and ``workspace.md`` into the folder given (default ``results/workspace``)."""
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0] if argv else ROOT / "results" / "workspace")
    out.mkdir(parents=True, exist_ok=True)
    study = workspace_study()
    write_text_atomic(out / "workspace.json", json.dumps(study, indent=2) + "\n")
    write_text_atomic(out / "workspace.md", markdown(study))
    print(f"wrote {out / 'workspace.json'} and {out / 'workspace.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
