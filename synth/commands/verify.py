"""``synth verify CONTROLLER.json [--problem PROBLEM.yaml]``: prove what a controller claims, or say what fails.

A ``controller.json`` claims a *status*: ``verified`` (every criterion proven for the controller as
written), ``unverified`` (a design, but some criterion not proven) or ``infeasible`` (no design: a
bound rules the problem out). This command reads the file with the one reader, proves its design
again by the same code that wrote it (:func:`synth.verify.verify_file`: the continuous certificate
and the sampled loop as it runs), recomputes what the file states from the design, and checks the
*export set* beside it: the runtime files listed in the file's manifest, each compared byte for byte
with what the writer gives this design. ``--problem`` checks the same controller against another
problem (other base models or walls). Exit 0 when the file is verified and its export set whole, 3
otherwise.

Terms: *certificate*, *criterion*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from synth.commands.controller_arg import add_controller_argument
from synth.commands.output import add_output_options, emit_json
from synth.commands.output import result as print_result

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_controller_argument(p)
    p.add_argument(
        "--problem",
        metavar="PROBLEM.yaml",
        help="verify against this problem instead of the one stored in the controller file",
    )
    add_output_options(p)


def _sampled_fields(rep) -> dict:
    return {
        "summary": rep.summary(),
        "sample_time": rep.sample_time,
        "delay_samples": rep.delay_samples,
        "wall_range": rep.wall_range,
        "stable_walls": rep.stable_walls,
        "required": rep.required,
        "required_holds": rep.required_holds,
    }


def run(args) -> int:
    from synth.export import check_export_set
    from synth.verify import load_controller, verify_file

    data = load_controller(args.controller)
    if data.get("status") == "infeasible" and data.get("servo") is None and data.get("filter") is None:
        print(
            f"synth: {args.controller}: holds no design (status infeasible: "
            "the bound rules the problem out); nothing to verify",
            file=sys.stderr,
        )
        return 3
    result, want = verify_file(data, problem=args.problem)
    beside = check_export_set(args.controller, data, want)
    lines = [f"controller          {args.controller}", result.report(), *(f"diagnosis: {line}" for line in beside)]
    files = [f for f in ((data.get("manifest") or {}).get("files") or []) if isinstance(f, dict)]
    present = any(os.path.lexists(Path(args.controller).parent / str(f.get("name"))) for f in files)
    if beside:
        many = "s" if len(beside) != 1 else ""
        lines.append(
            f"export set          NOT proven: {len(beside)} problem{many} above; "
            "the runtime files beside it are not what was verified"
        )
    if not beside and files:
        if present:
            n_report = sum(1 for f in files if str(f.get("name", "")).startswith("report"))
            counted = f"{len(files) - n_report} runtime files" + (f", {n_report} report files" if n_report else "")
            lines.append(
                "export set          whole: every file of the manifest beside it, "
                f"each the file the writer gives this design ({counted})"
            )
        else:
            lines.append(
                f"export set          not beside it: none of the {len(files)} files of the manifest "
                "(controller.json alone)"
            )
    emit_json(
        args,
        {
            "controller": args.controller,
            "problem": result.problem.name,
            "status": result.status,
            "claimed_status": result.claimed_status,
            "holds": result.holds and not beside,
            "headline": result.headline,
            "continuous": result.continuous,
            "diagnosis": list(result.diagnosis),
            "proven": result.statement(),
            "sampled": _sampled_fields(result.sampled),
            "export_set": {"files": len(files), "beside": present, "whole": not beside, "problems": beside},
        },
    )
    print_result(args, lines)
    return 0 if result.holds and not beside else 3
