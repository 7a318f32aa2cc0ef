"""``synth run PROBLEM.yaml [--out DIR] [--backend NAME]``: design, certify, write ``DIR/controller.json``.

The *problem* (a YAML file, :mod:`synth.problem.spec`) names the manipulator, the base's modes, the
desired impedance, the servo, the filter's structure and the criteria; :func:`synth.synthesize`
chooses the *design* (servo scale alpha and the filter ``Q``, or the stock controller's parameters)
that minimises the objective ``J`` and *certifies* it (exact checks, not the optimiser's grid). The
result's *status* is ``verified``, ``unverified`` or ``infeasible`` (exit 0, 3, 3). The command
writes ``controller.json`` and, for a verified design, the runtime files (C99, ROS 2) as one set
into ``DIR`` (default ``results/<name>/``), with ``--report`` the report too, and prints a summary
table: the gains [N/m, N s/m], the filter's sections (time constants in s), ``J`` over its band
[rad/s], the worst (3.55) ratio (it holds below 1; the design aims at ``robustness.max_ratio``) and the
crossings of the negative real axis.

Terms: *seed*, *(3.55)*, *stock*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from synth.commands.output import add_output_options, emit_json, quiet, warn
from synth.commands.output import result as print_result
from synth.errors import DesignError, ProblemError
from synth.problem.kinds import Scheme
from synth.progress import bar, callback

__all__ = [
    "RunSet",
    "add_arguments",
    "report_files",
    "run",
    "run_set",
    "status_line",
    "summary_json",
    "summary_table",
    "write_run_set",
]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("problem", help="problem file (YAML)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: results/<name>/)")
    p.add_argument("--starts", type=int, default=3, help="number of optimiser starts from the scan (default 3)")
    from synth.synthesis.backends import BACKENDS

    p.add_argument(
        "--report",
        action="store_true",
        help="also write report.html and report.md (figures, certificates, "
        "sampled loop, contact test) beside controller.json",
    )
    add_output_options(p)
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="ipopt",
        help="local solver: ipopt (default), scipy (global search then SLSQP) or cvxpy (sequential convex programming)",
    )
    p.add_argument(
        "--time-limit",
        type=float,
        metavar="SECONDS",
        help="wall-clock seconds for the search (default: none); a search it stops says so "
        "in the diagnosis, and its design is certified like any other",
    )


def status_line(result) -> str:
    """The status and what it covers (:func:`synth.verdict.headline`); the bare status when there is no design."""
    from synth.verdict import continuous_holds, headline

    if result.design is None:
        return result.status
    return headline(
        result.problem,
        result.status,
        continuous_holds(result.problem, result.certificate, result.design),
        result.sampled_report(),
    )


def summary_table(result, seconds: float | None = None) -> str:
    """A short human-readable table of a :class:`synth.Result`."""
    rows = [("status", status_line(result))]
    d = result.design
    if d is not None:
        if d.scheme == Scheme.POSITION:
            if d.alpha is not None:
                rows.append(("alpha", f"{d.alpha:.6g}"))
            rows.append(("kp [N/m]", f"{d.kp:.6g}"))
            rows.append(("kd [N s/m]", f"{d.kd:.6g}"))
        from synth.model.loop import poly_text

        for i, (num, den) in enumerate(d.sections):
            rows.append((f"Q section {i + 1}", f"({poly_text(num)})/({poly_text(den)})"))
        adm = getattr(d, "admittance", None)
        if adm is not None:  # the stock admittance_controller's parameters
            a = adm()
            rows.append(
                (
                    "admittance",
                    f"mass {a['mass']:.6g} kg, damping_ratio {a['damping_ratio']:.6g}, "
                    f"stiffness {a['stiffness']:.6g} N/m "
                    f"(damping {a['damping']:.6g} N s/m), filter_coefficient {a['filter_coefficient']:.6g}",
                )
            )
        elif not d.sections:
            rows.append(("Q", "1"))
        lo, hi = result.problem.objective.band
        rows.append(("J", f"{result.objective:.6g}   (band {lo:g}-{hi:g} rad/s)"))
        m = result.margins
        rows.append(
            (
                "worst (3.55) ratio",
                f"{m['max_ratio']:.6g} at {m['at_frequency']:.6g} rad/s   (limits "
                f"{m['limit_low']:.3g} at w->0, {m['limit_high']:.3g} at w->inf)",
            )
        )
        cr = sum(len(s.crossings) for s in result.certificate.scenarios)
        rows.append(("nyquist crossings", "none" if cr == 0 else str(cr)))
        if result.sampled_report() is not None:
            rows.append(("sampled loop", result.sampled_report().summary()))
        if result.verdict.data_check is not None:
            rows.append(("data check", result.verdict.data_check.summary()))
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


def summary_json(result, seconds: float, files: list[str]) -> dict:
    """The run summary for scripts: status, design, J, margins, sampled loop, files written, seconds."""
    out = {
        "status": result.status,
        "headline": status_line(result),
        "problem": result.problem.name,
        "diagnosis": list(result.diagnosis),
        "seconds": round(seconds, 3),
        "files": files,
    }
    d = result.design
    if d is not None:
        out["design"] = {
            "scheme": d.scheme,
            "alpha": d.alpha,
            "kp": d.kp,
            "kd": d.kd,
            "filter_sections": [{"num": list(map(float, n)), "den": list(map(float, de))} for n, de in d.sections],
        }
        out["objective"] = result.objective
        out["margins"] = result.margins
        out["crossings"] = sum(len(sc.crossings) for sc in result.certificate.scenarios)
        rep = result.sampled_report()
        out["sampled"] = (
            None if rep is None else {"summary": rep.summary(), "stable_walls": [list(p) for p in rep.stable_walls]}
        )
        check = result.verdict.data_check
        out["data_check"] = (
            None
            if check is None
            else {
                "summary": check.summary(),
                "holds": check.holds,
                "max_ratio": check.max_ratio,
                "at_frequency": check.at_frequency,
            }
        )
    else:
        out["bound"] = {"peak": result.bound.peak, "at_frequency": result.bound.at_frequency}
    return out


@dataclass(frozen=True)
class RunSet:
    """What :func:`run_set` wrote: the paths (``controller.json`` first), the warnings, the files of the earlier set it
    removed.

    ``warnings`` holds every message; ``notes``, the ones of them that need no action
    (what the runtime files say about themselves, :func:`synth.commands.output.note`).
    """

    files: tuple[Path, ...]
    warnings: tuple[str, ...]
    removed: tuple[Path, ...]
    notes: tuple[str, ...] = ()

    def lines(self) -> list[str]:
        """``wrote controller.json``, the warnings, the removed files, the other files written."""
        wrote = [f"wrote {p}" for p in self.files]
        return wrote[:1] + list(self.warnings) + [f"removed {p} (of the earlier set)" for p in self.removed] + wrote[1:]


def report_files(data: dict, *, quiet: bool = False) -> dict[str, bytes]:
    """``report.html``, ``report.md`` and their figures for ``controller.json`` content, as bytes.

    A progress bar runs on a terminal unless ``quiet``.
    """
    from synth.report.document import STEPS, build_report
    from synth.verify import read_controller

    problem, design, claimed = read_controller(data)
    with bar(STEPS, "report", quiet=quiet) as prog:
        rep = build_report(problem, design, status=claimed, progress=callback(prog))
    files = {"report.html": rep.to_html().encode("utf-8"), "report.md": rep.to_markdown().encode("utf-8")}
    files.update({f"report-{name}.png": png for name, png, _ in rep.figures()})
    return files


def run_set(result, out: Path, *, report: bool = False, quiet: bool = True) -> RunSet:
    """Write ``controller.json`` and, for a verified design, the C and ROS 2 files into ``out`` as one set.

    With ``report`` (and a design) the set also holds ``report.html``, ``report.md`` and
    their figures, listed in the manifest and replaced or removed with the set.
    """
    from synth.export import RUN_FORMATS, write_exports

    data = result.to_dict()
    notes = []
    formats: tuple[str, ...] = ()
    if result.design is not None and data.get("discrete") is None and result.problem.law == "seed":
        from synth.controller.file import discrete_for

        try:
            discrete_for(result.problem, result.design)
            notes.append("runtime files not written: the controller could not be discretised")
        except DesignError as exc:
            notes.append(f"runtime files not written: {exc}")
    elif result.design is not None and result.status != "verified":
        notes.append(
            "runtime files not written: the design is not verified; synth "
            "export --force writes them stamped NOT VERIFIED"
        )
    elif result.design is not None:
        formats = RUN_FORMATS
    extra = report_files(data, quiet=quiet) if report and result.design is not None else None
    report = write_exports(data, out, formats=formats, extra=extra)
    files = sorted(report.paths, key=lambda p: p.name != "controller.json")
    return RunSet(
        tuple(files), tuple(notes + report.notes), tuple(out / n for n in report.removed), tuple(report.notes)
    )


def write_run_set(result, out: Path) -> list[str]:
    """:func:`run_set`, as the lines ``synth run`` prints."""
    return run_set(result, out).lines()


def run(args) -> int:
    from synth.problem.spec import load_problem
    from synth.synthesis.core import synthesize

    t0 = time.perf_counter()
    problem = load_problem(args.problem)
    from synth.export.ros2 import check_problem

    bad = check_problem(problem)  # the ROS 2 file's keys and rate, before the synthesis, not after it
    if bad:
        raise ProblemError("", bad[0])
    out = Path(args.out) if args.out else Path("results") / problem.file_stem
    with bar(max(1, args.starts), "synthesis", quiet=quiet(args)) as prog:
        result = synthesize(
            problem,
            starts=max(1, args.starts),
            backend=args.backend,
            progress=callback(prog),
            time_limit=args.time_limit,
        )
    target = out / "controller.json"
    try:
        written = run_set(result, out, report=args.report, quiet=quiet(args))
    except OSError as exc:  # unwritable folder, disk full: one line, the earlier set left intact
        print(
            f"synth: error: {target}: cannot be written ({exc.strerror or exc}); "
            "nothing was written; choose a writable --out folder",
            file=sys.stderr,
        )
        return 2
    files = list(written.files)
    seconds = time.perf_counter() - t0
    for line in written.warnings:
        warn(line, args, action=line not in written.notes)
    summary = summary_json(result, seconds, [str(p) for p in files])
    emit_json(
        args,
        {
            **summary,
            "warnings": list(written.warnings),
            "notes": list(written.notes),
            "removed": [str(p) for p in written.removed],
        },
    )
    print_result(
        args,
        [
            summary_table(result, seconds),
            *(f"removed {p} (of the earlier set)" for p in written.removed),
            *(f"wrote {p}" for p in files),
        ],
    )
    return 0 if result.status == "verified" else 3
