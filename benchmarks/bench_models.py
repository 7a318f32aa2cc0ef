"""Design time against the number of models, continuous and sampled requirement: how a robust problem scales.

    python benchmarks/bench_models.py                       # 1, 2, 4, 8, 16, 32 scenarios, both requirements, and the mass range
    python benchmarks/bench_models.py --models 1 2 4 --kinds sampled
    python benchmarks/bench_models.py --kinds mass           # only the +/-5 % mass-range sampled problem against its nominal

Each row is one ``synthesize`` call in a fresh process (``python -m synth run FILE``):
the problem's kind, its number of models, exit status, status word, J, wall-clock and
CPU seconds, and the CPU time over that of the same kind's one-model problem. Kinds:

- ``continuous``: the seed's Fig. 3.13 problem (``problems/seed-fig3-13.yaml``) with
  ``n`` base scenarios, the base mass spread by 0.2 % a scenario (as the README's
  limits table does);
- ``sampled``: the seed's sampled problem (``problems/seed-sampled-1e5.yaml``, held to
  1e5 N/m) with the same ``n`` scenarios;
- ``mass``: the sampled problem at its nominal mass and with ``manipulator.mass:
  {min: 9.5, max: 10.5}`` (three mass models: the law's mass against both ends and
  itself; the judge checks five), and their ratio (target: at most 3).

The machine is shared: the load average is printed before and after, and CPU time
beside the wall clock (a busy machine stretches it far less). Nothing here asserts
on timings.
"""

from __future__ import annotations

import argparse
import copy
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def _seed(name: str) -> dict:
    return yaml.safe_load((ROOT / "problems" / name).read_text(encoding="utf-8"))


def scenarios(base: dict, n: int) -> dict:
    """``base`` with ``n`` base scenarios, the first mode's mass raised 0.2 % a scenario."""
    d = copy.deepcopy(base)
    mode = d["base"]["scenarios"][0]["modes"][0]
    d["base"]["scenarios"] = [{"modes": [{**mode, "mass": mode["mass"] * (1 + 0.002 * i)}]} for i in range(n)]
    d["name"] = f"{d['name']}-{n}-scenarios"
    return d


def _load() -> str:
    return "load average " + " ".join(f"{v:.2f}" for v in os.getloadavg()) + f" on {os.cpu_count()} cores"


def _run(data: dict, folder: Path) -> tuple[int, str, str, float, float]:
    """``(exit, status word, J, wall s, cpu s)`` of ``synth run`` on ``data`` in a fresh process."""
    path = folder / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "synth", "run", str(path), "--out", str(folder / data["name"]), "--quiet"],
                          capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    out = yaml.safe_load((folder / data["name"] / "controller.json").read_text()) if (folder / data["name"] / "controller.json").exists() else {}
    j = (out.get("objective") or {}).get("value")
    return proc.returncode, str(out.get("status", "-")), "-" if j is None else f"{j:.7g}", wall, cpu


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=int, nargs="+", default=[1, 2, 4, 8, 16, 32])
    ap.add_argument("--kinds", nargs="+", default=["continuous", "sampled", "mass"], choices=["continuous", "sampled", "mass"])
    args = ap.parse_args(argv)
    print(f"before: {_load()}", flush=True)
    print(f"{'kind':<11} {'models':>6} {'exit':>4} {'status':<11} {'J':>12} {'wall s':>8} {'cpu s':>8} {'cpu / 1 model':>13}", flush=True)
    with tempfile.TemporaryDirectory(prefix="synth-models-") as tmp:
        folder = Path(tmp)
        for kind in args.kinds:
            if kind == "mass":
                nominal = _seed("seed-sampled-1e5.yaml")
                ranged = copy.deepcopy(nominal)
                ranged["manipulator"]["mass"] = {"min": 9.5, "max": 10.5}
                ranged["name"] = "seed-sampled-1e5-mass-range"
                rows = [("nominal", _run(nominal, folder)), ("+/-5 %", _run(ranged, folder))]
                for label, (code, status, j, wall, cpu) in rows:
                    print(f"{'mass':<11} {label:>6} {code:>4} {status:<11} {j:>12} {wall:8.1f} {cpu:8.1f} {cpu / rows[0][1][4]:13.2f}", flush=True)
                continue
            base = _seed("seed-fig3-13.yaml" if kind == "continuous" else "seed-sampled-1e5.yaml")
            first = None
            for n in args.models:
                code, status, j, wall, cpu = _run(scenarios(base, n), folder)
                first = cpu if first is None else first
                print(f"{kind:<11} {n:>6} {code:>4} {status:<11} {j:>12} {wall:8.1f} {cpu:8.1f} {cpu / first:13.2f}", flush=True)
    print(f"after:  {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
