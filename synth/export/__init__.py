"""Export a design to controller runtimes: discretised blocks, JSON, C99, ROS 2 parameters.

Peers: :mod:`synth.export.discrete` (per-block discretisation), :mod:`synth.export.json_out`
(the ``discrete`` section of ``controller.json``), :mod:`synth.export.c_code` (C99 source),
:mod:`synth.export.ros2` (ros2_control ``admittance_controller`` parameters). This module
ties them together for the command line: :func:`rediscretise` recomputes the ``discrete``
section of a controller file, :func:`write_exports` writes the requested files from it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from synth.atomic import write_text_atomic
from synth.errors import DesignError

__all__ = ["FORMATS", "RUN_FORMATS", "ExportReport", "rediscretise", "write_exports", "settings_line", "exports_after_run"]

#: Output formats: ``json`` controller.json with ``discrete``; ``c`` the C99 header and source; ``ros2`` the parameter file.
FORMATS = ("json", "c", "ros2")
#: What ``synth run`` writes next to ``controller.json`` (which carries ``discrete`` itself).
RUN_FORMATS = ("c", "ros2")


@dataclass
class ExportReport:
    """Files written by :func:`write_exports` and what the user should know about them."""

    paths: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    ros2: object | None = None


def settings_line(disc: dict) -> str:
    """One line describing the discretisation of a ``discrete`` section."""
    ts = float(disc["sample_time"])
    how = "zero-order hold" if disc["method"] == "zoh" else (
        "Tustin" + (f" prewarped at {disc['prewarp']:.6g} rad/s" if disc.get("prewarp") is not None else "")
    )
    return f"Ts = {ts:.6g} s ({1.0 / ts:.6g} Hz), {how}, delay {disc['delay_samples']} sample(s), velocity {disc['servo']['velocity']}"


def rediscretise(source, *, sample_time: float | None = None, method: str | None = None, prewarp: float | None = None) -> tuple[dict, list[str]]:
    """``controller.json`` content with its ``discrete`` section computed for the given settings.

    Parameters
    ----------
    source : path, dict or synth.export.json_out.ControllerFile
    sample_time, method, prewarp
        Overrides of the problem's ``runtime`` settings ([s], tustin|zoh, [rad/s]).

    Returns
    -------
    (data, notes)
        The new content (the input is not modified) and notes for the user.

    Raises
    ------
    DesignError
        When the file holds no design, or the settings cannot be used.
    """
    from synth.export.json_out import ControllerFile, discrete_for, discrete_section, load_controller

    cf = source if isinstance(source, ControllerFile) else load_controller(source)
    if cf.design is None:
        raise DesignError(f"controller {cf.problem.name!r} holds no design (status {cf.status}); nothing to export")
    ctrl = discrete_for(cf.problem, cf.design, plant=cf.plant, sample_time=sample_time, method=method, prewarp=prewarp)
    data = json.loads(json.dumps(cf.data))
    data["discrete"] = discrete_section(ctrl)
    notes = []
    if cf.status != "verified":
        notes.append(f"warning: the design's status is {cf.status}: " + ("; ".join(cf.data.get("diagnosis") or []) or "see controller.json"))
    rt = cf.problem.runtime
    if (ctrl.sample_time, ctrl.method) != (rt.sample_time, rt.method) or (ctrl.method == "tustin" and rt.prewarp is not None and ctrl.prewarp != rt.prewarp):
        notes.append(
            "note: these settings differ from the problem's runtime block "
            f"(sample_time {rt.sample_time:g} s, {rt.method}); analyses made at those settings do not cover this export"
        )
    return data, notes


def write_exports(data: dict, out_dir: str | Path, *, formats=FORMATS, axis: str = "z") -> ExportReport:
    """Write the requested files for ``controller.json`` content that has a ``discrete`` section.

    ``json``: ``controller.json``; ``c``: ``<ident>_controller.h`` and ``.c``; ``ros2``:
    ``<ident>_ros2.yaml`` (``ident`` the problem name as a C identifier). Files are
    written atomically; returns the paths and the notes (e.g. that the design does
    not fit admittance_controller).
    """
    from synth.export.c_code import c_identifier, write_c
    from synth.export.ros2 import write_ros2
    from synth.runtime import Controller

    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise DesignError(f"unknown export format {unknown[0]!r}; use json, c or ros2")
    if not data.get("discrete"):
        raise DesignError("the controller has no discrete section (no design to export)")
    out = Path(out_dir)
    report = ExportReport()
    name = str(data["problem"]["name"])
    ident = c_identifier(name)
    if "json" in formats:
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
        report.paths.append(write_text_atomic(out / "controller.json", text))
    if "c" in formats:
        ctrl = Controller.from_dict(data)
        report.paths += list(write_c(ctrl, out, problem_name=name, status=str(data.get("status", "")), settings=settings_line(data["discrete"])))
    if "ros2" in formats:
        r = write_ros2(data, out, ident=ident, axis=axis)
        report.ros2 = r
        report.paths.append(r.path)
        if not r.expressible:
            report.notes.append("ros2: the design is NOT expressible as admittance_controller parameters: " + "; ".join(r.reasons)
                                + f"; {r.path.name} gives the desired impedance for it and the filters as TransferFunctionFilter chains for a custom controller")
        if not r.rate_exact:
            report.notes.append(f"ros2: update_rate rounded to {r.update_rate} Hz; the filters assume {data['discrete']['sample_time']!r} s")
    return report


def exports_after_run(controller_json: str | Path, *, axis: str = "z") -> list[str]:
    """Write the default export set next to a ``controller.json`` ``synth run`` just wrote.

    Returns the lines to print: the files written and the notes, or why nothing was
    exported (no design; settings that cannot be discretised; an unwritable folder).
    """
    path = Path(controller_json)
    data = json.loads(path.read_text(encoding="utf-8"))
    if data.get("filter") is None:
        return []
    if not data.get("discrete"):
        try:
            rediscretise(data)
        except DesignError as exc:
            return [f"export skipped: {exc}"]
        return ["export skipped: the controller could not be discretised"]
    try:
        report = write_exports(data, path.parent, formats=RUN_FORMATS, axis=axis)
    except (OSError, DesignError) as exc:
        return [f"export skipped: {exc}"]
    return report.notes + [f"wrote {p}" for p in report.paths]
