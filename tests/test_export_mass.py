"""Exports of a law whose mass is a runtime input: the law per unit mass, scaled by the mass of the pose.

Both schemes are affine in the law's mass ``m`` [kg]: ``H = m H_a - 1``, ``kp = m kp_a``,
``kd = m kd_a``. Checked on the shipped problems (``seed-fig3-13`` position,
``seed-force`` force, ``seed-sampled-1e5`` position with a rational Q, here with a
force filter): the transfer functions of the law built for ``m`` against the mass-free
parts scaled by ``m``; the sections of both against an exact-arithmetic evaluation of
the law; the Python runtime and the compiled C step taking ``m`` against the runtime of
the law built for that fixed ``m``; a mass that cannot be used changes nothing but the
mass flag; the C and Python runtimes agree bit for bit; the ROS 2 file and the schema.
"""

from __future__ import annotations

import copy
import math
import shutil
import subprocess
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest
import yaml
from conftest import PROBLEMS, SEED, SEED_FORCE, assert_close, read_json

from synth.controller.discrete import discrete_for, discrete_section, mass_is_input
from synth.controller.file import check_schema
from synth.errors import DesignError
from synth.export import write_exports
from synth.export.c_code import write_c
from synth.export.runtime import MASS_INVALID, MASS_OUT_OF_RANGE, Controller
from synth.model.design import Design
from synth.model.law import discrete_law, force_path, mass_free_law, mass_free_parts, runtime_law
from synth.model.plant import plant_of
from synth.model.sections import sos_response, tustin_gain
from synth.problem.spec import load_problem, read_yaml

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(
    GCC is None, reason="gcc is not installed: the exported C code cannot be compiled and run here"
)
CFLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
RANGE = (1.5, 20.0)
MASSES = (2.0, 5.6, 14.0)
SAMPLES = 1000


def _problem(path, **runtime):
    raw = read_yaml(path)
    raw["runtime"] = {**(raw.get("runtime") or {}), **runtime}
    return load_problem(raw)


def _cases():
    seed, force = load_problem(SEED), load_problem(SEED_FORCE)
    sampled = _problem(PROBLEMS / "seed-sampled-1e5.yaml", force_filter={"coefficient": 0.3})
    return {
        "position": (seed, lambda p: Design.from_alpha(p, 20.0, [(0.001, 0.0278854)])),
        "force": (force, lambda p: Design.lag("force", [(0.002, 0.05)])),
        "sampled-filtered": (
            sampled,
            lambda p: Design.lag("position", [(1.02, 0.0228), (0.001, 0.31)], kp=200.0, kd=280.0),
        ),
    }


CASES = _cases()


def _at_mass(plant, design, m):
    """The plant and design of the law built for the fixed mass ``m`` [kg] (servo gains in proportion, as ``kp = m
    kp_a``)."""
    r = m / plant.m
    return replace(plant, m=m), Design(
        design.scheme,
        design.kp * r,
        design.kd * r,
        design.sections,
        design.alpha,
        design.structure,
        described=design.described,
    )


def _case(name):
    problem, build = CASES[name]
    plant = plant_of(problem)
    return problem, plant, build(plant)


def _rel(a, b) -> float:
    """Largest difference relative to the largest entry of ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# ---- the law is affine in its mass ----------------------------------------------------------------


@pytest.mark.parametrize("method", ["tustin", "zoh"])
@pytest.mark.parametrize("name", list(CASES))
def test_the_law_built_with_a_mass_is_the_mass_free_law_scaled(name, method):
    problem, plant, design = _case(name)
    ts = problem.runtime.sample_time
    nominal = discrete_law(plant, design, sample_time=ts, method=method)
    free = mass_free_law(plant, design, nominal, RANGE)
    (na, da), (kpa, kda) = mass_free_parts(plant, design)
    for m in MASSES:
        p, d = _at_mass(plant, design, m)
        law = discrete_law(p, d, sample_time=ts, method=method)
        assert law.prewarp == nominal.prewarp  # the prewarp is the base's, not the mass's
        hn, hd = force_path(p, d)
        assert _rel(m * np.asarray(na) - np.asarray(da), hn) <= 1e-12 and _rel(da, hd) <= 1e-12, f"H(s) at m = {m}"
        assert _rel(m * free.num - free.den, law.num) <= 1e-12 and _rel(free.den, law.den) <= 1e-12, f"H(z) at m = {m}"
        assert_close([m * kpa, m * kda], [law.kp, law.kd], rtol=1e-12, what=f"gains at m = {m}")
        assert (free.kp, free.kd) == (kpa, kda)
    if design.scheme == "force":  # H_a = 1/(m_d Q), kp_a = k_d/m_d, kd_a = b_d/m_d
        assert (kpa, kda) == (plant.kd / plant.md, plant.bd / plant.md)
    else:  # kp = alpha (m/m_d) k_d for the seed's servo: kp_a = kp/m
        assert_close([kpa, kda], [design.kp / plant.m, design.kd / plant.m], rtol=1e-15)


def _exact_value(coeffs, s: Fraction) -> tuple[Fraction, Fraction]:
    """Real and imaginary parts of the polynomial ``coeffs`` at ``j s``, exactly (Horner's rule over fractions)."""
    re, im = Fraction(0), Fraction(0)
    for c in coeffs:
        re, im = -im * s + Fraction(float(c)), re * s
    return re, im


def _exact_response(num, den, w, ts, prewarp):
    """``num/den`` at the Tustin point of ``exp(j w Ts)``, ``s = j k tan(w Ts/2)``, in exact rational arithmetic."""
    k = tustin_gain(ts, prewarp)
    out = []
    for wi in w:
        s = Fraction(k * math.tan(wi * ts / 2.0))
        (a, b), (c, d) = _exact_value(num, s), _exact_value(den, s)
        q = c * c + d * d
        out.append(complex(float((a * c + b * d) / q), float((b * c - a * d) / q)))
    return np.array(out)


@pytest.mark.parametrize("name", list(CASES))
def test_sections_per_unit_mass_are_as_exact_as_the_sections_of_the_law_at_that_mass(name):
    """Sections are factored from roots: each realisation carries its own rounding (about 1e-10 near z = 1), the same
    for both."""
    problem, plant, design = _case(name)
    ts = problem.runtime.sample_time
    nominal = runtime_law(plant, design, problem.runtime)
    free = mass_free_law(plant, design, nominal, RANGE)
    w = np.geomspace(0.1, 0.9 * math.pi / ts, 40)
    for m in (2.0, 14.0):
        p, d = _at_mass(plant, design, m)
        exact = _exact_response(*force_path(p, d), w, ts, nominal.prewarp)
        fixed = sos_response(runtime_law(p, d, problem.runtime).sos, w, ts)
        scaled = m * sos_response(free.sos, w, ts) - 1.0
        assert_close(fixed, exact, rtol=1e-9, what=f"sections of the law at m = {m}")
        assert_close(scaled, exact, rtol=1e-9, what=f"m H_a(z) - 1 at m = {m}")


def test_the_fixed_mass_blocks_are_unchanged_and_the_switch_is_off_by_default():
    problem, plant, design = _case("position")
    assert mass_is_input(problem) is False
    off = discrete_section(discrete_for(problem, design))
    on = discrete_section(discrete_for(problem, design, mass_input=True, mass_range=RANGE))
    assert "mass_input" not in off and set(on) == set(off) | {"mass_input"}
    assert {k: v for k, v in on.items() if k != "mass_input"} == off
    free = on["mass_input"]
    assert free["nominal_mass"] == plant.m and free["mass_range"] == list(RANGE)
    assert free["servo"]["kp"] == off["servo"]["kp"] / plant.m


@pytest.mark.parametrize("bad", [(0.0, 5.0), (12.0, 20.0), (1.0, math.inf), (5.0, 2.0), (math.nan, 12.0)])
def test_a_mass_range_that_cannot_hold_the_nominal_mass_is_refused(bad):
    problem, plant, design = _case("position")
    with pytest.raises(
        DesignError, match=r"mass range .* kg is not two positive finite masses around the law's mass 10.0 kg"
    ):
        discrete_for(problem, design, mass_input=True, mass_range=bad)


# ---- the Python runtime ---------------------------------------------------------------------------


def _inputs(n: int = SAMPLES, seed: int = 7) -> np.ndarray:
    """Contact-like signals: a pressing force with noise and an impact, small motions, a set-point step."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    f_e = -5.0 + 20.0 * np.sin(0.004 * k) + 3.0 * rng.standard_normal(n)
    f_e[300:320] = -1e3
    x_rel = 1e-3 * np.sin(0.01 * k) + 1e-6 * rng.standard_normal(n)
    v_rel = 1e-2 * np.cos(0.01 * k) + 1e-4 * rng.standard_normal(n)
    x_set = np.where(k < n // 3, 0.0, 5e-3)
    return np.column_stack([f_e, x_rel, v_rel, x_set])


def _data(name, **runtime_limits):
    """``controller.json`` content with the law per unit mass (``runtime_limits``: the position case's runtime with
    these keys)."""
    problem, plant, design = _case(name)
    if runtime_limits:
        assert name == "position"
        problem = _problem(SEED, **runtime_limits)
    disc = discrete_section(discrete_for(problem, design, plant=plant, mass_input=True, mass_range=RANGE))
    return {"problem": problem.model_dump(mode="json"), "status": "verified", "discrete": disc}, problem, plant, design


def _fixed(problem, plant, design, m) -> Controller:
    """The runtime of the law built for the fixed mass ``m``."""
    p, d = _at_mass(plant, design, m)
    rt = problem.runtime
    ff = None if rt.force_filter is None else rt.force_filter.coefficient
    return Controller.from_design(
        p,
        d,
        sample_time=rt.sample_time,
        method=rt.method,
        prewarp=rt.prewarp,
        delay_samples=rt.delay_samples,
        force_filter=ff,
    )


#: max |F_mass_input - F_fixed| / max |F_fixed| over the record: the two realisations' rounding (see the sections test)
AGREE = {"position": 1e-12, "force": 1e-12, "sampled-filtered": 1e-12}


@pytest.mark.parametrize("name", list(CASES))
def test_python_step_with_the_mass_is_the_law_built_for_that_mass(name):
    data, problem, plant, design = _data(name)
    ctrl = Controller.from_dict(data)
    rows = _inputs()
    for m in (5.6, 14.0):
        ctrl.reset()
        got = ctrl.run(*rows.T, mass=[m] * SAMPLES)
        want = _fixed(problem, plant, design, m).run(*rows.T)
        assert _rel(got, want) <= AGREE[name], f"m = {m}: {_rel(got, want):.2e}"
        assert ctrl.mass == m and ctrl.mass_flag == 0
    ctrl.reset()
    nominal = ctrl.run(*rows.T, mass=[plant.m] * SAMPLES)
    assert (
        _rel(
            nominal,
            Controller.from_dict(
                {**data, "discrete": {k: v for k, v in data["discrete"].items() if k != "mass_input"}}
            ).run(*rows.T),
        )
        <= AGREE[name]
    )


def _bad_masses(nominal: float, n: int = SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """A mass that moves across the range [kg] with readings that cannot be used (NaN, not positive, outside the range);
    and the masses the runtime must use instead.

    Readings 0 to 499 that are refused are invalid ones, from 500 on also out-of-range ones.
    """
    k = np.arange(n)
    given = 7.0 + 5.0 * np.sin(0.003 * k)
    bad = {
        0: math.nan,
        100: -3.0,
        101: 0.0,
        250: math.inf,
        400: -math.inf,
        500: RANGE[1] * 1.001,
        501: RANGE[0] * 0.999,
        700: 1e300,
        701: 5e-324,
    }
    used = given.copy()
    for i, value in bad.items():
        given[i] = value
        used[i] = used[i - 1] if i else nominal  # the last good mass; the nominal one before any
    return given, used


@pytest.mark.parametrize("name", ["position", "force"])
def test_a_mass_that_cannot_be_used_changes_nothing_but_the_flag(name):
    data, _, plant, _ = _data(name)
    ctrl = Controller.from_dict(data)
    rows = _inputs()
    given, used = _bad_masses(plant.m)
    flags, out = [], []
    for row, m in zip(rows, given):
        out.append(ctrl.step(*row, mass=m))
        flags.append(ctrl.mass_flag)
    ctrl.reset()
    assert ctrl.mass == plant.m and ctrl.mass_flag == 0
    want = ctrl.run(*rows.T, mass=list(used))
    assert out == want, "a refused mass changed the command"
    assert ctrl.fault == 0 and all(math.isfinite(u) for u in out)
    assert set(flags[:500]) == {MASS_INVALID} and set(flags[500:]) == {MASS_INVALID | MASS_OUT_OF_RANGE}, (
        "the flag says which readings were refused, until reset"
    )


def test_from_design_with_a_mass_range_is_the_runtime_of_the_file():
    data, problem, plant, design = _data("force")
    built = Controller.from_design(plant, design, sample_time=problem.runtime.sample_time, mass_range=RANGE)
    read = Controller.from_dict(data)
    assert (built.sos, built.kp, built.kd, built.nominal_mass, built.mass_range) == (
        read.sos,
        read.kp,
        read.kd,
        read.nominal_mass,
        read.mass_range,
    )
    assert built.kp == plant.kd / plant.md and built.mass == plant.m


def test_the_mass_is_required_by_a_law_that_takes_it_and_refused_by_one_that_does_not():
    data, *_ = _data("position")
    free = Controller.from_dict(data)
    fixed = Controller.from_dict({**data, "discrete": {k: v for k, v in data["discrete"].items() if k != "mass_input"}})
    with pytest.raises(DesignError, match=r"takes the law's mass as an input: give step\(\.\.\., mass=m\)"):
        free.step(1.0, 0.0, 0.0)
    with pytest.raises(DesignError, match="is built for a fixed mass; it takes no mass"):
        fixed.step(1.0, 0.0, 0.0, mass=10.0)
    with pytest.raises(
        DesignError, match=r"nominal_mass = 30.0 kg is not a positive finite mass inside mass_range \[1.5, 20.0\] kg"
    ):
        Controller(free.sos, free.kp, free.kd, sample_time=1e-3, nominal_mass=30.0, mass_range=RANGE)
    with pytest.raises(DesignError, match="give both, a mass"):
        Controller(free.sos, free.kp, free.kd, sample_time=1e-3, nominal_mass=10.0)


# ---- the C step -----------------------------------------------------------------------------------

DRIVER = r"""
#include <stdio.h>
#include "{p}.h"

int main(int argc, char **argv)
{{
    {p} c;
    double row[5];
    double u;
    FILE *in, *out;
    if (argc != 3) return 2;
    in = fopen(argv[1], "rb");
    out = fopen(argv[2], "wb");
    if (!in || !out) return 2;
    {p}_init(&c);
    while (fread(row, sizeof(double), 5, in) == 5) {{
        u = {p}_step(&c, row[0], row[1], row[2], row[3]{mass});
        fwrite(&u, sizeof u, 1, out);
        {flag}
    }}
    fclose(in);
    fclose(out);
    return 0;
}}
"""


def _run_c(tmp_path, ctrl, rows, masses, tag):
    folder = tmp_path / tag
    folder.mkdir()
    h, c = write_c(ctrl, folder, problem_name=tag, status="verified", settings="test")
    free = ctrl.mass_range is not None
    flag = (
        "{ double f = (double)c.mass_flag; fwrite(&f, sizeof f, 1, out); fwrite(&c.mass, sizeof c.mass, 1, out); }"
        if free
        else ""
    )
    (folder / "driver.c").write_text(
        DRIVER.format(p=h.stem, mass=", row[4]" if free else "", flag=flag), encoding="utf-8"
    )
    build = subprocess.run(
        [GCC, *CFLAGS, "-o", str(folder / "driver"), str(c), str(folder / "driver.c")], capture_output=True, text=True
    )
    assert build.returncode == 0, build.stderr
    np.column_stack([rows, masses]).astype("<f8").tofile(folder / "in.bin")
    run = subprocess.run(
        [str(folder / "driver"), str(folder / "in.bin"), str(folder / "out.bin")], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    got = np.fromfile(folder / "out.bin", dtype="<f8")
    return got.reshape(-1, 3) if free else got


@needs_gcc
@pytest.mark.parametrize("name", list(CASES))
def test_c_step_with_the_mass_is_the_c_step_of_the_law_built_for_that_mass(tmp_path, name):
    data, problem, plant, design = _data(name)
    rows = _inputs()
    for m in (5.6, 14.0):
        got = _run_c(tmp_path, Controller.from_dict(data), rows, np.full(SAMPLES, m), f"free_{m:g}".replace(".", "_"))
        want = _run_c(
            tmp_path, _fixed(problem, plant, design, m), rows, np.zeros(SAMPLES), f"fixed_{m:g}".replace(".", "_")
        )
        assert _rel(got[:, 0], want) <= AGREE[name], f"m = {m}: {_rel(got[:, 0], want):.2e}"
        assert np.all(got[:, 1] == 0) and np.all(got[:, 2] == m)


@needs_gcc
@pytest.mark.parametrize(
    ("name", "limits"),
    [
        ("position", {}),
        ("position", {"output_limit": 40.0, "rate_limit": 2.0e4, "force_filter": {"coefficient": 0.05}}),
        ("force", {}),
    ],
    ids=["position", "position-limits-and-filter", "force"],
)
def test_c_and_python_refuse_the_same_masses_bit_for_bit(tmp_path, name, limits):
    data, *_ = _data(name, **limits)
    ctrl = Controller.from_dict(data)
    rows = _inputs()
    rows[900, 0] = math.nan  # an input fault holds the command; the mass is not read while it does
    given, used = _bad_masses(ctrl.nominal_mass)
    got = _run_c(tmp_path, ctrl, rows, given, "c")
    out, flags, mass = [], [], []
    for row, m in zip(rows, given):
        out.append(ctrl.step(*row, mass=m))
        flags.append(ctrl.mass_flag)
        mass.append(ctrl.mass)
    assert np.array_equal(got[:, 0], out), "C and Python commands differ"
    assert np.array_equal(got[:, 1], flags) and np.array_equal(got[:, 2], mass)
    fresh = Controller.from_dict(data)  # reset keeps the last command sent (the rate limit runs on from it): start anew
    assert out[:900] == fresh.run(*rows[:900].T, mass=list(used[:900])), "a refused mass changed the C command"
    assert all(u == out[899] for u in out[900:])


# ---- the export set, ROS 2 and the schema ---------------------------------------------------------


@pytest.fixture(scope="module")
def mass_file(seed_result):
    """The seed's controller.json with its law per unit mass, as written when the law's mass is an input."""
    data = seed_result.to_dict()
    data["discrete"] = discrete_section(
        discrete_for(seed_result.problem, seed_result.design, mass_input=True, mass_range=RANGE)
    )
    return data


def test_the_file_with_the_mass_free_law_validates_and_a_malformed_one_does_not(mass_file):
    check_schema(mass_file)
    for key, value in (("mass_range", [1.0, 2.0, 3.0]), ("nominal_mass", -1.0), ("extra", 1)):
        bad = copy.deepcopy(mass_file)
        bad["discrete"]["mass_input"][key] = value
        with pytest.raises(DesignError):
            check_schema(bad)


def test_the_export_set_carries_the_mass_free_law(mass_file, tmp_path):
    report = write_exports(mass_file, tmp_path, formats=("json", "c", "cpp", "ros2"))
    names = {p.name for p in report.paths}
    ident = "seed_fig3_13"
    assert {f"{ident}_controller.h", f"{ident}_controller.hpp", f"{ident}_ros2.yaml"} <= names
    header = (tmp_path / f"{ident}_controller.h").read_text(encoding="utf-8")
    assert "double m);" in header and "1/(n^T J(q) M(q)^-1 J(q)^T n)" in header
    assert f"#define SEED_FIG3_13_CONTROLLER_MASS_MIN {RANGE[0]!r}" in header and "NOMINAL_MASS 10.0" in header
    assert "double x_set, double m) noexcept;" in (tmp_path / f"{ident}_controller.hpp").read_text(encoding="utf-8")
    written = read_json(tmp_path / "controller.json")
    assert written["discrete"]["mass_input"] == mass_file["discrete"]["mass_input"]
    text = (tmp_path / f"{ident}_ros2.yaml").read_text(encoding="utf-8")
    doc = yaml.safe_load(text)
    assert "admittance_controller" not in doc, "the stock controller does not run the seed's law"
    assert "mass must be updated every sample from the" in text and "m = 1/(n^T J(q) M(q)^-1 J(q)^T n)" in text
    free = doc["synth_controller"]["ros__parameters"]["mass_input"]
    want = mass_file["discrete"]["mass_input"]
    assert free["enabled"] is True and free["nominal_mass"] == want["nominal_mass"] == 10.0
    assert [free["mass_min"], free["mass_max"]] == want["mass_range"]
    assert (free["kp_per_kg"], free["kd_per_kg"]) == (want["servo"]["kp"], want["servo"]["kd"])
    chain = [free["force_path_per_kg"][f"filter{i + 1}"]["params"] for i in range(len(want["force_path"]["sos"]))]
    assert [c["b"] + c["a"] for c in chain] == [row[:3] + row[3:] for row in want["force_path"]["sos"]]


CXX_DRIVER = r"""
#include <cstdio>
#include <utility>
#include "{p}.hpp"

static_assert(noexcept(std::declval<synth::{cls}&>().update(0.0, 0.0, 0.0, 0.0, 1.0)), "update() is noexcept");
static_assert(synth::{cls}::nominal_mass == 10.0, "the nominal mass");

int main(int argc, char **argv)
{{
    if (argc != 3) return 2;
    std::FILE *in = std::fopen(argv[1], "rb");
    std::FILE *out = std::fopen(argv[2], "wb");
    if (!in || !out) return 2;
    synth::{cls} ctrl;
    double row[5];
    while (std::fread(row, sizeof(double), 5, in) == 5) {{
        const double rec[3] = {{ctrl.update(row[0], row[1], row[2], row[3], row[4]), double(ctrl.mass_flag()),
                                ctrl.mass()}};
        std::fwrite(rec, sizeof(double), 3, out);
    }}
    std::fclose(in);
    std::fclose(out);
    return 0;
}}
"""


@pytest.mark.skipif(
    GCC is None or shutil.which("g++") is None,
    reason="gcc or g++ is not installed: the C++ class cannot be compiled here",
)
def test_the_cpp_class_takes_the_mass_and_equals_python_bit_for_bit(mass_file, tmp_path):
    from synth.export.cpp_code import cpp_class_name

    write_exports(mass_file, tmp_path, formats=("cpp",))
    p = "seed_fig3_13_controller"
    (tmp_path / "driver.cpp").write_text(CXX_DRIVER.format(p=p, cls=cpp_class_name("seed-fig3-13")), encoding="utf-8")
    cxx = ["g++", "-std=c++17", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
    steps = [
        [GCC, *CFLAGS, "-c", f"{p}.c", "-o", "c.o"],
        [*cxx, "-c", f"{p}.cpp", "-o", "cpp.o"],
        [*cxx, "-c", "driver.cpp", "-o", "driver.o"],
        ["g++", "-o", "driver", "c.o", "cpp.o", "driver.o"],
    ]
    for cmd in steps:
        build = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path)
        assert build.returncode == 0, f"{' '.join(cmd)}:\n{build.stderr}"
    rows = _inputs()
    given, _ = _bad_masses(10.0)
    np.column_stack([rows, given]).astype("<f8").tofile(tmp_path / "in.bin")
    run = subprocess.run(
        [str(tmp_path / "driver"), str(tmp_path / "in.bin"), str(tmp_path / "out.bin")], capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    got = np.fromfile(tmp_path / "out.bin", dtype="<f8").reshape(-1, 3)
    ctrl = Controller.from_dict(mass_file)
    want = [(ctrl.step(*row, mass=m), ctrl.mass_flag, ctrl.mass) for row, m in zip(rows, given)]
    assert np.array_equal(got, np.array(want, dtype=float))
