"""The proof of a whole export set: every file rendered again from the design and compared byte for byte.

``synth verify`` proves the design of a ``controller.json`` (:func:`synth.verify.verify_file`)
and, with :func:`check_export_set`, the files beside it: each runtime file is rendered
again by its target (:mod:`synth.export.targets`, the writer's own code) from the
content the writer gives the design (:func:`synth.verify.recomputed_content`), and must
equal the file on disk byte for byte. A SHA-256 in the manifest is compared too, but
proves nothing by itself: whoever edits a file can rewrite its hash.

What the check refuses, one line each: a manifest entry listed twice, a listed file that
is missing, a symbolic link, anything but a regular file, a file over
:data:`synth.export.manifest.MAX_MEMBER_BYTES`, a file that is not what the writer gives,
a target listed without all of its files (or without the targets it requires), a
runtime file beside it that the manifest does not list, the temporary folder of an
interrupted write, and ``forced``/``stamp`` that do not say what the status gives. A
``controller.json`` without a manifest (removed, or ``null``) has its runtime files
beside it checked the same way; one with none of its files beside it (copied on its
own) is no mixed set. The report files of ``synth run --report`` are documents, not
runtime files: rendering them again takes about 20 s, so they are checked for their
SHA-256 and for the status they state.
"""

from __future__ import annotations

import re
from pathlib import Path

from synth.atomic import TMP_PREFIX
from synth.controller.file import load_controller
from synth.export.manifest import REPORT_NAME, SetFileError, manifest_names, member_bytes, sha256, target_of_name
from synth.export.targets import TARGETS, stamp_of
from synth.verify import recomputed_content

__all__ = ["check_export_set", "expected_manifest_flags"]


def expected_manifest_flags(data: dict, runtime_files: bool) -> dict:
    """``forced`` and ``stamp`` of the manifest of content ``data`` with (or without) runtime files."""
    flags: dict = {"forced": bool(runtime_files) and data.get("status") != "verified"}
    if runtime_files and stamp_of(data):
        flags["stamp"] = stamp_of(data)
    return flags


def _first_line_difference(got: bytes, want: bytes) -> str:
    a, b = got.split(b"\n"), want.split(b"\n")
    line = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
    return f"line {line + 1}"


def _entries(man, problems: list[str]) -> list[tuple[str, str | None]]:
    entries = manifest_names(man)
    if isinstance(man, dict) and isinstance(man.get("files"), list) and len(entries) != len(man["files"]):
        problems.append("export set: the manifest has an entry that is not an object with a name and a SHA-256")
    seen: dict[str, int] = {}
    for name, _ in entries:
        seen[name] = seen.get(name, 0) + 1
    problems += [
        f"export set: {n} is listed {k} times in the manifest; a set lists each file once"
        for n, k in seen.items()
        if k > 1
    ]
    return entries


def _beside(folder: Path, names: set[str]) -> tuple[list[str], list[str]]:
    """Runtime files in ``folder`` not among ``names``, and temporary folders of interrupted writes."""
    extra, tmp = [], []
    try:
        listing = sorted(folder.iterdir())
    except OSError:
        return extra, tmp
    for p in listing:
        if p.name.startswith(TMP_PREFIX):
            tmp.append(f"export set: {p.name} is the temporary folder of an interrupted write")
        elif target_of_name(p.name) is not None and p.name not in names:
            extra.append(p.name)
    return extra, tmp


def _report_problem(name: str, data: bytes, want: dict) -> str | None:
    if name.endswith(".png"):
        return None
    text = data.decode("utf-8", errors="replace")
    m = re.search(r"checked here: (?:'|&#x27;)([a-z]+)(?:'|&#x27;)", text)
    status = str(want.get("status"))
    if m is None or m.group(1) != status:
        return (
            f"export set: {name} does not state the status the design has ({status!r}); "
            "write the set again with synth run --report"
        )
    return None


def _rendered(want: dict, names: list[str], options: dict, problems: list[str]) -> dict[str, bytes]:
    """The files of the targets ``names`` belong to, rendered again; the targets listed incompletely are reported."""
    ident_names = set(names)
    targets = {t.name: t for n in names if (t := target_of_name(n)) is not None}
    for required in [r for t in list(targets.values()) for r in t.requires]:
        if required not in targets:
            problems.append(
                f"export set: the {', '.join(sorted(targets))} files need the {required} files beside them, which the "
                "set does not list"
            )
    out: dict[str, bytes] = {}
    for target in targets.values():
        try:
            files = target.render(want, **(options.get(target.name) or {}))
        except Exception as exc:  # cannot render this content, or an unknown option: not what the writer gives
            problems.append(
                f"export set: the {target.name} files cannot be rendered again ({exc}); write the set again with "
                "synth export"
            )
            continue
        missing = [n for n in files if n not in ident_names]
        if missing:
            problems.append(
                f"export set: the set lists {target.name} files but not {', '.join(missing)}; write the set again "
                "with synth export"
            )
        out.update(files)
    return out


def check_export_set(controller_json: str | Path, data: dict | None = None, want: dict | None = None) -> list[str]:
    """What in the folder of ``controller_json`` is not the export set its design gives (empty: whole and proven).

    Parameters
    ----------
    controller_json : path
        The ``controller.json`` whose folder is checked.
    data : dict, optional
        Its content as read (:func:`synth.controller.file.load_controller`); read when omitted.
    want : dict, optional
        The content the writer gives its design (:func:`synth.verify.recomputed_content`); computed when omitted.

    Returns
    -------
    list of str
        One line per problem, each naming the file.
    """
    folder = Path(controller_json).parent
    if data is None or want is None:
        cf = load_controller(controller_json if data is None else data)
        if cf.design is None:
            return []
        data, want = cf.data, recomputed_content(cf)
    problems: list[str] = []
    man = data.get("manifest")
    has_manifest = isinstance(man, dict)
    entries = _entries(man, problems) if has_manifest else []
    names = [n for n, _ in entries if isinstance(n, str)]
    extra, tmp = _beside(folder, set(names))
    if not has_manifest:
        names = [n for n in extra if n in _own_names(want)]
        extra = [n for n in extra if n not in names]
        entries = [(n, None) for n in names]
    present: dict[str, bytes] = {}
    missing: list[str] = []
    for name, digest in entries:
        if name in present or any(name in line for line in missing):
            continue  # each name once: a duplicate is reported by _entries
        try:
            present[name] = member_bytes(folder, name)
        except SetFileError as exc:
            (missing if "missing" in str(exc) else problems).append(str(exc))
            continue
        if digest is not None and sha256(present[name]) != digest:
            problems.append(f"export set: {name} is not the file written with controller.json (SHA-256 differs)")
    alone = not present and not extra and not problems
    if not alone:
        problems = missing + problems
        problems += _compare(want, names, present, man if has_manifest else {})
    problems += [f"export set: {n} is not part of the set controller.json lists" for n in extra] + tmp
    return problems


def _own_names(want: dict) -> set[str]:
    name = str((want.get("problem") or {}).get("name", ""))
    return {n for t in TARGETS.values() for n in t.file_names(name)}


def _compare(want: dict, names: list[str], present: dict[str, bytes], man: dict) -> list[str]:
    problems: list[str] = []
    runtime = [n for n in dict.fromkeys(names) if target_of_name(n) is not None]
    others = [n for n in dict.fromkeys(names) if n not in runtime]
    for name in others:
        if not REPORT_NAME.fullmatch(name):
            problems.append(
                f"export set: {name} is no file synth writes into a set; write the set again with synth export"
            )
        elif name in present and (p := _report_problem(name, present[name], want)):
            problems.append(p)
    if runtime:
        options = man.get("options") if isinstance(man.get("options"), dict) else {}
        rendered = _rendered(want, runtime, options, problems)
        for name in runtime:
            if name in present and name in rendered and present[name] != rendered[name]:
                problems.append(
                    f"export set: {name} is not the file the writer gives this design (differs from "
                    f"{_first_line_difference(present[name], rendered[name])});"
                    " it would run something that was not verified; write the set again with synth export"
                )
    if man:
        flags = expected_manifest_flags(want, bool(runtime))
        for key in ("forced", "stamp"):
            if man.get(key) != flags.get(key, False if key == "forced" else None):
                problems.append(f"export set: manifest.{key} is {man.get(key)!r}, the status gives {flags.get(key)!r}")
    return problems
