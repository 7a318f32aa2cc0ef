"""A section kind is one class in one registry: a kind added here, in this file alone, runs through every stage.

The kind is a first-order lead-lag parametrised by its corner frequencies,
``(s/w_zero + 1)/(s/w_pole + 1)`` with ``w_pole <= w_zero`` (a lag), registered with the
structure ``corner_lag``. The same filter as the built-in ``lag`` (``tau1 = 1/w_zero``,
``tau2 = 1/w_pole``), so its design is checked against the built-in one, an independent
parametrisation of the same optimum. It is accepted in a problem, designed by the IPOPT
backend, certified, written to controller.json, read back by the one reader, verified and
exported (the C code compiles); once removed from the registry, the problem reader and the
file reader each refuse it with one line.
"""

from __future__ import annotations

import json
import math
import shutil
import subprocess

import numpy as np
import pytest
import yaml
from conftest import assert_one_line_error, read_json, run_cli, seed_dict

from synth.problem.section_kinds import KINDS, STRUCTURES, DenominatorMap, SectionKind, register, unregister

GCC = shutil.which("gcc")
CFLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]


class CornerLeadLag(SectionKind):
    """``(s/w_zero + 1)/(s/w_pole + 1)``; variables ``(log w_zero, log w_pole)``, ``w_pole <= w_zero`` in a lag."""

    name, keys, quantities = "corner_lead_lag", ("w_zero", "w_pole"), ("frequency", "frequency")
    rank, ascending, ordered = 1, False, (1, 0)
    denominator = DenominatorMap((1,), (1,), ((-1.0,),), ((),), (0.0,))  # d = 1/w_pole: log w_pole = -log d

    @staticmethod
    def coefficients(v, exp):
        return ((exp(-v[0]), 1.0), (exp(-v[1]), 1.0))


@pytest.fixture()
def corner_kind():
    register(CornerLeadLag, structure="corner_lag")
    yield CornerLeadLag
    unregister(CornerLeadLag)


def _problem_file(tmp_path, structure: str, name: str):
    d = seed_dict()
    d["name"] = name
    d["filter"] = {"structure": structure, "sections": 1, "tau": {"min": 0.001, "max": 10.0}}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(d), encoding="utf-8")
    return path


def _run(tmp_path, structure: str, name: str):
    out = tmp_path / name
    code, stdout, stderr = run_cli("run", _problem_file(tmp_path, structure, name), "--out", out, "-q")
    assert code == 0, stdout + stderr
    return out


def test_a_registered_kind_is_designed_certified_written_read_verified_and_exported(tmp_path, corner_kind):
    from synth import load_controller

    out = _run(tmp_path, "corner_lag", "corner")
    data = read_json(out / "controller.json")
    assert data["status"] == "verified"
    assert data["filter"]["structure"] == "corner_lag" and data["problem"]["filter"]["structure"] == "corner_lag"
    (sec,) = data["filter"]["sections"]
    assert sec["type"] == "corner_lead_lag" and sec["w_pole"] <= sec["w_zero"]
    # the one reader rebuilds the design the file describes, by the kind's own formula
    cf = load_controller(out / "controller.json")
    ((num, den),) = cf.design.sections
    np.testing.assert_allclose(num, (1.0 / sec["w_zero"], 1.0), rtol=1e-15)
    np.testing.assert_allclose(den, (1.0 / sec["w_pole"], 1.0), rtol=1e-15)
    assert cf.design.params["sections"][0]["type"] == "corner_lead_lag"
    code, stdout, stderr = run_cli("verify", out / "controller.json")
    assert code == 0, stdout + stderr
    # the same optimum as the built-in lag, found through the other parametrisation; IPOPT stops at a relative
    # 1e-7 (acceptable_tol), so the two designs agree to well within 1e-5
    lag = read_json(_run(tmp_path, "lag", "lag") / "controller.json")
    (lag_sec,) = lag["filter"]["sections"]
    assert math.isclose(1.0 / sec["w_zero"], lag_sec["tau1"], rel_tol=1e-5)
    assert math.isclose(1.0 / sec["w_pole"], lag_sec["tau2"], rel_tol=1e-5)
    assert math.isclose(data["objective"]["value"], lag["objective"]["value"], rel_tol=1e-5)
    # exported: the runtime's sections of H(z) are in the C code, which compiles
    header = next(out.glob("*_controller.h"))
    assert f"_SECTIONS {len(data['discrete']['force_path']['sos'])}" in header.read_text(encoding="utf-8")
    if GCC is not None:
        source = next(out.glob("*_controller.c"))
        cmd = [GCC, *CFLAGS, "-c", "-o", str(tmp_path / "c.o"), str(source)]
        build = subprocess.run(cmd, capture_output=True, text=True)
        assert build.returncode == 0, build.stderr


def test_an_unknown_kind_is_one_line_in_the_problem_reader_and_in_the_file_reader(tmp_path, corner_kind):
    out = _run(tmp_path, "corner_lag", "corner")
    problem = _problem_file(tmp_path, "corner_lag", "again")
    unregister(CornerLeadLag)
    assert "corner_lag" not in STRUCTURES and "corner_lead_lag" not in KINDS
    code, stdout, stderr = run_cli("run", problem, "--out", tmp_path / "refused")
    assert code == 2 and stdout == ""
    assert_one_line_error(
        stderr,
        r"filter\.structure: Input should be 'lag', 'lead_lag', 'notch', 'rational' "
        r"or 'none' \(got 'corner_lag'\)",
    )
    assert not (tmp_path / "refused").exists()
    # the file's design, once its kind is gone: the section is refused (its problem too: check the design alone)
    data = read_json(out / "controller.json")
    data["problem"]["filter"]["structure"] = "lag"
    data["filter"]["structure"] = "lag"
    path = tmp_path / "controller.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    code, stdout, stderr = run_cli("verify", path)
    assert code == 2 and stdout == ""
    assert_one_line_error(
        stderr,
        r"filter\.sections\[0\] has unknown type 'corner_lead_lag'; "
        r"use first_order \(tau1, tau2\)",
    )
    data["filter"]["structure"] = "corner_lag"
    path.write_text(json.dumps(data), encoding="utf-8")
    code, _, stderr = run_cli("verify", path)
    assert code == 2
    assert_one_line_error(stderr, r"filter\.structure: unknown filter structure 'corner_lag'")


def test_the_cvxpy_block_of_a_registered_kind_maps_both_ways(corner_kind):
    """The kind's denominator map: ``d = 1/w_pole``, and a new ``d`` changes that section's denominator only."""
    from synth import load_problem
    from synth.synthesis.backends.scp_structure import blocks_of
    from synth.synthesis.layout import layout_of

    d = seed_dict()
    d["filter"] = {"structure": "corner_lag", "sections": 2}
    lay = layout_of(load_problem(d))
    lb, ub = lay.bounds()
    x = lb + np.random.default_rng(1).random(lb.size) * (ub - lb)
    for block in blocks_of(lay):
        coeffs = block.coeffs(x)
        den = lay.filt.numeric_sections(x[lay.n_servo :])[block.section][1]
        np.testing.assert_allclose(coeffs, [den[0]], rtol=1e-14)
        x2 = block.x_of(x, coeffs * 1.5)
        den2 = lay.filt.numeric_sections(x2[lay.n_servo :])[block.section][1]
        np.testing.assert_allclose(den2[0], 1.5 * den[0], rtol=1e-14)


def test_a_kind_without_a_cvxpy_block_is_refused_by_that_backend_with_one_line(tmp_path):
    class Plain(CornerLeadLag):
        name, denominator = "plain_lead_lag", None

    register(Plain, structure="plain_lag")
    try:
        problem = _problem_file(tmp_path, "plain_lag", "plain")
        code, stdout, stderr = run_cli("run", problem, "--backend", "cvxpy", "--out", tmp_path / "o")
    finally:
        unregister(Plain)
    assert code == 2, stdout + stderr
    assert_one_line_error(
        stderr,
        r"filter\.structure: has sections of kind plain_lead_lag, "
        r"which the cvxpy backend has no exact block for",
    )


def test_register_refuses_a_kind_that_does_not_fit():
    class Disagrees(CornerLeadLag):
        name = "disagrees"

        @classmethod
        def natural(cls, values):
            return ((values[0], 1.0), (values[1], 1.0))  # w_zero where 1/w_zero belongs

    class Improper(CornerLeadLag):
        name = "improper"

        @staticmethod
        def coefficients(v, exp):
            return ((exp(v[0]), 1.0, 1.0), (exp(v[1]), 1.0))

    class WrongBlock(CornerLeadLag):
        name, denominator = (
            "wrong_block",
            DenominatorMap((1,), (1,), ((1.0,),), ((),), (0.0,)),
        )  # d = w_pole: not 1/w_pole

    with pytest.raises(ValueError, match=r"natural\(\) does not give the coefficients"):
        register(Disagrees)
    with pytest.raises(ValueError, match=r"its denominator map gives coefficients"):
        register(WrongBlock)
    with pytest.raises(ValueError, match=r"must be proper"):
        register(Improper)
    with pytest.raises(ValueError, match=r"already called 'notch'"):
        register(type("Twin", (CornerLeadLag,), {"name": "notch"}))
    with pytest.raises(ValueError, match=r"structure 'lag' is taken"):
        register(type("Other", (CornerLeadLag,), {"name": "other"}), structure="lag")
    assert set(KINDS) == {"first_order", "notch", "second_order"}


@pytest.mark.parametrize("kind", ["first_order", "notch", "second_order"])
def test_the_built_in_kinds_pass_the_checks_a_registered_kind_must(kind):
    """Formulas that agree, a proper section with Q(0) = 1 and a denominator map that gives the denominator."""
    copy = type("Copy", (KINDS[kind],), {"name": f"copy_of_{kind}"})
    register(copy)
    unregister(copy)
