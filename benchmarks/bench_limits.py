"""The largest problems the limits allow, one per dimension: write them, ``synth run`` each, print time and memory.

    python benchmarks/bench_limits.py --out /tmp/limits          # write the files and run them (several minutes each)
    python benchmarks/bench_limits.py --out /tmp/limits --write  # only write the files

Each run is ``/usr/bin/time -f "%e s %M kB" synth run FILE --quiet`` in a fresh
process; the figures are wall-clock seconds and peak resident memory. Prints
figures only.
"""

from __future__ import annotations

import argparse
import copy
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def _seed(name: str) -> dict:
    return yaml.safe_load((ROOT / "problems" / name).read_text(encoding="utf-8"))


def _range(v: float, f: float = 0.05) -> dict:
    return {"min": v * (1 - f), "max": v * (1 + f)}


def largest() -> dict[str, dict]:
    """The largest allowed problem of each dimension (see synth.problem.limits)."""
    seed = _seed("seed-fig3-13.yaml")
    stiff = [{"mass": 5.0, "damping": 2000.0 * (i + 1), "stiffness": 4e6 * (i + 1) ** 2} for i in range(7)]
    out = {}
    d = copy.deepcopy(seed)
    d["grid"]["points"] = 20_000
    out["points-20000"] = d
    d = copy.deepcopy(d)
    d["base"]["scenarios"] = [{"modes": seed["base"]["scenarios"][0]["modes"] + stiff}]
    out["points-20000-modes-8"] = d
    d = copy.deepcopy(seed)
    d["grid"]["points"] = 2500
    d["base"]["scenarios"] = [
        {"modes": [{"mass": 15.0 * (1 + 0.002 * i), "damping": 300.0, "stiffness": 37500.0}, stiff[0]]}
        for i in range(32)
    ]
    out["scenarios-32-modes-64"] = d
    d = copy.deepcopy(seed)
    d["grid"]["points"] = 4444
    d["filter"] = {"structure": "lag", "sections": 6, "tau": {"min": 0.001, "max": 10.0}}
    out["lag-6-sections"] = d
    d = copy.deepcopy(seed)
    del d["base"]["scenarios"]
    d["base"]["ranges"] = [
        {"mass": _range(15.0), "damping": 300.0, "stiffness": _range(37500.0)},
        {"mass": _range(5.0), "damping": 2000.0, "stiffness": _range(4e6)},
    ]
    out["ranges-4-uncertain"] = d
    d = _seed("seed-sampled-1e5.yaml")
    d["grid"]["points"] = 1000
    d["filter"] = {
        "structure": "rational",
        "order": 8,
        "tau": {"min": 0.001, "max": 10.0},
        "damping": {"min": 0.01, "max": 50.0},
    }
    out["rational-8-sampled"] = d
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--write", action="store_true", help="only write the problem files")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    synth = Path(sys.executable).with_name("synth")
    for name, data in largest().items():
        path = args.out / f"{name}.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        if args.write:
            print(f"wrote {path}")
            continue
        proc = subprocess.run(
            [
                "/usr/bin/time",
                "-f",
                "%e s %M kB",
                str(synth),
                "run",
                str(path),
                "--out",
                str(args.out / name),
                "--quiet",
            ],
            capture_output=True,
            text=True,
            check=False,
        )
        print(f"{name:24s} exit {proc.returncode}  {proc.stderr.strip().splitlines()[-1]}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
