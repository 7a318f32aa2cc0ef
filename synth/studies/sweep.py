"""Sweeps: one synthesis per point of a product grid of problem keys, on Dask.

An :class:`Axis` sets one dotted key of the problem's YAML mapping
(``servo.alpha``, ``runtime.sample_time``, ``base.scenarios[0].modes[0].stiffness``,
``filter.tau.max``) to each of its values, in the key's own unit. The grid is the
product of the axes, the last axis varying fastest; point ``i`` of it is written to
``out/point-<i>/controller.json`` (exactly what ``synth run`` writes for that problem)
and ``out/point-<i>/point.json`` (its row; written last, so a point is done when that
file exists and matches). ``out/sweep.csv`` holds one row a point, in grid order:
the swept keys as written, then ``status``, ``J``, ``ratio`` (worst (3.55) ratio),
``wall_max`` (stiffest wall [N/m] of the stable interval of the sampled loop that
starts at the softest wall checked), ``seconds`` (of the point, on its worker) and
``error``. A point whose synthesis raised is a row with its error.

Points run on ``dask.distributed``: a ``LocalCluster`` of worker processes (one
thread each), whose workers write each point's files themselves, or an existing
scheduler, whose results the client writes; a task holds a few points (at most 4,
at least 16 tasks per worker), so that the client and the scheduler stay off the workers' cores. A worker is a long-lived process, so the
compiled solver it builds for a problem structure (:mod:`synth.synthesis.backends.ipopt`)
serves every later point of that structure.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import itertools
import json
import logging
import math
import re
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.atomic import write_bytes_atomic, write_text_atomic
from synth.errors import ProblemError
from synth.plots import png, pyplot
from synth.problem.spec import load_problem, read_yaml
from synth.synthesis.core import synthesize
from synth.version import __version__

__all__ = ["COLUMNS", "Axis", "Row", "SweepResult", "grid", "parse_axis", "plot", "point_dir", "point_problem", "run_point", "run_points", "sweep", "write_csv"]

#: columns of sweep.csv after the swept keys
COLUMNS = ("status", "J", "ratio", "wall_max", "seconds", "error")
_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_SPEC_FIX = "write KEY=LO:HI:N or KEY=log:LO:HI:N, e.g. servo.alpha=20:100:5"


@dataclass(frozen=True)
class Axis:
    """One swept key and its values.

    Parameters
    ----------
    key : str
        The dotted key as written, e.g. ``base.scenarios[0].modes[0].stiffness``.
    path : tuple of str or int
        The key split into mapping names and list indices.
    values : tuple of float
        The values, in the key's unit, in sweep order.
    log : bool
        Whether the values are log-spaced (plotted on a log axis).
    """

    key: str
    path: tuple[str | int, ...]
    values: tuple[float, ...]
    log: bool = False


def _key_path(key: str) -> tuple[str | int, ...]:
    path: list[str | int] = []
    for part in key.split("."):
        m = _SEGMENT.match(part)
        if m is None:
            raise ProblemError(f"--set {key}", f"{part!r} is not a key name or name[index]", "write a dotted key such as base.scenarios[0].modes[0].stiffness")
        path.append(m.group(1))
        path += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    return tuple(path)


def parse_axis(text: str) -> Axis:
    """``"KEY=LO:HI:N"`` (N evenly spaced values) or ``"KEY=log:LO:HI:N"`` (log-spaced, 0 < LO)."""
    key, eq, spec = text.partition("=")
    key = key.strip()
    if not eq or not key:
        raise ProblemError("--set", f"{text!r} has no KEY=", _SPEC_FIX)
    parts = spec.split(":")
    log = parts[0].strip().lower() == "log"
    parts = parts[1:] if log else parts
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
    except (ValueError, IndexError):
        raise ProblemError(f"--set {key}", f"{spec!r} is not LO:HI:N", _SPEC_FIX) from None
    if len(parts) != 3 or n < 1 or not (math.isfinite(lo) and math.isfinite(hi)) or (log and min(lo, hi) <= 0):
        raise ProblemError(f"--set {key}", f"{spec!r} needs finite LO, HI (> 0 with log) and N >= 1 values", _SPEC_FIX)
    values = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    return Axis(key, _key_path(key), tuple(float(v) for v in values), log)


def grid(axes: tuple[Axis, ...]) -> list[tuple[float, ...]]:
    """The points of the product grid, the last axis varying fastest."""
    return list(itertools.product(*(a.values for a in axes)))


def _set(data, axis: Axis, value: float) -> None:
    node = data
    for i, step in enumerate(axis.path):
        where = axis.key if i == len(axis.path) - 1 else _where(axis.path[: i + 1])
        last = i == len(axis.path) - 1
        if isinstance(step, int):
            if not isinstance(node, list) or step >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ProblemError(f"--set {axis.key}", f"{where} does not exist ({_where(axis.path[:i]) or 'the problem'} has {size} entries)", "index an entry the problem file has")
            if last:
                node[step] = value
            node = node[step]
            continue
        if not isinstance(node, dict):
            raise ProblemError(f"--set {axis.key}", f"{_where(axis.path[:i])} is a {type(node).__name__}, not a mapping", "set a key inside a mapping of the problem file")
        if last:
            node[step] = value
        else:
            node = node.setdefault(step, {} if isinstance(axis.path[i + 1], str) else [])


def _where(path) -> str:
    return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in path).lstrip(".")


def point_problem(base: dict, axes: tuple[Axis, ...], values: tuple[float, ...]) -> dict:
    """A copy of the problem mapping ``base`` with each axis's key set to its value."""
    data = copy.deepcopy(base)
    for axis, value in zip(axes, values):
        _set(data, axis, value)
    return data


def _urdf_from(base: dict, folder: Path) -> dict:
    """``base`` with a relative ``manipulator.arm.urdf`` made absolute from the problem file's ``folder`` (the workers run elsewhere)."""
    arm = (base.get("manipulator") or {}).get("arm") if isinstance(base.get("manipulator"), dict) else None
    if not isinstance(arm, dict) or not isinstance(arm.get("urdf"), str) or Path(arm["urdf"]).is_absolute():
        return base
    return {**base, "manipulator": {**base["manipulator"], "arm": {**arm, "urdf": str(folder / arm["urdf"])}}}


def _validated(base: dict, axes: tuple[Axis, ...], points) -> list[dict]:
    """Every point's problem mapping, each checked by the schema; the first bad one raises."""
    out = []
    for values in points:
        data = point_problem(base, axes, values)
        try:
            load_problem(data)
        except ProblemError as exc:
            at = ", ".join(f"{a.key}={v:g}" for a, v in zip(axes, values))
            raise ProblemError("--set", f"at {at}: {exc}") from None
        out.append(data)
    return out


@dataclass(frozen=True)
class Row:
    """One point's line of ``sweep.csv``.

    Attributes
    ----------
    values : tuple of float
        The swept keys' values.
    status : str
        ``verified``, ``unverified``, ``infeasible`` or ``error``.
    objective, ratio, wall_max : float or None
        ``J``, the worst (3.55) ratio and the stiffest wall [N/m] held from the
        softest wall checked; None where there is no design (or no stable interval).
    seconds : float
        Wall time [s] of the point on its worker.
    error : str
        The error of a failed point, else empty.
    """

    values: tuple[float, ...]
    status: str
    objective: float | None
    ratio: float | None
    wall_max: float | None
    seconds: float
    error: str = ""

    def cells(self) -> list[str]:
        num = ("" if v is None else repr(float(v)) for v in (self.objective, self.ratio, self.wall_max))
        return [repr(float(v)) for v in self.values] + [self.status, *num, f"{self.seconds:.3f}", self.error]


def run_point(data: dict, *, starts: int = 3, backend: str = "ipopt", time_limit: float | None = None) -> dict:
    """Synthesise one point (a worker task): its row fields and the ``controller.json`` bytes.

    The controller file is the one :meth:`synth.Result.to_json` writes, read back,
    so that the client, not the worker, needs to see the output folder.
    """
    t0 = time.perf_counter()
    try:
        result = synthesize(load_problem(data), starts=max(1, int(starts)), backend=backend, time_limit=time_limit)
        with tempfile.TemporaryDirectory(prefix="synth-point-") as tmp:
            controller = result.to_json(Path(tmp) / "controller.json").read_bytes()
        held = None if result.design is None else result.sampled_report().stable_wall_range
        ratio = result.margins.get("max_ratio")
        fields = {"status": result.status, "objective": result.objective, "ratio": ratio, "wall_max": None if held is None else held[1], "error": ""}
    except Exception as exc:  # noqa: BLE001 - a failed point is a row with its error; the sweep goes on
        controller = None
        fields = {"status": "error", "objective": None, "ratio": None, "wall_max": None, "error": f"{type(exc).__name__}: {exc}".splitlines()[0]}
    return {**fields, "seconds": time.perf_counter() - t0, "controller": controller}


@dataclass(frozen=True)
class SweepResult:
    """What :func:`sweep` did: the rows in grid order (None for a point not done), and the files."""

    axes: tuple[Axis, ...]
    rows: tuple[Row | None, ...]
    skipped: int
    csv: Path
    png: Path | None

    @property
    def complete(self) -> bool:
        return all(r is not None for r in self.rows)

    def count(self, status: str) -> int:
        return sum(r is not None and r.status == status for r in self.rows)


def _digest(data: dict, starts: int, backend: str, time_limit: float | None = None) -> str:
    settings = {"problem": data, "starts": starts, "backend": backend, "synth": __version__}
    if time_limit is not None:  # a point run under a limit is another point (and one without keeps its digest)
        settings["time_limit"] = time_limit
    text = json.dumps(settings, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def point_dir(out: Path, index: int, total: int) -> Path:
    """``out/point-<index>``, the index zero-padded to the width of the last one."""
    return Path(out) / f"point-{index:0{len(str(max(total - 1, 0)))}d}"


def _done_row(folder: Path, digest: str) -> Row | None:
    """The row stored in ``folder`` when it belongs to this point and is complete, else None."""
    try:
        stored = json.loads((folder / "point.json").read_text(encoding="utf-8"))
        if stored["digest"] != digest or (stored["status"] != "error" and not (folder / "controller.json").is_file()):
            return None
        return Row(tuple(stored["values"]), stored["status"], stored["objective"], stored["ratio"], stored["wall_max"], stored["seconds"], stored["error"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _row(values, outcome: dict) -> Row:
    return Row(tuple(values), outcome["status"], outcome["objective"], outcome["ratio"], outcome["wall_max"], outcome["seconds"], outcome["error"])


def _store(folder: Path, digest: str, values, outcome: dict) -> Row:
    row = _row(values, outcome)
    if outcome["controller"] is not None:
        write_bytes_atomic(folder / "controller.json", outcome["controller"])
    fields = {"digest": digest, "values": list(row.values), "status": row.status, "objective": row.objective, "ratio": row.ratio, "wall_max": row.wall_max, "seconds": row.seconds, "error": row.error}
    write_text_atomic(folder / "point.json", json.dumps(fields, indent=1, allow_nan=False) + "\n")
    return row


def write_csv(path: Path, axes: tuple[Axis, ...], rows) -> Path:
    """``sweep.csv``: a header and the rows done, in grid order."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([a.key for a in axes] + list(COLUMNS))
    writer.writerows(r.cells() for r in rows if r is not None)
    return write_text_atomic(path, buf.getvalue())


def _client(workers: int, scheduler: str | None):
    """A ``dask.distributed`` client: to ``scheduler``, or to a new local cluster of worker processes."""
    try:
        from distributed import Client, LocalCluster  # heavy optional library
    except ImportError:
        raise ProblemError("--workers", "dask.distributed is not installed", "pip install 'synth-impedance[dask]'") from None
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ProblemError("--scheduler", f"cannot reach {scheduler!r} ({exc})", "give the address of a running dask scheduler, e.g. tcp://host:8786") from None
    cluster = LocalCluster(n_workers=max(1, int(workers)), threads_per_worker=1, processes=True, dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)
    return Client(cluster)


def sweep(
    problem: str | Path | dict,
    axes: tuple[Axis, ...],
    out: str | Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    starts: int = 3,
    backend: str = "ipopt",
    progress=None,
    time_limit: float | None = None,
) -> SweepResult:
    """Run one synthesis per grid point on Dask, writing what the module docstring lists.

    Parameters
    ----------
    problem : path or dict
        The problem file (or its mapping), before the swept keys are set.
    axes : tuple of Axis
        The swept keys (:func:`parse_axis`), at least one, each key once.
    out : path
        Output folder; points already written there for the same problem and
        settings are kept, not run again.
    workers : int
        Worker processes of the local cluster (ignored with ``scheduler``).
    scheduler : str, optional
        Address of an existing Dask scheduler whose workers have ``synth`` installed.
    starts, backend
        As for :func:`synth.synthesize`.
    time_limit : float, optional
        Seconds [s] for each point's search (:func:`synth.synthesize`'s ``time_limit``):
        a point that would run on is cut there, so one hard point cannot hold up the sweep.
    progress : callable, optional
        ``progress(done, total, note)`` after each point.

    Raises
    ------
    ProblemError
        A bad key or value, found before anything runs or is written.
    """
    axes = tuple(axes)
    if not axes or len({a.key for a in axes}) != len(axes):
        raise ProblemError("--set", "needs at least one key, each key once", _SPEC_FIX)
    base = read_yaml(problem) if isinstance(problem, (str, Path)) else problem
    if not isinstance(base, dict):
        raise ProblemError(str(problem), "is not a mapping of problem keys", "give a problem file")
    if isinstance(problem, (str, Path)):
        base = _urdf_from(base, Path(problem).resolve().parent)
    load_problem(base)
    points = grid(axes)
    problems = _validated(base, axes, points)
    out = Path(out)
    digests = [_digest(d, starts, backend, time_limit) for d in problems]
    folders = [point_dir(out, i, len(points)) for i in range(len(points))]
    rows: list[Row | None] = [_done_row(f, h) for f, h in zip(folders, digests)]
    skipped = sum(r is not None for r in rows)
    todo = [i for i, r in enumerate(rows) if r is None]
    csv_path = out / "sweep.csv"
    if progress is not None:
        progress(skipped, len(points), f"{skipped} already done" if skipped else "")
    try:
        if todo:
            _run_todo(problems, points, folders, digests, rows, todo, csv_path, axes, workers=workers, scheduler=scheduler, starts=starts, backend=backend, progress=progress, time_limit=time_limit)
    finally:  # interrupted too: the rows done so far, in grid order
        write_csv(csv_path, axes, rows)
    png = plot(out / "sweep.png", axes, rows)
    return SweepResult(axes, tuple(rows), skipped, csv_path, png)


def _batches(todo: list[int], workers: int) -> list[list[int]]:
    """``todo`` cut into tasks of a few points: at most 4 each, at least 16 tasks a worker.

    One task a point costs the client and the scheduler a round trip per point, which
    competes with the workers for the cores; a task of a few points keeps that small
    while the last tasks still spread over every worker.
    """
    size = max(1, min(4, len(todo) // (16 * max(1, workers))))
    return [todo[i : i + size] for i in range(0, len(todo), size)]


def run_points(items, *, starts: int = 3, backend: str = "ipopt", store: bool = False, time_limit: float | None = None) -> list[tuple[int, dict]]:
    """Synthesise several points in one worker task: ``(index, outcome)`` per item, in order.

    ``items`` holds ``(index, data, folder, digest, values)``. With ``store`` the worker
    writes each point's files itself (:func:`_store`: a worker of a local cluster sees the
    output folder) and returns its row without the controller bytes; otherwise the client
    writes them.
    """
    out = []
    for index, data, folder, digest, values in items:
        outcome = run_point(data, starts=starts, backend=backend, time_limit=time_limit)
        if store:
            _store(Path(folder), digest, values, outcome)
            outcome = {**outcome, "controller": None, "stored": True}
        out.append((index, outcome))
    return out


def _run_todo(problems, points, folders, digests, rows, todo, csv_path, axes, *, workers, scheduler, starts, backend, progress, time_limit=None):
    from distributed import as_completed  # heavy optional library

    client = _client(workers, scheduler)
    store = scheduler is None  # the local cluster's workers share this machine's files
    try:
        slots = sum(client.nthreads().values()) if scheduler is not None else workers
        futures = {}
        for batch in _batches(todo, slots):
            items = [(i, problems[i], str(folders[i]), digests[i], points[i]) for i in batch]
            key = f"synth-points-{digests[batch[0]][:16]}-{batch[0]}-{len(batch)}"
            futures[client.submit(run_points, items, starts=starts, backend=backend, store=store, time_limit=time_limit, pure=False, key=key)] = batch
        last_csv = time.monotonic()
        for future in as_completed(futures):
            try:
                done = future.result()
            except Exception as exc:  # noqa: BLE001 - the worker was lost: rows now, run again on resume
                error = f"{type(exc).__name__}: {exc}".splitlines()[0]
                done = [(i, {"lost": error}) for i in futures[future]]
            for i, outcome in done:
                rows[i] = _row_of(folders[i], digests[i], points[i], outcome)
            if progress is not None:
                progress(sum(r is not None for r in rows), len(points), "points")
            if time.monotonic() - last_csv > 2.0:
                write_csv(csv_path, axes, rows)
                last_csv = time.monotonic()
    finally:
        cluster = client.cluster
        client.close()
        if cluster is not None:
            cluster.close()


def _row_of(folder: Path, digest: str, values, outcome: dict) -> Row:
    """The row of a finished point, its files written here unless the worker wrote them."""
    if "lost" in outcome:
        return Row(tuple(values), "error", None, None, None, 0.0, outcome["lost"])
    if outcome.get("stored"):
        return _row(values, outcome)
    return _store(folder, digest, values, outcome)


def _grid_of(axes, rows, attr: str):
    """Values of ``attr`` over the first two axes (the best over any further ones), NaN where none."""
    shape = [len(a.values) for a in axes]
    full = np.full(shape, np.nan)
    for index, row in zip(np.ndindex(*shape), rows):
        value = None if row is None or row.status != "verified" else getattr(row, attr)
        if value is not None:
            full[index] = value
    keep = tuple(range(min(2, len(axes))))
    rest = tuple(range(len(keep), len(axes)))
    if not rest:
        return full
    with warnings.catch_warnings():  # an all-NaN slice (nothing verified there) stays NaN
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmin(full, axis=rest) if attr == "objective" else np.nanmax(full, axis=rest)


def plot(path: Path, axes: tuple[Axis, ...], rows) -> Path:
    """``sweep.png``: J and the wall limit of the verified points over the grid.

    A line for one key, heat maps for two (with more, the best over the others).
    """
    plt = pyplot()
    j, wall = _grid_of(axes, rows, "objective"), _grid_of(axes, rows, "wall_max")
    fig, panels = plt.subplots(1, 2, figsize=(10, 4.2))
    titles = ("J", "stiffest wall held [N/m]")
    fig.suptitle("verified points" + ("" if len(axes) == 1 else "; grey: none") + ("" if len(axes) < 3 else f"; best over {', '.join(a.key for a in axes[2:])}"))
    x = np.array(axes[0].values)
    for ax, data, title in zip(panels, (j, wall), titles):
        if len(axes) == 1:
            ax.plot(x, data, "o-")
            ax.set_yscale("log")
            ax.set_xscale("log" if axes[0].log else "linear")
            ax.set_xlabel(axes[0].key)
        else:
            # cells by index, labelled with the values: linear or log keys alike
            mesh = ax.imshow(np.log10(data), origin="lower", aspect="auto", interpolation="nearest")
            fig.colorbar(mesh, ax=ax, label="log10", format="%.4g")
            ax.set_facecolor("0.85")  # grey: no verified design
            for axis, set_ticks, set_labels, label in ((axes[1], ax.set_xticks, ax.set_xticklabels, ax.set_xlabel), (axes[0], ax.set_yticks, ax.set_yticklabels, ax.set_ylabel)):
                ticks = np.unique(np.linspace(0, len(axis.values) - 1, min(8, len(axis.values))).round().astype(int))
                set_ticks(ticks)
                set_labels([f"{axis.values[t]:.3g}" for t in ticks])
                label(axis.key)
        ax.set_title(title)
        if len(axes) == 1:
            ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return write_bytes_atomic(path, png(fig, dpi=110))
