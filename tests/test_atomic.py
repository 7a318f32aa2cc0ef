"""Files ``synth`` writes get the mode the umask gives, and are written atomically."""

from __future__ import annotations

import os
import stat

import pytest

from synth.atomic import write_bytes_atomic, write_text_atomic


@pytest.fixture
def umask():
    """Set the process umask for one test and restore it afterwards."""
    old = os.umask(0o022)
    try:
        yield lambda value: os.umask(value)
    finally:
        os.umask(old)


@pytest.mark.parametrize(("mask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_mode_follows_umask(tmp_path, umask, mask, mode):
    umask(mask)
    new = write_text_atomic(tmp_path / "a.json", "{}\n")
    assert stat.S_IMODE(new.stat().st_mode) == mode
    # replacing an existing file: the new file's mode is the umask's too, and no temporary is left
    (tmp_path / "b.bin").write_bytes(b"old")
    os.chmod(tmp_path / "b.bin", 0o600 if mode != 0o600 else 0o644)
    out = write_bytes_atomic(tmp_path / "b.bin", b"new")
    assert out.read_bytes() == b"new"
    assert stat.S_IMODE(out.stat().st_mode) == mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.bin"]


def test_controller_file_readable_by_others_under_022(tmp_path, umask):
    from conftest import SEED

    import synth
    from synth.model.design import Design
    from synth.model.plant import plant_of

    umask(0o022)
    problem = synth.load_problem(SEED)
    hand = Design.from_alpha(plant_of(problem), 20.0, [(0.01, 0.1)])
    path = synth.analyze(problem, hand).to_json(tmp_path / "controller.json")
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


#: (module, function) that call a library's file writer on a scratch folder, not on a result
WRITES_NO_RESULT = {
    ("synth/identify/hammer.py", "_write_uff"),  # pyuff into a temporary folder; the bytes go atomically
}
#: calls that write a file in place
IN_PLACE = {"write_text", "write_bytes", "savefig", "savetxt", "to_csv", "write_sets", "dump"}


def test_every_file_synth_writes_goes_through_the_atomic_writers():
    """No module writes a result in place (``Path.write_text``, ``open(..., "w")``, ``savefig`` ...): a run stopped
    half way must never leave a half-written file. Found by reading the code, every module but ``synth.atomic``."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "synth"
    found = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).as_posix()
        if rel == "synth/atomic.py":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for func in [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]:
            if (rel, func.name) in WRITES_NO_RESULT:
                continue
            memory = {  # names bound to an io.StringIO() or io.BytesIO(): writing there writes no file
                t.id
                for n in ast.walk(func)
                if isinstance(n, ast.Assign) and isinstance(n.value, ast.Call)
                for t in n.targets
                if isinstance(t, ast.Name)
                and getattr(n.value.func, "attr", getattr(n.value.func, "id", "")) in ("StringIO", "BytesIO")
            }
            for node in ast.walk(func):
                if not isinstance(node, ast.Call):
                    continue
                name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
                mode = None
                if name == "open":
                    mode = node.args[1] if len(node.args) > 1 else None
                    mode = next((k.value for k in node.keywords if k.arg == "mode"), mode)
                writes = (
                    isinstance(mode, ast.Constant) and isinstance(mode.value, str) and set(mode.value) & set("wax+")
                )
                in_memory = any(isinstance(a, ast.Name) and a.id in memory for a in node.args)
                if (name in IN_PLACE or writes) and not in_memory:
                    found.append(f"{rel}:{node.lineno} {name} in {func.name}")
    assert not found, "files written in place: " + ", ".join(sorted(set(found)))
