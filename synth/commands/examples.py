"""``synth examples [copy NAME DIR]``: the shipped problems, listed or copied out to work on.

The problems ship in the package (``synth/examples/``, copied from the repository's
``problems/`` when the wheel is built); in a clone or an editable install they are read
from ``problems/`` itself. ``copy`` writes ``DIR/<file>.yaml`` atomically and never
overwrites a file unless ``--force``: the shipped files stay as they are, and a run of the
copy writes its results beside it, not into the repository.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from synth.commands.output import add_output_options, emit_json, result

__all__ = ["add_arguments", "examples_folder", "list_examples", "run"]

#: the folder of the shipped problems inside the installed package
_PACKAGED = Path(__file__).resolve().parents[1] / "examples"
#: the repository's own folder (a clone, or an editable install)
_REPOSITORY = Path(__file__).resolve().parents[2] / "problems"


def examples_folder() -> Path:
    """The folder holding the shipped problem files: the package's copy, else the repository's ``problems/``."""
    for folder in (_PACKAGED, _REPOSITORY):
        if folder.is_dir() and any(folder.glob("*.yaml")):
            return folder
    raise FileNotFoundError(
        "the shipped problems are not installed; reinstall "
        "synth-impedance (pip install --force-reinstall synth-impedance)"
    )


def _summary(path: Path) -> str:
    """The first sentence of the file's leading comment (empty if it has none)."""
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    text = " ".join(lines)
    end = text.find(". ")
    text = text if end < 0 else text[: end + 1]
    return text if len(text) <= 110 else text[:107].rstrip() + "..."


def list_examples() -> dict[str, Path]:
    """Name -> path of every shipped problem; a file in a sub-folder is named ``folder/stem`` (``rigs/table-4.1``)."""
    folder = examples_folder()
    found = {}
    for path in sorted(folder.rglob("*.yaml")):
        rel = path.relative_to(folder).with_suffix("")
        found[rel.as_posix()] = path
    return found


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "action",
        nargs="?",
        choices=("list", "copy"),
        default="list",
        help="list the shipped problems (default), or copy one",
    )
    p.add_argument("name", nargs="?", help="copy: the example's name as listed (e.g. seed-fig3-13)")
    p.add_argument("dir", nargs="?", help="copy: the folder to write it into (made if missing)")
    p.add_argument("--force", action="store_true", help="copy: overwrite a file of that name in DIR")
    add_output_options(p)


def run(args) -> int:
    from synth.errors import ProblemError

    shipped = list_examples()
    if args.action == "list":
        if args.name is not None:
            raise ProblemError(
                "examples",
                f"'list' takes no name (got {args.name!r})",
                "run 'synth examples' or 'synth examples copy NAME DIR'",
            )
        emit_json(args, {"examples": [{"name": n, "file": str(p), "summary": _summary(p)} for n, p in shipped.items()]})
        width = max(map(len, shipped))
        result(args, [f"{n:<{width}}  {_summary(p)}" for n, p in shipped.items()])
        return 0
    if args.name is None or args.dir is None:
        raise ProblemError(
            "examples copy",
            "needs NAME and DIR",
            "run 'synth examples copy seed-fig3-13 work' (names: 'synth examples')",
        )
    name = args.name[:-5] if args.name.endswith(".yaml") else args.name
    if name not in shipped:
        raise ProblemError("examples copy", f"no example named {args.name!r}", f"use one of: {', '.join(shipped)}")
    return _copy(args, shipped[name], Path(args.dir))


def _copy(args, source: Path, folder: Path) -> int:
    from synth.atomic import write_bytes_atomic

    target = folder / source.name
    if target.exists() and not args.force:
        print(f"synth: error: {target}: exists; choose another folder or give --force to overwrite it", file=sys.stderr)
        return 2
    try:
        folder.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(target, source.read_bytes())
    except OSError as exc:
        print(
            f"synth: error: {target}: cannot be written ({exc.strerror or exc}); choose a writable folder",
            file=sys.stderr,
        )
        return 2
    emit_json(args, {"example": source.stem, "files": [str(target)]})
    result(args, [f"wrote {target}"])
    return 0
