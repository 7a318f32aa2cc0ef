"""The law and admittance keys: what the stock law refuses, each with a one-line error naming the key."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from synth.errors import ProblemError
from synth.problem.spec import load_problem, read_yaml

ROOT = Path(__file__).resolve().parents[1]
STOCK = ROOT / "problems" / "stock-lab-rig.yaml"


def _stock(**changes):
    data = read_yaml(STOCK)
    data.update(changes)
    return data


@pytest.mark.parametrize(
    "changes, where, why",
    [
        ({"admittance": {"stiffness": 0}}, "admittance.stiffness", "D = 2 damping_ratio sqrt"),
        ({"admittance": {"stiffness": {"min": 0, "max": 10}}}, "admittance.stiffness", "no damping at all"),
        ({"admittance": {"mass": 1e-5}}, "admittance.mass", "at least 0.0001"),
        ({"admittance": {"filter_coefficient": 1.5}}, "admittance.filter_coefficient", "at most 1"),
        ({"admittance": {"filter_coefficient": 0}}, "admittance.filter_coefficient", "above 0"),
        ({"admittance": {"damping": 3}}, "admittance.damping", "unknown key"),
        ({"scheme": "force", "servo": None}, "scheme", "commands a position"),
        ({"servo": {"alpha": 20}}, "servo", "fixed position loop"),
        ({"servo": {"kp": {"min": 1e3, "max": 1e4}, "kd": 100}}, "servo", "fixed position loop"),
        ({"runtime": {"force_filter": {"coefficient": 0.1}}}, "runtime.force_filter", "filter_coefficient"),
        ({"law": "seed"}, "admittance", "law is seed"),
        ({"law": "stock"}, "law", "one of the listed values"),
    ],
)
def test_refused_with_the_key_and_why(changes, where, why):
    data = _stock(**changes)
    data = {k: v for k, v in data.items() if v is not None}
    with pytest.raises(ProblemError, match=why) as err:
        load_problem(data)
    assert str(err.value).startswith(where)


def test_defaults_are_the_parameter_definition_bounds():
    data = _stock()
    del data["admittance"]
    adm = load_problem(data).model_dump(mode="python")["admittance"]
    assert adm is None
    from synth.problem.admittance import Admittance

    a = Admittance()
    assert (a.mass.min, a.mass.max, a.stiffness.max, a.filter_coefficient.max) == (1e-4, 1e6, 1e8, 1.0)


def test_a_seed_problem_dumps_without_the_law_keys():
    data = load_problem(ROOT / "problems" / "lab-rig.yaml").model_dump(mode="json")
    assert "law" not in data and "admittance" not in data
    assert load_problem(STOCK).model_dump(mode="json")["law"] == "admittance_controller"


def test_cli_refuses_zero_stiffness_with_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_stock(admittance={"stiffness": 0})), encoding="utf-8")
    out = tmp_path / "out"
    run = subprocess.run(
        [sys.executable, "-m", "synth", "run", str(bad), "--out", str(out)], capture_output=True, text=True, cwd=ROOT
    )
    assert run.returncode == 2
    assert "Traceback" not in run.stderr and len(run.stderr.strip().splitlines()) == 1
    assert "admittance.stiffness" in run.stderr and not out.exists()
