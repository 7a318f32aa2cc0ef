"""Benchmark of ``synth sweep``: 2 Dask workers against 1, and against one ``synth run`` process per point.

Run from the repository root::

    python benchmarks/bench_sweep.py                  # 1000 points: servo.alpha x filter.tau.max
    python benchmarks/bench_sweep.py --points 200 --cli-runs 10

In one process it

1. sweeps the seed problem (``problems/seed-fig3-13.yaml``) over ``servo.alpha``
   (log-spaced, 5 to 25) x ``filter.tau.max`` (log-spaced, 0.3 to 30 s), ``--points``
   points in all, with a local cluster of ``--workers`` worker processes (default 2),
   then the same grid with 1 worker, each into a fresh folder;
2. runs ``python -m synth run`` as a subprocess on ``--cli-runs`` points of the same
   grid, one after the other, and extrapolates their mean to every point;
3. prints wall times (cluster start-up and the workers' first solver builds
   included), points per second, the steady rate (from the first point done to
   the last), the CPU seconds per point of this process (the client and the local
   cluster's scheduler), the workers' CPU seconds per point (what the rate would be with a
   free core per worker), the speed-up of N workers over 1 and over the sequential processes,
   whether the two sweeps wrote the same CSV (the ``seconds`` column aside), and the
   load average before and after each phase (the machine may be shared).

Times are wall clock (``time.perf_counter``) in seconds. Nothing here asserts on timings.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PROBLEM = ROOT / "problems" / "seed-fig3-13.yaml"


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load {one:.2f} (1 min) {five:.2f} (5 min) on {os.cpu_count()} cores"


def axes_for(points: int):
    """``servo.alpha`` x ``filter.tau.max`` with about ``points`` points (40 x 25 for 1000)."""
    from synth.studies.sweep import parse_axis

    n_alpha = max(1, round(math.sqrt(points * 1.6)))
    n_tau = max(1, points // n_alpha)
    return (parse_axis(f"servo.alpha=log:5:25:{n_alpha}"), parse_axis(f"filter.tau.max=log:0.3:30:{n_tau}"))


def worker_cpu(client) -> float:
    """CPU seconds used so far by the worker processes of ``client``'s cluster."""
    return sum(client.run(time.process_time).values())


def timed_sweep(problem: Path, axes, out: Path, workers: int) -> dict:
    import logging

    from distributed import Client, LocalCluster

    from synth.studies.sweep import sweep

    stamps: list[tuple[float, int]] = []
    before = load()
    t0 = time.perf_counter()
    client_cpu0 = time.process_time()
    # the cluster the sweep would start, started here so that its workers' CPU time can be read
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        cpu0 = worker_cpu(client)
        res = sweep(problem, axes, out, scheduler=cluster.scheduler_address, progress=lambda done, total, note="": stamps.append((time.perf_counter(), done)))
        cpu = worker_cpu(client) - cpu0
    wall = time.perf_counter() - t0
    client_cpu = time.process_time() - client_cpu0
    done = stamps[1:]  # the first call reports the points already there (none); then one call a finished task
    steady = (done[-1][1] - done[0][1]) / (done[-1][0] - done[0][0]) if len(done) > 1 and done[-1][0] > done[0][0] else float("nan")
    statuses = {s: res.count(s) for s in ("verified", "unverified", "infeasible", "error")}
    return {"wall": wall, "cpu": cpu / max(1, len(res.rows)), "points": len(res.rows), "rate": len(res.rows) / wall, "steady": steady, "first": done[0][0] - t0 if done else float("nan"), "client": client_cpu / max(1, len(res.rows)), "statuses": statuses, "csv": res.csv, "load": (before, load())}


def csv_without_seconds(path: Path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    col = rows[0].index("seconds")
    return [r[:col] + r[col + 1 :] for r in rows]


def sequential_runs(problem: Path, axes, runs: int, tmp: Path) -> dict:
    import yaml

    from synth.problem.spec import read_yaml
    from synth.studies.sweep import grid, point_problem

    base = read_yaml(problem)
    points = grid(axes)
    picks = [points[round(i * (len(points) - 1) / max(1, runs - 1))] for i in range(runs)]
    before = load()
    times = []
    for i, values in enumerate(picks):
        path = tmp / f"cli-{i}.yaml"
        path.write_text(yaml.safe_dump(point_problem(base, axes, values)))
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "synth", "run", str(path), "--out", str(tmp / f"cli-{i}"), "--quiet"], check=False, cwd=tmp)
        times.append(time.perf_counter() - t0)
    return {"mean": statistics.mean(times), "median": statistics.median(times), "total": sum(times), "load": (before, load())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", type=Path, default=DEFAULT_PROBLEM)
    ap.add_argument("--points", type=int, default=1000, help="grid points (default 1000)")
    ap.add_argument("--workers", type=int, default=2, help="workers of the first sweep (default 2)")
    ap.add_argument("--cli-runs", type=int, default=20, help="synth run processes to time (default 20; 0 skips)")
    args = ap.parse_args(argv)
    axes = axes_for(args.points)
    n = math.prod(len(a.values) for a in axes)
    print(f"grid: {' x '.join(f'{a.key} ({len(a.values)})' for a in axes)} = {n} points of {args.problem.name}")
    print(f"start: {load()}")
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        many = timed_sweep(args.problem, axes, tmp / f"w{args.workers}", args.workers)
        one = timed_sweep(args.problem, axes, tmp / "w1", 1)
        same = csv_without_seconds(many["csv"]) == csv_without_seconds(one["csv"])
        cli = sequential_runs(args.problem, axes, args.cli_runs, tmp) if args.cli_runs > 0 else None
    print(f"{'run':<28}{'wall [s]':>10}{'points/s':>10}{'steady/s':>10}{'first [s]':>11}{'CPU/point':>11}  load before -> after")
    for label, r in ((f"sweep, {args.workers} workers", many), ("sweep, 1 worker", one)):
        print(f"{label:<28}{r['wall']:>10.1f}{r['rate']:>10.2f}{r['steady']:>10.2f}{r['first']:>11.1f}{r['cpu']:>11.3f}  {r['load'][0]} -> {r['load'][1]}")
    if cli is not None:
        total = cli["mean"] * n
        print(f"{f'{n} x synth run (from {args.cli_runs})':<28}{total:>10.1f}{n / total:>10.2f}{'':>10}{cli['mean']:>11.2f}  {cli['load'][0]} -> {cli['load'][1]}")
    print(f"statuses: {many['statuses']}")
    print(f"speed-up, {args.workers} workers over 1: {one['wall'] / many['wall']:.2f}x wall, {many['steady'] / one['steady']:.2f}x steady (target >= 1.7x)")
    if cli is not None:
        print(f"speed-up over sequential synth run processes: {cli['mean'] * n / many['wall']:.1f}x ({args.workers} workers), {cli['mean'] * n / one['wall']:.1f}x (1 worker)")
    print(f"client and scheduler CPU per point (this process): {many['client']:.4f} s ({args.workers} workers), {one['client']:.4f} s (1 worker)")
    print(f"worker CPU per point: {many['cpu']:.3f} s ({args.workers} workers), {one['cpu']:.3f} s (1 worker): with a core per worker the rate scales by {args.workers * one['cpu'] / many['cpu']:.2f}x (each worker's imports and solver build included: meaningful for many points)")
    print(f"same sweep.csv with {args.workers} workers and 1 (seconds aside): {same}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
