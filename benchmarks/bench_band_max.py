"""A force problem whose ``band_max`` epigraph once ran one IPOPT solve for over 9 minutes: time it.

    python benchmarks/bench_band_max.py                 # write the problem to a temporary folder and run it
    python benchmarks/bench_band_max.py --out /tmp/bm   # keep the problem file and the run's output there

The problem: the force scheme, ``base.ranges`` over the seed's mode (9 design models),
a rational filter of order 3, ``objective.type: band_max`` over 0.1-10 rad/s of a
2 000-point grid (1 000 objective frequencies), and the runtime's force smoothing
``coefficient: 0.05``. With the epigraph imposed at every objective frequency of every
model (9 000 dense rows) IPOPT's linear algebra filled in (MUMPS delayed pivots) and
the second solve ran past 9 minutes; the epigraph is now exchanged as the criteria
are (``synth.synthesis.backends.ipopt.OBJECTIVE_SLOTS`` frequencies imposed, all
checked). Prints the exit status, the status line, J, the wall-clock and CPU time of
``python -m synth run`` in a fresh process, and the load average before and after
(the machine is shared). Target: within 120 s. Nothing here asserts on timings.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]

PROBLEM = {
    "name": "force-ranges-rational3-band-max-filtered",
    "scheme": "force",
    "manipulator": {"mass": 10.0},
    "desired": {"mass": 1.0, "damping": 1.4, "stiffness": 1.0},
    "base": {
        "ranges": [
            {
                "mass": {"min": 13.5, "max": 16.5},
                "damping": {"min": 280.0, "max": 320.0},
                "stiffness": {"min": 34000.0, "max": 41000.0},
            }
        ]
    },
    "filter": {
        "structure": "rational",
        "order": 3,
        "tau": {"min": 0.001, "max": 10.0},
        "damping": {"min": 0.01, "max": 50.0},
    },
    "grid": {"w_min": 0.1, "w_max": 1000.0, "points": 2000},
    "objective": {"type": "band_max", "band": [0.1, 10.0]},
    "runtime": {"sample_time": 0.001, "delay_samples": 1, "force_filter": {"coefficient": 0.05}},
}


def _load() -> str:
    return "load average " + " ".join(f"{v:.2f}" for v in os.getloadavg()) + f" on {os.cpu_count()} cores"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for the problem file and the run's output (default: a temporary one)",
    )
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="synth-band-max-") as tmp:
        folder = args.out or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "force-band-max.yaml"
        path.write_text(yaml.safe_dump(PROBLEM, sort_keys=False), encoding="utf-8")
        print(f"before: {_load()}", flush=True)
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "synth", "run", str(path), "--out", str(folder / "out")],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        wall = time.perf_counter() - t0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        lines = proc.stdout.splitlines()
        for key in ("status", "J "):
            print(
                next((ln for ln in lines if ln.startswith(key)), f"{key.strip()}: (none) {proc.stderr.strip()[-300:]}")
            )
        cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
        print(f"exit {proc.returncode}; wall clock {wall:.1f} s, cpu {cpu:.1f} s (target: within 120 s)")
        print(f"after:  {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
