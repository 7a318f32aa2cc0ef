"""Time one sampled-constrained synthesis and the points of a small trade-off curve (prints figures, asserts nothing).

    python benchmarks/bench_tradeoff.py

1. ``synthesize`` on ``problems/seed-sampled-1e5.yaml`` (1 ms, walls 1e2-1e5 N/m,
   second-order rational Q): the full scan and multi-start, and a run started
   from the reference design of docs/theory.md section 7.
2. ``synth.studies.tradeoff.tradeoff`` at 1 ms over stiffest walls 1e3-1e5 N/m (3 points):
   seconds per point.
"""

from __future__ import annotations

import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "seed-sampled-1e5.yaml"


def main() -> None:
    import sys

    sys.path.insert(0, str(ROOT / "tests"))
    from test_sampled_synthesis import _reference

    from synth.model.plant import plant_of
    from synth.problem.spec import load_problem
    from synth.studies.tradeoff import tradeoff
    from synth.synthesis.core import synthesize

    prob = load_problem(PROBLEM)
    t0 = time.perf_counter()
    r = synthesize(prob)
    t1 = time.perf_counter()
    print(f"sampled-constrained synthesis (scan, 3 starts): {t1 - t0:.1f} s, status {r.status}, J = {r.objective:.4g}")
    t0 = time.perf_counter()
    r = synthesize(prob, start=_reference(plant_of(prob)))
    t1 = time.perf_counter()
    print(
        "sampled-constrained synthesis (from the reference design): "
        f"{t1 - t0:.1f} s, status {r.status}, J = {r.objective:.4g}"
    )
    t0 = time.perf_counter()
    res = tradeoff(prob, wall_max=(1e3, 1e5), sample_times=(1e-3,), points=3)
    total = time.perf_counter() - t0
    for p in res.points:
        print(
            f"trade-off point Ts = {p.sample_time:g} s, wall max {p.wall_max:.3g} N/m: "
            f"{p.seconds:.1f} s, J = {p.objective if p.objective is not None else 'not held'}"
        )
    print(f"trade-off, 3 points with the continuous optimum: {total:.1f} s ({total / len(res.points):.1f} s per point)")


if __name__ == "__main__":
    main()
