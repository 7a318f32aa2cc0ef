"""``synth export CONTROLLER.json [--format json,c,cpp,ros2] [--sample-time TS] [--method tustin|zoh] [--prewarp W]
[--out DIR] [--force]``.

Discretises the design of a ``controller.json`` (defaults: the problem's
``runtime`` block, i.e. 1 kHz Tustin prewarped at the first base mode while below half the Nyquist frequency), decides
its status again with :func:`synth.verdict.assess` for the controller as written,
and writes ``controller.json`` with its ``discrete`` section and manifest, the C99
controller ``<name>_controller.h``/``.c`` (with ``cpp`` also the C++17 class
``<name>_controller.hpp``/``.cpp`` around it) and the ROS 2 parameter file
``<name>_ros2.yaml`` into ``DIR`` (default: the folder of ``CONTROLLER.json``) as
one set (``--ros2-params THEIRS.yaml``: the ROS 2 file of a stock-law design is that file with the design merged in,
docs/ros2.md). A design that is not verified gets no runtime file (exit 3) unless
``--force``, which writes them stamped NOT VERIFIED (exit 3 too).

Terms: *seed*, *stock*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from synth.commands.controller_arg import add_controller_argument
from synth.commands.output import add_output_options, emit_json, result, warn

__all__ = ["add_arguments", "run", "export_summary"]


def _formats(text: str) -> tuple[str, ...]:
    from synth.export import known_formats

    out = tuple(f.strip() for f in text.split(",") if f.strip())
    bad = [f for f in out if f not in known_formats()]
    if bad or not out:
        raise argparse.ArgumentTypeError(
            f"unknown format {bad[0] if bad else text!r}; "
            f"use {', '.join(known_formats())} or a comma-separated list of them"
        )
    return out


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number")
    return v


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_controller_argument(p)
    p.add_argument(
        "--format",
        type=_formats,
        default=("json", "c", "ros2"),
        metavar="FORMATS",
        help="json, c, cpp (the C code and a C++17 class around it), ros2, "
        "or a comma-separated list (default: json,c,ros2)",
    )
    p.add_argument(
        "--sample-time",
        type=_positive,
        metavar="TS",
        help="sample time [s] (default: the problem's runtime.sample_time)",
    )
    p.add_argument("--method", choices=("tustin", "zoh"), help="discretisation (default: the problem's runtime.method)")
    p.add_argument(
        "--prewarp",
        type=_positive,
        metavar="W",
        help="Tustin prewarp frequency [rad/s] (default: runtime.prewarp, else the "
        "first base mode while below half the Nyquist frequency)",
    )
    p.add_argument(
        "--axis", choices=("x", "y", "z"), default="z", help="contact-normal axis in the ROS 2 file (default z)"
    )
    p.add_argument(
        "--ros2-params",
        metavar="THEIRS.yaml",
        help="your ros2_control parameter file: the ROS 2 file of a law: "
        "admittance_controller design is it, comments kept, with the design merged in",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default: the folder of CONTROLLER.json)")
    p.add_argument(
        "--force",
        action="store_true",
        help="write the runtime files of a design that is not verified, stamped NOT VERIFIED with the reason",
    )
    add_output_options(p)


def _row(values) -> str:
    return "[" + ", ".join(f"{float(v): .17g}" for v in values) + "]"


def export_summary(data: dict) -> list[str]:
    """Lines describing the ``discrete`` section of ``controller.json`` content."""
    from synth.export import settings_line

    disc = data["discrete"]
    if disc is None:  # the stock law: its parameters, no discretised block
        a = data["admittance"]
        rt = data["problem"]["runtime"]
        return [
            f"controller   {data['problem']['name']} ({data['problem']['scheme']} "
            f"scheme, law admittance_controller, status {data.get('status')})",
            f"sampled      Ts = {rt['sample_time']:.6g} s, delay {rt['delay_samples']} sample(s), the stock update",
            f"admittance   M = {a['mass']:.17g} kg, damping_ratio = "
            f"{a['damping_ratio']:.17g}, K = {a['stiffness']:.17g} N/m, "
            f"D = {a['damping']:.17g} N s/m, filter_coefficient = {a['filter_coefficient']:.17g}",
        ]
    h = disc["force_path"]
    lines = [
        f"controller   {data['problem']['name']} ({data['problem']['scheme']} scheme, status {data.get('status')})",
        f"sampled      {settings_line(disc)}",
        f"law          {disc['law']}",
        f"servo        kp = {disc['servo']['kp']:.17g} N/m, kd = {disc['servo']['kd']:.17g} N s/m",
        f"H(z) num     {_row(h['num'])}",
        f"H(z) den     {_row(h['den'])}",
        "H(z) sos     [b0 b1 b2 a0 a1 a2], run in cascade:",
    ]
    lines += [f"             {_row(row)}" for row in h["sos"]]
    return lines


def _discrete_fields(data: dict) -> dict | None:
    disc = data["discrete"]
    if disc is None:
        return None
    keys = ("sample_time", "method", "prewarp", "delay_samples", "law", "force_filter", "output_limit", "rate_limit")
    return {
        **{k: disc.get(k) for k in keys},
        "kp": disc["servo"]["kp"],
        "kd": disc["servo"]["kd"],
        "sos": disc["force_path"]["sos"],
    }


def run(args) -> int:
    from synth.export import NotVerified, reassess, write_exports

    src = Path(args.controller)
    out = Path(args.out) if args.out else src.parent
    data, verification, notes = reassess(src, sample_time=args.sample_time, method=args.method, prewarp=args.prewarp)
    try:
        report = write_exports(
            data,
            out,
            formats=args.format,
            axis=args.axis,
            force=args.force,
            options={"ros2": {"theirs": str(Path(args.ros2_params).resolve())}} if args.ros2_params else None,
        )
    except NotVerified as exc:
        if not args.json:
            print(f"status       {verification.headline}", file=sys.stderr)
        print(f"synth: error: {exc}", file=sys.stderr)
        return 3
    except OSError as exc:
        print(
            f"synth: error: {out}: cannot be written ({exc.strerror or exc}); nothing "
            "of the new set was written; choose a writable --out folder",
            file=sys.stderr,
        )
        return 2
    warnings = notes + report.notes
    info = [line.removeprefix("note: ") for line in warnings]  # what the files written say about themselves
    if not verification.holds:
        warnings.append("written with --force: the design is NOT VERIFIED; every file says so")
    for line in warnings:
        warn(line.removeprefix("note: "), args, action=line.removeprefix("note: ") not in info)
    removed = [out / name for name in report.removed]
    ros2 = (
        None if report.ros2 is None else dict(zip(("expressible", "reasons", "update_rate", "rate_exact"), report.ros2))
    )
    emit_json(
        args,
        {
            "controller": str(src),
            "problem": data["problem"]["name"],
            "status": verification.status,
            "headline": verification.headline,
            "diagnosis": list(verification.diagnosis),
            "formats": list(args.format),
            "discrete": _discrete_fields(data),
            "ros2": ros2,
            "files": [str(p) for p in report.paths],
            "removed": [str(p) for p in removed],
            "warnings": warnings,
            "notes": info,
        },
    )
    result(
        args,
        [
            *export_summary(data),
            f"status       {verification.headline}",
            *(f"removed {p} (of the earlier set)" for p in removed),
            *(f"wrote {p}" for p in report.paths),
        ],
    )
    return 0 if verification.holds else 3
