"""The stock update's runtimes: Python against the model's update, C against Python bit for bit (compiled with gcc)."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from synth.export.runtime import FAULT_INPUT
from synth.export.stock_c import write_stock_c
from synth.export.stock_runtime import StockController
from synth.model.stock_law import StockDesign, stock_law

GCC = shutil.which("gcc")
# no contraction into fused multiply-adds: the C code then does the Python runtime's operations exactly
CFLAGS = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", "-ffp-contract=off"]

DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "{p}.h"
int main(int argc, char **argv) {{
    FILE *in;
    (void)argc;
    in = fopen(argv[1], "r");
    long reset_at;
    {p}_state s;
    reset_at = atol(argv[2]);
    double f, x, p, v;
    long k = 0;
    {p}_reset(&s);
    while (fscanf(in, "%lf %lf", &f, &x) == 2) {{
        if (k == reset_at) {p}_reset(&s);
        {p}_step(&s, f, x, &p, &v);
        printf("%.17g %.17g %d\n", p, v, s.fault);
        k++;
    }}
    fclose(in);
    return 0;
}}
"""


def _inputs(n=3000):
    rng = np.random.default_rng(5)
    k = np.arange(n)
    f_e = -20.0 + 5.0 * np.sin(0.01 * k) + rng.standard_normal(n)
    x = 1e-3 * np.sin(0.003 * k) + 1e-6 * rng.standard_normal(n)
    f_e[900] = np.nan  # a fault, cleared by the reset at 1500
    return np.column_stack([f_e, x])


CASES = {"smoothed": (9.31, 0.778, 4790.3, 0.05, 2e-3), "unsmoothed": (2.0, 1.0, 3947.8, 1.0, 1e-3)}


@pytest.mark.parametrize("case", sorted(CASES))
def test_python_runtime_is_the_model_update(case):
    m, z, k, c, ts = CASES[case]
    ctrl = StockController(m, z, k, c, ts)
    law = stock_law(StockDesign(m, z, k, c, sample_time=ts, kp=0.0, kd=0.0), delay_samples=1)
    state = (0.0, 0.0, 0.0)
    for f, x in _inputs()[:800]:
        state, _ = law.step(state, x, 0.0, f)
        p, v = ctrl.step(f, x)
        assert (p, v) == (state[2], state[1])


def test_a_bad_sample_holds_the_last_output():
    ctrl = StockController(*CASES["smoothed"])
    good = ctrl.step(-10.0, 1e-3)
    assert ctrl.step(float("nan"), 0.0) == good and ctrl.fault == FAULT_INPUT
    assert ctrl.step(-10.0, 1e-3) == good
    ctrl.reset()
    assert ctrl.fault == 0


@pytest.mark.skipif(GCC is None, reason="gcc is not installed")
@pytest.mark.parametrize("case", sorted(CASES))
def test_c_equals_python_bit_for_bit(tmp_path, case):
    ctrl = StockController(*CASES[case])
    h, c = write_stock_c(ctrl, tmp_path, problem_name="rig", status="verified")
    (tmp_path / "driver.c").write_text(DRIVER.format(p=h.stem), encoding="utf-8")
    exe = tmp_path / "driver"
    build = subprocess.run(
        [GCC, *CFLAGS, "-o", str(exe), str(c), str(tmp_path / "driver.c"), "-lm"], capture_output=True, text=True
    )
    assert build.returncode == 0, build.stderr
    inputs = _inputs()
    data = tmp_path / "in.txt"
    data.write_text("\n".join(f"{float(f)!r} {float(x)!r}" for f, x in inputs) + "\n", encoding="utf-8")
    out = subprocess.run([str(exe), str(data), "1500"], capture_output=True, text=True, check=True).stdout.split("\n")
    ctrl.reset()
    for k, ((f, x), line) in enumerate(zip(inputs, out)):
        if k == 1500:
            ctrl.reset()
        p, v = ctrl.step(float(f), float(x))
        cp, cv, fault = line.split()
        assert (float(cp), float(cv), int(fault)) == (p, v, ctrl.fault), k


@pytest.mark.skipif(GCC is None, reason="gcc is not installed")
def test_unverified_header_refuses_to_compile(tmp_path):
    ctrl = StockController(*CASES["smoothed"])
    h, c = write_stock_c(ctrl, tmp_path, problem_name="rig", status="unverified")
    build = subprocess.run([GCC, *CFLAGS, "-c", "-o", str(tmp_path / "x.o"), str(c)], capture_output=True, text=True)
    assert build.returncode != 0 and "NOT VERIFIED" in build.stderr
