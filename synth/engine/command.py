"""``synth simulate CONTROLLER.json --engine mujoco``: the contact test on the rig in MuJoCo.

The rig comes from ``--rig RIG.yaml`` (a file with a ``rig:`` block, e.g.
``problems/rigs/table-4.1.yaml``) or from the controller's ``manipulator.arm`` when the
problem has one (planar or URDF, with the problem's ``manipulator.normal``); ``--pose Q1,Q2``
replaces its contact pose. The base is the problem's
scenario, the wall the experiment's (after ``--wall-stiffness``). Beside the MuJoCo run
the one-DOF sampled simulation of the same controller runs for ``compare.png``.

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from synth.engine.contact_test import engine_run
from synth.engine.rig import load_rig
from synth.engine.run_files import KEYS, write_engine_run
from synth.errors import ProblemError
from synth.model.plant import plant_of
from synth.problem.spec import read_yaml
from synth.simulate.contact import simulate

__all = ["rig_for", "run_engine"]


def _pose(text: str) -> tuple[float, ...]:
    """The joint angles [rad] of ``--pose``: finite, each within +-MAX_JOINT_ANGLE (a ProblemError otherwise)."""
    import math

    from synth.problem.spec import MAX_JOINT_ANGLE

    try:
        angles = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ProblemError(
            "--pose",
            f"{text!r} is not a list of angles",
            "give the joint angles [rad] separated by commas, e.g. "
            "--pose=-1.2042,1.2 (with = when the first is negative)",
        ) from None
    for i, q in enumerate(angles):
        if not (math.isfinite(q) and abs(q) <= MAX_JOINT_ANGLE):
            raise ProblemError(
                "--pose",
                f"joint {i} is {q:g} rad, not a finite angle within +-{MAX_JOINT_ANGLE:g} rad",
                "give every joint angle [rad] within that range",
            )
    return angles


def rig_for(args, data: dict, problem, modes):
    """The :class:`~synth.engine.rig.Rig` the command runs (see the module docstring)."""
    base_dir = None
    if getattr(args, "rig", None):
        raw = read_yaml(args.rig)
        if not isinstance(raw, dict) or "rig" not in raw:
            raise ProblemError(
                "--rig", f"{args.rig} has no rig: block", "give a file like problems/rigs/table-4.1.yaml"
            )
        spec, base_dir = dict(raw["rig"]), Path(args.rig).resolve().parent
    else:
        manipulator = (data.get("problem") or {}).get("manipulator") or {}
        spec = manipulator.get("arm")
        if not isinstance(spec, dict):
            raise ProblemError(
                "--rig",
                "is needed: the controller's problem has no manipulator.arm",
                "give --rig RIG.yaml with a rig: block (e.g. problems/rigs/table-4.1.yaml)",
            )
        spec = {**spec, **({"normal": manipulator["normal"]} if manipulator.get("normal") is not None else {})}
    if getattr(args, "pose", None):
        spec["pose" if "arm" in spec else "joints"] = list(_pose(args.pose))
    exp = problem.experiment
    return load_rig(
        spec, modes=modes, wall_stiffness=exp.wall_stiffness, wall_damping=exp.wall_damping, base_dir=base_dir
    )


def run_engine(args, data: dict, problem, design, out: Path) -> int:
    """Run, write and print; the ``--engine mujoco`` branch of ``synth simulate``."""
    rig = rig_for(args, data, problem, plant_of(problem).modes[args.scenario])
    kw = {"use_q": not args.no_q, "q_on_time": args.q_on}
    run = engine_run(rig, problem, design, controller_data=data, **kw)
    one_dof = simulate(problem, design, sampled=True, runtime=True, scenario=args.scenario, **kw)
    try:
        paths, note = write_engine_run(out, run, one_dof, picture=True)
    except OSError as exc:
        print(
            f"synth: error: {out}: cannot be written ({exc.strerror or exc}); choose a writable --out folder",
            file=sys.stderr,
        )
        return 2
    s, e = run.summary, run.summary["engine"]
    print(
        f"MuJoCo {e['version']} rig at pose {[round(q, 6) for q in e['pose']]} rad, normal {e['normal']}, "
        f"mass along it {e['normal_mass_held']:.4g} kg (problem: {e['problem_mass']:.4g} kg)"
    )
    print(f"{'':16}{'MuJoCo':>14}{'one-DOF':>14}")
    for key in KEYS:
        a, b = s[key], one_dof.summary[key]
        print(f"{key:16}{a:>14.6g}{b:>14.6g}" if not isinstance(a, bool) else f"{key:16}{a!s:>14}{b!s:>14}")
    if note:
        print(note)
    for p in paths:
        print(f"wrote {p}")
    sys.stdout.flush()
    return 0
