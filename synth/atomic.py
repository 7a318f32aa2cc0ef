"""Atomic file output: a file, or a set of files, is either its old content or its complete new content.

:func:`write_bytes_atomic` writes one file through a temporary file beside it and
``os.replace``. :func:`write_set_atomic` writes a set of files into a temporary
folder inside the target folder, then moves them into place and removes the
files of the earlier set that the new one does not write. SIGINT and SIGTERM
raise an exception while files are being written, so the temporary files are
removed, and are held back while the files are moved into place, so an
interrupted command never leaves part of a set beside part of another.
:func:`folder_lock` serialises the writers of one folder (an advisory ``flock`` on
the folder itself), so two commands writing sets into it never interleave.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
import threading
import time
from pathlib import Path

__all__ = [
    "write_text_atomic",
    "write_bytes_atomic",
    "write_set_atomic",
    "folder_lock",
    "Terminated",
    "TMP_PREFIX",
    "LOCK_WAIT",
]

#: Seconds :func:`folder_lock` waits for another writer of the folder before it refuses.
LOCK_WAIT = 120.0

#: Prefix of the temporary folders :func:`write_set_atomic` makes (hidden, in the target folder).
TMP_PREFIX = ".synth-set."


class Terminated(SystemExit):
    """Raised in place of SIGTERM's default action while files are written (exit status 143)."""

    def __init__(self):
        super().__init__(128 + signal.SIGTERM)


@contextlib.contextmanager
def _signals(state: dict):
    """SIGINT and SIGTERM as exceptions; while ``state["hold"]`` is true they wait until it is false."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, _frame):
        if state.get("hold"):
            state["pending"] = signum
            return
        raise KeyboardInterrupt if signum == signal.SIGINT else Terminated()

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    if state.get("pending") is not None:
        raise KeyboardInterrupt if state["pending"] == signal.SIGINT else Terminated()


@contextlib.contextmanager
def _held(state: dict):
    state["hold"] = True
    try:
        yield
    finally:
        state["hold"] = False
        pending = state.pop("pending", None)
        if pending is not None:
            raise KeyboardInterrupt if pending == signal.SIGINT else Terminated()


def _write_synced(path: Path, data: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _sync_folder(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _create_temp(path: Path) -> tuple[int, str]:
    """A new, exclusive temporary file beside ``path`` with the mode the umask gives (0644 under 022).

    ``tempfile.mkstemp`` would always give 0600; ``os.open`` with 0666 lets the kernel apply the umask.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0) | getattr(os, "O_NOFOLLOW", 0)
    for _ in range(100):
        tmp = str(path.parent / f".{path.name}.{os.urandom(6).hex()}.tmp")
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(
        f"{path.parent}: no free temporary name for {path.name}; remove stale .{path.name}.*.tmp files"
    )


@contextlib.contextmanager
def folder_lock(folder: str | Path, *, wait: float = LOCK_WAIT):
    """Hold an exclusive advisory lock on ``folder`` (created when missing) while the block runs.

    The lock is a ``flock`` on the folder's own descriptor: no lock file is left
    behind, and the kernel releases it when the process ends, however it ends.
    Another writer waits up to ``wait`` seconds [s].

    Raises
    ------
    OSError
        When ``folder`` is not a folder, or another writer holds it longer than ``wait``.
    """
    import fcntl

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        deadline = time.monotonic() + wait
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise BlockingIOError(
                        f"another synth has been writing into {folder} for {wait:g} s; "
                        "wait for it to end, or choose another --out folder"
                    ) from None
                time.sleep(0.02)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    state: dict = {}
    with _signals(state):
        tmp = None
        try:
            with _held(state):  # a signal between creating the file and noting its name would leave it
                fd, tmp = _create_temp(path)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            with _held(state):
                os.replace(tmp, path)
        except BaseException:
            if tmp is not None:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(tmp)
            raise
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically; see :func:`write_bytes_atomic`."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_set_atomic(folder: str | Path, files: dict[str, bytes], *, remove=(), last: str | None = None) -> list[Path]:
    """Write a set of files into ``folder`` as one unit.

    Parameters
    ----------
    folder : path
        Created when missing.
    files : dict of str to bytes
        File names (no folders) and their content.
    remove : iterable of str
        Names of an earlier set; those not in ``files`` are deleted in the same step.
    last : str, optional
        The name moved into place last (the file that lists the others).

    Returns
    -------
    list of Path
        The files written, in the order of ``files``.

    Raises
    ------
    OSError
        When any file cannot be written; the folder then holds the earlier set, untouched.
    """
    folder = Path(folder)
    for name in [*files, *remove]:
        if Path(name).name != name or name in ("", ".", ".."):
            raise ValueError(f"{name!r} is not a plain file name")
    folder.mkdir(parents=True, exist_ok=True)
    order = [n for n in files if n != last] + ([last] if last in files else [])
    state: dict = {}
    with _signals(state):
        tmp = None
        try:
            with _held(state):  # a signal between creating the folder and noting its name would leave it
                tmp = Path(tempfile.mkdtemp(prefix=TMP_PREFIX, dir=folder))
            for name in order:
                _write_synced(tmp / name, files[name])
            with _held(state):
                for name in remove:
                    if name not in files:
                        with contextlib.suppress(FileNotFoundError):
                            os.unlink(folder / name)
                for name in order:
                    os.replace(tmp / name, folder / name)
                _sync_folder(folder)
                tmp.rmdir()
        except BaseException:
            if tmp is not None:
                shutil.rmtree(tmp, ignore_errors=True)
            raise
    return [folder / n for n in files]
