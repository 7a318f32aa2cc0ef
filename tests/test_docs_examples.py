"""Every shell and Python example of the README and the documentation runs, in a temporary folder,
and writes nothing into the repository.

A page's fenced ``sh`` and ``python`` blocks run in order in one fresh folder (a later block may use
what an earlier one wrote), with ``synth`` and ``python`` being this tree's. A block right after the
line ``<!-- docs-test: skip -->`` is not run (installs, the test suite itself, runs of many minutes).
The README's blocks are in the default set; the documentation's pages run whole syntheses and
simulations and are in the slow set.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

SKIP = "<!-- docs-test: skip -->"
_FENCE = re.compile(r"^```(\w+)[^\n]*\n(.*?)^```\s*$", re.M | re.S)
#: pages whose examples are cheap enough for the default set [about 30 s each on a loaded 2-core machine]
FAST_PAGES = ("README.md",)


def blocks(text: str) -> list[tuple[str, str, bool]]:
    """(language, code, skipped) of every fenced block of a Markdown text, in order."""
    out = []
    for m in _FENCE.finditer(text):
        before = text[: m.start()].rstrip().splitlines()
        out.append((m.group(1), m.group(2), bool(before) and before[-1].strip() == SKIP))
    return out


def _pages() -> list[Path]:
    docs = [p for p in sorted((ROOT / "docs").rglob("*.md")) if "_build" not in p.parts]
    return [ROOT / "README.md", *docs]


def _runnable(page: Path) -> list[tuple[str, str]]:
    return [
        (lang, code)
        for lang, code, skipped in blocks(page.read_text(encoding="utf-8"))
        if lang in ("sh", "python") and not skipped
    ]


PAGES = [p for p in _pages() if _runnable(p)]


def _tracked_state() -> str | None:
    """``git status`` of the repository (None when it is not a git checkout)."""
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        return None
    proc = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    return proc.stdout if proc.returncode == 0 else None


def _environment(tmp_path: Path) -> dict:
    """PATH with ``synth`` and ``python`` of this tree first; figures without a display."""
    bin_dir = tmp_path / ".bin"
    bin_dir.mkdir()
    for name, command in (
        ("synth", f'exec "{sys.executable}" -m synth "$@"'),
        ("python", f'exec "{sys.executable}" "$@"'),
    ):
        path = bin_dir / name
        path.write_text(f"#!/bin/sh\n{command}\n")
        path.chmod(0o755)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}", MPLBACKEND="Agg")
    env["PYTHONPATH"] = f"{ROOT}{os.pathsep}{env['PYTHONPATH']}" if env.get("PYTHONPATH") else str(ROOT)
    env.pop("SYNTH_CACHE_DIR", None)
    return env


def _params():
    for page in PAGES:
        name = page.relative_to(ROOT).as_posix()
        marks = () if name in FAST_PAGES else (pytest.mark.slow,)
        yield pytest.param(page, id=name, marks=marks)


def test_blocks_are_found_and_skips_honoured():
    text = (
        "a\n"
        "\n"
        "```sh\n"
        "echo 1\n"
        "```\n"
        "\n"
        "<!-- docs-test: skip -->\n"
        "```sh\n"
        "exit 1\n"
        "```\n"
        "```python\n"
        "x = 1\n"
        "```\n"
        "```yaml\n"
        "k: v\n"
        "```\n"
    )
    assert blocks(text) == [
        ("sh", "echo 1\n", False),
        ("sh", "exit 1\n", True),
        ("python", "x = 1\n", False),
        ("yaml", "k: v\n", False),
    ]
    assert ROOT / "README.md" in PAGES, "the README has no runnable example"


@pytest.mark.parametrize("page", list(_params()))
def test_examples_of_the_page_run_in_a_temporary_folder(page, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    env = _environment(tmp_path)
    before = _tracked_state()
    for i, (lang, code) in enumerate(_runnable(page)):
        if lang == "sh":
            argv = ["bash", "-e", "-o", "pipefail", "-c", code]
        else:
            argv = [sys.executable, "-c", code]
        proc = subprocess.run(argv, cwd=work, env=env, capture_output=True, text=True, timeout=1800, check=False)
        assert proc.returncode == 0, (
            f"{page.name} block {i + 1} ({lang}) exited {proc.returncode}:\n{code}\n{proc.stderr[-3000:]}"
        )
    assert _tracked_state() == before, f"{page.name}: its examples changed tracked files of the repository"
    assert any(work.iterdir()), f"{page.name}: its examples wrote nothing in their folder"
