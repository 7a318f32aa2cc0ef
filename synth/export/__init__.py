"""Export a design to controller runtimes: discretised blocks, JSON, C99, ROS 2 parameters.

Peers: :mod:`synth.model.discretise` (per-block discretisation), :mod:`synth.controller.discrete`
(the ``discrete`` section of ``controller.json``), :mod:`synth.controller.file` (its one
reader and writer), :mod:`synth.export.c_code` (C99 source),
:mod:`synth.export.ros2` (ros2_control ``admittance_controller`` parameters). This module
ties them together for the command line:

- :func:`reassess` rebuilds a controller file for the given discretisation settings,
  with its status computed again by :func:`synth.verdict.assess` for the controller
  as it will be written (nothing is copied from the file but the design);
- :func:`write_exports` writes ``controller.json`` and the runtime files as one set
  (:func:`synth.atomic.write_set_atomic`): ``controller.json`` lists the other files
  with their SHA-256 (``manifest``), the files of the earlier set in the folder that
  the new one does not write are removed, and runtime files of a design that is not
  verified are written only when forced, stamped NOT VERIFIED with the reason;
- :func:`check_export_set` finds what in a folder does not belong to its set;
- :func:`mass_is_input` says whether a problem's law takes its mass as a runtime input,
  in which case ``discrete.mass_input`` carries the law per unit mass and every runtime
  file takes the mass (:mod:`synth.controller.discrete`).
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

from synth.atomic import TMP_PREFIX, write_set_atomic
from synth.controller.discrete import mass_is_input
from synth.controller.file import ControllerFile, discrete_for, load_controller
from synth.criteria.bounds import no_filter_bound
from synth.errors import DesignError
from synth.export.c_code import c_identifier, c_sources
from synth.export.cpp_code import cpp_sources
from synth.export.ros2 import ros2_notes, ros2_parameters
from synth.export.runtime import Controller
from synth.model.loop import plant_of
from synth.problem.spec import load_problem
from synth.result import Result
from synth.verdict import assess

__all__ = [
    "FORMATS",
    "DEFAULT_FORMATS",
    "RUN_FORMATS",
    "ExportReport",
    "NotVerified",
    "reassess",
    "rediscretise",
    "write_exports",
    "settings_line",
    "check_export_set",
    "previous_set",
    "mass_is_input",
]

#: Output formats: ``json`` controller.json with ``discrete``; ``c`` the C99 header and source; ``cpp`` those and the
#: C++17 class around them (:mod:`synth.export.cpp_code`); ``ros2`` the parameter file.
FORMATS = ("json", "c", "cpp", "ros2")
#: What ``synth export`` writes when no ``--format`` is given.
DEFAULT_FORMATS = ("json", "c", "ros2")
#: What ``synth run`` writes next to ``controller.json`` (which carries ``discrete`` itself).
RUN_FORMATS = ("c", "ros2")
_RUNTIME_FILE = re.compile(r".+(_controller\.(h|c|hpp|cpp)|_ros2\.yaml)$")


class NotVerified(DesignError):
    """Runtime files were asked for a design whose status is not ``verified`` (exit status 3)."""


@dataclass
class ExportReport:
    """Files written by :func:`write_exports` and what the user should know about them."""

    paths: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    ros2: object | None = None
    removed: list[str] = field(default_factory=list)


def settings_line(disc: dict) -> str:
    """One line describing the discretisation of a ``discrete`` section."""
    ts = float(disc["sample_time"])
    how = "zero-order hold" if disc["method"] == "zoh" else (
        "Tustin" + (f" prewarped at {disc['prewarp']:.6g} rad/s" if disc.get("prewarp") is not None else "")
    )
    return f"Ts = {ts:.6g} s ({1.0 / ts:.6g} Hz), {how}, delay {disc['delay_samples']} sample(s), velocity {disc['servo']['velocity']}"


def _with_runtime(problem, sample_time, method, prewarp):
    updates = {k: v for k, v in (("sample_time", sample_time), ("method", method), ("prewarp", prewarp)) if v is not None}
    if method == "zoh":
        updates["prewarp"] = None
    if not updates:
        return problem
    raw = problem.model_dump(mode="json")
    raw["runtime"] = {**raw["runtime"], **updates}
    return load_problem(raw)


def reassess(source, *, sample_time: float | None = None, method: str | None = None, prewarp: float | None = None):
    """``controller.json`` content for the given settings, every verdict in it computed again.

    The design is read from ``source`` (path, dict or
    :class:`synth.controller.file.ControllerFile`); the problem's ``runtime`` gets the
    overrides; :func:`synth.verdict.assess` decides the status of the design as it
    will run, and the content is written by :meth:`synth.result.Result.to_dict`
    exactly as ``synth run`` writes it.

    Returns
    -------
    (data, verification, notes)

    Raises
    ------
    DesignError
        When the file holds no design, or the settings cannot be used.
    """
    cf = source if isinstance(source, ControllerFile) else load_controller(source)
    if cf.design is None:
        raise DesignError(f"controller {cf.problem.name!r} holds no design (status {cf.status}); nothing to export")
    problem = _with_runtime(cf.problem, sample_time, method, prewarp)
    plant = plant_of(problem)
    discrete_for(problem, cf.design, plant=plant)  # unusable settings: the reason, before any analysis
    v = assess(problem, cf.design)
    objective = (cf.data.get("objective") or {}).get("value")
    result = Result(problem, cf.design, objective, v, no_filter_bound(problem, plant), 0)
    data = result.to_dict()
    notes = []
    if problem is not cf.problem:
        notes.append("note: problem.runtime in the written controller.json has these settings; status and sampled loop are for them")
    return data, v, notes


def rediscretise(source, *, sample_time: float | None = None, method: str | None = None, prewarp: float | None = None) -> tuple[dict, list[str]]:
    """:func:`reassess` without the verification: ``(data, notes)``."""
    data, _, notes = reassess(source, sample_time=sample_time, method=method, prewarp=prewarp)
    return data, notes


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def previous_set(folder: str | Path) -> list[str]:
    """Names of the files of the export set in ``folder``: its manifest, or for a file without one the names its problem gives."""
    path = Path(folder) / "controller.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return []
    if not isinstance(data, dict):
        return []
    man = data.get("manifest")
    if isinstance(man, dict) and isinstance(man.get("files"), list):
        names = [f.get("name") for f in man["files"] if isinstance(f, dict)]
        return [n for n in names if isinstance(n, str) and n and Path(n).name == n and n not in (".", "..")]
    name = (data.get("problem") or {}).get("name") if isinstance(data.get("problem"), dict) else None
    if not isinstance(name, str):
        return []
    ident = c_identifier(name)
    return [f"{ident}_controller.{ext}" for ext in ("h", "c", "hpp", "cpp")] + [f"{ident}_ros2.yaml"]


def _stamp(data: dict) -> str:
    if data.get("status") == "verified":
        return ""
    why = "; ".join(data.get("diagnosis") or []) or "the design does not meet its problem's criteria"
    return f"NOT VERIFIED ({data.get('status')}): {why}"


def _runtime_files(data: dict, formats, axis: str, report: ExportReport, ros2_params=None) -> dict[str, bytes]:
    files: dict[str, bytes] = {}
    name = str(data["problem"]["name"])
    ident = c_identifier(name)
    status, stamp = str(data.get("status", "")), _stamp(data)
    mass_input = "mass_input" in data["discrete"]
    if "c" in formats or "cpp" in formats:
        _, header, source = c_sources(Controller.from_dict(data), problem_name=name, status=status, settings=settings_line(data["discrete"]), reason=stamp)
        files[f"{ident}_controller.h"] = header.encode("utf-8")
        files[f"{ident}_controller.c"] = source.encode("utf-8")
    if "cpp" in formats:
        _, header, source = cpp_sources(problem_name=name, status=status, reason=stamp, mass_input=mass_input)
        files[f"{ident}_controller.hpp"] = header.encode("utf-8")
        files[f"{ident}_controller.cpp"] = source.encode("utf-8")
    if "ros2" in formats:
        text, ok, reasons, rate, exact = ros2_parameters(data, axis=axis, stamp=stamp, theirs=ros2_params)
        files[f"{ident}_ros2.yaml"] = text.encode("utf-8")
        report.ros2 = (ok, reasons, rate, exact)
        report.notes += ros2_notes(data, text, theirs=ros2_params)
    return files


def write_exports(data: dict, out_dir: str | Path, *, formats=DEFAULT_FORMATS, axis: str = "z", force: bool = False,
                  ros2_params: str | Path | None = None) -> ExportReport:
    """Write ``controller.json`` and the requested runtime files into ``out_dir`` as one set.

    ``c``: ``<ident>_controller.h`` and ``.c``; ``cpp``: those and ``<ident>_controller.hpp``
    and ``.cpp``; ``ros2``: ``<ident>_ros2.yaml``
    (``ident`` the problem name as a C identifier; ``ros2_params`` the user's own
    parameter file the design is merged into, :func:`synth.export.ros2.ros2_parameters`); ``controller.json`` is always
    written, with ``manifest`` listing the others and their SHA-256. Files of the
    earlier set in the folder that this one does not write are removed.

    Raises
    ------
    NotVerified
        Runtime files asked for a design whose status is not ``verified``, without
        ``force``; nothing is written.
    DesignError
        Unknown formats, or runtime files asked for content without a ``discrete`` section.
    OSError
        When a file cannot be written; the folder then holds the earlier set.
    """
    unknown = [f for f in formats if f not in FORMATS]
    if unknown:
        raise DesignError(f"unknown export format {unknown[0]!r}; use json, c, cpp or ros2")
    runtime = [f for f in formats if f != "json"]
    if runtime and not data.get("discrete"):
        raise DesignError("the controller has no discrete section (no design to export)")
    if runtime and data.get("status") != "verified" and not force:
        raise NotVerified(
            f"the design is not verified ({'; '.join(data.get('diagnosis') or []) or data.get('status')}); "
            "no runtime file was written; fix the design, or give --force to write them stamped NOT VERIFIED"
        )
    report = ExportReport()
    files = _runtime_files(data, runtime, axis, report, ros2_params) if runtime else {}
    data = dict(data)
    data["manifest"] = {"files": [{"name": n, "sha256": _sha256(b)} for n, b in files.items()], "forced": bool(files) and data.get("status") != "verified"}
    if files and _stamp(data):
        data["manifest"]["stamp"] = _stamp(data)
    files["controller.json"] = (json.dumps(data, indent=2, allow_nan=False) + "\n").encode("utf-8")
    old = previous_set(out_dir)
    report.removed = [n for n in old if n not in files and (Path(out_dir) / n).exists()]
    report.paths = write_set_atomic(out_dir, files, remove=old, last="controller.json")
    return report


def check_export_set(controller_json: str | Path) -> list[str]:
    """What in the folder of ``controller_json`` does not belong to its export set (empty: one set, whole).

    Each file of the ``manifest`` must be there with its SHA-256; no other runtime
    file (``*_controller.h``/``.c``/``.hpp``/``.cpp``, ``*_ros2.yaml``) and no temporary folder of an
    interrupted write may be beside it. A ``controller.json`` with none of its
    runtime files beside it (copied on its own) is no mixed set: nothing is reported.
    """
    path = Path(controller_json)
    folder = path.parent
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return [f"{path}: cannot be read ({exc.__class__.__name__})"]
    man = data.get("manifest") if isinstance(data, dict) else None
    if not isinstance(man, dict):
        return []
    out = []
    missing = []
    listed = set()
    for entry in man.get("files") or []:
        name = entry.get("name")
        listed.add(name)
        try:
            got = _sha256((folder / name).read_bytes())
        except OSError:
            missing.append(f"export set: {name} is listed in controller.json but missing")
            continue
        if got != entry.get("sha256"):
            out.append(f"export set: {name} is not the file written with controller.json (SHA-256 differs)")
    if len(missing) < len(listed):
        out = missing + out
    for p in sorted(folder.iterdir()):
        if p.is_file() and _RUNTIME_FILE.match(p.name) and p.name not in listed:
            out.append(f"export set: {p.name} is not part of the set controller.json lists")
        if p.name.startswith(TMP_PREFIX):
            out.append(f"export set: {p.name} is the temporary folder of an interrupted write")
    return out
