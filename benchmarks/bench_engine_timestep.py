"""The MuJoCo rig's physics time step: halve it and compare every reported figure.

    python benchmarks/bench_engine_timestep.py [--substeps 10] [--duration T] [--arm]

For the seed's runs on the rig (``problems/rig-*.yaml`` at the pose of
``problems/rigs/table-4.1.yaml``; force no Q, force Q from the start, position no Q,
position Q from the start, the hand design ``Q = (0.01 s + 1)/(0.1 s + 1)``; with ``--arm``
also the ``synth`` designs of ``problems/rig-arm-{force,position}.yaml`` from
``results/engine/rig-arm-*/controller.json``, whose law takes the pose's mass) it runs
``synth.engine.contact_test.engine_run`` at ``--substeps`` physics steps per 1 ms sample and at
twice as many, and prints ``settled``, ``contact_losses``, ``steady_force`` and
``force_p2p_last_s`` for both, the change of ``steady_force`` relative to it and of
``force_p2p_last_s`` relative to the force step, and the wall-clock time of each (their
ratio is the cost of halving the step). It asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import yaml

from synth.engine.contact_test import engine_run
from synth.engine.rig import load_rig
from synth.model.plant import plant_of
from synth.problem.spec import load_problem
from synth.seed.rig import hand_design
from synth.verify import read_controller

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--substeps", type=int, default=10)
    parser.add_argument("--duration", type=float, default=None, help="[s] shorten every run (default: the problem's)")
    parser.add_argument("--arm", action="store_true", help="also the arm problems' synth designs")
    args = parser.parse_args()
    spec = yaml.safe_load((ROOT / "problems" / "rigs" / "table-4.1.yaml").read_text())["rig"]
    print(
        f"{'run':22}{'substeps':>9}{'settled':>9}{'losses':>8}{'steady [N]':>14}"
        f"{'p2p last [N]':>14}{'d steady':>10}{'d p2p/step':>11}{'time [s]':>9}"
    )
    runs = [("force", False), ("force", True), ("position", False), ("position", True)] + (
        [("arm-force", True), ("arm-position", True)] if args.arm else []
    )
    for scheme, use_q in runs:
        problem = load_problem(ROOT / "problems" / f"rig-{scheme}.yaml")
        exp = (
            problem.experiment
            if args.duration is None
            else problem.experiment.model_copy(update={"duration": args.duration})
        )
        data = (
            json.loads((ROOT / "results" / "engine" / f"rig-{scheme}" / "controller.json").read_text())
            if scheme.startswith("arm")
            else None
        )
        design = read_controller(data)[1] if data else hand_design(plant_of(problem), problem)
        rig = load_rig(spec, modes=plant_of(problem).modes[0], wall_stiffness=exp.wall_stiffness)
        out = []
        for n in (args.substeps, 2 * args.substeps):
            t0 = time.perf_counter()
            s = engine_run(rig, problem, design, controller_data=data, use_q=use_q, experiment=exp, substeps=n).summary
            out.append((n, s, time.perf_counter() - t0))
        (_, a, _), (_, b, _) = out
        d_steady = abs(b["steady_force"] - a["steady_force"]) / abs(a["steady_force"])
        d_p2p = abs(b["force_p2p_last_s"] - a["force_p2p_last_s"]) / abs(a["force_step"])
        name = f"{scheme} {'synth' if data else 'Q' if use_q else 'no Q'}"
        for (n, s, dt), tail in zip(out, ("", f"{d_steady:>10.2e}{d_p2p:>11.2e}")):
            print(
                f"{name:22}{n:>9}{s['settled']!s:>9}{s['contact_losses']:>8}{s['steady_force']:>14.6g}"
                f"{s['force_p2p_last_s']:>14.6g}{tail or ' ' * 21}{dt:>9.2f}"
            )
        print(f"{'':22}time ratio (2x substeps / 1x): {out[1][2] / out[0][2]:.2f}")


if __name__ == "__main__":
    main()
