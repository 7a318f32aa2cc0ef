"""The C++17 class around the exported C99 controller: compiles cleanly, equals the Python runtime bit for bit.

The C code is compiled as C (``gcc -std=c99 -pedantic -Wall -Wextra -Werror``), the
class and a driver as C++ (``g++ -std=c++17 -pedantic -Wall -Wextra -Werror``), and
linked. The driver reads raw doubles (NaN and inf pass unchanged), calls
``update`` per sample with resets in between, and writes the raw IEEE bits of each
command with ``fault()`` and ``limited()``; every record must equal the Python
runtime's. It also counts every ``operator new`` after construction (none may
happen) and asserts at compile time that ``update`` is ``noexcept``.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import SEED, SEED_FORCE, read_json, run_cli

from synth.export.c_code import c_identifier, write_c
from synth.export.cpp_code import cpp_class_name, cpp_sources, write_cpp
from synth.export.runtime import (
    FAULT_INPUT,
    FAULT_NUMERIC,
    LIMITED_OUTPUT,
    LIMITED_RATE,
    Controller,
)
from synth.model.design import Design
from synth.model.plant import plant_of
from synth.problem.spec import load_problem

GCC, GXX = shutil.which("gcc"), shutil.which("g++")
pytestmark = pytest.mark.skipif(
    GCC is None or GXX is None, reason="gcc or g++ is not installed: the C++ class cannot be compiled here"
)
CFLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
CXXFLAGS = ["-std=c++17", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]
SAMPLES = 10_000
RESETS = (2000, 4000, 5200, 6500, 8200, 9000)
RECORD = np.dtype([("u", "<u8"), ("fault", "<i4"), ("limited", "<i4")])

DRIVER = r"""
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <utility>
#include "{p}.hpp"

static long allocations = 0;
void *operator new(std::size_t n)
{{
    ++allocations;
    void *p = std::malloc(n ? n : 1);
    if (!p) throw std::bad_alloc();
    return p;
}}
void operator delete(void *p) noexcept {{ std::free(p); }}
void operator delete(void *p, std::size_t) noexcept {{ std::free(p); }}

static_assert(noexcept(std::declval<synth::{cls}&>().update(0.0, 0.0, 0.0, 0.0)), "update() is noexcept");
static_assert(noexcept(std::declval<synth::{cls}&>().reset()), "reset() is noexcept");
static_assert(noexcept(std::declval<const synth::{cls}&>().fault()), "fault() is noexcept");

struct Record {{
    std::uint64_t u;
    std::int32_t fault;
    std::int32_t limited;
}};

int main(int argc, char **argv)
{{
    if (argc < 3) return 2;
    std::FILE *in = std::fopen(argv[1], "rb");
    std::FILE *out = std::fopen(argv[2], "wb");
    if (!in || !out) return 2;
    synth::{cls} ctrl;
    const long before = allocations;
    double row[4];
    long k = 0;
    int next = 3;
    while (std::fread(row, sizeof(double), 4, in) == 4) {{
        if (next < argc && k == std::atol(argv[next])) {{
            ctrl.reset();
            ++next;
        }}
        const double u = ctrl.update(row[0], row[1], row[2], row[3]);
        const double held = ctrl.last_command();
        if (std::memcmp(&u, &held, sizeof u) != 0) return 5;
        Record r;
        std::memcpy(&r.u, &u, sizeof u);
        r.fault = ctrl.fault();
        r.limited = ctrl.limited();
        std::fwrite(&r, sizeof r, 1, out);
        ++k;
    }}
    std::fclose(in);
    std::fclose(out);
    if (allocations != before) return 4;
    std::printf("%a %d %d\n", synth::{cls}::sample_time, synth::{cls}::delay_samples, synth::{cls}::verified ? 1 : 0);
    return 0;
}}
"""


def _build(folder, ident: str, *, extra: tuple[str, ...] = ()):
    """Compile ``<ident>_controller.c`` as C, the class and the driver as C++17, link; returns the executable."""
    p = f"{ident}_controller"
    (folder / "driver.cpp").write_text(DRIVER.format(p=p, cls=cpp_class_name(ident)), encoding="utf-8")
    steps = [
        [GCC, *CFLAGS, *extra, "-c", f"{p}.c", "-o", f"{p}.o"],
        [GXX, *CXXFLAGS, *extra, "-c", f"{p}.cpp", "-o", f"{p}_cpp.o"],
        [GXX, *CXXFLAGS, *extra, "-c", "driver.cpp", "-o", "driver.o"],
        [GXX, "-o", "driver", f"{p}.o", f"{p}_cpp.o", "driver.o"],
    ]
    for cmd in steps:
        build = subprocess.run(cmd, check=False, capture_output=True, text=True, cwd=folder)
        assert build.returncode == 0, f"{' '.join(cmd)} failed:\n{build.stderr}"
    return folder / "driver"


def _inputs(n: int = SAMPLES, seed: int = 3) -> np.ndarray:
    """Contact-like signals with an impact, set-point steps, and NaN, inf, huge and subnormal samples."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    rows = np.column_stack(
        [
            -5.0 + 20.0 * np.sin(0.004 * k) + 3.0 * rng.standard_normal(n),
            1e-3 * np.sin(0.01 * k) + 1e-6 * rng.standard_normal(n),
            1e-2 * np.cos(0.01 * k) + 1e-4 * rng.standard_normal(n),
            np.where((k // 1500) % 2 == 0, 0.0, 5e-3),
        ]
    )
    rows[400:420, 0] = -1e3  # an impact: the limits act
    bad = {
        1500: (0, math.nan),
        3500: (1, math.inf),
        5000: (2, -math.inf),
        6000: (0, 1e308),
        7000: (3, -1e300),
        7001: (3, 0.0),
        8000: (1, 1e308),
        8100: (3, math.nan),
        9500: (0, 5e-324),
    }
    for i, (col, value) in bad.items():
        rows[i, col] = value
    return rows


def _python(ctrl: Controller, rows: np.ndarray) -> np.ndarray:
    ctrl.reset()
    out = np.zeros(len(rows), dtype=RECORD)
    for k, row in enumerate(rows):
        if k in RESETS:
            ctrl.reset()
        u = ctrl.step(*(float(v) for v in row))
        out[k] = (np.float64(u).view(np.uint64), ctrl.fault, ctrl.limited)
    return out


def _cpp(exe, folder, rows: np.ndarray) -> tuple[np.ndarray, str]:
    rows.astype("<f8").tofile(folder / "in.bin")
    run = subprocess.run(
        [str(exe), str(folder / "in.bin"), str(folder / "out.bin"), *map(str, RESETS)],
        check=False,
        capture_output=True,
        text=True,
    )
    assert run.returncode != 4, "update() or reset() allocated memory"
    assert run.returncode != 5, "last_command() differs from the command update() returned"
    assert run.returncode == 0, run.stderr
    return np.fromfile(folder / "out.bin", dtype=RECORD), run.stdout


def _designs():
    seed, force = load_problem(SEED), load_problem(SEED_FORCE)
    sp, fp = plant_of(seed), plant_of(force)
    return {
        "position-q-filter-limits": (
            "seed-fig3-13",
            Controller.from_design(
                sp,
                Design.from_alpha(sp, 20.0, [(0.001, 0.0278854)]),
                sample_time=1e-3,
                force_filter=0.05,
                output_limit=40.0,
                rate_limit=2.0e4,
            ),
        ),
        "force": (force.name, Controller.from_design(fp, Design.lag("force", [(0.002, 0.05)]), sample_time=5e-4)),
    }


DESIGNS = _designs()


def _assert_bit_equal(got: np.ndarray, want: np.ndarray) -> None:
    assert got.shape == want.shape == (SAMPLES,)
    differ = np.flatnonzero(got != want)
    assert differ.size == 0, (
        f"{differ.size} of {SAMPLES} samples differ, first at "
        f"{differ[0]}: C++ {got[differ[0]]}, Python {want[differ[0]]}"
    )


@pytest.mark.parametrize("which", sorted(DESIGNS))
def test_cpp_class_equals_python_runtime_bit_for_bit(tmp_path, which):
    name, ctrl = DESIGNS[which]
    write_c(ctrl, tmp_path, problem_name=name, status="verified", settings="test")
    write_cpp(tmp_path, problem_name=name, status="verified")
    exe = _build(tmp_path, c_identifier(name))
    rows = _inputs()
    got, stdout = _cpp(exe, tmp_path, rows)
    want = _python(ctrl, rows)
    _assert_bit_equal(got, want)
    ts, delay, verified = stdout.split()
    assert float.fromhex(ts) == ctrl.sample_time and (int(delay), verified) == (ctrl.delay_samples, "1")
    # the run went through every branch: faults of both kinds, held commands, resets, limits where set
    faults = want["fault"]
    assert faults[1500] == FAULT_INPUT and faults[6000] == FAULT_NUMERIC and faults[8000] == FAULT_NUMERIC
    assert np.all(want["u"][1500:2000] == want["u"][1499]) and faults[2000] == 0
    if ctrl.output_limit is not None:
        assert (want["limited"] & LIMITED_OUTPUT).any() and (want["limited"] & LIMITED_RATE).any()
        cmd = want["u"].view(np.float64)
        assert np.all(np.abs(cmd) <= ctrl.output_limit)


def test_the_exported_set_with_cpp_is_listed_verified_and_runs_as_written(tmp_path, seed_result):
    """``synth export --format cpp`` writes the C and C++ files, lists them in the manifest, and ``synth verify``
    accepts the set."""
    src = seed_result.to_json(tmp_path / "in" / "controller.json")
    out = tmp_path / "set"
    code, _, err = run_cli("export", src, "--format", "cpp", "--out", out)
    assert code == 0, err
    data = read_json(out / "controller.json")
    ident = c_identifier(data["problem"]["name"])
    names = sorted(f["name"] for f in data["manifest"]["files"])
    assert names == sorted(f"{ident}_controller.{ext}" for ext in ("h", "c", "hpp", "cpp"))
    assert {p.name for p in out.iterdir()} == {*names, "controller.json"}
    code, report, err = run_cli("verify", out / "controller.json")
    assert code == 0, report + err
    assert "export set          whole" in report and "(4 runtime files)" in report
    exe = _build(out, ident)
    rows = _inputs(seed=8)
    got, _ = _cpp(exe, out, rows)
    _assert_bit_equal(got, _python(Controller.from_json(out / "controller.json"), rows))
    # a C++ file edited after the export breaks the set
    (out / f"{ident}_controller.hpp").write_text("// edited\n", encoding="utf-8")
    code, report, _ = run_cli("verify", out / "controller.json")
    assert code == 3 and f"{ident}_controller.hpp is not the file written with controller.json" in report


def test_not_verified_design_does_not_build_without_the_macro(tmp_path):
    from synth.export.c_code import c_sources, ctrl_macro

    name, ctrl = DESIGNS["force"]
    ident, header, source = c_sources(ctrl, problem_name=name, status="unverified", reason="stamped for the test")
    (tmp_path / f"{ident}_controller.h").write_text(header, encoding="utf-8")
    (tmp_path / f"{ident}_controller.c").write_text(source, encoding="utf-8")
    _, hpp, cpp = cpp_sources(problem_name=name, status="unverified", reason="stamped for the test")
    (tmp_path / f"{ident}_controller.hpp").write_text(hpp, encoding="utf-8")
    (tmp_path / f"{ident}_controller.cpp").write_text(cpp, encoding="utf-8")
    assert "Certificate status: NOT VERIFIED" in hpp and "stamped for the test" in cpp
    plain = subprocess.run(
        [GXX, *CXXFLAGS, "-fsyntax-only", f"{ident}_controller.cpp"],
        check=False,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert plain.returncode != 0 and "NOT VERIFIED design" in plain.stderr
    exe = _build(tmp_path, ident, extra=(f"-D{ctrl_macro(name)}_ALLOW_UNVERIFIED",))
    rows = _inputs(seed=4)
    got, stdout = _cpp(exe, tmp_path, rows)
    _assert_bit_equal(got, _python(ctrl, rows))
    assert stdout.split()[2] == "0", "the class says verified = false"


@pytest.mark.parametrize(
    "name", ['x"; exit(1); //', 'a */ exit(2); /* ??/\n#include <stdlib.h>\\\n"; system("rm -rf /"); //', "class"]
)
def test_hostile_problem_name_gives_valid_harmless_cpp(tmp_path, name):
    _, ctrl = DESIGNS["force"]
    write_c(ctrl, tmp_path, problem_name=name, status="verified")
    _, cpp = write_cpp(tmp_path, problem_name=name, status="verified")
    ident, cls = c_identifier(name), cpp_class_name(name)
    assert re.fullmatch(r"[A-Z][A-Za-z0-9]*Controller", cls)
    pre = subprocess.run(
        [GXX, "-std=c++17", "-E", "-P", cpp.name], check=False, capture_output=True, text=True, cwd=tmp_path
    )
    assert pre.returncode == 0, pre.stderr
    code = pre.stdout.replace(ident, "IDENT").replace(cls, "CLASS")
    for bad in ("exit", "system", "stdlib", "rm -rf"):
        assert bad not in code, f"{bad!r} survived into the compiled code"
    assert code.count('"') == 2, 'only extern "C" is quoted'
    rows = _inputs(seed=5)
    got, _ = _cpp(_build(tmp_path, ident), tmp_path, rows)
    _assert_bit_equal(got, _python(ctrl, rows))


def test_class_names():
    assert cpp_class_name("seed-fig3-13") == "SeedFig313Controller"
    assert cpp_class_name("Rig force, 2 kHz") == "RigForce2KhzController"
    assert cpp_class_name("") == "ControllerController"
