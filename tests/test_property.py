"""Property-based test: generated problem files, valid and broken, with physical
parameters over decades, run through ``synth run`` in-process.

Every run ends in exactly one of:
- exit 2, a one-line message on stderr, nothing written (every broken file ends here);
- exit 3, a controller.json whose status is infeasible/unverified with a non-empty diagnosis;
- exit 0, a verified design that passes the test's own dense re-check (10x denser grid,
  (3.55) ratio < 1, stable poles, no crossing of the negative real axis).
No exception may escape.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import pytest
import yaml
from conftest import PROBLEMS, assert_one_line_error, dense_recheck, design_from_json, read_json, run_cli
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from synth import load_problem
from synth.problem.spec import read_yaml


def decade(lo: float, hi: float):
    """A number log-uniformly between lo and hi."""
    return st.floats(math.log10(lo), math.log10(hi), allow_nan=False, allow_infinity=False).map(
        lambda x: float(f"{10.0**x:.6g}")
    )


@st.composite
def valid_problems(draw) -> dict:
    scheme = draw(st.sampled_from(["position", "force"]))
    # "general" draws every parameter over its decades; "damped" keeps the base modes heavier than
    # the arm and well damped, where a robust filter usually exists, so verified designs get tested too
    regime = draw(st.sampled_from(["damped", "general", "damped"]))
    m = draw(decade(1e-2, 1e3))
    md = draw(decade(1e-2, 1e3))
    kd = draw(decade(1e1, 1e7) if regime == "general" else decade(1e1, 1e4))
    zeta_d = draw(decade(1e-3, 1.0))
    scenarios = []
    for _ in range(draw(st.integers(1, 2))):
        modes = []
        for _ in range(draw(st.integers(1, 2))):
            if regime == "general":
                mb, kb, zb = draw(decade(1e-2, 1e3)), draw(decade(1e1, 1e7)), draw(decade(1e-3, 1.0))
            else:
                # static compliance well below the desired one (the ratio tends to gamma k_d / k_b as w -> 0)
                mb, kb, zb = (
                    float(f"{m * 10 ** draw(st.floats(0.0, 2.0)):.6g}"),
                    float(f"{kd * 10 ** draw(st.floats(1.5, 3.0)):.6g}"),
                    draw(decade(0.2, 1.0)),
                )
            modes.append({"mass": mb, "damping": float(f"{2 * zb * math.sqrt(kb * mb):.6g}"), "stiffness": kb})
        scenarios.append({"modes": modes})
    w_min = draw(decade(1e-2, 1e2))
    span = draw(st.floats(1.5, 5.0))
    w_max = float(f"{w_min * 10**span:.6g}")
    a, b = sorted(draw(st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0))))
    b = max(b, a + 0.05)
    band = [float(f"{w_min * 10 ** (a * span * 0.98):.6g}"), float(f"{w_min * 10 ** (min(b, 1.0) * span * 0.98):.6g}")]
    tau_min = draw(decade(1e-4, 1e-2))
    structure = draw(
        st.sampled_from(["lag", "lag", "lead_lag", "none"] if regime == "general" else ["lag", "lead_lag"])
    )
    problem = {
        "name": draw(st.sampled_from(["gen", "gen problem", "../odd/name", "g-1"])),
        "scheme": scheme,
        "manipulator": {"mass": m},
        "desired": {"mass": md, "damping": float(f"{2 * zeta_d * math.sqrt(kd * md):.6g}"), "stiffness": kd},
        "base": {
            "scenarios": scenarios,
            "uncertainty_factor": draw(st.sampled_from([1.0, 1.0, 1.5, 3.0] if regime == "general" else [1.0])),
        },
        "filter": {
            "structure": structure,
            "sections": draw(st.integers(1, 2)),
            "tau": {"min": tau_min, "max": float(f"{tau_min * 10 ** draw(st.floats(1.0, 4.0)):.6g}")},
        },
        "grid": {"w_min": w_min, "w_max": w_max, "points": draw(st.integers(200, 600))},
        "objective": {"band": band},
    }
    if scheme == "position":
        form = draw(
            st.sampled_from(["fixed", "range", "range", "gains"] if regime == "general" else ["fixed", "range"])
        )
        lo = draw(decade(1.0, 3e2))
        if form == "fixed":
            problem["servo"] = {"alpha": lo}
        elif form == "range":
            problem["servo"] = {"alpha": {"min": lo, "max": float(f"{lo * 10 ** draw(st.floats(0.0, 1.5)):.6g}")}}
        else:
            problem["servo"] = {"kp": draw(decade(1.0, 1e8)), "kd": draw(decade(1e-1, 1e6))}
    return problem


# ---- breaking mutations: each one always makes the problem invalid ------------------------------


def _mappings(p: dict) -> list[dict]:
    out = [p, p["manipulator"], p["desired"], p["base"], p["grid"], p["objective"], p["filter"], p["filter"]["tau"]]
    out += [mo for sc in p["base"]["scenarios"] for mo in sc["modes"]]
    if "servo" in p:
        out.append(p["servo"])
    return out


def _positives(p: dict) -> list[tuple[dict, str]]:
    out = [
        (p["manipulator"], "mass"),
        (p["desired"], "mass"),
        (p["desired"], "damping"),
        (p["desired"], "stiffness"),
        (p["grid"], "w_min"),
        (p["filter"]["tau"], "min"),
    ]
    out += [(mo, k) for sc in p["base"]["scenarios"] for mo in sc["modes"] for k in ("mass", "stiffness")]
    return out


def _required(p: dict) -> list[tuple[dict, str]]:
    out = [(p, k) for k in ("name", "scheme", "manipulator", "desired", "base", "grid", "objective")]
    out += [
        (p["manipulator"], "mass"),
        (p["grid"], "w_min"),
        (p["grid"], "w_max"),
        (p["objective"], "band"),
        (p["base"], "scenarios"),
    ]
    out += [(p["desired"], k) for k in ("mass", "damping", "stiffness")]
    out += [(mo, k) for sc in p["base"]["scenarios"] for mo in sc["modes"] for k in ("mass", "damping", "stiffness")]
    return out


@st.composite
def broken_problems(draw) -> tuple[str, object]:
    """(kind, problem dict or raw file text)."""
    p = draw(valid_problems())
    kind = draw(
        st.sampled_from(
            [
                "unknown",
                "missing",
                "nonpositive",
                "min_above_max",
                "band_outside",
                "servo_toggle",
                "wrong_type",
                "not_yaml",
                "not_mapping",
            ]
        )
    )
    if kind == "unknown":
        target = draw(st.sampled_from(_mappings(p)))
        target[draw(st.sampled_from(["bogus", "Mass", "stifness", "w_mn", "typo_key"]))] = 1.0
    elif kind == "missing":
        d, k = draw(st.sampled_from(_required(p)))
        del d[k]
    elif kind == "nonpositive":
        d, k = draw(st.sampled_from(_positives(p)))
        d[k] = draw(st.sampled_from([0, 0.0, -1.0, -1e3, "-1e-3"]))
    elif kind == "min_above_max":
        which = draw(st.sampled_from(["tau", "grid", "band"] + (["alpha"] if "alpha" in p.get("servo", {}) else [])))
        if which == "tau":
            t = p["filter"]["tau"]
            t["min"], t["max"] = t["max"], t["min"]
        elif which == "grid":
            g = p["grid"]
            g["w_min"], g["w_max"] = g["w_max"], g["w_min"]
        elif which == "band":
            p["objective"]["band"] = p["objective"]["band"][::-1]
        else:
            a = p["servo"]["alpha"]
            lo = a if not isinstance(a, dict) else a["min"]
            p["servo"]["alpha"] = {"min": lo * 2.0, "max": lo}
    elif kind == "band_outside":
        lo, hi = p["objective"]["band"]
        if draw(st.booleans()):
            p["objective"]["band"] = [p["grid"]["w_min"] / draw(st.sampled_from([1.5, 10.0, 1e3])), hi]
        else:
            p["objective"]["band"] = [lo, p["grid"]["w_max"] * draw(st.sampled_from([1.5, 10.0, 1e3]))]
    elif kind == "servo_toggle":
        if p["scheme"] == "force":
            p["servo"] = {"alpha": 20.0}
        else:
            del p["servo"]
    elif kind == "wrong_type":
        d, k = draw(
            st.sampled_from(
                _positives(p) + [(p, "manipulator"), (p["base"], "scenarios"), (p["grid"], "points"), (p, "scheme")]
            )
        )
        d[k] = draw(st.sampled_from(["abc", [1.0, 2.0], {"x": 1.0}, True, None]))
    elif kind == "not_yaml":
        text = yaml.safe_dump(p, sort_keys=False)
        cut = draw(st.integers(0, max(0, len(text) - 1)))
        return kind, text[:cut] + "\n: [unclosed {\n"
    else:
        return kind, yaml.safe_dump(draw(st.sampled_from([[p], ["a", "b"], 3.5, "just text"])))
    return kind, p


def _text(problem, as_json: bool) -> str:
    if isinstance(problem, str):
        return problem
    # JSON is YAML too, and writes exponents such as 1e-05 that YAML 1.1 loaders read as text
    return json.dumps(problem) if as_json else yaml.safe_dump(problem, sort_keys=False)


def _check_run(text: str, expect_bad: bool) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "problem.yaml"
        path.write_text(text, encoding="utf-8")
        out = Path(tmp) / "out"
        code, stdout, stderr = run_cli("run", path, "--out", out)
        assert "Traceback" not in stderr
        if expect_bad:
            assert code == 2, (code, stderr, text)
        if code == 2:
            assert_one_line_error(stderr)
            assert stdout == ""
            assert not out.exists() or not any(out.iterdir())
            return code
        data = read_json(out / "controller.json")
        problem = load_problem(path)
        assert load_problem(data["problem"]) == problem
        if code == 3:
            assert data["status"] in ("infeasible", "unverified")
            assert data["diagnosis"] and all(line.strip() for line in data["diagnosis"])
            assert "diagnosis: " in stdout
            return code
        assert code == 0, (code, stderr)
        assert data["status"] == "verified" and data["diagnosis"] == []
        design = design_from_json(data)
        dense_recheck(problem, design, factor=10)
        assert data["robustness"]["max_ratio"] < 1.0 and data["nyquist"] == []
        f = problem.filter
        for sec in data["filter"]["sections"]:
            for tau in (sec["tau1"], sec["tau2"]):
                assert f.tau.min * (1 - 1e-12) <= tau <= f.tau.max * (1 + 1e-12)
            if f.structure == "lag":
                assert sec["tau1"] <= sec["tau2"] * (1 + 1e-12)
        if problem.scheme == "position" and problem.servo.alpha is not None:
            a = data["servo"]["alpha"]
            assert problem.servo.alpha.min * (1 - 1e-12) <= a <= problem.servo.alpha.max * (1 + 1e-12)
        return code


SETTINGS = settings(
    max_examples=25,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


def _shipped(name: str) -> dict:
    return read_yaml((PROBLEMS / name))


@pytest.mark.slow
@SETTINGS
@given(problem=valid_problems(), as_json=st.booleans())
@example(problem=_shipped("seed-fig3-13.yaml"), as_json=False)
@example(problem=_shipped("ruled-out-light-mode.yaml"), as_json=True)
def test_valid_problems_end_in_verified_or_diagnosed(problem, as_json):
    code = _check_run(_text(problem, as_json), expect_bad=False)
    event(f"exit {code} ({problem['scheme']})")
    assert code in (0, 3)


@settings(SETTINGS, max_examples=150)
@given(case=broken_problems(), as_json=st.booleans())
def test_broken_problems_end_in_one_line_exit_2(case, as_json):
    kind, problem = case
    event(kind)
    _check_run(_text(problem, as_json), expect_bad=True)
