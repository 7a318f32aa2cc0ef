"""Simulated impact-hammer tests on a known base, written as UFF 58 time histories with pyuff.

The base is a sum of modes ``1/(m s^2 + b s + k)`` (masses in kg, damping in N s/m,
stiffness in N/m). Each hit is a short half-sine force pulse; the response at the mount
(displacement, velocity or acceleration) follows from the exact first-order-hold
discretisation of the modes (exact for a force that is linear between samples), then
noise is added to both channels. Times in s, rates in Hz, forces in N.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.atomic import write_bytes_atomic
from synth.identify.measurement import KINDS, TimeData

__all__ = ["HammerTest", "simulate", "write_time_uff", "write_frf_uff", "UFF_TYPES"]

#: UFF 58 ordinate specific data type: response kind -> code, and the force's code
UFF_TYPES = {"d": 8, "v": 11, "a": 12, "force": 13}
_KIND_OF_RESPONSE = {"d": "receptance", "v": "mobility", "a": "accelerance"}


@dataclass(frozen=True)
class HammerTest:
    """How the test is run: ``hits`` records of ``duration`` [s] at ``rate`` [Hz].

    ``force_noise`` [N] and ``response_noise`` (a fraction of each hit's peak response)
    are standard deviations of white noise; ``pulse`` [s] the hammer's contact time.
    """

    rate: float = 256.0
    duration: float = 8.0
    hits: int = 4
    pulse: float = 0.01
    amplitude: float = 100.0
    force_noise: float = 0.02
    response_noise: float = 0.002
    response: str = "a"
    seed: int = 0


def _state_space(modes) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the summed modes with outputs displacement, velocity, acceleration."""
    n = len(modes)
    a = np.zeros((2 * n, 2 * n))
    b = np.zeros((2 * n, 1))
    c = np.zeros((3, 2 * n))
    d = np.zeros((3, 1))
    for i, (m, bb, k) in enumerate(modes):
        a[2 * i, 2 * i + 1] = 1.0
        a[2 * i + 1, 2 * i] = -k / m
        a[2 * i + 1, 2 * i + 1] = -bb / m
        b[2 * i + 1, 0] = 1.0 / m
        c[0, 2 * i] = 1.0
        c[1, 2 * i + 1] = 1.0
        c[2, :] += a[2 * i + 1, :]
        d[2, 0] += 1.0 / m
    return a, b, c, d


def _pulse(test: HammerTest, rng: np.random.Generator, n: int) -> np.ndarray:
    t = np.arange(n) / test.rate
    start = rng.uniform(0.02, 0.05)
    amp = test.amplitude * rng.uniform(0.8, 1.2)
    u = (t - start) / test.pulse
    return np.where((u > 0.0) & (u < 1.0), amp * np.sin(np.pi * np.clip(u, 0.0, 1.0)), 0.0)


def simulate(modes, test: HammerTest = HammerTest()) -> TimeData:
    """The hits of ``test`` on the base ``modes`` (rows ``(mass, damping, stiffness)`` in SI units).

    Deterministic: the same ``test.seed`` gives the same records, bit for bit.
    """
    from scipy.signal import cont2discrete, dlsim  # heavy import

    rng = np.random.default_rng(test.seed)
    n = int(round(test.duration * test.rate))
    a, b, c, d = _state_space(np.asarray(modes, dtype=float))
    sys_d = cont2discrete((a, b, c, d), 1.0 / test.rate, method="foh")
    row = "dva".index(test.response)
    forces, responses = [], []
    for _ in range(test.hits):
        f = _pulse(test, rng, n)
        _, y, _ = dlsim(sys_d[:4] + (1.0 / test.rate,), f)
        x = y[:, row]
        forces.append(f + test.force_noise * rng.standard_normal(n))
        responses.append(x + test.response_noise * np.max(np.abs(x)) * rng.standard_normal(n))
    return TimeData(test.rate, np.array(forces), np.array(responses), test.response)


def _set58(func_type: int, data, *, inc: float, ordinate: int, denominator: int, case: int, x=None) -> dict:
    import pyuff  # optional library (extra 'identify')

    return pyuff.prepare_58(
        binary=0,
        func_type=func_type,
        rsp_node=1,
        rsp_dir=1,
        ref_node=1,
        ref_dir=1,
        load_case_id=case,
        id1="synth simulated hammer test",
        data=data,
        x=x,
        abscissa_min=0.0,
        abscissa_inc=inc,
        abscissa_spec_data_type=17 if func_type == 1 else 18,
        ordinate_spec_data_type=ordinate,
        orddenom_spec_data_type=denominator,
        abscissa_spacing=1,
    )


def write_time_uff(path: str | Path, data: TimeData) -> Path:
    """Write the hits of ``data`` to ``path`` as UFF 58 type-1 sets (force, response per hit), ASCII."""
    sets = []
    t = np.arange(data.force.shape[1]) / data.rate
    for i in range(data.force.shape[0]):
        sets.append(
            _set58(1, data.force[i], inc=1.0 / data.rate, ordinate=UFF_TYPES["force"], denominator=0, case=i + 1, x=t)
        )
        sets.append(
            _set58(
                1,
                data.response[i],
                inc=1.0 / data.rate,
                ordinate=UFF_TYPES[data.response_kind],
                denominator=0,
                case=i + 1,
                x=t,
            )
        )
    return _write_uff(path, sets)


def write_frf_uff(
    path: str | Path, w: np.ndarray, frf: np.ndarray, kind: str, coherence: np.ndarray | None = None
) -> Path:
    """Write one FRF (``w`` [rad/s], complex ``frf`` of ``kind``) as a UFF 58 type-4 set, its coherence as type 6."""
    if kind not in KINDS:
        raise ValueError(f"kind {kind!r} is not one of {', '.join(KINDS)}")
    code = {v: UFF_TYPES[k] for k, v in _KIND_OF_RESPONSE.items()}[kind]
    f = np.asarray(w, dtype=float) / (2.0 * np.pi)
    inc = float(f[1] - f[0]) if f.size > 1 else 0.0
    sets = [
        _set58(4, np.asarray(frf, dtype=complex), inc=inc, ordinate=code, denominator=UFF_TYPES["force"], case=1, x=f)
    ]
    if coherence is not None:
        sets.append(_set58(6, np.asarray(coherence, dtype=float), inc=inc, ordinate=0, denominator=0, case=1, x=f))
    return _write_uff(path, sets)


def _write_uff(path: str | Path, sets: list[dict]) -> Path:
    """Write ``sets`` to ``path`` as one UFF file: pyuff writes them into a scratch folder, and the bytes replace
    ``path`` atomically (:func:`synth.atomic.write_bytes_atomic`), so an earlier file is never half-overwritten."""
    import tempfile

    import pyuff  # optional library (extra 'identify')

    with tempfile.TemporaryDirectory() as scratch:
        written = Path(scratch) / "sets.uff"
        pyuff.UFF(str(written)).write_sets(sets, mode="add")
        data = written.read_bytes()
    return write_bytes_atomic(path, data)
