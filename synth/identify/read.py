"""Reading a measurement: UFF 58 (pyuff) holding an FRF (function type 4) or time histories (type 1), or CSV.

UFF: the FRF's kind comes from the ordinate's specific data type (8 displacement,
11 velocity, 12 acceleration over 13 force); time histories are paired in file order,
a force set (type 13) and a response set (8, 11 or 12) per hit; a coherence set
(function type 6) beside an FRF is kept. CSV: a header row naming the first column's unit,
``frequency [Hz]`` or ``frequency [rad/s]`` then ``real``, ``imag`` (and optionally
``coherence``) columns, or ``time [s]`` then ``force`` and ``response`` columns (several
hits as further force/response pairs); the FRF's or response's unit in its header
(``[m/N]``, ``[m/s/N]``, ``[m/s^2/N]``; ``[m]``, ``[m/s]``, ``[m/s^2]``) gives the kind,
else ``kind``. Frequencies in rad/s once read.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np

from synth.errors import ProblemError
from synth.identify.measurement import KINDS, FrfData, TimeData, check_frf, check_time

__all__ = ["read_measurement", "RESPONSE_OF_KIND"]

RESPONSE_OF_KIND = {"receptance": "d", "mobility": "v", "accelerance": "a"}
#: UFF 58 ``ordinate_spec_data_type`` codes: 8 displacement, 11 velocity, 12 acceleration (the FRF's kind), 13 force
_KIND_OF_CODE = {8: "receptance", 11: "mobility", 12: "accelerance"}
_FORCE = 13
_FIX_KIND = "give --kind receptance, mobility or accelerance"


def read_measurement(path: str | Path, *, kind: str | None = None) -> FrfData | TimeData:
    """The FRF or the hammer hits in ``path`` (``.uff``/``.unv`` or ``.csv``), checked.

    Raises
    ------
    ProblemError
        Naming the file and what is wrong: missing, empty, truncated, not a number,
        frequencies not increasing, a function type that is neither an FRF nor a time
        history, a force channel that is zero.
    """
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise ProblemError(where, "not found", "give the path of a UFF (.uff, .unv) or CSV measurement")
    if path.stat().st_size == 0:
        raise ProblemError(where, "is empty", "give a UFF or CSV file holding the measurement")
    if kind is not None and kind not in KINDS:
        raise ProblemError("--kind", f"{kind!r} is not one of {', '.join(KINDS)}", _FIX_KIND)
    if path.suffix.lower() == ".csv":
        data = _read_csv(path, kind, where)
    else:
        data = _read_uff(path, kind, where)
    return check_frf(data, where) if isinstance(data, FrfData) else check_time(data, where)


def _uff_sets(path: Path, where: str) -> list[dict]:
    import pyuff  # optional library (extra 'identify')

    try:
        uff = pyuff.UFF(str(path))
        types = list(uff.get_set_types())
        sets = uff.read_sets() if types else []
    except Exception as exc:  # pyuff raises bare Exceptions (and others) on a damaged file
        raise ProblemError(
            where,
            f"cannot be read as UFF ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0][:120] if str(exc) else 'no detail'}); it may be truncated",
            "write the file again from the measurement system",
        ) from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    sets = [s for s, t in zip(sets, types) if int(t) == 58]
    if not sets:
        raise ProblemError(
            where, "holds no UFF 58 data set (function data)", "export the FRF or the time histories as UFF 58"
        )
    return sets


def _read_uff(path: Path, kind: str | None, where: str) -> FrfData | TimeData:
    sets = _uff_sets(path, where)
    funcs = sorted({int(s.get("func_type", -1)) for s in sets})
    if 4 in funcs:
        return _uff_frf(sets, kind, where)
    if 1 in funcs:
        return _uff_time(sets, kind, where)
    raise ProblemError(
        where,
        f"holds function type {funcs[0]}, neither an FRF (4) nor a time history (1)",
        "export the FRF (function type 4) or the force and response time histories (type 1)",
    )


def _kind_of(code: int, kind: str | None, where: str) -> str:
    found = _KIND_OF_CODE.get(int(code))
    if found is None and kind is None:
        raise ProblemError(
            where,
            f"does not say whether the response is a displacement, velocity or acceleration (ordinate type {code})",
            _FIX_KIND,
        )
    return kind or found


def _uff_frf(sets: list[dict], kind: str | None, where: str) -> FrfData:
    frf = next(s for s in sets if int(s["func_type"]) == 4)
    coh = next((s for s in sets if int(s["func_type"]) == 6), None)
    w = 2.0 * math.pi * np.asarray(frf["x"], dtype=float)
    h = np.asarray(frf["data"], dtype=complex)
    if w.shape != h.shape:
        raise ProblemError(
            where, f"has {w.size} frequencies for {h.size} FRF values; it may be truncated", "write the file again"
        )
    coherence = None
    if coh is not None:
        coherence = np.asarray(coh["data"], dtype=float)
        if coherence.shape != w.shape:
            raise ProblemError(
                where,
                "has a coherence of another length than its FRF",
                "write the coherence on the FRF's frequency lines",
            )
    keep = w > 0.0
    return FrfData(
        w[keep],
        h[keep],
        _kind_of(frf.get("ordinate_spec_data_type", 0), kind, where),
        None if coherence is None else coherence[keep],
    )


def _uff_time(sets: list[dict], kind: str | None, where: str) -> TimeData:
    series = [s for s in sets if int(s["func_type"]) == 1]
    forces = [s for s in series if int(s.get("ordinate_spec_data_type", 0)) == _FORCE]
    responses = [s for s in series if int(s.get("ordinate_spec_data_type", 0)) != _FORCE]
    if not forces or len(forces) != len(responses):
        raise ProblemError(
            where,
            f"holds {len(forces)} force and {len(responses)} response time histories; it may be truncated",
            "give one force (type 13) and one response record per hit",
        )
    lengths = {np.asarray(s["data"]).size for s in series}
    if len(lengths) != 1:
        raise ProblemError(
            where,
            f"has records of different lengths {sorted(lengths)}; it may be truncated",
            "give records of one length",
        )
    inc = float(forces[0].get("abscissa_inc", 0.0))
    if not (math.isfinite(inc) and inc > 0.0):
        raise ProblemError(where, f"has a sampling interval of {inc!r} s", "give the records' sampling interval")
    rkind = _kind_of(responses[0].get("ordinate_spec_data_type", 0), kind, where)
    return TimeData(
        _uff_rate(inc),
        np.array([np.asarray(s["data"], dtype=float) for s in forces]),
        np.array([np.asarray(s["data"], dtype=float) for s in responses]),
        RESPONSE_OF_KIND[rkind],
    )


#: relative precision of a UFF 58 abscissa increment: written as E13.5, six significant digits
_UFF_INC_PRECISION = 5e-6


def _uff_rate(inc: float) -> float:
    """The sampling rate [Hz] of a UFF 58 sampling interval ``inc`` [s].

    UFF keeps the interval to six significant digits, so 512 Hz (1.953125e-3 s) reads back as
    1.95312e-3 s, 512.0013 Hz. A rate that is a whole number of hertz within that precision is
    that whole number; any other is returned as read (and refused by the time-history check).
    """
    rate = 1.0 / inc
    whole = round(rate)
    return float(whole) if whole > 0 and abs(rate - whole) <= _UFF_INC_PRECISION * rate else rate


#: a CSV's frequency lines within this fraction of a line spacing of an even grid are that grid
_LINE_ROUNDING = 0.01


def _even_lines(w: np.ndarray) -> np.ndarray:
    """``w`` [rad/s] as the even grid from its first line to its last, when every line lies within
    :data:`_LINE_ROUNDING` of a spacing of that grid; ``w`` as read otherwise.

    An FFT gives its lines on an even grid, and a CSV keeps them to the digits it was written with:
    0.149123 Hz lines printed to 6 decimals are uneven by 7e-6 of a spacing, and the fit needs them even.
    A grid that is really uneven (a missing line, log spacing) is kept, to be refused where even lines
    are needed.
    """
    if w.size < 3:
        return w
    grid = np.linspace(w[0], w[-1], w.size)
    step = (w[-1] - w[0]) / (w.size - 1)
    return grid if step > 0 and np.max(np.abs(w - grid)) <= _LINE_ROUNDING * step else w


_UNIT = re.compile(r"\[([^\]]*)\]")
_FRF_UNITS = {
    "m/n": "receptance",
    "m/s/n": "mobility",
    "(m/s)/n": "mobility",
    "m/s^2/n": "accelerance",
    "(m/s^2)/n": "accelerance",
    "m/s2/n": "accelerance",
}
_RESPONSE_UNITS = {"m": "receptance", "m/s": "mobility", "m/s^2": "accelerance", "m/s2": "accelerance"}


def _unit(header: str) -> str | None:
    match = _UNIT.search(header)
    return match.group(1).strip().lower().replace(" ", "") if match else None


def _csv_rows(path: Path, where: str) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    if len(rows) < 2:
        raise ProblemError(
            where, "has no data rows under its header", "give a header row and one row per frequency line or sample"
        )
    header = [c.strip() for c in rows[0]]
    try:
        values = np.array([[float(c) for c in r] for r in rows[1:]], dtype=float)
    except ValueError as exc:
        raise ProblemError(
            where,
            f"has a value that is not a number ({str(exc).split(':')[-1].strip()})",
            "write numbers only under the header",
        ) from None
    if values.ndim != 2 or values.shape[1] != len(header):
        raise ProblemError(
            where,
            f"has rows of another length than its header of {len(header)} columns; it may be truncated",
            "give every row one value per header column",
        )
    return header, values


def _read_csv(path: Path, kind: str | None, where: str) -> FrfData | TimeData:
    header, v = _csv_rows(path, where)
    first = header[0].lower()
    unit = _unit(header[0])
    if first.startswith("time"):
        if unit not in (None, "s") or len(header) < 3 or len(header) % 2 != 1:
            raise ProblemError(
                where,
                "time columns must be 'time [s]' then force and response pairs",
                "write the header as time [s], force [N], response [m/s^2], ...",
            )
        dt = np.diff(v[:, 0])
        if not np.all(dt > 0):
            raise ProblemError(where, "has times that are not increasing", "sort the rows by time")
        rkind = kind or _RESPONSE_UNITS.get(_unit(header[2]) or "")
        if rkind is None:
            raise ProblemError(where, f"does not give the response's unit in its header ({header[2]!r})", _FIX_KIND)
        return TimeData(1.0 / float(np.mean(dt)), v[:, 1::2].T.copy(), v[:, 2::2].T.copy(), RESPONSE_OF_KIND[rkind])
    if not first.startswith("freq") or unit not in ("hz", "rad/s") or len(header) not in (3, 4):
        raise ProblemError(
            where,
            f"header {','.join(header)!r} is neither 'frequency [Hz] or [rad/s], real, imag[, coherence]' "
            "nor 'time [s], force, response'",
            "write the header as frequency [Hz], real [m/N], imag [m/N]",
        )
    w = _even_lines(v[:, 0] * (2.0 * math.pi if unit == "hz" else 1.0))
    fkind = kind or _FRF_UNITS.get(_unit(header[1]) or "")
    if fkind is None:
        raise ProblemError(where, f"does not give the FRF's unit in its header ({header[1]!r})", _FIX_KIND)
    coherence = v[:, 3] if len(header) == 4 else None
    return FrfData(w, v[:, 1] + 1j * v[:, 2], fkind, coherence)
