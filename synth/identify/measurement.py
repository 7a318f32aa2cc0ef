"""What a measurement holds once read: an FRF on a frequency axis, or hammer hits as time histories.

Frequencies are in rad/s, times in s, forces in N, responses in m, m/s or m/s^2
(displacement, velocity or acceleration). ``kind`` names what the FRF relates to the
force: ``receptance`` (displacement), ``mobility`` (velocity) or ``accelerance``
(acceleration); docs/theory.md section 12.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synth.errors import ProblemError

__all__ = ["KINDS", "FrfData", "TimeData", "check_frf", "check_time"]

#: FRF kind -> power of s that turns a receptance into it (mobility = s G, accelerance = s^2 G)
KINDS = {"receptance": 0, "mobility": 1, "accelerance": 2}


@dataclass(frozen=True)
class FrfData:
    """One driving-point FRF: ``w`` [rad/s] increasing, ``frf`` complex, ``coherence`` in [0, 1] or None."""

    w: np.ndarray
    frf: np.ndarray
    kind: str
    coherence: np.ndarray | None = None
    hits: int = 0
    #: 1/tau_w [1/s] an exponential window on the response added to every zeta_i w_i (0: none)
    window_decay: float = 0.0


@dataclass(frozen=True)
class TimeData:
    """Hammer hits: ``force`` and ``response`` shaped (hit, sample) at ``rate`` [Hz]; ``response_kind`` d, v or a."""

    rate: float
    force: np.ndarray
    response: np.ndarray
    response_kind: str


def check_frf(data: FrfData, where: str) -> FrfData:
    """``data`` when usable; a :class:`ProblemError` at ``where`` naming the first fault otherwise."""
    w, h = data.w, data.frf
    if w.size < 8:
        raise ProblemError(
            where, f"holds {w.size} frequency lines", "give an FRF of at least 8 lines (the file may be truncated)"
        )
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(h.real)) and np.all(np.isfinite(h.imag))):
        bad = int(np.argmax(~(np.isfinite(w) & np.isfinite(h.real) & np.isfinite(h.imag))))
        raise ProblemError(
            where, f"has a value that is not a number (NaN or inf) at data line {bad + 1}", "remove or repair that line"
        )
    steps = np.diff(w)
    if np.any(steps == 0.0):
        i = int(np.argmax(steps == 0.0))
        raise ProblemError(
            where,
            f"has a duplicate frequency {w[i]:g} rad/s (data lines {i + 1} and {i + 2})",
            "give each frequency once",
        )
    if np.any(steps < 0.0):
        i = int(np.argmax(steps < 0.0))
        raise ProblemError(
            where,
            f"has frequencies that are not increasing ({w[i]:g} then {w[i + 1]:g} rad/s at data line {i + 2})",
            "sort the lines by frequency",
        )
    if w[0] < 0.0:
        raise ProblemError(where, f"starts at a negative frequency ({w[0]:g} rad/s)", "give frequencies >= 0")
    if not np.any(np.abs(h) > 0.0):
        raise ProblemError(where, "is zero at every frequency", "give the measured FRF")
    if data.kind not in KINDS:
        raise ProblemError(
            where,
            f"kind {data.kind!r} is not one of {', '.join(KINDS)}",
            "give --kind receptance, mobility or accelerance",
        )
    return data


def check_time(data: TimeData, where: str) -> TimeData:
    """``data`` when usable; a :class:`ProblemError` at ``where`` naming the first fault otherwise."""
    f, x = data.force, data.response
    if f.shape != x.shape or f.ndim != 2:
        raise ProblemError(
            where,
            f"has force records {f.shape} and response records {x.shape}",
            "give one force and one response record per hit, of equal length",
        )
    if f.shape[1] < 16:
        raise ProblemError(
            where,
            f"has records of {f.shape[1]} samples",
            "give records of at least 16 samples (the file may be truncated)",
        )
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(x))):
        raise ProblemError(where, "has a sample that is not a number (NaN or inf)", "remove or repair the record")
    if not (np.isfinite(data.rate) and data.rate > 0.0):
        raise ProblemError(where, f"has sampling rate {data.rate!r} Hz", "give a positive sampling interval")
    if abs(data.rate - round(data.rate)) > 1e-6 * data.rate:
        # sdypy-FRF takes the sampling rate as a whole number of hertz
        raise ProblemError(
            where, f"has a sampling rate of {data.rate:.9g} Hz, not a whole number of hertz", "resample the records"
        )
    dead = [i for i in range(f.shape[0]) if not np.any(f[i] != 0.0)]
    if dead:
        raise ProblemError(
            where,
            f"force channel of hit {dead[0]} is zero throughout",
            "give the hammer's force record (or leave that hit out)",
        )
    if not np.any(x != 0.0):
        raise ProblemError(where, "response channel is zero throughout", "give the response record at the mount")
    if data.response_kind not in ("d", "v", "a"):
        raise ProblemError(
            where, f"response type {data.response_kind!r} is not displacement, velocity or acceleration", "give --kind"
        )
    return data
