"""Wall time of ``synth run`` in a fresh process; ``synthesize`` in process.

Run from the repository root::

    python benchmarks/bench_startup.py                                   # seed Fig. 3.13 problem, 5 runs each
    python benchmarks/bench_startup.py --problem problems/seed-uncertain-base.yaml --repeat 3

It prints

1. the median (and range) over ``--repeat`` fresh processes of
   ``python -m synth run PROBLEM --out TMP --quiet``, interleaved with the two lines
   below, so a change of the machine's load hits them alike;
2. ``python -c "import synth"`` the same way, and ``python -c "import numpy, casadi,
   yaml; from pydantic import BaseModel"`` (the libraries a run cannot do without: the floor no change to
   synth can go under), and each run's wall time above that floor: on a shared
   machine whose speed drifts by half, the share that is synth's own;
3. the median over ``--calls`` calls of ``synth.synthesize(problem)`` in this process,
   after one call that builds the solver;
4. (first) a line on the package's bytecode, which it brings up to date with
   ``compileall`` so that it times runs as installed: a wheel install compiles the
   modules, an editable one writes their bytecode on the first run unless
   ``PYTHONDONTWRITEBYTECODE`` is set, and then every run compiles the package's
   some 65 modules from source (0.1-0.2 s on this package's machines);
5. the load average (``os.getloadavg()``) before and after: the machine is shared,
   so every figure is for the load printed beside it; beside each wall-clock median,
   the median CPU time (user + system) of the same processes or calls, which a busy
   machine stretches far less.

Nothing here asserts on timings. Units: seconds.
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
DEFAULT_PROBLEM = ROOT / "problems" / "seed-fig3-13.yaml"
#: the third-party imports every run needs
FLOOR = "import numpy, casadi, yaml; from pydantic import BaseModel"


def _bytecode() -> str:
    """Compile the package's stale or missing bytecode, as a wheel install does; the line that says so."""
    import compileall

    t0 = time.perf_counter()
    compileall.compile_dir(str(ROOT / "synth"), quiet=1)
    flag = os.environ.get("PYTHONDONTWRITEBYTECODE", "unset")
    return (
        f"bytecode of synth/ up to date ({time.perf_counter() - t0:.2f} s "
        f"to bring it there; PYTHONDONTWRITEBYTECODE {flag})"
    )


def _load() -> str:
    return "load average " + " ".join(f"{v:.2f}" for v in os.getloadavg()) + f" on {os.cpu_count()} cores"


#: CPU seconds (user + system) of each finished child process, by kind, beside the wall clock
_CPU: dict[str, list[float]] = {}


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _wall(cmd: list[str], kind: str = "") -> float:
    c0, t0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    dt = time.perf_counter() - t0
    _CPU.setdefault(kind, []).append(_children_cpu() - c0)
    if proc.returncode not in (0, 3):
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()[-400:]}")
    return dt


def _row(label: str, times: list[float]) -> str:
    med = statistics.median(times)
    cpu = f"   cpu median {statistics.median(_CPU[label]):.3f} s" if _CPU.get(label) else ""
    return f"  {label:<8} median {med:7.3f} s   range {min(times):.3f}-{max(times):.3f} s   ({len(times)} runs){cpu}"


def runs(problem: Path, repeat: int) -> list[str]:
    """Runs of ``synth run``, ``import synth`` and the import floor, interleaved, as printed lines."""
    times: dict[str, list[float]] = {"run": [], "import": [], "floor": []}
    with tempfile.TemporaryDirectory(prefix="synth-bench-") as tmp:
        run = [sys.executable, "-m", "synth", "run", str(problem), "--out", str(Path(tmp) / "out"), "--quiet"]
        for i in range(repeat):
            times["run"].append(_wall(run, "run"))
            times["import"].append(_wall([sys.executable, "-c", "import synth"], "import"))
            times["floor"].append(_wall([sys.executable, "-c", FLOOR], "floor"))
            print(
                f"  round {i + 1}: " + ", ".join(f"{k} {v[-1]:.2f} s" for k, v in times.items()) + f"  ({_load()})",
                flush=True,
            )
    return [
        f"synth run {problem.relative_to(ROOT) if problem.is_relative_to(ROOT) else problem} "
        "(fresh process, wall clock)",
        _row("run", times["run"]),
        _row("import", times["import"]) + "   (python -c 'import synth')",
        _row("floor", times["floor"]) + f"   (python -c '{FLOOR}')",
        "  above the floor (median over rounds of run minus the same round's floor): "
        + ", ".join(
            f"{k} {statistics.median([a - b for a, b in zip(times[k], times['floor'])]):.3f} s"
            for k in ("run", "import")
        ),
    ]


def in_process(problem: Path, calls: int) -> list[str]:
    """The median of ``calls`` calls of ``synthesize`` in this process, after a first one."""
    import synth

    p = synth.load_problem(problem)
    t0 = time.perf_counter()
    synth.synthesize(p)
    first = time.perf_counter() - t0
    times, cpu = [], []
    for _ in range(calls):
        t0, c0 = time.perf_counter(), time.process_time()
        synth.synthesize(p)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return [
        "synthesize in process",
        f"  first call {first:.3f} s (imports and the solver build included)",
        f"  later calls median {1e3 * statistics.median(times):.1f} ms   range "
        f"{1e3 * min(times):.1f}-{1e3 * max(times):.1f} ms   ({calls} calls)"
        f"   cpu median {1e3 * statistics.median(cpu):.1f} ms",
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problem", type=Path, default=DEFAULT_PROBLEM)
    ap.add_argument("--repeat", type=int, default=5, help="fresh processes of each kind (default 5)")
    ap.add_argument("--calls", type=int, default=20, help="in-process synthesize calls after the first (default 20)")
    args = ap.parse_args(argv)
    problem = args.problem.resolve()
    print(_bytecode(), flush=True)
    print(f"before: {_load()}", flush=True)
    for line in runs(problem, args.repeat) + in_process(problem, args.calls):
        print(line, flush=True)
    print(f"after:  {_load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
