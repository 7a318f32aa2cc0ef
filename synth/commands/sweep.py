"""``synth sweep PROBLEM.yaml --set KEY=[log:]LO:HI:N [--set ...] [--out DIR] [--workers N | --scheduler ADDRESS]``.

Exit status: 0 when every point has a result and one at least is verified; 3 when a
point has no result (its synthesis raised, or its worker died on it twice: its row says
why) or none is verified; 2 for bad input or a sweep beyond :mod:`synth.limits`;
130 interrupted (one line; the points done are kept).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from synth.commands.output import add_output_options, emit_json, quiet, result, warn
from synth.errors import ProblemError
from synth.progress import bar, callback

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("problem", help="problem file (YAML)")
    p.add_argument(
        "--set",
        dest="axes",
        action="append",
        required=True,
        metavar="KEY=[log:]LO:HI:N",
        help="a dotted problem key and its N values, evenly or log-spaced (repeat for a product grid), e.g. "
        "servo.alpha=20:100:5, filter.tau.max=log:0.1:10:4",
    )
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default results/<name>-sweep/); points already there are kept"
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=int,
        default=2,
        metavar="N",
        help="worker processes of a local Dask cluster, one thread each (default 2; capped at the points and cores)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="address of a running Dask scheduler instead, e.g. tcp://host:8786 (each worker runs one point at a time)",
    )
    p.add_argument("--starts", type=int, default=3, help="optimiser starts per point, as for synth run (default 3)")
    from synth.synthesis.backends import BACKENDS

    p.add_argument(
        "--backend", choices=BACKENDS, default="ipopt", help="local solver, as for synth run (default ipopt)"
    )
    p.add_argument(
        "--time-limit",
        type=float,
        metavar="SECONDS",
        help="wall-clock seconds for each point's search, as for synth run (default: none)",
    )

    add_output_options(p)


def run(args) -> int:
    from synth.problem.spec import load_problem, safe_name
    from synth.studies.sweep import check_size, parse_axis, sweep

    t0 = time.perf_counter()
    axes = tuple(parse_axis(text) for text in args.axes)
    total = check_size(axes)
    problem = load_problem(args.problem)
    if args.workers < 1:
        raise ProblemError("--workers", f"is {args.workers}", "give at least 1 worker process")
    out = Path(args.out) if args.out else Path("results") / f"{safe_name(problem.name)}-sweep"
    try:
        with bar(total, "sweep", quiet=quiet(args)) as prog:
            where = {"workers": args.workers, "scheduler": args.scheduler}
            settings = {"starts": args.starts, "backend": args.backend, "time_limit": args.time_limit}
            res = sweep(args.problem, axes, out, **where, **settings, progress=callback(prog), note=warn)
    except OSError as exc:  # an unwritable folder, a full disk: one line; the points done are kept
        print(
            f"synth: error: {out}: cannot be written ({exc.strerror or exc}); choose a writable --out folder",
            file=sys.stderr,
        )
        return 2
    except KeyboardInterrupt:
        print(
            f"synth: interrupted; the points done are in {out / 'sweep.csv'}; run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    counts = {s: res.count(s) for s in ("verified", "unverified", "infeasible", "error")}
    seconds = time.perf_counter() - t0
    emit_json(
        args,
        {
            "problem": problem.name,
            "out": str(out),
            "points": len(res.rows),
            "skipped": res.skipped,
            **counts,
            "seconds": round(seconds, 3),
            "files": [str(res.csv), str(res.png)],
        },
    )
    result(
        args,
        [
            f"{len(res.rows)} points ({res.skipped} already done): "
            + ", ".join(f"{n} {s}" for s, n in counts.items())
            + f"; {seconds:.1f} s",
            f"wrote {res.csv}, {res.png} and {len(res.rows) - counts['error']} controller.json under {out}",
        ],
    )
    if counts["error"]:
        first = next(r for r in res.rows if r is not None and r.status == "error")
        print(
            f"synth: error: {counts['error']} of {len(res.rows)} points have no result (the first: "
            f"{first.error[:200]}); "
            f"their rows in {res.csv} say why; run the same command again to run them again",
            file=sys.stderr,
        )
        return 3
    return 0 if counts["verified"] else 3
