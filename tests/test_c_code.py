"""The exported C99 controller: compiles cleanly, is harmless whatever the problem name, equals the Python runtime.

Compiled with ``gcc -std=c99 -pedantic -Wall -Wextra -Werror``; run on an input
sequence (with a reset half-way); every output equals the Python reference
runtime's to 1e-12 relative.
"""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import SEED, SEED_FORCE

from synth.errors import DesignError
from synth.export.c_code import c_double, c_identifier, c_sources, comment_text, write_c
from synth.export.runtime import Controller
from synth.model.design import Design
from synth.model.plant import plant_of
from synth.problem.spec import load_problem

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(
    GCC is None, reason="gcc is not installed: the exported C code cannot be compiled and run here"
)
CFLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2"]

HOSTILE = 'x"; exit(1); //'
WORSE = 'a */ exit(2); /* ??/\n#include <stdlib.h>\\\n"; system("rm -rf /"); //'

DRIVER = r"""
#include <stdio.h>
#include "{p}.h"

int main(int argc, char **argv)
{{
    {p} c;
    double f, x, v, s;
    long k = 0, reset_at;
    FILE *in;
    if (argc != 3) return 2;
    in = fopen(argv[1], "r");
    if (!in) return 2;
    reset_at = atol_(argv[2]);
    {p}_init(&c);
    while (fscanf(in, "%lf %lf %lf %lf", &f, &x, &v, &s) == 4) {{
        if (k == reset_at) {p}_reset(&c);
        printf("%.17g\n", {p}_step(&c, f, x, v, s));
        ++k;
    }}
    fclose(in);
    return 0;
}}
"""


def _driver(p: str) -> str:
    # atol_ without <stdlib.h>, so the driver needs nothing but stdio
    helper = (
        "static long atol_(const char *t)\n"
        "{\n"
        "    long v = 0;\n"
        "    while (*t >= '0' && *t <= '9') v = 10 * v + (*t++ - '0');\n"
        "    return v;\n"
        "}\n"
    )
    text = DRIVER.format(p=p)
    return text.replace("int main(", helper + "\nint main(", 1)


def _controllers():
    seed = load_problem(SEED)
    sp = plant_of(seed)
    force = load_problem(SEED_FORCE)
    fp = plant_of(force)
    return {
        "seed-tustin": (
            seed.name,
            Controller.from_design(sp, Design.from_alpha(sp, 20.0, [(0.001, 0.0278854)]), sample_time=1e-3),
        ),
        "seed-zoh": (
            seed.name,
            Controller.from_design(sp, Design.from_alpha(sp, 20.0, [(0.01, 0.1)]), sample_time=1e-3, method="zoh"),
        ),
        "two-sections": (
            "two sections",
            Controller.from_design(
                sp, Design.lag("position", [(1.02, 0.0228), (0.001, 0.31)], kp=200.0, kd=280.0), sample_time=1e-3
            ),
        ),
        "force": (force.name, Controller.from_design(fp, Design.lag("force", [(0.002, 0.05)]), sample_time=5e-4)),
        "no-filter": ("plain", Controller.from_design(sp, Design.from_alpha(sp, 20.0, []), sample_time=1e-3)),
    }


CONTROLLERS = _controllers()


def _inputs(n: int = 3000) -> np.ndarray:
    rng = np.random.default_rng(11)
    k = np.arange(n)
    f_e = 20.0 * np.sin(0.004 * k) + 3.0 * rng.standard_normal(n)
    f_e[500:520] = 1e3  # an impact
    x_rel = 1e-3 * np.sin(0.01 * k) + 1e-6 * rng.standard_normal(n)
    v_rel = 1e-2 * np.cos(0.01 * k) + 1e-4 * rng.standard_normal(n)
    x_set = np.where(k < n // 3, 0.0, 5e-3)
    return np.column_stack([f_e, x_rel, v_rel, x_set])


def _compile_and_run(tmp_path, ctrl, name, inputs, reset_at):
    h, c = write_c(ctrl, tmp_path, problem_name=name, status="verified", settings="test")
    p = h.stem
    (tmp_path / "driver.c").write_text(_driver(p), encoding="utf-8")
    exe = tmp_path / "driver"
    build = subprocess.run(
        [GCC, *CFLAGS, "-o", str(exe), str(c), str(tmp_path / "driver.c")], capture_output=True, text=True
    )
    assert build.returncode == 0, f"gcc failed:\n{build.stderr}"
    data = tmp_path / "inputs.txt"
    data.write_text("\n".join(" ".join(repr(float(v)) for v in row) for row in inputs) + "\n", encoding="utf-8")
    runp = subprocess.run([str(exe), str(data), str(reset_at)], capture_output=True, text=True)
    assert runp.returncode == 0, runp.stderr
    return np.array([float(v) for v in runp.stdout.split()]), (h, c)


def _python(ctrl, inputs, reset_at):
    ctrl.reset()
    out = []
    for k, (f, x, v, s) in enumerate(inputs):
        if k == reset_at:
            ctrl.reset()
        out.append(ctrl.step(f, x, v, s))
    return np.array(out)


def _max_rel(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))


@needs_gcc
@pytest.mark.parametrize("which", sorted(CONTROLLERS))
def test_c_equals_python_runtime(tmp_path, which):
    name, ctrl = CONTROLLERS[which]
    inputs = _inputs()
    reset_at = 1700
    got, _ = _compile_and_run(tmp_path, ctrl, name, inputs, reset_at)
    want = _python(ctrl, inputs, reset_at)
    assert got.shape == want.shape
    rel = _max_rel(got, want)
    assert rel <= 1e-12, f"C and Python differ by {rel:.3e} relative"


@needs_gcc
@pytest.mark.parametrize("name", [HOSTILE, WORSE])
def test_hostile_problem_name_gives_valid_harmless_c(tmp_path, name):
    _, ctrl = CONTROLLERS["seed-tustin"]
    inputs = _inputs(200)
    got, (h, c) = _compile_and_run(tmp_path, ctrl, name, inputs, 10**9)
    assert _max_rel(got, _python(ctrl, inputs, 10**9)) <= 1e-12
    assert h.name == f"{c_identifier(name)}_controller.h" and re.fullmatch(r"[a-z][a-z0-9_]*_controller\.h", h.name)
    # with the comments removed by the preprocessor nothing of the name is left but the identifier
    pre = subprocess.run([GCC, "-std=c99", "-E", "-P", str(c)], capture_output=True, text=True, cwd=tmp_path)
    assert pre.returncode == 0, pre.stderr
    code = pre.stdout.replace(c_identifier(name), "IDENT")
    for bad in ("exit", "system", "stdlib", '"', "rm -rf"):
        assert bad not in code, f"{bad!r} survived into the compiled code"
    for text in (h.read_text(encoding="utf-8"), c.read_text(encoding="utf-8")):
        body = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
        assert "*/" not in body and "??" not in text and "\\" not in text
        assert body.count('"') == 2 * body.count('#include "') + 2 * body.count('extern "C"')


def test_identifier_sanitisation():
    cases = {
        "seed-fig3-13": "seed_fig3_13",
        HOSTILE: "x_exit_1",
        "123 go": "c_123_go",
        "": "controller",
        "***": "controller",
        "int": "int_",
        "__Init__": "init",
        "Ünïcode ☃ arm": "n_code_arm",
        "a" * 100: "a" * 40,
    }
    for name, ident in cases.items():
        assert c_identifier(name) == ident, name
        assert re.fullmatch(r"[a-z][a-z0-9_]*", ident) and "__" not in ident


def test_comment_text_cannot_leave_the_comment():
    text = comment_text("a */ b /* c ??/ d \\ e \n f \" g ' h ☃")
    assert "*" not in text and "?" not in text and "\\" not in text and "\n" not in text
    assert '"' not in text and "'" not in text and text.isascii()


def test_coefficients_round_trip_and_no_allocation():
    name, ctrl = CONTROLLERS["two-sections"]
    ident, header, source = c_sources(ctrl, problem_name=name)
    table = source[source.index("_sos[") : source.index("};")]
    numbers = [float(v) for v in re.findall(r"[-+]?\d+\.\d*(?:e[-+]?\d+)?|[-+]?\d+e[-+]?\d+", table.split("=", 1)[1])]
    assert numbers == [v for row in ctrl.sos for v in row]
    kp = float(re.search(r"_kp = ([^;]+);", source).group(1))
    kd = float(re.search(r"_kd = ([^;]+);", source).group(1))
    assert (kp, kd) == (ctrl.kp, ctrl.kd)
    for word in ("malloc", "calloc", "realloc", "free(", "float "):
        assert word not in source and word not in header
    assert f"#define {ident.upper()}_CONTROLLER_SECTIONS {len(ctrl.sos)}" in header


@pytest.mark.parametrize(
    "x, text",
    [
        (1.0, "1.0"),
        (1e-05, "1e-05"),
        (200.0, "200.0"),
        (-0.1, "-0.1"),
        (1e16, "1e+16"),
        (0.1 + 0.2, "0.30000000000000004"),
    ],
)
def test_c_double_literals(x, text):
    assert c_double(x) == text and float(c_double(x)) == x


def test_non_finite_coefficient_is_refused():
    with pytest.raises(DesignError, match=r"coefficient inf is not finite; it cannot be written as C"):
        c_double(float("inf"))
