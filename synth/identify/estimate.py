"""H1 and coherence from hammer hits, averaged over the hits, with sdypy-FRF (pyFRF).

``H1 = S_xf / S_ff`` averaged over the hits; the coherence ``|S_xf|^2 / (S_xx S_ff)``
says where the data can be trusted (docs/theory.md section 12). The force record is cut by a
force window just after the impact (the rest of it is noise); an optional exponential
window ``e^{-t/tau_w}`` on the response adds ``1/tau_w`` [1/s] to every ``zeta_i w_i``,
which the fit takes off again. Frequencies in rad/s.
"""

from __future__ import annotations

import math

import numpy as np

from synth.identify.measurement import FrfData, TimeData

__all__ = ["FORCE_LEVEL", "force_window", "h1"]

#: the force window ends a few samples after the last force sample above this fraction of the peak
FORCE_LEVEL = 0.05
#: those few samples
_FORCE_MARGIN = 4


def force_window(data: TimeData) -> float:
    """The force window as a fraction of the record: up to the end of the latest impact, plus a margin."""
    n = data.force.shape[1]
    ends = []
    for f in data.force:
        above = np.nonzero(np.abs(f) >= FORCE_LEVEL * np.max(np.abs(f)))[0]
        ends.append(int(above[-1]))
    return min(1.0, (max(ends) + 1 + _FORCE_MARGIN) / n)


def h1(data: TimeData, *, exponential: float | None = None) -> FrfData:
    """The receptance H1 [m/N] and the coherence of ``data`` on its own frequency lines (0 Hz dropped).

    Parameters
    ----------
    data : TimeData
    exponential : float, optional
        End value in (0, 1] of an exponential window on the response (None: no window).
    """
    import sdypy.FRF  # optional library (extra 'identify')

    resp_window = "none" if exponential is None else f"exponential:{exponential:.12g}"
    est = sdypy.FRF.FRF(
        int(round(data.rate)),
        exc=data.force,
        resp=data.response,
        exc_type="f",
        resp_type=data.response_kind,
        window=(f"force:{force_window(data):.12g}", resp_window),
        frf_estimator="H1",
    )
    frf = est.get_FRF(frf_estimator="H1", frf_form="receptance")[0, 0]
    coherence = np.clip(np.real(est.get_coherence()[0]), 0.0, 1.0)
    w = est.get_w_axis()
    keep = w > 0.0
    decay = 0.0
    if exponential is not None:
        record = (data.force.shape[1] - 1) / data.rate
        decay = -math.log(exponential) / record
    return FrfData(w[keep], frf[keep], "receptance", coherence[keep], hits=data.force.shape[0], window_decay=decay)
