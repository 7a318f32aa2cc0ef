"""Benchmark of the three synthesis backends (ipopt, scipy, cvxpy) on one problem.

Run from the repository root::

    python benchmarks/bench_backends.py                      # seed problem, 3 repeats
    python benchmarks/bench_backends.py --repeat 5 --problem problems/seed-force.yaml

Each backend runs in a fresh Python process, so its first call pays its own lazy
imports (CasADi, cvxpy, scipy.optimize) and solver builds and nothing of the
others'. In that process the benchmark times ``import synth``, the first
``synthesize(problem, backend=...)`` and ``--repeat`` further calls, and reports
``J``, the status and the worst (3.55) ratio of the design. The table gives the
first call, the median of the repeats, ``J`` and its deviation from IPOPT's, and
both times divided by IPOPT's.

Times are wall-clock (``time.perf_counter``) in seconds. Nothing here asserts on timings.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PROBLEM = ROOT / "problems" / "seed-fig3-13.yaml"
BACKENDS = ("ipopt", "scipy", "cvxpy")


def worker(problem_path: str, backend: str, repeat: int) -> dict:
    """Time one backend in this process; returns the measurements as a dictionary."""
    t0 = time.perf_counter()
    import synth

    t_import = time.perf_counter() - t0
    problem = synth.load_problem(problem_path)
    t0 = time.perf_counter()
    result = synth.synthesize(problem, backend=backend)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        again = synth.synthesize(problem, backend=backend)
        times.append(time.perf_counter() - t0)
        if again.objective != result.objective:
            raise SystemExit(f"{backend}: J changed between calls ({result.objective!r} then {again.objective!r})")
    m = result.margins or {}
    return {
        "backend": backend,
        "import": t_import,
        "first": first,
        "times": times,
        "J": result.objective,
        "status": result.status,
        "max_ratio": m.get("max_ratio"),
        "iterations": result.iterations,
    }


def run_one(problem: Path, backend: str, repeat: int) -> dict:
    out = subprocess.run(
        [
            sys.executable,
            str(Path(__file__).resolve()),
            "--worker",
            backend,
            "--problem",
            str(problem),
            "--repeat",
            str(repeat),
        ],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
    )
    if out.returncode != 0:
        raise SystemExit(f"{backend}: worker failed (exit {out.returncode}):\n{out.stderr.strip()}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def table(rows: list[dict]) -> str:
    ref = next(r for r in rows if r["backend"] == "ipopt")
    ref_med = statistics.median(ref["times"]) if ref["times"] else ref["first"]
    head = (
        f"{'backend':<8} {'first call [s]':>14} {'median [s]':>11} {'J':>14} {'J/J_ipopt-1':>12} "
        f"{'status':>10} {'ratio':>8} {'first/ipopt':>12} {'median/ipopt':>13}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        med = statistics.median(r["times"]) if r["times"] else r["first"]
        lines.append(
            f"{r['backend']:<8} {r['first']:>14.3f} {med:>11.3f} {r['J']:>14.8g} {r['J'] / ref['J'] - 1:>12.2e} "
            f"{r['status']:>10} {r['max_ratio']:>8.5f} {r['first'] / ref['first']:>12.2f} {med / ref_med:>13.2f}"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default=str(DEFAULT_PROBLEM), help="problem file (default: the seed problem)")
    ap.add_argument("--repeat", type=int, default=3, help="calls after the first, per backend (default 3)")
    ap.add_argument("--backends", default=",".join(BACKENDS), help="comma-separated subset (ipopt is always included)")
    ap.add_argument("--worker", metavar="BACKEND", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args.problem, args.worker, max(0, args.repeat))))
        return 0
    names = ["ipopt", *[b for b in args.backends.split(",") if b and b != "ipopt"]]
    rows = []
    for name in names:
        print(f"running {name} ...", file=sys.stderr, flush=True)
        rows.append(run_one(Path(args.problem), name, max(0, args.repeat)))
    shown = Path(args.problem).resolve()
    shown = shown.relative_to(ROOT) if shown.is_relative_to(ROOT) else shown
    print(f"problem: {shown}; {max(0, args.repeat)} repeats after the first call; each backend in a fresh process")
    print(table(rows))
    print("ratio: worst (3.55) ratio of the design over all frequencies (certificate); times are wall-clock")
    return 0


if __name__ == "__main__":
    sys.exit(main())
