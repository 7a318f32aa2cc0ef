"""The package's structure: layers that import only downward, no import cycle, short functions.

The import graph is built from the source (every ``import`` statement, those inside
functions included), so an import moved into a function to dodge a cycle is still seen.
"""

from __future__ import annotations

import ast
import graphlib
from pathlib import Path

import pytest

SYNTH = Path(__file__).resolve().parents[1] / "synth"

#: module-name prefix -> layer; a module may import its own layer and the ones below.
#: The longest matching prefix decides.
LAYERS = {
    "synth.errors": 0,
    "synth.limits": 0,
    "synth.files": 0,
    "synth.atomic": 0,
    "synth.extras": 0,
    "synth.progress": 0,
    "synth.threads": 0,
    "synth.version": 0,
    "synth.plots": 0,
    "synth.problem": 1,
    "synth.model": 2,
    "synth.identify": 2,
    "synth.criteria": 3,
    "synth.verdict": 4,
    "synth.controller": 5,
    "synth.result": 6,
    "synth.synthesis": 7,
    "synth.verify": 8,
    "synth.export": 9,
    "synth.interop": 10,
    "synth.simulate": 10,
    "synth.seed": 11,
    "synth.report": 11,
    "synth.studies": 11,
    "synth.engine": 12,
    "synth.commands": 13,
    "synth.cli": 14,
    "synth": 15,
    "synth.__main__": 15,
}

#: functions allowed over the length limit: code templates only
LONG_ALLOWED: set[tuple[str, str]] = set()
MAX_FUNCTION_LINES = 80


def _modules(root: Path = SYNTH) -> dict[str, Path]:
    mods = {}
    for path in root.rglob("*.py"):
        parts = path.relative_to(root.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = path
    return mods


def _targets(module: str, path: Path, node: ast.AST, mods: dict[str, Path]) -> list[str]:
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    assert isinstance(node, ast.ImportFrom)
    if node.level:
        package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
        base = package[: len(package) - node.level + 1]
        source = ".".join(base + ([node.module] if node.module else []))
    else:
        source = node.module or ""
    return [f"{source}.{a.name}" if f"{source}.{a.name}" in mods else source for a in node.names]


def import_graph(root: Path = SYNTH) -> dict[str, set[str]]:
    """``module -> modules of the package at root it imports``, function-level imports included."""
    mods = _modules(root)
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for module, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                graph[module] |= {t for t in _targets(module, path, node, mods) if t in mods and t != module}
    return graph


def layer_of(module: str) -> int:
    best = max((p for p in LAYERS if module == p or module.startswith(p + ".")), key=len, default=None)
    if best is None:
        raise AssertionError(f"{module} is in no layer: add it to LAYERS in tests/test_layers.py")
    return LAYERS[best]


def test_the_graph_sees_function_level_and_relative_imports(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "low.py").write_text("def f():\n    from pkg.sub import high\n    return high\n")
    (pkg / "sub" / "high.py").write_text("from ..low import f\n")
    graph = import_graph(pkg)
    assert graph["pkg.low"] == {"pkg.sub.high"} and graph["pkg.sub.high"] == {"pkg.low"}
    with pytest.raises(graphlib.CycleError):
        tuple(graphlib.TopologicalSorter(graph).static_order())


def test_no_import_cycle():
    try:
        tuple(graphlib.TopologicalSorter(import_graph()).static_order())
    except graphlib.CycleError as e:
        pytest.fail(f"import cycle: {' -> '.join(e.args[1])}")


def test_imports_only_downward():
    upward = [
        f"{a} ({layer_of(a)}) -> {b} ({layer_of(b)})"
        for a, bs in import_graph().items()
        for b in bs
        if layer_of(b) > layer_of(a)
    ]
    assert not upward, "imports up a layer:\n" + "\n".join(sorted(upward))


def test_functions_are_short():
    long = []
    for path in SYNTH.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                where = (str(path.relative_to(SYNTH.parent)), node.name)
                if lines > MAX_FUNCTION_LINES and where not in LONG_ALLOWED:
                    long.append(f"{where[0]}:{node.lineno} {node.name} ({lines} lines)")
    assert not long, "functions longer than 80 lines:\n" + "\n".join(sorted(long))
