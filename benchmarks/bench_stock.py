"""Design time of the stock admittance_controller law against the seed's law on the same problem.

Run from the repository root::

    python benchmarks/bench_stock.py                                   # problems/stock-lab-rig.yaml
    python benchmarks/bench_stock.py --problem problems/stock-rig-arm.yaml --no-walls

Each law runs in one process, one after the other (the stock law first): ``synthesize`` of the
``law: admittance_controller`` problem, then of the same problem with ``law: seed`` and one lag
section (:func:`synth.studies.stock_cost.seed_law_problem`). ``--no-walls`` drops
``runtime.wall_stiffness`` from both. Prints wall-clock seconds (``time.perf_counter``), the
process CPU seconds (``time.process_time``: on a shared machine the honest figure), status and
``J``. Nothing here asserts on timings.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default=str(ROOT / "problems" / "stock-lab-rig.yaml"))
    ap.add_argument("--no-walls", action="store_true", help="drop runtime.wall_stiffness")
    args = ap.parse_args()
    from synth import load_problem
    from synth.studies.stock_cost import seed_law_problem
    from synth.synthesis.core import synthesize

    stock = load_problem(args.problem)
    if args.no_walls:
        data = stock.model_dump(mode="python")
        data["runtime"]["wall_stiffness"] = None
        stock = load_problem(data)
    rows = []
    for label, problem in (("admittance_controller", stock), ("seed (lag Q)", seed_law_problem(stock))):
        t0, c0 = time.perf_counter(), time.process_time()
        result = synthesize(problem)
        rows.append((label, time.perf_counter() - t0, time.process_time() - c0, result.status, result.objective))
    print(f"problem {stock.name}{' (no wall requirement)' if args.no_walls else ''}")
    print(f"{'law':24s} {'wall [s]':>9s} {'cpu [s]':>9s}  {'status':10s} J")
    for label, wall, cpu, status, j in rows:
        print(f"{label:24s} {wall:9.2f} {cpu:9.2f}  {status:10s} {j:.4g}")


if __name__ == "__main__":
    main()
