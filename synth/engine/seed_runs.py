"""The seed's §4.2 experiments and the wall limits on the rig in MuJoCo: ``python -m synth.engine.seed_runs [OUT]``.

Runs, on ``problems/rigs/table-4.1.yaml`` with the base of ``problems/rig-*.yaml``, the
seed's hand design (``Q = (0.01 s + 1)/(0.1 s + 1)``), the same without Q and the
design ``synth run`` wrote for each problem (``OUT/rig-*/controller.json``):

- force-based: Figure 4.5 (no Q), 4.6 (Q switched on at 1 s), 4.7 (Q from the start, a
  set-point step of 2 mm at 1 s); position-based: no Q, Figure 4.8 (Q switched on at
  6.2 s), 4.9 (Q from the start); each ``synth`` design from the start;
- the arm problems ``problems/rig-arm-{force,position}.yaml`` (the Table 4.1 arm itself at
  the same pose, ``law_mass: pose``, tangent held): their ``synth`` designs
  (``OUT/rig-arm-*/controller.json``) from the start, on the rig of the problem's own arm,
  the law fed MuJoCo's mass along the normal every sample;
- for every design, the stiffest wall at which the MuJoCo run settles (bisection,
  :func:`synth.engine.wall_limit.measured_limit`) against the sampled loop's
  ``stable_wall_range``.

Each run writes ``OUT/<run>/`` (:func:`synth.engine.run_files.write_engine_run`);
``OUT/engine-experiments.json`` and ``OUT/engine-limits.json`` hold every number
(``python -m synth.engine.seed_runs OUT experiments`` or ``... OUT limits`` runs one part;
``--problems arm-force,arm-position`` only those problems' rows, the others kept from the files).

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

from synth.atomic import write_text_atomic
from synth.controller.file import read_json
from synth.engine.contact_test import engine_run
from synth.engine.linear import multibody_limit
from synth.engine.rig import load_rig
from synth.engine.run_files import KEYS, write_engine_run
from synth.engine.wall_limit import measured_limit, predicted_limit
from synth.model.plant import plant_of
from synth.problem.spec import load_problem
from synth.seed.rig import hand_design
from synth.simulate.contact import simulate
from synth.simulate.shared import without_q
from synth.verify import read_controller

__all__ = ["PROBLEMS", "RIG_FILE", "RUNS", "seed_runs"]

ROOT = Path(__file__).resolve().parents[2]
RIG_FILE = ROOT / "problems" / "rigs" / "table-4.1.yaml"

#: problem (``problems/rig-<problem>.yaml``) -> the designs run on it
PROBLEMS = {
    "force": ("hand", "no_q", "synth"),
    "position": ("hand", "no_q", "synth"),
    "arm-force": ("synth",),
    "arm-position": ("synth",),
}

#: run name -> (problem, design, q: "none" | "on at T" | "start", experiment overrides)
RUNS = {
    "fig4_5": ("force", "hand", "none", {}),
    "fig4_6": ("force", "hand", 1.0, {}),
    "fig4_7": ("force", "hand", "start", {"step": 0.002, "step_time": 1.0}),
    "force_synth": ("force", "synth", "start", {}),
    "position_no_q": ("position", "hand", "none", {}),
    "fig4_8": ("position", "hand", 6.2, {}),
    "fig4_9": ("position", "hand", "start", {}),
    "position_synth": ("position", "synth", "start", {}),
    "arm_force_synth": ("arm-force", "synth", "start", {}),
    "arm_position_synth": ("arm-position", "synth", "start", {}),
}


def _designs(out: Path, problems):
    designs = {}
    for name in problems:
        problem = load_problem(ROOT / "problems" / f"rig-{name}.yaml")
        data = read_json(out / f"rig-{name}" / "controller.json")
        _, synth_design, _ = read_controller(data)
        designs[name] = {"problem": problem, "synth": (synth_design, data)}
        if "hand" in PROBLEMS[name]:
            hand = hand_design(plant_of(problem), problem)
            designs[name].update(hand=(hand, None), no_q=(without_q(hand), None))
    return designs


def _rig(problem, wall):
    """The rig of ``problem``: its own arm when it has one, else ``RIG_FILE``."""
    m = problem.manipulator
    if m.arm is not None:
        spec = {**m.arm.model_dump(mode="json"), "normal": list(m.normal)}
        spec["joints"] = spec["joints"][0]
    else:
        spec = yaml.safe_load(RIG_FILE.read_text())["rig"]
    return load_rig(spec, modes=plant_of(problem).modes[0], wall_stiffness=wall)


def _experiments(designs, out: Path, note) -> dict:
    rows = {}
    for name, (scheme, which, q, changes) in RUNS.items():
        if scheme not in designs:
            continue
        problem = designs[scheme]["problem"]
        design, data = designs[scheme][which]
        exp = problem.experiment.model_copy(update=changes)
        kw = {"use_q": q != "none", "q_on_time": q if isinstance(q, float) else None}
        run = engine_run(_rig(problem, exp.wall_stiffness), problem, design, controller_data=data, experiment=exp, **kw)
        one = simulate(problem, design, sampled=True, runtime=True, experiment=exp, **kw)
        _, picture = write_engine_run(out / name, run, one, picture=name == "fig4_9")
        rows[name] = {
            "mujoco": {k: run.summary[k] for k in KEYS},
            "one_dof": {k: one.summary[k] for k in KEYS},
            "scheme": scheme,
            "design": which,
            "q": q,
        }
        note(
            f"{name}: MuJoCo settled {run.summary['settled']}, one-DOF settled {one.summary['settled']}"
            + (f"; {picture}" if picture else "")
        )
    return rows


def _limits(designs, note) -> dict:
    rows = {}
    for scheme in designs:
        problem = designs[scheme]["problem"]
        exp = problem.experiment.model_copy(update={"duration": problem.experiment.step_time + 3.0})
        for which in PROBLEMS[scheme]:
            design, data = designs[scheme][which]
            pred = predicted_limit(problem, design, problem.runtime.wall_range[0])
            rig = _rig(problem, pred)
            row = {
                "predicted": pred,
                "multibody_linear": multibody_limit(rig, problem, design),
                "stable_interval_top_at_experiment_wall": predicted_limit(
                    problem, design, problem.experiment.wall_stiffness
                ),
            }
            try:
                lim = measured_limit(rig, problem, design, guess=pred, experiment=exp, controller_data=data, expand=4)
                row.update(
                    settles=lim.settles,
                    fails=lim.fails,
                    estimate=lim.estimate,
                    ratio=lim.estimate / pred,
                    runs=[list(r) for r in lim.runs],
                )
                note(
                    f"{scheme} {which}: predicted {pred:.4g} N/m, linearised rig {row['multibody_linear']:.4g}, "
                    f"MuJoCo holds {lim.settles:.4g}, not {lim.fails:.4g} N/m"
                )
            except ValueError as exc:
                row.update(settles=None, fails=None, estimate=None, ratio=None, note=str(exc))
                note(f"{scheme} {which}: predicted {pred:.4g} N/m, linearised rig {row['multibody_linear']:.4g}; {exc}")
            rows[f"{scheme.replace('-', '_')}_{which}"] = row
    return rows


def seed_runs(
    out: str | Path = "results/engine", *, parts=("experiments", "limits"), problems=tuple(PROBLEMS), note=print
) -> dict:
    """Run ``parts`` (see the module docstring) for ``problems`` (keys of :data:`PROBLEMS`) into ``out``; returns the
    numbers.

    Rows of other problems already in ``OUT/engine-<part>.json`` are kept.
    """
    out = Path(out)
    designs = _designs(out, problems)
    numbers = {}
    for part, run in (("experiments", _experiments), ("limits", _limits)):
        if part in parts:
            path = out / f"engine-{part}.json"
            kept = json.loads(path.read_text()) if path.is_file() and set(problems) != set(PROBLEMS) else {}
            numbers[part] = {**kept, **(run(designs, out, note) if part == "experiments" else run(designs, note))}
            write_text_atomic(path, json.dumps(numbers[part], indent=2) + "\n")
    return numbers


def _main(argv) -> None:
    args = list(argv)
    problems = tuple(PROBLEMS)
    if "--problems" in args:
        i = args.index("--problems")
        problems = tuple(args[i + 1].split(","))
        del args[i : i + 2]
    unknown = sorted(set(problems) - set(PROBLEMS))
    if unknown:
        sys.exit(f"--problems: {unknown[0]!r} is not one of {', '.join(PROBLEMS)}")
    seed_runs(
        args[0] if args else "results/engine", parts=tuple(args[1:]) or ("experiments", "limits"), problems=problems
    )


if __name__ == "__main__":
    _main(sys.argv[1:])
