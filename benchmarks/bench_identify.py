"""Benchmark of ``synth identify`` on the shipped example measurement (problems/measured/hammer.uff).

Run from the repository root::

    python benchmarks/bench_identify.py              # 3 runs
    python benchmarks/bench_identify.py --repeat 5

Each run is the command as a user types it, ``python -m synth identify hammer.uff --out DIR``,
in a fresh process (imports of numpy, scipy, pyuff, sdypy and matplotlib included). In one
process the benchmark also times the stages of :func:`synth.identify.identify` (read, H1,
LSCF over 30 model orders, LSFD per stable pole, writing the three files). The target is a
whole command under 10 s. Times are wall-clock (``time.perf_counter``) in seconds; nothing here
asserts on them.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MEASUREMENT = ROOT / "problems" / "measured" / "hammer.uff"


def command_seconds(out: Path) -> float:
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "synth", "identify", str(MEASUREMENT), "--out", str(out), "--quiet"], check=True, env=env
    )
    return time.perf_counter() - t0


def stages(out: Path) -> dict:
    sys.path.insert(0, str(ROOT))
    t = {}
    t0 = time.perf_counter()
    from synth.identify.core import identify
    from synth.identify.estimate import h1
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
        print(
            f"synth identify {MEASUREMENT.relative_to(ROOT)}: median {statistics.median(runs):.2f} s, "
            f"runs {', '.join(f'{r:.2f}' for r in runs)} s (target < 10 s)"
        )
        for name, seconds in stages(Path(tmp) / "stages").items():
            print(f"  {name:<26} {seconds:6.3f} s")


if __name__ == "__main__":
    main()
