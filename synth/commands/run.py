"""``synth run PROBLEM.yaml [--out DIR] [--backend NAME]``: design, certify, write ``DIR/controller.json``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["add_arguments", "run", "summary_table"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("problem", help="problem file (YAML)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: results/<name>/)")
    p.add_argument("--starts", type=int, default=3, help="number of optimiser starts from the scan (default 3)")
    from synth.backends import BACKENDS

    p.add_argument("--backend", choices=BACKENDS, default="ipopt", help="local solver: ipopt (default), scipy (global search then SLSQP) or cvxpy (sequential convex programming)")


def summary_table(result, seconds: float | None = None) -> str:
    """A short human-readable table of a :class:`synth.Result`."""
    rows = [("status", result.status)]
    d = result.design
    if d is not None:
        if d.scheme == "position":
            if d.alpha is not None:
                rows.append(("alpha", f"{d.alpha:.6g}"))
            rows.append(("kp [N/m]", f"{d.kp:.6g}"))
            rows.append(("kd [N s/m]", f"{d.kd:.6g}"))
        for i, (num, den) in enumerate(d.sections):
            rows.append((f"Q section {i + 1}", f"({num[0]:.6g} s + 1)/({den[0]:.6g} s + 1)   tau1={num[0]:.6g} s, tau2={den[0]:.6g} s"))
        if not d.sections:
            rows.append(("Q", "1"))
        lo, hi = result.problem.objective.band
        rows.append(("J", f"{result.objective:.6g}   (band {lo:g}-{hi:g} rad/s)"))
        m = result.margins
        rows.append(("worst (3.55) ratio", f"{m['max_ratio']:.6g} at {m['at_frequency']:.6g} rad/s   (limits {m['limit_low']:.3g} at w->0, {m['limit_high']:.3g} at w->inf)"))
        cr = sum(len(s.crossings) for s in result.certificate.scenarios)
        rows.append(("nyquist crossings", "none" if cr == 0 else str(cr)))
        if result.sampled_report() is not None:
            rows.append(("sampled loop", result.sampled_report().summary()))
    else:
        b = result.bound
        rows.append(("bound gamma|delta/c|", f"{b.peak:.6g} at {b.at_frequency:.6g} rad/s"))
    if seconds is not None:
        rows.append(("time", f"{seconds:.2f} s"))
    width = max(len(k) for k, _ in rows)
    lines = [f"{k:<{width}}  {v}" for k, v in rows]
    for line in result.diagnosis:
        lines.append(f"diagnosis: {line}")
    return "\n".join(lines)


def run(args) -> int:
    from synth.problem import load_problem
    from synth.synthesis import synthesize

    t0 = time.perf_counter()
    problem = load_problem(args.problem)
    out = Path(args.out) if args.out else Path("results") / problem.file_stem
    result = synthesize(problem, starts=max(1, args.starts), backend=args.backend)
    target = out / "controller.json"
    try:
        path = result.to_json(target)
    except OSError as exc:  # unwritable folder, disk full: one line, any earlier result left intact
        print(f"synth: error: {target}: cannot be written ({exc.strerror or exc}); choose a writable --out folder", file=sys.stderr)
        return 2
    print(summary_table(result, time.perf_counter() - t0))
    print(f"wrote {path}")
    from synth.export import exports_after_run

    for line in exports_after_run(path):  # the C controller and the ROS 2 parameters, next to controller.json
        print(line)
    sys.stdout.flush()
    return 0 if result.status == "verified" else 3
