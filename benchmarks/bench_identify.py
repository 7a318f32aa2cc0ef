"""Benchmark of ``synth identify`` on the shipped example measurement (problems/measured/hammer.uff).

Run from the repository root::

    python benchmarks/bench_identify.py              # 3 runs
    python benchmarks/bench_identify.py --repeat 5

Each run is the command as a user types it, ``python -m synth identify hammer.uff --out DIR``,
in a fresh process (imports of numpy, scipy, pyuff, sdypy and matplotlib included). In one
process the benchmark also times the stages of :func:`synth.identify.identify` (read, H1,
LSCF over 30 model orders, LSFD per stable pole, writing the three files). The target is a
whole command under 10 s. Times are wall-clock (``time.perf_counter``) and, for the command, CPU
(user + system of the child process) in seconds; nothing here asserts on them.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MEASUREMENT = ROOT / "problems" / "measured" / "hammer.uff"


def command_seconds(out: Path) -> tuple[float, float]:
    """Wall-clock and CPU (user + system) seconds of one command in a fresh process."""
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    cmd = [sys.executable, "-m", "synth", "identify", str(MEASUREMENT), "--out", str(out), "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def stages(out: Path) -> dict:
    sys.path.insert(0, str(ROOT))
    t = {}
    t0 = time.perf_counter()
    from synth.identify.estimate import h1
    from synth.identify.pipeline import identify
    from synth.identify.read import read_measurement
    from synth.identify.write import write_identification

    t["import"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    data = read_measurement(MEASUREMENT)
    t["read (pyuff)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    frf = h1(data)
    t["H1 (sdypy-FRF)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    ident = identify(frf)
    t["LSCF + LSFD (sdypy-EMA)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    write_identification(ident, out)
    t["write (json, yaml, png)"] = time.perf_counter() - t0
    return t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        runs = [command_seconds(Path(tmp) / f"run{i}") for i in range(args.repeat)]
        wall, cpu = [r[0] for r in runs], [r[1] for r in runs]
        print(
            f"synth identify {MEASUREMENT.relative_to(ROOT)}: median {statistics.median(wall):.2f} s wall "
            f"(runs {', '.join(f'{r:.2f}' for r in wall)} s), median {statistics.median(cpu):.2f} s CPU; target < 10 s"
        )
        print(
            f"  load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} "
            "cores (a busy machine stretches the wall time)"
        )
        for name, seconds in stages(Path(tmp) / "stages").items():
            print(f"  {name:<26} {seconds:6.3f} s")


if __name__ == "__main__":
    main()
