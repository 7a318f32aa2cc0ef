"""Design time against the number of models, continuous and sampled requirement: how a robust problem scales.

    python benchmarks/bench_models.py                            # every kind, 1 2 4 8 16 32 models, both requirements
    python benchmarks/bench_models.py --kinds mass limits        # the targets only: the mass range and the README's two
    python benchmarks/bench_models.py --kinds scenarios --requirements sampled --models 1 2 4

Each row is one ``synth run FILE`` in a fresh process: the kind, the requirement, the
number of base models the design starts with (a box or a mass range may add the worst
model of the judge's grid in later rounds), exit status, status word, J, the wall
clock and the CPU time of that process (``time.process_time``, taken at its exit),
and the ratios of both to the same kind's one-model row. Kinds:

- ``scenarios``: ``n`` base scenarios, the first mode's mass raised 0.2 % a scenario
  (the README's limits table does the same);
- ``box``: ``base.ranges`` of the two-mode base of the README's limits table with
  ``log2 n`` uncertain parameters (5 % each way; n = 1 is no range), so ``n`` box
  corners and the centre: ``n + 1`` models (at most 4 uncertain parameters: 16 corners);
- ``mass``: the nominal mass against ``manipulator.mass: {min: 9.5, max: 10.5}``
  (the law's mass against both ends and itself: 3 models; the judge checks 5);
- ``limits``: the README's two largest robust problems, a box of 4 uncertain
  parameters and 32 scenarios of 2 modes (``benchmarks/bench_limits.py``), continuous only.

The requirement is ``continuous`` (``problems/seed-fig3-13.yaml``) or ``sampled``
(``problems/seed-sampled-1e5.yaml``, walls 1e2-1e5 N/m; its grid cut so that the largest
row keeps within the design-cost limit of a wall requirement, grid points times base
modes at most 16 000, the same grid for every row of a kind). The targets are
printed beside their rows: the mass-range sampled problem at most 3 times its
nominal, the two limits problems at most 60 s each. The machine is shared: the load
average is printed before and after; CPU time stretches far less than the wall clock
on a busy machine. Nothing here asserts on timings.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_limits import largest  # noqa: E402  (a sibling script, not a package)

#: one ``synth run`` with its own clocks, printed as JSON on stderr's last line at exit
_CHILD = """
import atexit, json, runpy, sys, time
t0 = time.perf_counter()
clocks = lambda: {"wall": time.perf_counter() - t0, "cpu": time.process_time()}
atexit.register(lambda: print(json.dumps(clocks()), file=sys.stderr))
sys.argv = ["synth", "run", sys.argv[1], "--out", sys.argv[2], "--quiet"]
runpy.run_module("synth", run_name="__main__")
"""

_REQUIREMENTS = {"continuous": "seed-fig3-13.yaml", "sampled": "seed-sampled-1e5.yaml"}
#: the README's two-mode base (bench_limits): the mode and the uncertain entries the box frees, in order
_BOX_MODES = [
    {"mass": 15.0, "damping": 300.0, "stiffness": 37500.0},
    {"mass": 5.0, "damping": 2000.0, "stiffness": 4e6},
]
_BOX_FREE = [(0, "mass"), (1, "stiffness"), (0, "stiffness"), (1, "mass")]


def _seed(name: str) -> dict:
    return yaml.safe_load((ROOT / "problems" / name).read_text(encoding="utf-8"))


def scenarios(base: dict, n: int) -> dict:
    """``base`` with ``n`` base scenarios, the first mode's mass raised 0.2 % a scenario."""
    d = copy.deepcopy(base)
    mode = d["base"]["scenarios"][0]["modes"][0]
    d["base"]["scenarios"] = [{"modes": [{**mode, "mass": mode["mass"] * (1 + 0.002 * i)}]} for i in range(n)]
    d["name"] = f"{d['name']}-{n}-scenarios"
    return d


def box(base: dict, corners: int) -> dict:
    """``base`` on the two-mode base with ``log2 corners`` uncertain parameters (+/-5 %) as ``base.ranges``.

    ``corners`` 1: the two-mode base fixed, as one scenario.
    """
    d = copy.deepcopy(base)
    free = int(round(math.log2(corners)))
    if 2**free != corners or free > len(_BOX_FREE):
        raise SystemExit(
            f"--models {corners}: a box has 1, 2, 4, 8 or 16 corners (at most {len(_BOX_FREE)} uncertain parameters)"
        )
    del d["base"]["scenarios"]
    if free == 0:
        d["base"]["scenarios"] = [{"modes": copy.deepcopy(_BOX_MODES)}]
    else:
        ranges = [dict(m) for m in _BOX_MODES]
        for i, key in _BOX_FREE[:free]:
            v = ranges[i][key]
            ranges[i][key] = {"min": v * 0.95, "max": v * 1.05}
        d["base"]["ranges"] = ranges
    d["name"] = f"{d['name']}-box-{corners}-corners"
    return d


def mass_range(base: dict) -> dict:
    d = copy.deepcopy(base)
    d["manipulator"]["mass"] = {"min": 9.5, "max": 10.5}
    d["name"] = f"{d['name']}-mass-range"
    return d


def _models(path: Path) -> int:
    """The base models the design of the problem at ``path`` starts with."""
    from synth.model.plant import plant_of
    from synth.problem.spec import load_problem

    return plant_of(load_problem(path)).n_models


def _load() -> str:
    return "load average " + " ".join(f"{v:.2f}" for v in os.getloadavg()) + f" on {os.cpu_count()} cores"


def _run(data: dict, folder: Path) -> dict:
    """Exit, status word, J, models, wall s and CPU s of ``synth run`` on ``data`` in a fresh process."""
    path = folder / f"{data['name']}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    out = folder / data["name"]
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(path), str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    wall = time.perf_counter() - t0
    try:
        clocks = json.loads(proc.stderr.strip().splitlines()[-1])
    except (ValueError, IndexError):
        clocks = {"wall": wall, "cpu": float("nan")}
    ctrl = out / "controller.json"
    res = json.loads(ctrl.read_text()) if ctrl.exists() else {}
    j = (res.get("objective") or {}).get("value")
    return {
        "exit": proc.returncode,
        "status": str(res.get("status", "-")),
        "J": "-" if j is None else f"{j:.7g}",
        "models": _models(path),
        "wall": clocks["wall"],
        "cpu": clocks["cpu"],
    }


def _row(kind: str, req: str, label: str, r: dict, first: dict | None, target: str = "") -> None:
    ratio = "" if first is None else f"{r['wall'] / first['wall']:7.2f} {r['cpu'] / first['cpu']:7.2f}"
    print(
        f"{kind:<9} {req:<10} {label:>7} {r['models']:>6} {r['exit']:>4} {r['status']:<10} {r['J']:>12} "
        f"{r['wall']:8.1f} {r['cpu']:8.1f} {ratio:>15} {target}",
        flush=True,
    )


def _counts(kind: str, models: list[int]) -> list[int]:
    return [n for n in models if kind != "box" or n <= 2 ** len(_BOX_FREE)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=int, nargs="+", default=[1, 2, 4, 8, 16, 32])
    kinds = ["scenarios", "box", "mass", "limits"]
    ap.add_argument("--kinds", nargs="+", default=kinds, choices=kinds)
    ap.add_argument("--requirements", nargs="+", default=["continuous", "sampled"], choices=list(_REQUIREMENTS))
    args = ap.parse_args(argv)
    print(f"before: {_load()}", flush=True)
    print(
        f"{'kind':<9} {'require':<10} {'n':>7} {'models':>6} {'exit':>4} {'status':<10} {'J':>12} "
        f"{'wall s':>8} {'cpu s':>8} {'wall, cpu / n=1':>15} target",
        flush=True,
    )
    with tempfile.TemporaryDirectory(prefix="synth-models-") as tmp:
        folder = Path(tmp)
        for kind in args.kinds:
            if kind == "limits":
                for name in ("ranges-4-uncertain", "scenarios-32-modes-64"):
                    r = _run({**largest()[name], "name": name}, folder)
                    ok = "met" if r["wall"] <= 60.0 else "missed"
                    _row(kind, "continuous", name.split("-")[0], r, None, f"wall <= 60 s: {ok}")
                continue
            for req in args.requirements:
                base = _seed(_REQUIREMENTS[req])
                if kind == "mass":
                    first = _run(base, folder)
                    _row(kind, req, "nominal", first, first)
                    r = _run(mass_range(base), folder)
                    met = "met" if r["wall"] <= 3.0 * first["wall"] else "missed"
                    target = f"wall <= 3x nominal: {met}" if req == "sampled" else ""
                    _row(kind, req, "+/-5 %", r, first, target)
                    continue
                counts = _counts(kind, args.models)
                if req == "sampled":
                    # the design-cost limit with walls (grid points x base modes <= 16 000): one grid for every row
                    modes = max(n if kind == "scenarios" else 2 * (n + 1 if n > 1 else 1) for n in counts)
                    base["grid"]["points"] = min(base["grid"]["points"], 16_000 // modes)
                    print(f"# {kind}, sampled: grid.points {base['grid']['points']} for every row (the limit's 16 000)")
                first = None
                for n in counts:
                    r = _run(scenarios(base, n) if kind == "scenarios" else box(base, n), folder)
                    first = r if first is None else first
                    _row(kind, req, str(n), r, first)
    print(f"after:  {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
