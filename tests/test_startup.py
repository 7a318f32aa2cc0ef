"""What a run imports: the libraries it does not use stay out; the discretisation gives python-control's numbers bit
for bit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from synth.model.sections import discretise

ROOT = Path(__file__).resolve().parents[1]


def _control_route(num, den, ts, method, prewarp):
    """The earlier implementation: python-control's ``sample_system``."""
    control = pytest.importorskip("control")
    kwargs = {"prewarp_frequency": prewarp} if (method == "tustin" and prewarp is not None) else {}
    sys_d = control.sample_system(
        control.tf(np.asarray(num, dtype=float), np.asarray(den, dtype=float)), ts, method=method, **kwargs
    )
    nz, dz = np.asarray(sys_d.num[0][0], dtype=float), np.asarray(sys_d.den[0][0], dtype=float)
    nz = np.concatenate([np.zeros(dz.size - nz.size), nz]) if nz.size < dz.size else nz
    return nz / dz[0], dz / dz[0]


@pytest.mark.parametrize("seed", range(40))
def test_discretise_equals_python_control_bit_for_bit(seed):
    """Tustin and the zero-order hold to the bit: the same SciPy steps as python-control's ``sample_system``."""
    rng = np.random.default_rng(seed)
    order = int(rng.integers(1, 5))
    den = np.poly(-np.exp(rng.uniform(-1, 4, order)))
    num = rng.normal(size=int(rng.integers(1, order + 2))) * 10.0 ** rng.uniform(-3, 3)
    if seed % 7 == 0:
        num = np.r_[0.0, 0.0, num]  # leading zeros, as a reduced polynomial may carry
    ts = 10.0 ** rng.uniform(-4, -2)
    method = ("tustin", "zoh")[seed % 2]
    prewarp = float(rng.uniform(1, 0.9 * np.pi / ts)) if seed % 3 else None
    got = discretise(num, den, ts, method=method, prewarp=prewarp)
    want = _control_route(num, den, ts, method, prewarp)
    for g, w in zip(got, want):
        assert g.shape == w.shape and g.tobytes() == w.tobytes()


def test_discretise_of_a_zero_block():
    nz, dz = discretise([0.0, 0.0], [1.0, 2.0], 1e-3)
    want = _control_route([0.0, 0.0], [1.0, 2.0], 1e-3, "tustin", None)
    assert nz.tobytes() == want[0].tobytes() and dz.tobytes() == want[1].tobytes()


#: libraries a run of a problem without plots, cvxpy, sweeps, MuJoCo or arm models does not need
_UNUSED = (
    "matplotlib",
    "control",
    "cvxpy",
    "dask",
    "distributed",
    "mujoco",
    "pinocchio",
    "pandas",
)  # jsonschema: a run validates the controller.json it writes


@pytest.mark.slow
def test_synth_run_imports_none_of_the_libraries_it_does_not_use(tmp_path):
    script = (
        "import sys, json\n"
        "from synth.cli import main\n"
        f"code = main(['run', {str(ROOT / 'problems' / 'seed-fig3-13.yaml')!r}, '--out', "
        f"{str(tmp_path / 'out')!r}, '--quiet'])\n"
        f"print(json.dumps([code, sorted(m for m in {_UNUSED!r} if m in sys.modules)]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    code, loaded = json.loads(proc.stdout.strip().splitlines()[-1])
    assert code == 0
    assert loaded == []
