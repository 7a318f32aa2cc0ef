"""``synth tradeoff PROBLEM.yaml --wall-max LO:HI [--sample-times TS,...] [--points N] [--out DIR]``: what stiffer
walls cost.

A *wall* is the environment the tool touches, a spring of stiffness ``k_e`` [N/m]; the sampled loop
(the controller at its sample time ``Ts`` [s], with its delay) *holds* a wall when it is stable in
contact with it. For each sample time and for ``N`` top walls ``k_max`` log-spaced in ``LO:HI``
[N/m], :func:`synth.studies.tradeoff.tradeoff` designs the best controller that holds every wall
from the problem's lowest up to ``k_max``: the objective ``J`` (the deviation of the contact
admittance from the desired one) rises as ``k_max`` does. It writes ``tradeoff.txt``, ``tradeoff.csv``,
``tradeoff.png`` and each verified point's ``controller.json`` into ``DIR`` (default ``results/<file name>-tradeoff/``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from synth.commands.output import add_output_options, emit_json, result
from synth.errors import ProblemError
from synth.problem import limits

__all__ = ["MAX_POINTS", "MAX_SAMPLE_TIMES", "add_arguments", "check_points", "parse_range", "parse_times", "run"]

#: stiffest walls per sample time, and sample times, of one trade-off (each point is a synthesis)
MAX_POINTS, MAX_SAMPLE_TIMES = 8, 4


def parse_range(text: str) -> tuple[float, float]:
    """``"1e3:1e6"`` -> ``(1e3, 1e6)`` [N/m]; a single number gives one point."""

    try:
        parts = [float(v) for v in text.split(":")]
    except ValueError:
        raise ProblemError(
            "--wall-max", f"is not a number or LO:HI range (got {text!r})", "give e.g. 1e3:1e6 (N/m)"
        ) from None
    if len(parts) == 1:
        parts = parts * 2
    lo, hi = limits.VALUE_RANGE
    if len(parts) != 2 or not all(lo <= v <= hi for v in parts) or parts[0] > parts[1]:
        raise ProblemError(
            "--wall-max", f"must be LO:HI with {lo:g} <= LO <= HI <= {hi:g} (got {text!r})", "give e.g. 1e3:1e6 (N/m)"
        )
    return parts[0], parts[1]


def parse_times(text: str) -> tuple[float, ...]:
    """``"1e-3,5e-4"`` -> ``(1e-3, 5e-4)`` [s]."""

    try:
        out = tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise ProblemError(
            "--sample-times",
            f"is not a comma-separated list of numbers (got {text!r})",
            "give e.g. 1e-3,5e-4,2.5e-4 (s)",
        ) from None
    lo, hi = limits.SAMPLE_TIME_RANGE
    if not out or not all(lo <= v <= hi for v in out):
        raise ProblemError(
            "--sample-times",
            f"must be sample times in [{lo:g}, {hi:g}] s (got {text!r})",
            "give e.g. 1e-3,5e-4,2.5e-4 (s)",
        )
    if len(out) > MAX_SAMPLE_TIMES:
        raise ProblemError(
            "--sample-times", f"gives {len(out)} sample times, more than {MAX_SAMPLE_TIMES}", "give fewer"
        )
    return out


def check_points(points: int) -> int:
    """``--points`` within 1 to :data:`MAX_POINTS`."""

    if not 1 <= points <= MAX_POINTS:
        raise ProblemError(
            "--points", f"must be 1 to {MAX_POINTS} (got {points})", "give fewer stiffest walls per sample time"
        )
    return points


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("problem", help="problem file (YAML); its filter structure is kept")
    p.add_argument(
        "--wall-max", required=True, metavar="LO:HI", help="range of the stiffest wall required [N/m], e.g. 1e3:1e6"
    )
    p.add_argument(
        "--sample-times",
        default="1e-3,5e-4,2.5e-4",
        metavar="TS,...",
        help="sample times [s] (default 1e-3,5e-4,2.5e-4)",
    )
    p.add_argument("--points", type=int, default=4, help="stiffest walls per sample time, log-spaced (default 4)")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/<problem file's name>-tradeoff/)")

    add_output_options(p)


def _point(p, out: Path) -> dict:
    return {
        "sample_time": p.sample_time,
        "wall_max": p.wall_max,
        "objective": p.objective,
        "status": p.result.status if p.result is not None else None,
        "verified": p.verified,
        "seconds": p.seconds,
        "controller": None if p.path is None else str(p.path),
    }


def run(args) -> int:
    from synth.studies.tradeoff import tradeoff

    out = (
        Path(args.out) if args.out else Path("results") / f"{Path(args.problem).stem}-tradeoff"
    )  # not the committed results/tradeoff
    res = tradeoff(
        args.problem,
        wall_max=parse_range(args.wall_max),
        sample_times=parse_times(args.sample_times),
        points=check_points(args.points),
        out=out,
    )
    from synth.atomic import write_text_atomic

    text = res.table()
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "tradeoff.txt", text + "\n")
    rows = ["sample_time_s,wall_max_N_per_m,J,status,seconds,controller"]
    for p in res.points:
        rows.append(
            f"{p.sample_time:g},{p.wall_max:g},{'' if p.objective is None else f'{p.objective:.6g}'},"
            f"{p.result.status if p.result is not None else 'none'},{p.seconds:.2f},"
            f"{'' if p.path is None else p.path.relative_to(out).as_posix()}"
        )
    write_text_atomic(out / "tradeoff.csv", "\n".join(rows) + "\n")
    png = res.plot(out / "tradeoff.png")
    verified = sum(p.verified for p in res.points)
    emit_json(
        args,
        {
            "problem": res.problem.name,
            "out": str(out),
            "points": [_point(p, out) for p in res.points],
            "verified": verified,
            "notes": list(res.notes),
            "files": [str(out / "tradeoff.txt"), str(out / "tradeoff.csv"), str(png)],
        },
    )
    result(args, [text, f"wrote {out / 'tradeoff.txt'}, {out / 'tradeoff.csv'}, {png} and {verified} controller.json"])
    return 0 if verified else 3
