"""The cost rule behind ``synth.limits.MAX_SIM_STEPS`` against the integrator: steps and seconds per wall.

For the seed design (designed here, ``synth run`` of problems/seed-fig3-13.yaml in
process), each wall stiffness [N/m] is simulated for ``--duration`` seconds of contact;
the right-hand sides the integrator evaluates are counted (12 per DOP853 step) and set
against :func:`synth.simulate.shared.implied_steps`. Prints figures only.

    python benchmarks/bench_simulate_cost.py                 # walls 1e3 1e5 1e6 1e7, 2 s
    python benchmarks/bench_simulate_cost.py --walls 1e8 --duration 2
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--walls", type=float, nargs="+", default=[1e3, 1e5, 1e6, 1e7])
    ap.add_argument("--duration", type=float, default=2.0)
    args = ap.parse_args()

    from synth import load_problem, synthesize
    from synth.limits import MAX_SIM_STEPS
    from synth.problem.spec import Experiment
    from synth.simulate.contact import simulate
    from synth.simulate.shared import implied_steps, run_setup

    problem = load_problem(ROOT / "problems" / "seed-fig3-13.yaml")
    design = synthesize(problem, starts=1).design
    print(
        f"{'wall [N/m]':>11} {'rule [steps]':>13} {'measured':>9} "
        f"{'rule/meas':>9} {'time [s]':>9}  allowed (<= {MAX_SIM_STEPS})"
    )
    for wall in args.walls:
        exp = Experiment(wall_stiffness=wall, duration=args.duration, step_time=min(1.0, 0.5 * args.duration))
        rule, _, _ = implied_steps(
            run_setup(problem, design, use_q=True, q_on_time=None, scenario=0, experiment=exp, output_step=1e-3)
        )
        if rule > MAX_SIM_STEPS:
            print(f"{wall:11.3g} {rule:13.0f} {'-':>9} {'-':>9} {'-':>9}  refused")
            continue
        calls: list[float] = []
        t0 = time.perf_counter()
        simulate(problem, design, experiment=exp, progress=calls.append)
        seconds = time.perf_counter() - t0
        steps = len(calls) / 12
        print(f"{wall:11.3g} {rule:13.0f} {steps:9.0f} {rule / steps:9.2f} {seconds:9.2f}  yes")


if __name__ == "__main__":
    main()
