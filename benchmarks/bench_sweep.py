"""Benchmark of ``synth sweep``: the same points with 2 Dask workers and with 1, in one run.

Run from the repository root::

    python benchmarks/bench_sweep.py                      # 1000 points: servo.alpha x filter.tau.max
    python benchmarks/bench_sweep.py --points 200         # shorter, while changing the code
    python benchmarks/bench_sweep.py --cli-runs 10        # also time 10 synth run processes

The point problem is the seed problem (``problems/seed-fig3-13.yaml``: the continuous
criteria, a rational order-2 design, 3 starts a point), swept over ``servo.alpha``
(log-spaced, 5 to 25) x ``filter.tau.max`` (log-spaced, 0.3 to 30 s): every point is
verified and costs about 0.25 s of CPU, so 1000 points take about 4 minutes with 1 worker.

In one process it runs :func:`synth.studies.sweep.sweep` exactly as ``synth sweep`` does
(a local cluster it starts and closes itself, whose workers write the point files), first
with ``--workers`` workers (default 2), then with 1, each into a fresh folder, and prints
for each

- the wall time from the call to its return, split into the start (the cluster and its
  workers up, the synthesis's libraries imported in each), the points (from the workers
  ready to the last point's row) and the end (the CSV, the plot, the cluster closed);
- the CPU seconds a point of this process (the client, the scheduler and the nannies) and
  of the worker processes, over the whole sweep (each worker's start and first solver build
  included) and over the points alone;
- the CPU the machine's other processes used meanwhile (from ``/proc/stat``, in cores), and
  the load average (``os.getloadavg``) before and after: the machine may be shared, and a
  second worker then gets no second core;

then the speed-up of N workers over 1, of the whole wall time and of the points alone (what
the cores give once the workers are warm), and whether the two sweeps wrote the same
``sweep.csv`` (the ``seconds`` column aside). With ``--cli-runs M`` it also times M
``python -m synth run`` processes on points of the grid and extrapolates to every point.

Times are wall clock (``time.perf_counter``) in seconds. Nothing here asserts on timings.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import resource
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
    return f"load {one:.2f} (1 min) {five:.2f} (5 min)"


def busy_cpu() -> float:
    """CPU seconds all processes of the machine have used (``/proc/stat``; NaN where there is none)."""
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            fields = [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return float("nan")
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle and iowait
    return (sum(fields[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def own_cpu() -> tuple[float, float]:
    """CPU seconds of this process, and of its children that have ended (the worker processes, once closed)."""
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time(), kids.ru_utime + kids.ru_stime


def workers_cpu() -> float:
    """CPU seconds used so far by the running child processes of this one (the local cluster's workers)."""
    import psutil  # a dependency of distributed

    total = 0.0
    for child in psutil.Process().children(recursive=True):
        try:
            times = child.cpu_times()
        except psutil.Error:  # ended meanwhile
            continue
        total += times.user + times.system
    return total


def axes_for(points: int):
    """``servo.alpha`` x ``filter.tau.max`` with about ``points`` points (40 x 25 for 1000)."""
    from synth.studies.sweep import parse_axis

    n_alpha = max(1, round(math.sqrt(points * 1.6)))
    n_tau = max(1, points // n_alpha)
    return (parse_axis(f"servo.alpha=log:5:25:{n_alpha}"), parse_axis(f"filter.tau.max=log:0.3:30:{n_tau}"))


def timed_sweep(problem: Path, axes, out: Path, workers: int) -> dict:
    """One sweep as ``synth sweep --workers N`` runs it, timed in phases (see the module docstring)."""
    from synth.studies.sweep import sweep

    stamps: dict[str, tuple[float, float]] = {}

    def progress(done, total, note=""):
        if note.endswith("ready"):
            stamps["ready"] = (time.perf_counter(), workers_cpu())
        elif "ready" in stamps and done:
            stamps["last"] = (time.perf_counter(), workers_cpu())

    before, busy0, (me0, kids0) = load(), busy_cpu(), own_cpu()
    t0 = time.perf_counter()
    res = sweep(problem, axes, out, workers=workers, progress=progress)
    t1 = time.perf_counter()
    busy, (me, kids) = busy_cpu() - busy0, own_cpu()
    n = len(res.rows)
    (ready, cpu0), (last, cpu1) = stamps.get("ready", (t0, 0.0)), stamps.get("last", (t1, 0.0))
    ours = (me - me0) + (kids - kids0)
    return {
        "wall": t1 - t0,
        "start": ready - t0,
        "points_wall": last - ready,
        "end": t1 - last,
        "n": n,
        "client": (me - me0) / n,
        "worker": (kids - kids0) / n,
        "steady": (cpu1 - cpu0) / n,
        "others": (busy - ours) / (t1 - t0),
        "statuses": {s: res.count(s) for s in ("verified", "unverified", "infeasible", "error")},
        "csv": res.csv,
        "load": (before, load()),
    }


def csv_without_seconds(path: Path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    col = rows[0].index("seconds")
    return [r[:col] + r[col + 1 :] for r in rows]


def sequential_runs(problem: Path, axes, runs: int, tmp: Path) -> dict:
    """``runs`` ``python -m synth run`` processes, one after the other, on points spread over the grid."""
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
        cmd = [sys.executable, "-m", "synth", "run", str(path), "--out", str(tmp / f"cli-{i}"), "--quiet"]
        subprocess.run(cmd, check=False, cwd=tmp)
        times.append(time.perf_counter() - t0)
    return {"mean": statistics.mean(times), "load": (before, load())}


def report(args, n: int, many: dict, one: dict, same: bool, cli: dict | None) -> None:
    w = args.workers
    cols = ("wall", "start", "points", "end", "points/s", "client", "workers", "in points", "others")
    units = ("[s]", "[s]", "[s]", "[s]", "(points)", "CPU/pt", "CPU/pt", "CPU/pt", "[cores]")
    widths = (8, 8, 8, 7, 10, 9, 9, 11, 9)
    print(f"{'run':<18}" + "".join(f"{c:>{k}}" for c, k in zip(cols, widths)) + "  load before -> after")
    print(f"{'':<18}" + "".join(f"{u:>{k}}" for u, k in zip(units, widths)))
    for label, r in ((f"sweep, {w} workers", many), ("sweep, 1 worker", one)):
        rate = r["n"] / r["points_wall"] if r["points_wall"] > 0 else float("nan")
        cells = (
            f"{r['wall']:.1f}",
            f"{r['start']:.1f}",
            f"{r['points_wall']:.1f}",
            f"{r['end']:.1f}",
            f"{rate:.2f}",
            f"{r['client']:.4f}",
            f"{r['worker']:.3f}",
            f"{r['steady']:.3f}",
            f"{r['others']:.2f}",
        )
        row = "".join(f"{c:>{k}}" for c, k in zip(cells, widths))
        print(f"{label:<18}{row}  {r['load'][0]} -> {r['load'][1]}")
    if cli is not None:
        print(
            f"{n} x synth run, extrapolated from {args.cli_runs}: {cli['mean'] * n:.1f} s "
            f"({cli['mean']:.2f} s each; {cli['load'][0]} -> {cli['load'][1]})"
        )
    print(f"statuses: {many['statuses']} ({w} workers), {one['statuses']} (1 worker)")
    print(
        f"speed-up, {w} workers over 1 on the same {n} points: {one['wall'] / many['wall']:.2f}x wall, "
        f"{one['points_wall'] / many['points_wall']:.2f}x points alone (target >= 1.7x on 2 idle cores)"
    )
    print(
        f"with a free core per worker (the workers' CPU a point, all / points alone): "
        f"{w * one['worker'] / many['worker']:.2f}x / {w * one['steady'] / many['steady']:.2f}x"
    )
    if cli is not None:
        print(
            f"speed-up over sequential synth run processes: {cli['mean'] * n / many['wall']:.1f}x ({w} workers), "
            f"{cli['mean'] * n / one['wall']:.1f}x (1 worker)"
        )
    print(f"same sweep.csv with {w} workers and 1 (seconds aside): {same}")
    if max(many["others"], one["others"]) > 0.1:
        print(
            f"note: other processes used up to {max(many['others'], one['others']):.2f} of the {os.cpu_count()} "
            "cores meanwhile; the speed-up above is lower than on an idle machine"
        )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", type=Path, default=DEFAULT_PROBLEM)
    ap.add_argument("--points", type=int, default=1000, help="grid points (default 1000)")
    ap.add_argument("--workers", type=int, default=2, help="workers of the first sweep (default 2)")
    ap.add_argument("--cli-runs", type=int, default=0, help="synth run processes to time (default 0: none)")
    args = ap.parse_args(argv)
    axes = axes_for(args.points)
    n = math.prod(len(a.values) for a in axes)
    print(f"grid: {' x '.join(f'{a.key} ({len(a.values)})' for a in axes)} = {n} points of {args.problem.name}")
    print(f"start: {load()} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        many = timed_sweep(args.problem, axes, tmp / f"w{args.workers}", args.workers)
        one = timed_sweep(args.problem, axes, tmp / "w1", 1)
        same = csv_without_seconds(many["csv"]) == csv_without_seconds(one["csv"])
        cli = sequential_runs(args.problem, axes, args.cli_runs, tmp) if args.cli_runs > 0 else None
    report(args, n, many, one, same, cli)
    return 0


if __name__ == "__main__":
    sys.exit(main())
