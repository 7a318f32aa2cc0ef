"""Reading back a ``synth identify`` folder: the measured FRF that ``base: {measured: DIR}`` keeps.

Frequencies in rad/s, the receptance in m/N.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.errors import ProblemError

__all__ = ["MeasuredFrf", "load_measured"]


@dataclass(frozen=True)
class MeasuredFrf:
    """The measured receptance ``G_b(j w)`` [m/N] at ``w`` [rad/s]; ``good`` where the coherence is trusted."""

    w: np.ndarray
    receptance: np.ndarray
    good: np.ndarray
    coherence_threshold: float


def load_measured(folder: str | Path) -> MeasuredFrf:
    """The measured FRF of a ``synth identify`` folder (its ``identify.json``)."""
    path = Path(folder) / "identify.json"
    try:
        body = json.loads(path.read_text())
        m = body["measured"]
        w = np.asarray(m["w"], dtype=float)
        g = np.asarray(m["receptance_real"], dtype=float) + 1j * np.asarray(m["receptance_imag"], dtype=float)
        coh = m.get("coherence")
        threshold = float(m.get("coherence_threshold", 0.9))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ProblemError(
            "base.measured",
            f"{str(path)!r} cannot be read ({type(exc).__name__})",
            "give a folder written by synth identify",
        ) from None
    good = np.ones(w.size, bool) if coh is None else np.asarray(coh, dtype=float) >= threshold
    if w.shape != g.shape or w.shape != good.shape:
        raise ProblemError(
            "base.measured",
            f"{str(path)!r} holds a measured FRF of mismatched lengths",
            "write the folder again with synth identify",
        )
    return MeasuredFrf(w, g, good, threshold)
