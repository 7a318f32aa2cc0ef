"""Export a design to controller runtimes: discretised blocks, JSON, C99, C++17, ROS 2 parameters.

Peers: :mod:`synth.model.discretise` (per-block discretisation), :mod:`synth.controller.discrete`
(the ``discrete`` section of ``controller.json``), :mod:`synth.controller.file` (its one
reader and writer), :mod:`synth.export.targets` (one class per runtime, in the registry
:data:`synth.export.targets.TARGETS`: C99, the C++17 class, the ROS 2 parameters),
:mod:`synth.export.manifest` (the files of a set, read safely, and which are this synth's own),
:mod:`synth.export.proof` (the set rendered again and compared). This module ties them
together for the command line:

- :func:`reassess` rebuilds a controller file for the given discretisation settings,
  with its status, objective and every other claim computed again
  (:func:`synth.verify.recomputed_content`; nothing is copied from the file but the design);
- :func:`write_exports` writes ``controller.json`` and the runtime files as one set
  (:func:`synth.atomic.write_set_atomic`) under the folder's lock
  (:func:`synth.atomic.folder_lock`): everything is rendered and checked first (the
  schema of the ``controller.json`` to be written, what is in the way in the folder),
  ``controller.json`` lists the other files with their SHA-256 (``manifest``), the
  files of the earlier set that this synth wrote and the new set does not are removed
  (never a file it cannot recognise as its own), and runtime files of a design that
  is not verified are written only when forced, stamped NOT VERIFIED with the reason;
- :func:`check_export_set` proves a set whole (:mod:`synth.export.proof`);
- :func:`mass_is_input` says whether a problem's law takes its mass as a runtime input,
  in which case ``discrete.mass_input`` carries the law per unit mass and every runtime
  file takes the mass (:mod:`synth.controller.discrete`).
"""

from __future__ import annotations

import json
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from synth.atomic import folder_lock, write_set_atomic
from synth.controller.discrete import mass_is_input
from synth.controller.file import ControllerFile, check_schema, discrete_for, load_controller
from synth.errors import DesignError
from synth.export.manifest import REPORT_NAME, own_previous_files, sha256
from synth.export.proof import check_export_set, expected_manifest_flags
from synth.export.ros2 import ros2_notes
from synth.export.targets import TARGETS, Ros2Target, is_stock, settings_line
from synth.model.plant import plant_of
from synth.problem.spec import load_problem
from synth.verify import recomputed_content

__all__ = [
    "FORMATS",
    "known_formats",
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
#: C++17 class around them (:mod:`synth.export.cpp_code`); ``ros2`` the parameter file. Targets registered later
#: (:func:`synth.export.targets.register_target`) are formats too: see :func:`known_formats`.
FORMATS = ("json", *TARGETS)
#: What ``synth export`` writes when no ``--format`` is given.
DEFAULT_FORMATS = ("json", "c", "ros2")
#: What ``synth run`` writes next to ``controller.json`` (which carries ``discrete`` itself).
RUN_FORMATS = ("c", "ros2")


def known_formats() -> tuple[str, ...]:
    """``json`` and the names of the registered targets, in their order."""
    return ("json", *TARGETS)


class NotVerified(DesignError):
    """Runtime files were asked for a design whose status is not ``verified`` (exit status 3)."""


@dataclass
class ExportReport:
    """Files written by :func:`write_exports` and what the user should know about them."""

    paths: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    ros2: object | None = None
    removed: list[str] = field(default_factory=list)


def _with_runtime(problem, sample_time, method, prewarp):
    given = (("sample_time", sample_time), ("method", method), ("prewarp", prewarp))
    updates = {k: v for k, v in given if v is not None}
    if method == "zoh":
        updates["prewarp"] = None
    if not updates:
        return problem
    raw = problem.model_dump(mode="json")
    raw["runtime"] = {**raw["runtime"], **updates}
    return load_problem(raw)


def reassess(source, *, sample_time: float | None = None, method: str | None = None, prewarp: float | None = None):
    """``controller.json`` content for the given settings, every claim in it computed again.

    The design is read from ``source`` (path, dict or
    :class:`synth.controller.file.ControllerFile`); the problem's ``runtime`` gets the
    overrides; :func:`synth.verify.recomputed_content` decides the status of the design as it
    will run and computes the objective, the bound and the certificate again, and the
    content is written by :meth:`synth.result.Result.to_dict` exactly as ``synth run`` writes it.

    Returns
    -------
    (data, verification, notes)

    Raises
    ------
    DesignError
        When the file holds no design, or the settings cannot be used.
    """
    from synth.verdict import assess

    cf = source if isinstance(source, ControllerFile) else load_controller(source)
    if cf.design is None:
        raise DesignError(f"controller {cf.problem.name!r} holds no design (status {cf.status}); nothing to export")
    problem = _with_runtime(cf.problem, sample_time, method, prewarp)
    plant = plant_of(problem) if problem is not cf.problem else cf.plant
    if problem.law == "seed":  # the stock law runs its own update, no discretised block
        discrete_for(problem, cf.design, plant=plant)  # unusable settings: the reason, before any analysis
    v = assess(problem, cf.design, margins=True)
    data = recomputed_content(ControllerFile(cf.path, cf.data, problem, plant, cf.design, problem), v)
    notes = []
    if problem is not cf.problem:
        notes.append(
            "note: problem.runtime in the written controller.json has these settings; "
            "status and sampled loop are for them"
        )
    return data, v, notes


def rediscretise(
    source, *, sample_time: float | None = None, method: str | None = None, prewarp: float | None = None
) -> tuple[dict, list[str]]:
    """:func:`reassess` without the verification: ``(data, notes)``."""
    data, _, notes = reassess(source, sample_time=sample_time, method=method, prewarp=prewarp)
    return data, notes


def previous_set(folder: str | Path) -> list[str]:
    """Names of the files of the set in ``folder`` that this synth wrote and may remove (:func:`own_previous_files`)."""
    return own_previous_files(folder, names_for=_names_for)


def _names_for(problem_name: str) -> list[str]:
    return [n for t in TARGETS.values() for n in t.file_names(problem_name)]


def _with_required(formats) -> list[str]:
    """The targets of ``formats`` and those they require, each once, in the order of :data:`TARGETS`."""
    want = set(formats)
    for name in list(want):
        want.update(TARGETS[name].requires)
    return [t for t in TARGETS if t in want]


def _render(data: dict, targets: list[str], options: dict, report: ExportReport) -> dict[str, bytes]:
    files: dict[str, bytes] = {}
    for name in targets:
        target = TARGETS[name]
        if isinstance(target, Ros2Target):
            rendered, report.ros2 = target.rendered(data, **(options.get(name) or {}))
            _ros2_notes(data, rendered, options.get(name) or {}, report)
        else:
            rendered = target.render(data, **(options.get(name) or {}))
        clash = sorted(set(rendered) & set(files))
        if clash:
            raise DesignError(
                f"export target {name!r} writes {clash[0]}, which another target of the set writes; "
                "give each target its own file names"
            )
        files.update(rendered)
    return files


def _ros2_notes(data: dict, files: dict[str, bytes], options: dict, report: ExportReport) -> None:
    (name,) = TARGETS["ros2"].file_names(str(data["problem"]["name"]))
    report.notes += ros2_notes(data, files[name].decode("utf-8"), theirs=options.get("theirs"))


def _options(targets: list[str], axis: str, options: dict | None) -> dict:
    """The render options of each target: given, checked, and those that differ from its defaults (for the manifest)."""
    given = {k: dict(v) for k, v in (options or {}).items()}
    if "ros2" in targets and axis != "z":
        given.setdefault("ros2", {})["axis"] = axis
    unknown = sorted(set(given) - set(targets))
    if unknown:
        raise DesignError(
            f"options given for {unknown[0]!r}, which is not a format of this set; "
            "give options only for the formats written"
        )
    out = {}
    for name, opts in given.items():
        TARGETS[name].check_options(opts)
        changed = {k: v for k, v in opts.items() if TARGETS[name].defaults.get(k) != v}
        if changed:
            out[name] = changed
    return out


def _in_the_way(folder: Path, names) -> None:
    """Refuse, before any byte is written, a destination that is no folder, or a name taken by other than a file."""
    try:
        st = os.stat(folder)
    except FileNotFoundError:
        return
    if not stat.S_ISDIR(st.st_mode):
        raise DesignError(f"--out {folder}: is not a folder; nothing was written; give a folder")
    for name in names:
        try:
            st = os.lstat(folder / name)
        except FileNotFoundError:
            continue
        if not stat.S_ISREG(st.st_mode):
            kind = (
                "a folder"
                if stat.S_ISDIR(st.st_mode)
                else "a symbolic link"
                if stat.S_ISLNK(st.st_mode)
                else "not a regular file"
            )
            raise DesignError(
                f"{folder / name}: is {kind}, where the set writes a file; nothing was written; "
                "remove it or choose another --out folder"
            )


def _check_request(data: dict, runtime: list[str], force: bool, extra: dict) -> None:
    unknown = [f for f in runtime if f not in TARGETS]
    if unknown:
        raise DesignError(f"unknown export format {unknown[0]!r}; use {', '.join(known_formats())}")
    if runtime and not data.get("discrete") and not is_stock(data):
        raise DesignError("the controller has no discrete section (no design to export)")
    if runtime and data.get("status") != "verified" and not force:
        raise NotVerified(
            f"the design is not verified ({'; '.join(data.get('diagnosis') or []) or data.get('status')}); "
            "no runtime file was written; fix the design, or give --force to write them stamped NOT VERIFIED"
        )
    bad = [n for n in extra if not REPORT_NAME.fullmatch(n)]
    if bad:
        raise DesignError(
            f"{bad[0]!r} is no report file name (report.html, report.md, report-NAME.png); only the report joins a set"
        )


def write_exports(
    data: dict,
    out_dir: str | Path,
    *,
    formats=DEFAULT_FORMATS,
    axis: str = "z",
    force: bool = False,
    options: dict | None = None,
    extra: dict[str, bytes] | None = None,
) -> ExportReport:
    """Write ``controller.json`` and the requested runtime files into ``out_dir`` as one set.

    ``c``: ``<ident>_controller.h`` and ``.c``; ``cpp``: those and ``<ident>_controller.hpp``
    and ``.cpp``; ``ros2``: ``<ident>_ros2.yaml``; any registered target its own files
    (``ident`` the problem name as a C identifier); ``controller.json`` is always
    written, with ``manifest`` listing the others and their SHA-256, and the render
    options that differ from the defaults (``options``). ``extra`` adds the report
    files of ``synth run --report`` to the set. Files of the earlier set in the folder
    that this synth wrote and the new set does not write are removed. Everything is
    rendered and checked before the first byte is written, under the folder's lock.

    Raises
    ------
    NotVerified
        Runtime files asked for a design whose status is not ``verified``, without
        ``force``; nothing is written.
    DesignError
        Unknown formats, runtime files asked for content without a ``discrete`` section,
        content the shipped schema refuses, or a destination in the way; nothing is written.
    OSError
        When a file cannot be written; the folder then holds the earlier set.
    """
    extra = dict(extra or {})
    runtime = [f for f in formats if f != "json"]
    _check_request(data, runtime, force, extra)
    report = ExportReport()
    targets = _with_required(runtime)
    opts = _options(targets, axis, options)
    files = _render(data, targets, opts, report) if targets else {}
    data = dict(data)
    data["manifest"] = {
        "files": [{"name": n, "sha256": sha256(b)} for n, b in [*files.items(), *extra.items()]],
        **expected_manifest_flags(data, bool(files)),
    }
    if opts:
        data["manifest"]["options"] = opts
    check_schema(data)  # what is written is what the reader takes
    files.update(extra)
    files["controller.json"] = (json.dumps(data, indent=2, allow_nan=False) + "\n").encode("utf-8")
    folder = Path(out_dir)
    _in_the_way(folder, files)
    with folder_lock(folder):
        _in_the_way(folder, files)
        old = previous_set(folder)
        report.removed = [n for n in old if n not in files]
        report.paths = write_set_atomic(folder, files, remove=report.removed, last="controller.json")
    return report
