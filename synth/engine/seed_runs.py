"""The seed's §4.2 experiments and the wall limits on the rig in MuJoCo: ``python -m synth.engine.seed_runs [OUT]``.

Runs, on ``problems/rigs/table-4.1.yaml`` with the base of ``problems/rig-*.yaml``, the
seed's hand design (``Q = (0.01 s + 1)/(0.1 s + 1)``), the same without Q and the
design ``synth run`` wrote for each problem (``OUT/rig-*/controller.json``):

- force-based: Figure 4.5 (no Q), 4.6 (Q switched on at 1 s), 4.7 (Q from the start, a
  set-point step of 2 mm at 1 s); position-based: no Q, Figure 4.8 (Q switched on at
  6.2 s), 4.9 (Q from the start); each ``synth`` design from the start;
- for every design, the stiffest wall at which the MuJoCo run settles (bisection,
  :func:`synth.engine.wall_limit.measured_limit`) against the sampled loop's
  ``stable_wall_range``.

Each run writes ``OUT/<run>/`` (:func:`synth.engine.report.write_engine_run`);
``OUT/engine-experiments.json`` and ``OUT/engine-limits.json`` hold every number
(``python -m synth.engine.seed_runs OUT experiments`` or ``... OUT limits`` runs one part).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

from synth.atomic import write_text_atomic
from synth.engine.linear import multibody_limit
from synth.engine.report import KEYS, write_engine_run
from synth.engine.rig import load_rig
from synth.engine.run import engine_run
from synth.engine.wall_limit import measured_limit, predicted_limit
from synth.model.loop import plant_of
from synth.problem.spec import load_problem
from synth.seed.rig import hand_design
from synth.simulate.contact import simulate
from synth.simulate.shared import without_q
from synth.verify import read_controller

__all__ = ["RIG_FILE", "RUNS", "seed_runs"]

ROOT = Path(__file__).resolve().parents[2]
RIG_FILE = ROOT / "problems" / "rigs" / "table-4.1.yaml"

#: run name -> (scheme, design, q: "none" | "on at T" | "start", experiment overrides)
RUNS = {
    "fig4_5": ("force", "hand", "none", {}),
    "fig4_6": ("force", "hand", 1.0, {}),
    "fig4_7": ("force", "hand", "start", {"step": 0.002, "step_time": 1.0}),
    "force_synth": ("force", "synth", "start", {}),
    "position_no_q": ("position", "hand", "none", {}),
    "fig4_8": ("position", "hand", 6.2, {}),
    "fig4_9": ("position", "hand", "start", {}),
    "position_synth": ("position", "synth", "start", {}),
}


def _designs(out: Path):
    designs = {}
    for scheme in ("force", "position"):
        problem = load_problem(ROOT / "problems" / f"rig-{scheme}.yaml")
        hand = hand_design(plant_of(problem), problem)
        data = json.loads((out / f"rig-{scheme}" / "controller.json").read_text())
        _, synth_design, _ = read_controller(data)
        designs[scheme] = {"problem": problem, "hand": (hand, None), "no_q": (without_q(hand), None), "synth": (synth_design, data)}
    return designs


def _rig(problem, wall):
    spec = yaml.safe_load(RIG_FILE.read_text())["rig"]
    return load_rig(spec, modes=plant_of(problem).modes[0], wall_stiffness=wall)


def _experiments(designs, out: Path, note) -> dict:
    rows = {}
    for name, (scheme, which, q, changes) in RUNS.items():
        problem = designs[scheme]["problem"]
        design, data = designs[scheme][which]
        exp = problem.experiment.model_copy(update=changes)
        kw = {"use_q": q != "none", "q_on_time": q if isinstance(q, float) else None}
        run = engine_run(_rig(problem, exp.wall_stiffness), problem, design, controller_data=data, experiment=exp, **kw)
        one = simulate(problem, design, sampled=True, runtime=True, experiment=exp, **kw)
        _, picture = write_engine_run(out / name, run, one, picture=name == "fig4_9")
        rows[name] = {"mujoco": {k: run.summary[k] for k in KEYS}, "one_dof": {k: one.summary[k] for k in KEYS}, "scheme": scheme, "design": which, "q": q}
        note(f"{name}: MuJoCo settled {run.summary['settled']}, one-DOF settled {one.summary['settled']}" + (f"; {picture}" if picture else ""))
    return rows


def _limits(designs, note) -> dict:
    rows = {}
    for scheme in ("force", "position"):
        problem = designs[scheme]["problem"]
        exp = problem.experiment.model_copy(update={"duration": problem.experiment.step_time + 3.0})
        for which in ("hand", "no_q", "synth"):
            design, data = designs[scheme][which]
            pred = predicted_limit(problem, design, problem.runtime.wall_range[0])
            rig = _rig(problem, pred)
            row = {"predicted": pred, "multibody_linear": multibody_limit(rig, problem, design), "stable_interval_top_at_experiment_wall": predicted_limit(problem, design, problem.experiment.wall_stiffness)}
            try:
                lim = measured_limit(rig, problem, design, guess=pred, experiment=exp, controller_data=data, expand=4)
                row.update(settles=lim.settles, fails=lim.fails, estimate=lim.estimate, ratio=lim.estimate / pred, runs=[list(r) for r in lim.runs])
                note(f"{scheme} {which}: predicted {pred:.4g} N/m, linearised rig {row['multibody_linear']:.4g}, MuJoCo holds {lim.settles:.4g}, not {lim.fails:.4g} N/m")
            except ValueError as exc:
                row.update(settles=None, fails=None, estimate=None, ratio=None, note=str(exc))
                note(f"{scheme} {which}: predicted {pred:.4g} N/m, linearised rig {row['multibody_linear']:.4g}; {exc}")
            rows[f"{scheme}_{which}"] = row
    return rows


def seed_runs(out: str | Path = "results/engine", *, parts=("experiments", "limits"), note=print) -> dict:
    """Run ``parts`` (see the module docstring) into ``out``; returns the numbers."""
    out = Path(out)
    designs = _designs(out)
    numbers = {}
    for part, run in (("experiments", _experiments), ("limits", _limits)):
        if part in parts:
            numbers[part] = run(designs, out, note) if part == "experiments" else run(designs, note)
            write_text_atomic(out / f"engine-{part}.json", json.dumps(numbers[part], indent=2) + "\n")
    return numbers


if __name__ == "__main__":
    seed_runs(sys.argv[1] if len(sys.argv) > 1 else "results/engine", parts=tuple(sys.argv[2:]) or ("experiments", "limits"))
