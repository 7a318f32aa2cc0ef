"""Benchmark of the sampled-loop requirement (``runtime.wall_stiffness``) in ``synth run``.

Run from the repository root::

    python benchmarks/bench_sampled.py                      # both problems, 1 run each
    python benchmarks/bench_sampled.py --repeat 2 --backend sampled

In one process, as subprocesses ``python -m synth run PROBLEM --out TMP --json``, it runs

1. ``problems/seed-sampled-1e5.yaml`` with ``robustness.max_ratio: 0.9999`` (walls
   1e2-1e5 N/m required at 1 ms, one sample of delay, decay rate <= -0.05 1/s on the
   constrained walls), and the same problem without ``runtime.wall_stiffness``;
2. the shipped ``problems/seed-sampled-1e5.yaml`` (``max_ratio: 0.99``).

It prints status, J and wall time [s] of each run, the ratio of the wall times of
the sampled problem and its unconstrained twin (same machine, same process, run
back to back) and their difference (what the wall requirement itself costs,
which a faster start of every run does not lower), the load average, and the
targets: ``verified``, J <= 0.1301 (an independent DE + Nelder-Mead search
reaches 0.1288), time ratio <= 2; the shipped problem
verified with J <= 0.1365. ``--backend sampled`` runs the SLSQP +
finite-difference backend instead, for comparison. Nothing here asserts.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SEED = ROOT / "problems" / "seed-sampled-1e5.yaml"


def _variant(tmp: Path, name: str, *, max_ratio: float | None = None, walls: bool = True) -> Path:
    data = yaml.safe_load(SEED.read_text())
    if max_ratio is not None:
        data.setdefault("robustness", {})["max_ratio"] = max_ratio
    if not walls:
        data["runtime"].pop("wall_stiffness", None)
    data["name"] = name
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _run(problem: Path, out: Path, backend: str) -> dict:
    cmd = [sys.executable, "-m", "synth", "run", str(problem), "--out", str(out), "--json", "--backend", backend]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=dict(os.environ))
    seconds = time.perf_counter() - t0
    try:
        summary = json.loads(proc.stdout)
    except json.JSONDecodeError:
        return {
            "status": f"error (exit {proc.returncode}): {proc.stderr.strip()[-200:]}",
            "objective": float("nan"),
            "seconds": seconds,
        }
    return {"status": summary["status"], "objective": summary.get("objective", float("nan")), "seconds": seconds}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs per problem (the median time is printed)")
    ap.add_argument(
        "--backend",
        default="ipopt",
        help="backend of the sampled runs: ipopt (default) or sampled (SLSQP, for comparison)",
    )
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        cases = [
            ("max_ratio 0.9999, walls 1e2-1e5", _variant(tmp, "target", max_ratio=0.9999), args.backend),
            ("max_ratio 0.9999, no wall requirement", _variant(tmp, "free", max_ratio=0.9999, walls=False), "ipopt"),
            ("shipped (max_ratio 0.99), walls 1e2-1e5", SEED, args.backend),
        ]
        rows = []
        for label, path, backend in cases:
            runs = [_run(path, tmp / f"out-{len(rows)}-{i}", backend) for i in range(max(1, args.repeat))]
            runs.sort(key=lambda r: r["seconds"])
            rows.append((label, backend, runs[len(runs) // 2]))
    width = max(len(r[0]) for r in rows)
    print(f"{'problem':<{width}}  backend  status      J          wall time [s]")
    for label, backend, r in rows:
        print(f"{label:<{width}}  {backend:<7}  {r['status']:<10}  {r['objective']:<9.6g}  {r['seconds']:.2f}")
    target, free, shipped = (r[2] for r in rows)
    ratio = target["seconds"] / free["seconds"]
    print(
        f"time ratio (walls required / not required, max_ratio 0.9999): {ratio:.2f}; the wall "
        f"requirement's own seconds (with - without): {target['seconds'] - free['seconds']:.2f}"
    )
    print(f"load average (1, 5, 15 min) at the end: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    print("targets:")
    print(
        f"  0.9999 problem verified: {target['status'] == 'verified'}; J = "
        f"{target['objective']:.6g} <= 0.1301: {target['objective'] <= 0.1301}"
    )
    print(f"  time ratio {ratio:.2f} <= 2: {ratio <= 2.0}")
    print(
        f"  shipped problem verified: {shipped['status'] == 'verified'}; J = {shipped['objective']:.6g} <= "
        f"0.1365069 (the SLSQP backend's): {shipped['objective'] <= 0.1365069}"
    )


if __name__ == "__main__":
    main()
