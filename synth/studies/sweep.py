"""Sweeps: one synthesis per point of a product grid of problem keys, on Dask.

An :class:`Axis` sets one dotted key of the problem's YAML mapping
(``servo.alpha``, ``runtime.sample_time``, ``base.scenarios[0].modes[0].stiffness``,
``filter.tau.max``) to each of its values, in the key's own unit. The grid is the
product of the axes, the last axis varying fastest; point ``i`` of it is written to
``out/point-<i>/controller.json`` (exactly what ``synth run`` writes for that problem)
and ``out/point-<i>/point.json`` (its row, the digest of its problem and settings and
the SHA-256 of its controller.json; written last). ``out/sweep.csv`` holds one row a
point, in grid order: the swept keys as written, then ``status``, ``J``, ``ratio``
(worst (3.55) ratio), ``wall_max`` (stiffest wall [N/m] of the stable interval of the
sampled loop that starts at the softest wall checked), ``seconds`` (of the point, on its
worker) and ``error``. A point whose synthesis raised, or whose worker died on it twice,
is a row with its error and no result.

Points run on ``dask.distributed``, one at a time in each worker process (CasADi and
IPOPT are not safe to share between threads: :func:`run_points` holds a lock of the
process for each point): a ``LocalCluster`` of worker processes with one thread each,
whose workers write each point's files themselves, or an existing scheduler, whose
results the client writes. A task holds a few points (at most 4, fewer as the points left run
out: :func:`_batches`), so that the client and the scheduler stay off the workers' cores and
no worker waits long at the end for another. Each point of a
task whose worker died runs again, :data:`synth.limits.POINT_RETRIES` times, once the first
runs are done and alone on the cluster (so that a point that kills its worker takes no other
point with it). A local cluster's workers import the synthesis's libraries as they join, and
run without dask's statistical profiler (:data:`_LOCAL_CONFIG`). A worker is a long-lived
process, so the compiled solver it builds for a problem
structure (:mod:`synth.synthesis.backends.ipopt`) serves every later point of that structure.

A sweep run again into the same folder keeps a point done before only when its files
are proven again (:func:`recheck`): a designed point by :func:`synth.verify.verify` of
its controller.json against the point's own problem, an infeasible one by running it
again; anything else (edited, swapped, corrupt, an error) is run again.
"""

from __future__ import annotations

import copy
import csv
import functools
import hashlib
import io
import itertools
import json
import logging
import math
import os
import re
import stat
import tempfile
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth import limits
from synth.atomic import write_bytes_atomic, write_text_atomic
from synth.errors import ProblemError
from synth.plots import png, pyplot
from synth.problem.limits import MAX_CONTROLLER_BYTES
from synth.problem.spec import load_problem, read_yaml
from synth.synthesis.core import synthesize
from synth.version import __version__

__all__ = [
    "COLUMNS",
    "TASKS_PER_WORKER",
    "TASK_POINTS",
    "Axis",
    "Row",
    "SweepResult",
    "check_size",
    "cores",
    "grid",
    "parse_axis",
    "plot",
    "point_dir",
    "point_problem",
    "recheck",
    "run_point",
    "run_points",
    "sweep",
    "worker_count",
    "write_csv",
]

#: columns of sweep.csv after the swept keys
COLUMNS = ("status", "J", "ratio", "wall_max", "seconds", "error")
_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
_SPEC_FIX = "write KEY=LO:HI:N or KEY=log:LO:HI:N, e.g. servo.alpha=20:100:5"
_SIZE_FIX = "sweep fewer values, or split the grid into several sweeps into different --out folders"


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
            raise ProblemError(
                f"--set {key}",
                f"{part!r} is not a key name or name[index]",
                "write a dotted key such as base.scenarios[0].modes[0].stiffness",
            )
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
    if n > limits.MAX_SWEEP_POINTS:  # before the values exist: N = 1e9 would be 8 GB of them
        what = f"N = {n} is more than the {limits.MAX_SWEEP_POINTS} points a sweep may have"
        raise ProblemError(f"--set {key}", what, _SIZE_FIX)
    values = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
    return Axis(key, _key_path(key), tuple(float(v) for v in values), log)


def check_size(axes: tuple[Axis, ...]) -> int:
    """The number of grid points of ``axes``; a :class:`ProblemError` beyond :mod:`synth.limits`' sweep limits."""
    if len(axes) > limits.MAX_SWEEP_AXES:
        what = f"{len(axes)} keys is more than the {limits.MAX_SWEEP_AXES} a sweep may have"
        raise ProblemError("--set", what, _SIZE_FIX)
    total = math.prod(len(a.values) for a in axes)
    if total > limits.MAX_SWEEP_POINTS:
        sizes = " x ".join(str(len(a.values)) for a in axes)
        what = f"{sizes} = {total} points is more than the {limits.MAX_SWEEP_POINTS} a sweep may have"
        raise ProblemError("--set", what, _SIZE_FIX)
    return total


def grid(axes: tuple[Axis, ...]) -> list[tuple[float, ...]]:
    """The points of the product grid, the last axis varying fastest (at most :data:`synth.limits.MAX_SWEEP_POINTS`)."""
    check_size(tuple(axes))
    return list(itertools.product(*(a.values for a in axes)))


def _set(data, axis: Axis, value: float) -> None:
    node = data
    for i, step in enumerate(axis.path):
        where = axis.key if i == len(axis.path) - 1 else _where(axis.path[: i + 1])
        last = i == len(axis.path) - 1
        if isinstance(step, int):
            if not isinstance(node, list) or step >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ProblemError(
                    f"--set {axis.key}",
                    f"{where} does not exist ({_where(axis.path[:i]) or 'the problem'} has {size} entries)",
                    "index an entry the problem file has",
                )
            if last:
                node[step] = value
            node = node[step]
            continue
        if not isinstance(node, dict):
            raise ProblemError(
                f"--set {axis.key}",
                f"{_where(axis.path[:i])} is a {type(node).__name__}, not a mapping",
                "set a key inside a mapping of the problem file",
            )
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
    """``base`` with a relative ``manipulator.arm.urdf`` made absolute from the problem file's ``folder`` (the workers
    run elsewhere).
    """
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
        fields = {
            "status": result.status,
            "objective": result.objective,
            "ratio": ratio,
            "wall_max": None if held is None else held[1],
            "error": "",
        }
    except Exception as exc:  # noqa: BLE001 - a failed point is a row with its error; the sweep goes on
        controller = None
        fields = {
            "status": "error",
            "objective": None,
            "ratio": None,
            "wall_max": None,
            "error": f"{type(exc).__name__}: {exc}".splitlines()[0],
        }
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


#: the keys of a point.json, each once
_POINT_KEYS = frozenset(
    {"digest", "values", "status", "objective", "ratio", "wall_max", "seconds", "error", "controller_sha256"}
)
#: statuses of a point with a controller.json
_WITH_FILE = ("verified", "unverified", "infeasible")
#: relative agreement of a stored figure with its recomputation: the same code on the same
#: design gives the same bits; the margins allow a BLAS of another build (ratio, J) and the
#: wall bisection's 1e-7 relative tolerance (wall_max)
_RTOL = {"objective": 1e-9, "ratio": 1e-9, "wall_max": 1e-6}


def _read_bounded(path: Path, limit: int) -> bytes:
    """The bytes of a regular file (not a link) of at most ``limit`` bytes; ValueError otherwise."""
    info = os.lstat(path)
    if not stat.S_ISREG(info.st_mode) or info.st_size > limit:
        raise ValueError(f"{path} is not a regular file of at most {limit} bytes")
    with open(path, "rb") as fh:
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"{path} is larger than {limit} bytes")
    return data


def _stored(folder: Path, digest: str) -> tuple[bytes, bytes | None] | None:
    """The point.json and controller.json bytes of a point done before with this digest, else None.

    Only the digest is looked at here; :func:`recheck` (on a worker) decides whether they hold.
    """
    try:
        raw = _read_bounded(folder / "point.json", limits.MAX_POINT_BYTES)
        stored = json.loads(raw)
        if not isinstance(stored, dict) or stored.get("digest") != digest:
            return None
        with_file = stored.get("status") in _WITH_FILE
        return raw, _read_bounded(folder / "controller.json", MAX_CONTROLLER_BYTES) if with_file else None
    except (OSError, ValueError):  # absent, unreadable, not JSON (UnicodeDecodeError is a ValueError)
        return None


def _number(value) -> bool:
    return value is None or (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value))


def _well_formed(row, digest: str, values) -> bool:
    """Whether ``row`` (a point.json read back) has exactly the keys and types :func:`_store` writes, for this point."""
    if not isinstance(row, dict) or set(row) != _POINT_KEYS or row["digest"] != digest:
        return False
    stored = row["values"]
    if not isinstance(stored, list) or len(stored) != len(values):
        return False
    if not all(_number(v) and v is not None for v in stored):
        return False
    if [float(v) for v in stored] != [float(v) for v in values]:
        return False
    numbers = all(_number(row[k]) for k in ("objective", "ratio", "wall_max")) and _number(row["seconds"])
    texts = isinstance(row["error"], str) and isinstance(row["controller_sha256"], str)
    return numbers and row["seconds"] is not None and texts and row["status"] in _WITH_FILE


def _agree(row: dict, fresh: dict) -> bool:
    """Whether the stored row says what the recomputation ``fresh`` found (status exactly, figures to :data:`_RTOL`)."""
    if row["status"] != fresh["status"] or row["error"] != fresh["error"]:
        return False
    for key, rtol in _RTOL.items():
        a, b = row[key], fresh[key]
        if (a is None) != (b is None) or (a is not None and not math.isclose(a, b, rel_tol=rtol, abs_tol=0.0)):
            return False
    return True


def _designed_fields(data: dict, controller: bytes) -> dict:
    """Status, J, ratio and wall_max of a controller.json, recomputed (the file verified; its problem the point's)."""
    from synth.synthesis.objective import score
    from synth.verify import verify

    content = json.loads(controller)
    problem = load_problem(data)
    if not isinstance(content, dict) or load_problem(content.get("problem")) != problem:
        raise ValueError("controller.json is not the design of this point's problem")
    v = verify(content)
    held = None if v.sampled is None else v.sampled.stable_wall_range
    fields = {"status": v.status, "objective": score(problem, v.design), "ratio": v.certificate.ratio.max_ratio}
    return {**fields, "wall_max": None if held is None else held[1], "error": ""}


def recheck(data: dict, digest: str, values, stored: tuple[bytes, bytes | None], run) -> tuple[dict | None, ...]:
    """Whether a point done before holds: ``(kept, fresh)``.

    ``kept`` is the stored outcome when its point.json is well formed, names this point
    (digest, values) and the SHA-256 of the controller.json beside it, and says what a
    recomputation finds: :func:`synth.verify.verify` of that controller.json for a design
    (with J from the design), the point run again (``run(data)``) for an infeasible one.
    Otherwise ``kept`` is None, and ``fresh`` is the outcome of the run when one was made
    (to be stored), else None. A corrupt or unreadable file is not an error: the point runs.
    """
    point_bytes, controller = stored
    fresh = None
    try:
        row = json.loads(point_bytes)
        if not _well_formed(row, digest, values) or controller is None:
            return None, None
        if hashlib.sha256(controller).hexdigest() != row["controller_sha256"]:
            return None, None
        if row["status"] == "infeasible":
            fresh = run(data)
            again = fresh["controller"]
            same = again is not None and hashlib.sha256(again).hexdigest() == row["controller_sha256"]
            return ({**_outcome_of(row), "kept": True} if same and _agree(row, fresh) else None), fresh
        kept = _agree(row, _designed_fields(data, controller))
    except Exception:  # noqa: BLE001 - a file that does not read back or verify is run again, never fatal
        return None, fresh
    return ({**_outcome_of(row), "kept": True} if kept else None), None


def _outcome_of(row: dict) -> dict:
    return {k: row[k] for k in ("status", "objective", "ratio", "wall_max", "seconds", "error")} | {"controller": None}


def _row(values, outcome: dict) -> Row:
    return Row(
        tuple(values),
        outcome["status"],
        outcome["objective"],
        outcome["ratio"],
        outcome["wall_max"],
        outcome["seconds"],
        outcome["error"],
    )


def _store(folder: Path, digest: str, values, outcome: dict) -> Row:
    row = _row(values, outcome)
    controller = outcome["controller"]
    if controller is not None:
        write_bytes_atomic(folder / "controller.json", controller)
    fields = {
        "digest": digest,
        "values": list(row.values),
        "status": row.status,
        "objective": row.objective,
        "ratio": row.ratio,
        "wall_max": row.wall_max,
        "seconds": row.seconds,
        "error": row.error,
        "controller_sha256": None if controller is None else hashlib.sha256(controller).hexdigest(),
    }
    write_text_atomic(folder / "point.json", json.dumps(fields, indent=1, allow_nan=False) + "\n")
    return row


def write_csv(path: Path, axes: tuple[Axis, ...], rows) -> Path:
    """``sweep.csv``: a header and the rows done, in grid order."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([a.key for a in axes] + list(COLUMNS))
    writer.writerows(r.cells() for r in rows if r is not None)
    return write_text_atomic(path, buf.getvalue())


def cores() -> int:
    """The CPU cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def worker_count(requested: int, points: int) -> tuple[int, str]:
    """``(workers, note)``: ``requested`` capped at the points and at :func:`cores`; the note says so when capped.

    A worker beyond the cores only competes for them (each point is one process's
    CPU-bound work), and one beyond the points has nothing to do but start.
    """
    if int(requested) < 1:
        raise ProblemError("--workers", f"is {requested}", "give at least 1 worker process")
    cap = max(1, min(int(requested), int(points), cores()))
    if cap >= requested:
        return int(requested), ""
    why = f"{points} point{'s' if points != 1 else ''}" if cap == points else f"{cores()} cores"
    return cap, f"--workers {requested} capped to {cap} ({why})"


def _ignore_sigint(worker=None) -> None:
    import signal

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


#: what a point imports at its first solve (the synthesis imports its heavy libraries where it needs them)
_WARM = ("scipy.linalg", "scipy.optimize", "scipy.signal", "threadpoolctl")
_WARM_BACKEND = {"ipopt": ("casadi",)}


def _warm(backend: str) -> None:
    """Import what the first point of ``backend`` would, so that it is not counted in that point's time."""
    import importlib

    for name in (*_WARM, *_WARM_BACKEND.get(backend, ())):
        try:
            importlib.import_module(name)
        except ImportError:  # the point that needs it says so in its row
            pass


def _worker_plugin(backend: str):
    """A worker plugin run by each worker process (a restarted one too) as it joins, before any point.

    It ignores SIGINT (every process of the terminal's process group gets the SIGINT of a Ctrl-C, and each
    worker would print its own traceback; the sweep's own process stops and closes the cluster) and imports
    the synthesis's libraries, off the worker's event loop, so that the workers are warm when the points start.
    """
    from distributed import WorkerPlugin  # heavy optional library

    class SweepWorker(WorkerPlugin):
        name = "synth-sweep-worker"

        async def setup(self, worker) -> None:
            import asyncio

            _ignore_sigint(worker)
            await asyncio.to_thread(_warm, backend)

    return SweepWorker()


#: dask settings of the local cluster, whose scheduler, nannies and client share the cores with the workers:
#: no statistical profiler in the workers (it samples the running point's stack every 10 ms, taking the GIL
#: from it), and event-loop health ticks and system monitors 50 and 10 times less often than dask's defaults
_LOCAL_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}


def _client(workers: int, scheduler: str | None, note, backend: str = "ipopt"):
    """A ``dask.distributed`` client and its worker count: to ``scheduler``, or to a new local cluster."""
    try:
        import dask  # heavy optional library
        from distributed import Client, LocalCluster
    except ImportError:
        raise ProblemError(
            "--workers", "dask.distributed is not installed", "pip install 'synth-impedance[dask]'"
        ) from None
    if scheduler is not None:
        return _remote(Client, scheduler, note)
    with dask.config.set(_LOCAL_CONFIG):  # read as the scheduler, nannies and client start; passed to each worker
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
            scheduler_kwargs={"allowed_failures": 0},
        )
        client = Client(cluster)
    try:
        client.register_plugin(_worker_plugin(backend))  # returns once every worker has run it
    except BaseException:  # Ctrl-C while the workers start too: no cluster left behind
        _close(client)
        raise
    return client, workers


def _remote(Client, scheduler: str, note):
    """A client of an existing scheduler with at least one worker, and its number of workers."""
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        fix = "give the address of a running dask scheduler, e.g. tcp://host:8786"
        raise ProblemError("--scheduler", f"cannot reach {scheduler!r} ({exc})", fix) from None
    try:
        client.wait_for_workers(1, timeout=30)
    except TimeoutError:
        client.close()
        fix = f"start one: dask worker {scheduler} --nthreads 1"
        raise ProblemError("--scheduler", f"{scheduler!r} has no worker", fix) from None
    threads = client.nthreads()
    many = sum(n > 1 for n in threads.values())
    if many and note is not None:
        note(
            f"{many} of the {len(threads)} workers of {scheduler} have more than one thread; each runs one point at "
            "a time (CasADi and IPOPT are not thread-safe): start them with dask worker --nthreads 1 to keep no "
            "thread idle"
        )
    return client, len(threads)


def _checked_base(problem: str | Path | dict, axes: tuple[Axis, ...]) -> dict:
    """The problem mapping a sweep starts from, its axes and the mapping checked (:class:`ProblemError` if not)."""
    if not axes or len({a.key for a in axes}) != len(axes):
        raise ProblemError("--set", "needs at least one key, each key once", _SPEC_FIX)
    check_size(axes)
    base = read_yaml(problem) if isinstance(problem, (str, Path)) else problem
    if not isinstance(base, dict):
        raise ProblemError(str(problem), "is not a mapping of problem keys", "give a problem file")
    if isinstance(problem, (str, Path)):
        base = _urdf_from(base, Path(problem).resolve().parent)
    load_problem(base)
    return base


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
    note=None,
    point=None,
) -> SweepResult:
    """Run one synthesis per grid point on Dask, writing what the module docstring lists.

    Parameters
    ----------
    problem : path or dict
        The problem file (or its mapping), before the swept keys are set.
    axes : tuple of Axis
        The swept keys (:func:`parse_axis`), at least one, each key once, at most
        :data:`synth.limits.MAX_SWEEP_POINTS` points in all.
    out : path
        Output folder; points already written there for the same problem and
        settings are kept, not run again, when :func:`recheck` proves them.
    workers : int
        Worker processes of the local cluster (ignored with ``scheduler``), capped
        at the points and the cores (:func:`worker_count`).
    scheduler : str, optional
        Address of an existing Dask scheduler whose workers have ``synth`` installed.
    starts, backend
        As for :func:`synth.synthesize`.
    time_limit : float, optional
        Seconds [s] for each point's search (:func:`synth.synthesize`'s ``time_limit``):
        a point that would run on is cut there, so one hard point cannot hold up the sweep.
    progress : callable, optional
        ``progress(done, total, note)`` after each point.
    note : callable, optional
        ``note(text)`` for what the user should know before the points run (a capped
        worker count, workers of several threads).
    point : callable, optional
        ``point(data, starts=, backend=, time_limit=) -> outcome``, run for each point
        on the workers (default :func:`run_point`); it must be importable or picklable there.

    Raises
    ------
    ProblemError
        A bad key or value, or a sweep beyond the limits, found before anything runs or is written.
    """
    axes = tuple(axes)
    base = _checked_base(problem, axes)
    points = grid(axes)
    problems = _validated(base, axes, points)
    out = Path(out)
    plan = _Plan(
        problems,
        points,
        [point_dir(out, i, len(points)) for i in range(len(points))],
        [_digest(d, starts, backend, time_limit) for d in problems],
    )
    stored = [_stored(f, h) for f, h in zip(plan.folders, plan.digests)]
    rows: list[Row | None] = [None] * len(points)
    csv_path = out / "sweep.csv"
    if progress is not None:
        found = sum(s is not None for s in stored)
        progress(0, len(points), f"{found} done before, to check" if found else "")
    settings = {"starts": starts, "backend": backend, "time_limit": time_limit, "point": point or run_point}
    try:
        where = {"workers": workers, "scheduler": scheduler, "progress": progress, "note": note}
        kept = _run_all(plan, stored, rows, settings, csv_path, axes, **where)
    finally:  # interrupted too: the rows done so far, in grid order
        write_csv(csv_path, axes, rows)
    png = plot(out / "sweep.png", axes, rows)
    return SweepResult(axes, tuple(rows), kept, csv_path, png)


@dataclass(frozen=True)
class _Plan:
    """Each point's problem mapping, grid values, folder and digest, in grid order."""

    problems: list
    points: list
    folders: list
    digests: list

    def item(self, i: int, stored) -> tuple:
        return (i, self.problems[i], str(self.folders[i]), self.digests[i], self.points[i], stored)


#: points of a task at most, and tasks a worker at least among the points left (see :func:`_batches`)
TASK_POINTS, TASKS_PER_WORKER = 4, 8


def _batches(todo: list[int], workers: int) -> list[list[int]]:
    """``todo`` cut into tasks, in order, each of the points left over ``TASKS_PER_WORKER`` x ``workers``.

    A task holds 1 to ``TASK_POINTS`` points. One task a point costs the client and the
    scheduler a round trip per point, which competes with the workers for the cores; tasks
    of a few points keep that small. The tasks shrink as the points left run out (the last
    ones are single points), so that no worker waits long at the end for another's last
    task, and a worker that dies loses the few points of its task only.
    """
    out, at = [], 0
    while at < len(todo):
        size = max(1, min(TASK_POINTS, (len(todo) - at) // (TASKS_PER_WORKER * max(1, workers))))
        out.append(todo[at : at + size])
        at += size
    return out


#: one point at a time in a worker process, whatever its threads: CasADi and IPOPT are not thread-safe
_POINT_LOCK = threading.Lock()


def run_points(
    items, *, starts: int = 3, backend: str = "ipopt", store: bool = False, time_limit: float | None = None, point=None
) -> list[tuple[int, dict]]:
    """Synthesise several points in one worker task: ``(index, outcome)`` per item, in order.

    ``items`` holds ``(index, data, folder, digest, values, stored)``, ``stored`` the bytes
    of a point done before (:func:`recheck`) or None. Each point holds the process's lock
    while it runs, so that a worker of several threads runs one point at a time. With
    ``store`` the worker writes each point's files itself (:func:`_store`: a worker of a
    local cluster sees the output folder) and returns its row without the controller
    bytes; otherwise the client writes them.
    """
    run = functools.partial(point or run_point, starts=starts, backend=backend, time_limit=time_limit)
    out = []
    for index, data, folder, digest, values, stored in items:
        with _POINT_LOCK:
            kept, outcome = recheck(data, digest, values, stored, run) if stored is not None else (None, None)
            outcome = kept or outcome or run(data)
        if store and not outcome.get("kept"):
            _store(Path(folder), digest, values, outcome)
            outcome = {**outcome, "controller": None, "stored": True}
        out.append((index, outcome))
    return out


def _run_all(plan: _Plan, stored, rows, settings, csv_path, axes, *, workers, scheduler, progress, note) -> int:
    """Run (or recheck) every point on a cluster; the rows in place; the number of points kept."""
    if scheduler is None:
        workers, capped = worker_count(workers, len(plan.points))
        if capped and note is not None:
            note(capped)
    client, slots = _client(workers, scheduler, note, settings["backend"])
    store = scheduler is None  # the local cluster's workers share this machine's files
    try:
        if progress is not None:
            progress(0, len(plan.points), f"{slots} worker{'s' if slots != 1 else ''} ready")
        return _collect(client, plan, stored, rows, settings, store, slots, _flusher(csv_path, axes, rows), progress)
    finally:
        _close(client)


def _close(client) -> None:
    cluster = client.cluster
    client.close()
    if cluster is not None:
        cluster.close()


def _collect(client, plan: _Plan, stored, rows, settings, store: bool, slots: int, flush, progress) -> int:
    """Submit the points in batches and collect them as they finish; then each lost point again, alone.

    A point lost with its worker runs again once every first run is done, one point at a
    time on the whole cluster: a worker of several threads runs other points beside it,
    and a point that kills its worker would take them down with it again.
    """
    from distributed import as_completed  # heavy optional library

    def submit(indices, attempt):
        items = [plan.item(i, stored[i]) for i in indices]
        key = f"synth-points-{plan.digests[indices[0]][:16]}-{indices[0]}-{len(indices)}-{attempt}"
        future = client.submit(run_points, items, store=store, pure=False, key=key, **settings)
        futures[future] = (indices, attempt)
        return future

    futures: dict = {}
    again: list[tuple[int, int]] = []  # (point, attempt) to run alone once the first runs are done
    pending = as_completed([submit(batch, 0) for batch in _batches(list(range(len(plan.points))), slots)])
    kept = 0
    for future in pending:
        indices, attempt = futures.pop(future)
        try:
            done = future.result()
        except Exception as exc:  # noqa: BLE001 - the worker died or was lost (a point's own failure is its row)
            error = f"{type(exc).__name__}: {exc}".splitlines()[0][:300]
            how = "its worker died" if type(exc).__name__ == "KilledWorker" else "it failed on its worker"
            retry = attempt < limits.POINT_RETRIES
            again += [(i, attempt + 1) for i in indices] if retry else []
            done = [] if retry else [(i, {"lost": f"{how} {attempt + 1} times running it ({error})"}) for i in indices]
        for i, outcome in done:
            kept += bool(outcome.get("kept"))
            rows[i] = _row_of(plan.folders[i], plan.digests[i], plan.points[i], outcome)
        if progress is not None and done:
            progress(sum(r is not None for r in rows), len(plan.points), "points")
        flush()
        if not futures and again:
            i, attempt = again.pop(0)
            pending.add(submit([i], attempt))
    return kept


def _flusher(csv_path: Path, axes, rows):
    """A function writing ``sweep.csv`` now and then while the points come in (every 2 s at most)."""
    last = time.monotonic()

    def flush() -> None:
        nonlocal last
        if time.monotonic() - last > 2.0:
            write_csv(csv_path, axes, rows)
            last = time.monotonic()

    return flush


def _row_of(folder: Path, digest: str, values, outcome: dict) -> Row:
    """The row of a finished point, its files written here unless the worker wrote them (or kept them)."""
    if "lost" in outcome:
        return Row(tuple(values), "error", None, None, None, 0.0, outcome["lost"])
    if outcome.get("stored") or outcome.get("kept"):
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
    fig.suptitle(
        "verified points"
        + ("" if len(axes) == 1 else "; grey: none")
        + ("" if len(axes) < 3 else f"; best over {', '.join(a.key for a in axes[2:])}")
    )
    x = np.array(axes[0].values)
    for ax, data, title in zip(panels, (j, wall), titles):
        if len(axes) == 1:
            ax.plot(x, data, "o-")
            if np.isfinite(data).any():  # a log axis of no value at all (nothing verified) cannot be drawn
                ax.set_yscale("log")
            ax.set_xscale("log" if axes[0].log else "linear")
            ax.set_xlabel(axes[0].key)
        else:
            # cells by index, labelled with the values: linear or log keys alike
            mesh = ax.imshow(np.log10(data), origin="lower", aspect="auto", interpolation="nearest")
            fig.colorbar(mesh, ax=ax, label="log10", format="%.4g")
            ax.set_facecolor("0.85")  # grey: no verified design
            for axis, set_ticks, set_labels, label in (
                (axes[1], ax.set_xticks, ax.set_xticklabels, ax.set_xlabel),
                (axes[0], ax.set_yticks, ax.set_yticklabels, ax.set_ylabel),
            ):
                ticks = np.unique(np.linspace(0, len(axis.values) - 1, min(8, len(axis.values))).round().astype(int))
                set_ticks(ticks)
                set_labels([f"{axis.values[t]:.3g}" for t in ticks])
                label(axis.key)
        ax.set_title(title)
        if len(axes) == 1:
            ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return write_bytes_atomic(path, png(fig, dpi=110))
