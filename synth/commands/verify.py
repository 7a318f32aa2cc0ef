"""``synth verify CONTROLLER.json [--problem PROBLEM.yaml]``: prove what a controller claims, or say what fails."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("controller", help="controller.json written by synth run")
    p.add_argument("--problem", metavar="PROBLEM.yaml", help="verify against this problem instead of the one stored in the controller file")


def run(args) -> int:
    from synth.verify import load_controller, verify

    data = load_controller(args.controller)
    if data.get("status") == "infeasible" and data.get("servo") is None and data.get("filter") is None:
        print(f"synth: {args.controller}: holds no design (status infeasible: the bound rules the problem out); nothing to verify", file=sys.stderr)
        return 3
    result = verify(data, problem=args.problem)
    from synth.export import check_export_set

    beside = check_export_set(args.controller)
    print(f"controller          {args.controller}")
    print(result.report())
    for line in beside:
        print(f"diagnosis: {line}")
    files = (data.get("manifest") or {}).get("files") or []
    if not beside and files:
        if any((Path(args.controller).parent / str(f.get("name"))).exists() for f in files):
            print(f"export set          whole: every file of the manifest beside it with its SHA-256 ({len(files)} runtime files)")
        else:
            print(f"export set          not beside it: none of the {len(files)} runtime files of the manifest (controller.json alone)")
    sys.stdout.flush()
    return 0 if result.holds and not beside else 3
