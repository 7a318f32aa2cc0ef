"""Sphinx extension of the synth documentation: pages generated from the code at build time.

- ``reference/problem.md``: every key of a problem file, walked from the pydantic model
  :class:`synth.problem.spec.Problem` (types, defaults, bounds, descriptions, the block's docstring);
- ``reference/cli.md``: every command and option, from the argparse parser of :mod:`synth.cli`;
- the index's tutorial list: every top-level page that is not one of the fixed ones, so that a new
  tutorial page ``docs/NAME.md`` is picked up without editing the index.

The generated pages are written into the source folder before reading (they are ``.gitignore``d).
"""

from __future__ import annotations

import argparse
import inspect
import re
import typing
from pathlib import Path

#: top-level pages with a fixed place in the index (everything else at the top level is a tutorial)
FIXED_PAGES = (
    "index",
    "quickstart",
    "seed-example",
    "sampled",
    "arm",
    "mujoco",
    "theory",
    "performance",
    "problem-limits",
    "criteria",
    "sections",
    "search",
    "robust-cost",
    "changelog",
)
#: the tutorials in reading order; other pages follow in alphabetical order
ORDERED_TUTORIALS = ("seed-example", "sampled", "stock", "ros2", "identify", "arm", "mujoco", "sweep", "exports")
TUTORIAL_MARK = "%TUTORIALS%"


def _md(text: str) -> str:
    """An RST-flavoured docstring as Markdown: ``code`` -> `code`, :role:`x` -> `x`."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text or "")
    return text.replace("``", "`")


def _cell(text: str) -> str:
    return _md(text).replace("|", "\\|").replace("\n", " ")


def _type_name(annotation) -> str:
    """A short, readable name of a field's type (models by their class name)."""
    from pydantic import BaseModel

    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        names = [_type_name(a) for a in args if a is not type(None)]
        return " or ".join(names) + (" or null" if type(None) in args else "")
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (tuple, list):
        inner = [a for a in args if a is not Ellipsis]
        return f"list of {_type_name(inner[0])}" if inner else "list"
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation.__name__
    if hasattr(annotation, "__members__"):  # an Enum
        return " | ".join(str(m.value) for m in annotation)
    return getattr(annotation, "__name__", str(annotation)).replace("typing.", "")


def _bounds(field) -> str:
    """The numeric and length bounds pydantic enforces on a field, e.g. ``> 0``, ``1 to 20000``."""
    found = {}

    def collect(meta):
        for m in meta:
            for name in ("gt", "ge", "lt", "le", "min_length", "max_length"):
                value = getattr(m, name, None)
                if value is not None:
                    found[name] = value
            collect(getattr(m, "metadata", ()))

    collect(field.metadata)
    annotation = field.annotation
    for arg in typing.get_args(annotation):
        if typing.get_origin(arg) is typing.Annotated:
            collect(typing.get_args(arg)[1:])
            for inner in typing.get_args(arg)[1:]:
                collect(getattr(inner, "metadata", ()))
    if typing.get_origin(annotation) is typing.Annotated:
        collect(typing.get_args(annotation)[1:])
    parts = []
    for name, sign in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
        if name in found:
            parts.append(f"{sign} {found[name]:g}" if isinstance(found[name], float) else f"{sign} {found[name]}")
    if "min_length" in found or "max_length" in found:
        lo, hi = found.get("min_length"), found.get("max_length")
        parts.append(f"at least {lo} entries" if hi is None else f"{lo or 0} to {hi} entries")
    return ", ".join(parts)


def _models_of(annotation):
    from pydantic import BaseModel

    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        yield annotation
    for arg in typing.get_args(annotation):
        yield from _models_of(arg)


def _default(field) -> str:
    from pydantic import BaseModel
    from pydantic_core import PydanticUndefined

    if field.is_required():
        return "required"
    value = field.default
    if value is PydanticUndefined:
        return ""
    if isinstance(value, BaseModel):
        return "see below"
    if hasattr(value, "value"):
        value = value.value
    return "null" if value is None else f"`{value!r}`"


def problem_reference() -> str:
    """The problem-file reference page, from the pydantic model (MyST Markdown)."""
    from synth.problem.spec import Problem

    out = [
        "# Problem file reference",
        "",
        "Generated from the schema (`synth.problem.spec.Problem`) when the documentation is built.",
        "Every key, its type, default and the bounds the schema enforces; units are SI, frequencies",
        "in rad/s. A problem file is read strictly and every value is bounded further by",
        "`synth.problem.limits` (see [Problem limits](../problem-limits.md)). An unknown key, a missing",
        "required key or a value out of bounds is refused with one line naming its key path (exit status 2).",
        "",
    ]
    seen: set[type] = set()
    queue: list[tuple[str, type]] = [("(top level)", Problem)]
    while queue:
        path, model = queue.pop(0)
        if model in seen:
            out += [f"## `{path}`", "", f"The same keys as `{model.__name__}` above.", ""]
            continue
        seen.add(model)
        out += [f"## `{path}`" if path != "(top level)" else "## The top level", ""]
        doc = _md(inspect.cleandoc(model.__doc__ or ""))
        if doc:
            out += [doc, ""]
        out += [
            f"Model: `{model.__module__}.{model.__name__}`.",
            "",
            "| key | type | default | bounds | meaning |",
            "|---|---|---|---|---|",
        ]
        for name, field in model.model_fields.items():
            out.append(
                f"| `{name}` | {_cell(_type_name(field.annotation))} | {_cell(_default(field))} | "
                f"{_cell(_bounds(field))} | {_cell(field.description or '')} |"
            )
            for sub in _models_of(field.annotation):
                queue.append((name if path == "(top level)" else f"{path}.{name}", sub))
        out.append("")
    return "\n".join(out)


def _option_row(action: argparse.Action) -> str:
    names = ", ".join(f"`{o}`" for o in action.option_strings) or f"`{action.metavar or action.dest}`"
    if action.nargs == 0:
        value = ""
    else:
        value = f"`{action.metavar or action.dest.upper()}`" if action.option_strings else ""
        if action.choices:
            value = " \\| ".join(f"`{c}`" for c in action.choices)
    default = "" if action.default in (None, False, argparse.SUPPRESS) or action.nargs == 0 else f"`{action.default}`"
    return f"| {names} | {value} | {default} | {_cell(action.help or '')} |"


def cli_reference() -> str:
    """The command-line reference page, from the parser of :func:`synth.cli.build_parser` (MyST Markdown)."""
    from synth.cli import COMMANDS, build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    out = [
        "# Command-line reference",
        "",
        "Generated from the parser (`synth.cli.build_parser`) when the documentation is built.",
        "Exit status of every command: 0 success (a design verified), 2 bad input or a file that",
        "cannot be written (one line on standard error, nothing written), 3 infeasible, not verified",
        "or a numerical failure (with a diagnosis), 1 an internal error, 130 interrupted.",
        "Results go to standard output; warnings, progress and errors to standard error.",
        "",
        "| command | what it does |",
        "|---|---|",
        *(f"| [`synth {name}`](#synth-{name}) | {_cell(help_)} |" for name, help_ in COMMANDS.items()),
        "",
    ]
    for name, p in sub.choices.items():
        p.prog = f"synth {name}"
        out += [
            f"(synth-{name})=",
            f"## `synth {name}`",
            "",
            _md(p.description or ""),
            "",
            "```text",
            p.format_usage().strip(),
            "```",
            "",
        ]
        out += ["| option | value | default | meaning |", "|---|---|---|---|"]
        out += [_option_row(a) for a in p._actions if not isinstance(a, argparse._HelpAction)]
        out.append("")
    return "\n".join(out)


def _write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def _generate(app) -> None:
    src = Path(app.srcdir)
    _write_if_changed(src / "reference" / "problem.md", problem_reference())
    _write_if_changed(src / "reference" / "cli.md", cli_reference())


def tutorial_pages(src: Path) -> list[str]:
    """The tutorial pages present: those of :data:`ORDERED_TUTORIALS` in order, then any other top-level page."""
    present = {p.stem for p in src.glob("*.md")}
    ordered = [name for name in ORDERED_TUTORIALS if name in present]
    others = sorted(present - set(FIXED_PAGES) - set(ordered))
    return ordered + others


def _index_tutorials(app, docname, source) -> None:
    if docname == "index" and TUTORIAL_MARK in source[0]:
        source[0] = source[0].replace(TUTORIAL_MARK, "\n".join(tutorial_pages(Path(app.srcdir))))


def setup(app):
    app.connect("builder-inited", _generate)
    app.connect("source-read", _index_tutorials)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
