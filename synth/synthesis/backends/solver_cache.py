"""The compiled IPOPT solver kept on disk, so that a new process skips building it.

Building the solver (the NLP and its exact derivatives, ``casadi.nlpsol``) is
paid once per NLP shape and process; CasADi serialises the built solver
(``Function.serialize``) and reads it back (``Function.deserialize``) as the same
function, evaluated by the same virtual machine, so a solver from the cache gives
the same iterates bit for bit as one built in the process. The backend stores its
MX solvers (the mapped point functions, whose Lagrangian's Hessian is summed from
the points'). They build in about as long as they read back: the seed's Fig. 3.13
problem 0.05 s either way (1.3 MB), its uncertain base (9 models) 0.17 s (4.2 MB);
a cold run pays 0.06-0.13 s more to write the entry. The point functions in SX
blocks (:class:`synth.synthesis.backends.ipopt._OverPoints`) build faster still
and read back 1.6-3.5x slower than they build (the seed problem: 0.10-0.13 s to
build, 0.30-0.36 s to read; its uncertain base 0.33-0.41 s against 0.50-0.53 s),
so the cache is off unless ``SYNTH_CACHE_DIR`` names a folder. The one SX graph
of the sampled wall constraint (one or two models), whose CasADi Hessian is some
10^5 instructions, is never stored: it reads back slower than it builds.

An entry is one file per NLP shape, ``ipopt-<digest>.casadi`` in :func:`cache_dir`:
a header line (JSON: the key, the SHA-256 of the payload, the payload's length and
the sizes the caller keeps beside the solver), then the serialised solver. The key
is the SHA-256 of the shape, the IPOPT options, the source of the modules that
build the NLP, and the versions of CasADi, NumPy, synth and Python. A file that
cannot be read, whose key is another, or whose payload does not match its
checksum is never deserialised: the solver is built again and the file
replaced. Files are written through a temporary file and an atomic rename
(:func:`synth.atomic.write_bytes_atomic`), so processes writing the same entry at
once leave one complete file.

A solver is stored only when it reads back faster than it builds. The process
that builds it times the build and one read of the serialised solver; when the
read is not faster (:func:`worth_storing`), the entry is the header alone, marked
``"stored": false`` with both times, and later processes build the solver without
reading anything back. So turning the cache on never makes a run slower than
with it off, on a machine where reading wins or loses. The cold run pays one read
more. On this package's machines every MX solver of the shipped problems read back
slower than it built (the seed's Fig. 3.13 problem: 0.13 s to build, 0.23-0.25 s to
read 6.2 MB; its uncertain base 0.30 s against 0.36 s; the lab rig 0.19 s against
0.44 s), and their entries are headers.

``SYNTH_CACHE_DIR`` names the folder and turns the cache on; unset, empty or
``off``, there is no cache.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

from synth.atomic import write_bytes_atomic
from synth.version import __version__

__all__ = ["cache_dir", "cached_solver", "entry_path", "solver_key", "worth_storing", "ENV"]

#: the environment variable naming the cache folder ("" or "off": no cache)
ENV = "SYNTH_CACHE_DIR"

_FORMAT = 1
#: the parts of the package whose source shapes the NLP (any change there is a new key)
_SOURCES = ("model", "criteria", "synthesis/backends", "problem")

_log = logging.getLogger(__name__)


def cache_dir() -> Path | None:
    """The cache folder: ``$SYNTH_CACHE_DIR``; None when it is unset, empty or ``off`` (the default: see the module docstring)."""
    env = os.environ.get(ENV)
    if env is None or env.strip() in ("", "off"):
        return None
    return Path(env).expanduser()


def _source_digest() -> str:
    """SHA-256 over the path and content of every module under :data:`_SOURCES`."""
    root = Path(__file__).resolve().parents[2]
    h = hashlib.sha256()
    for part in _SOURCES:
        for path in sorted((root / part).rglob("*.py")):
            h.update(path.relative_to(root).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def solver_key(shape: str, options: dict) -> str:
    """The key of a solver: SHA-256 of ``shape`` (its ``repr``), the IPOPT ``options``, the NLP's source and the versions."""
    import casadi
    import numpy

    parts = {
        "format": _FORMAT,
        "shape": shape,
        "options": sorted((str(k), repr(v)) for k, v in options.items()),
        "source": _source_digest(),
        "casadi": casadi.__version__,
        "numpy": numpy.__version__,
        "synth": __version__,
        "python": sys.version,
    }
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def entry_path(folder: Path, shape: str) -> Path:
    """The file of the solver of ``shape`` in ``folder`` (one per shape; its header holds the full key)."""
    return folder / f"ipopt-{hashlib.sha256(shape.encode()).hexdigest()[:24]}.casadi"


def _read(path: Path, key: str):
    """``(payload, sizes)`` of the entry at ``path`` when its header carries ``key`` and the payload its checksum; else None.

    An entry of a solver not worth storing gives ``(None, sizes)``: build it, read nothing back.
    """
    try:
        data = path.read_bytes()
    except OSError:
        return None
    head, sep, payload = data.partition(b"\n")
    try:
        meta = json.loads(head) if sep else None
    except ValueError:
        return None
    if not isinstance(meta, dict) or meta.get("key") != key or meta.get("size") != len(payload):
        return None
    if meta.get("stored") is False:
        return (None, meta.get("sizes", {})) if not payload else None
    if meta.get("sha256") != hashlib.sha256(payload).hexdigest():
        return None
    return payload, meta.get("sizes", {})


def _write(path: Path, key: str, payload: bytes, sizes: dict, times: dict | None = None) -> None:
    """Store ``payload``; with ``times`` (the solver is not worth storing) the header alone, with those times [s]."""
    if times is None:
        meta = {"key": key, "size": len(payload), "sha256": hashlib.sha256(payload).hexdigest(), "sizes": sizes}
        body = payload
    else:
        meta = {"key": key, "size": 0, "stored": False, "sizes": sizes, **times}
        body = b""
    try:
        write_bytes_atomic(path, json.dumps(meta, sort_keys=True).encode() + b"\n" + body)
    except OSError as exc:  # a read-only or full cache folder costs the next process a build, nothing more
        _log.debug("solver cache: %s not written (%s)", path, exc)


def worth_storing(build_seconds: float, read_seconds: float) -> bool:
    """Whether a solver that took ``build_seconds`` to build and ``read_seconds`` to read back [s] is kept: reading must be faster."""
    return read_seconds < build_seconds


def _discard(path: Path) -> None:
    if path.exists():
        _log.debug("solver cache: %s discarded (another key, or damaged)", path)
    with contextlib.suppress(OSError):
        path.unlink()


def cached_solver(shape: str, options: dict, build: Callable[[], tuple]) -> tuple:
    """``(solver, sizes)``: from the cache when its entry for ``shape`` and ``options`` is sound, else ``build()`` (then stored, or marked not worth storing).

    Parameters
    ----------
    shape : str
        What fixes the NLP, as text (the ``repr`` of the backend's shape).
    options : dict
        The solver's options (part of the key).
    build : callable
        Returns ``(solver, sizes)``: the ``casadi.Function`` and a dict of ints kept beside it.
    """
    folder = cache_dir()
    if folder is None:
        return build()
    import casadi as ca  # heavy optional library

    key = solver_key(shape, options)
    path = entry_path(folder, shape)
    entry = _read(path, key)
    if entry is not None and entry[0] is None:
        return build()[0], entry[1]
    if entry is not None:
        try:
            return ca.Function.deserialize(entry[0].decode("ascii")), entry[1]
        except (RuntimeError, UnicodeDecodeError) as exc:
            _log.debug("solver cache: %s discarded (%s)", path, exc)
    _discard(path)
    t0 = time.perf_counter()
    solver, sizes = build()
    built = time.perf_counter() - t0
    text = solver.serialize()
    t0 = time.perf_counter()
    ca.Function.deserialize(text)
    read = time.perf_counter() - t0
    keep = worth_storing(built, read)
    _write(path, key, text.encode("ascii"), sizes, None if keep else {"build_seconds": round(built, 4), "read_seconds": round(read, 4)})
    return solver, sizes
