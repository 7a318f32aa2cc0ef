"""Files ``synth`` reads are regular files, refused otherwise before a byte is read.

A FIFO given as a problem or controller file would block the reader forever, a device
(``/dev/zero``) would never end and a folder cannot be parsed: :func:`read_regular` opens
without blocking, looks at what it opened and refuses anything but a regular file;
:func:`not_regular` says the same of a path another library opens (a URDF).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

__all__ = ["NotRegularFile", "not_regular", "read_regular"]


class NotRegularFile(OSError):
    """The path names something that is not a regular file; ``kind`` says what (e.g. ``"a FIFO (named pipe)"``)."""

    def __init__(self, path: str | Path, kind: str):
        self.kind = kind
        super().__init__(f"{path}: is {kind}, not a regular file")


def _kind(mode: int) -> str | None:
    if stat.S_ISREG(mode):
        return None
    kinds = (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    for test, name in kinds:
        if test(mode):
            return name
    return "not a regular file"


def not_regular(path: str | Path) -> str | None:
    """What ``path`` is when it exists and is not a regular file (links followed); None for a regular or missing one."""
    try:
        return _kind(os.stat(path).st_mode)
    except OSError:
        return None


def read_regular(path: str | Path, max_bytes: int) -> bytes:
    """At most ``max_bytes + 1`` bytes of the regular file ``path`` (one more than allowed tells a file too large).

    Raises
    ------
    FileNotFoundError
        No such file.
    NotRegularFile
        A folder, FIFO, device or socket: refused without reading (a FIFO is opened
        without blocking, so no writer is waited for).
    OSError
        Any other failure to read.
    """
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        kind = _kind(os.fstat(fd).st_mode)
        if kind is not None:
            raise NotRegularFile(path, kind)
        chunks, left = [], max_bytes + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)
