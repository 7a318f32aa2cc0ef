"""Optional dependencies: the default install runs ``synth run``; a missing extra is a one-line error naming the fix.

A missing module is simulated in a fresh interpreter by a ``sys.meta_path`` finder
that refuses to import it, as an environment without that package would.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from conftest import ROOT, SEED

from synth.extras import DISTRIBUTION, EXTRAS, missing_extra

_RUNNER = """
import sys
blocked = set(sys.argv[1].split(","))

class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in blocked:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, Blocker())
from synth.cli import main
sys.exit(main(sys.argv[2:]))
"""


def _synth_without(modules, *args, cwd):
    return subprocess.run(
        [sys.executable, "-c", _RUNNER, ",".join(modules), *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_cvxpy_backend_without_cvxpy_names_the_extra(tmp_path):
    out = tmp_path / "out"
    proc = _synth_without(["cvxpy"], "run", SEED, "--backend", "cvxpy", "--out", out, "--quiet", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == [
        f"synth: error: cvxpy is not installed; install the extra that provides it: pip install '{DISTRIBUTION}[cvxpy]'"
    ]
    assert "Traceback" not in proc.stderr
    assert not out.exists() or not any(out.iterdir())


def test_default_install_runs_without_any_extra_but_plots(tmp_path):
    # matplotlib stays: python-control, a core dependency, imports it
    blocked = sorted(m for m, extra in EXTRAS.items() if extra != "plots")
    out = tmp_path / "out"
    proc = _synth_without(blocked, "run", SEED, "--out", out, "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["status"] == "verified"
    assert (out / "controller.json").is_file()


def test_report_without_matplotlib_names_plots(tmp_path):
    out = tmp_path / "out"
    run = _synth_without([], "run", SEED, "--out", out, "--quiet", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    before = sorted(p.name for p in out.iterdir())
    proc = _synth_without(["matplotlib"], "report", out / "controller.json", cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "synth: error: matplotlib is not installed; install the extra "
        f"that provides it: pip install '{DISTRIBUTION}[plots]'"
    ]
    assert sorted(p.name for p in out.iterdir()) == before


@pytest.mark.parametrize(("module", "extra"), sorted(EXTRAS.items()))
def test_message_per_module(module, extra):
    exc = ModuleNotFoundError(f"No module named '{module}.sub'", name=f"{module}.sub")
    assert missing_extra(exc).endswith(f"pip install '{DISTRIBUTION}[{extra}]'")


def test_other_import_errors_are_not_disguised():
    assert missing_extra(ModuleNotFoundError("No module named 'casadi'", name="casadi")) is None
    assert missing_extra(ImportError("cannot import name 'x' from 'synth'")) is None


def test_every_extra_is_declared_and_test_installs_all():
    import re

    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    declared = set(
        re.findall(r"^(\w+) = \[", text.split("[project.optional-dependencies]")[1].split("\n[")[0], re.MULTILINE)
    )
    assert set(EXTRAS.values()) | {"all", "test"} <= declared
    assert f'"{DISTRIBUTION}[all]"' in text
    assert f'name = "{DISTRIBUTION}"' in text
