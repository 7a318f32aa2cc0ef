"""``synth verify`` of a whole export set: wall-clock seconds of each run, in fresh processes.

    python benchmarks/bench_verify_set.py                         # the seed problem, 5 repeats
    python benchmarks/bench_verify_set.py --problem problems/seed-uncertain-base.yaml --repeat 3

Writes the set once with ``synth run PROBLEM --out DIR`` (and once with ``--format c,cpp,ros2``
through ``synth export``), then times ``synth verify DIR/controller.json``: the design proven
again, every stored claim recomputed, every runtime file rendered again and compared byte
for byte. The figure includes the interpreter start and the imports. Prints figures only.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _synth(*args: str) -> tuple[int, float]:
    t0 = time.perf_counter()
    code = subprocess.run([sys.executable, "-m", "synth", *args], cwd=ROOT, capture_output=True, text=True).returncode
    return code, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", default=str(ROOT / "problems" / "seed-fig3-13.yaml"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "set"
        code, seconds = _synth("run", args.problem, "--out", str(out), "--quiet")
        print(f"synth run            exit {code}  {seconds:.2f} s")
        for label, folder in (("run set (c, ros2)", out), ("export set (c, cpp, ros2)", Path(tmp) / "cpp")):
            if folder != out:
                _synth(
                    "export",
                    str(out / "controller.json"),
                    "--format",
                    "json,c,cpp,ros2",
                    "--out",
                    str(folder),
                    "--force",
                )
            times, codes = [], set()
            for _ in range(args.repeat):
                code, seconds = _synth("verify", str(folder / "controller.json"), "--quiet")
                times.append(seconds)
                codes.add(code)
            print(
                f"synth verify {label:<26} exit {sorted(codes)}  median {statistics.median(times):.2f} s  max "
                f"{max(times):.2f} s"
                f"  ({args.repeat} runs)"
            )


if __name__ == "__main__":
    main()
