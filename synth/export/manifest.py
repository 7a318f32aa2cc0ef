"""The manifest of an export set: which files belong to it, read safely, and which of them this synth wrote.

An *export set* is ``controller.json`` and the files written with it into one folder
(runtime files of :mod:`synth.export.targets`, and the report of ``synth run --report``).
``controller.json`` lists them in ``manifest.files`` with their SHA-256.

- :func:`member_bytes` reads a file of a set: a plain name, a regular file (no symlink,
  device, FIFO or folder), at most :data:`MAX_MEMBER_BYTES`;
- :func:`own_previous_files` names the files of the set already in a folder that a new
  set may remove: listed in its manifest (or, for a file without one, named for its
  problem), named as this synth names its files, holding what this synth writes (its
  marker, and the SHA-256 the manifest gives). A user's file (``README.md``, a file
  edited since) is never among them, whatever the manifest says.
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
from pathlib import Path

from synth.controller.file_bounds import read_bounded_json
from synth.errors import DesignError
from synth.export.targets import TARGETS, Target

__all__ = [
    "MAX_MEMBER_BYTES",
    "REPORT_NAME",
    "SetFileError",
    "sha256",
    "member_bytes",
    "manifest_names",
    "own_previous_files",
    "is_set_name",
    "target_of_name",
]

#: Largest file of a set [bytes]: the report's HTML with its figures inline is about 0.6 MB, a runtime file a few kB.
MAX_MEMBER_BYTES = 32 << 20
#: Names of the report files of ``synth run --report``.
REPORT_NAME = re.compile(r"report\.(html|md)|report-[a-z0-9_-]+\.png")
_IDENT = re.compile(r"[a-z][a-z0-9_]*")
_PNG = b"\x89PNG\r\n\x1a\n"


class SetFileError(DesignError):
    """A file of an export set that cannot be one (missing, a symlink, not a regular file, too large)."""


def sha256(data: bytes) -> str:
    """Hex SHA-256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def target_of_name(name: str) -> Target | None:
    """The registered target (:data:`synth.export.targets.TARGETS`) writing files called ``name``, or None."""
    for target in TARGETS.values():
        for suffix in target.suffixes:
            if name.endswith(suffix) and _IDENT.fullmatch(name[: -len(suffix)]):
                return target
    return None


def is_set_name(name: str) -> bool:
    """Whether ``name`` is one this synth gives the files of a set: a target's runtime file or a report file."""
    return isinstance(name, str) and (target_of_name(name) is not None or bool(REPORT_NAME.fullmatch(name)))


def _marker(name: str) -> bytes | None:
    target = target_of_name(name)
    if target is not None:
        return target.marker
    if name.endswith(".png"):
        return _PNG
    return b"synth report" if REPORT_NAME.fullmatch(name) else None


def member_bytes(folder: Path, name: str, *, max_bytes: int = MAX_MEMBER_BYTES) -> bytes:
    """The content of the set file ``folder/name``, refused unless it is a plain regular file within ``max_bytes``.

    The file is opened without following a symlink and checked on the open descriptor,
    so nothing can swap it between the check and the read.

    Raises
    ------
    SetFileError
        Naming the file and what is wrong.
    """
    if not isinstance(name, str) or not name or Path(name).name != name or name in (".", ".."):
        raise SetFileError(f"export set: {name!r} is not a plain file name; write the set again with synth export")
    path = folder / name
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise SetFileError(f"export set: {name} is listed in controller.json but missing") from None
    except OSError as exc:
        if os.path.islink(path):
            raise SetFileError(
                f"export set: {name} is a symbolic link, not a file of the set; write the set again with synth export"
            ) from None
        raise SetFileError(f"export set: {name} cannot be read ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise SetFileError(f"export set: {name} is not a regular file; write the set again with synth export")
        if st.st_size > max_bytes:
            raise SetFileError(
                f"export set: {name} is larger than {max_bytes} bytes, no file synth writes is; write the set again "
                "with synth export"
            )
        with os.fdopen(fd, "rb", closefd=False) as fh:
            data = fh.read(max_bytes + 1)
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise SetFileError(
            f"export set: {name} is larger than {max_bytes} bytes, no file synth writes is; write the set again with "
            "synth export"
        )
    return data


def manifest_names(manifest) -> list[tuple[str, str | None]]:
    """``(name, sha256)`` of each entry of a manifest as written (entries that are no object are left out)."""
    if not isinstance(manifest, dict) or not isinstance(manifest.get("files"), list):
        return []
    return [(e.get("name"), e.get("sha256")) for e in manifest["files"] if isinstance(e, dict)]


def _recognised(folder: Path, name: str, digest: str | None) -> bool:
    """Whether ``folder/name`` holds what this synth wrote: its marker, and ``digest`` when one is known."""
    try:
        data = member_bytes(folder, name)
    except SetFileError:
        return False
    marker = _marker(name)
    if marker is None or marker not in data[:512]:
        return False
    if digest is None:
        return marker != _PNG  # a figure without the manifest's SHA-256 is not recognisable
    return sha256(data) == digest


def own_previous_files(folder: str | Path, *, names_for=None) -> list[str]:
    """Names of the files of the set in ``folder`` that a new set written there may remove.

    Parameters
    ----------
    folder : path
    names_for : callable, optional
        ``names_for(problem_name) -> iterable of str``: the runtime file names of a problem,
        used for a ``controller.json`` without a manifest.

    Only files named as this synth names them (:func:`is_set_name`), regular, and holding
    this synth's marker (and the manifest's SHA-256 when it has one) are named.
    """
    folder = Path(folder)
    try:
        data = read_bounded_json(folder / "controller.json")
    except (DesignError, OSError, ValueError):
        return []
    if not isinstance(data, dict):
        return []
    man = data.get("manifest")
    if isinstance(man, dict):
        listed = manifest_names(man)
    else:
        name = (data.get("problem") or {}).get("name") if isinstance(data.get("problem"), dict) else None
        listed = [(n, None) for n in names_for(name)] if isinstance(name, str) and names_for is not None else []
    out: list[str] = []
    for name, digest in listed:
        if (
            isinstance(name, str)
            and name not in out
            and is_set_name(name)
            and _recognised(folder, name, digest if isinstance(digest, str) else None)
        ):
            out.append(name)
    return out
