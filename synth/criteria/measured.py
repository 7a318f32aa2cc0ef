"""The data check: a design's criteria on the measured base FRF, at its own frequencies (``base: {measured: DIR}``).

On every line ``w`` [rad/s] of the measurement where the coherence is good, the loop's
``c`` and ``delta`` are those of the model (:func:`synth.model.loop.combine`) with the
measured receptance ``G_b(j w)`` in place of the modes' sum. Then

- the (3.55) ratio ``|delta| / d(c)`` (:func:`synth.model.loop.phase_radius`) must stay below 1
  with ``robustness.phase: unknown`` (the measured magnitude is the base's; gamma, which
  covers the fit's residual, is not applied to the data themselves);
- ``T`` must not cross the negative real axis between two adjacent good lines
  (``v = (c + delta)/(1 + delta)`` passing through the positive real axis,
  :func:`synth.criteria.crossing.crossing_point`), whatever the phase setting.

Between and beyond the measured lines the certificate on the identified box judges.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from synth.criteria.criterion import Criterion, Evidence
from synth.criteria.crossing import crossing_point
from synth.identify.store import load_measured
from synth.model.cplx import Cplx, jw
from synth.model.design import Design
from synth.model.loop import admittance, combine, filter_response, model_designs, phase_radius, terms
from synth.model.plant import plant_of
from synth.problem.kinds import Phase
from synth.problem.spec import Problem

__all__ = ["DataCheck", "check_measured", "MeasuredData", "MEASURED"]


@dataclass(frozen=True)
class DataCheck:
    """The criteria on the measured FRF: worst ratio and where, crossings ``(w [rad/s], T [m/N])``."""

    folder: str
    lines: int
    band: tuple[float, float]
    max_ratio: float
    at_frequency: float
    crossings: tuple[tuple[float, float], ...]
    ratio_required: bool

    @property
    def holds(self) -> bool:
        return not self.crossings and (not self.ratio_required or self.max_ratio < 1.0)

    def failures(self) -> list[str]:
        """One line per failing criterion (empty when the check holds)."""
        out = []
        if self.ratio_required and self.max_ratio >= 1.0:
            out.append(
                f"data check: (3.55) ratio on the measured base FRF is {self.max_ratio:.4g} >= 1 "
                f"at {self.at_frequency:.6g} rad/s"
            )
        out += [
            f"data check: T crosses the negative real axis on the measured base FRF "
            f"near {w:.6g} rad/s (T = {t:.4g} m/N)"
            for w, t in self.crossings
        ]
        return out

    def summary(self) -> str:
        """One line: what was checked and the outcome."""
        verdict = "holds" if self.holds else "FAILS"
        need = "" if self.ratio_required else " (reported, not required)"
        cross = "no crossing" if not self.crossings else f"{len(self.crossings)} crossing(s)"
        return (
            f"{verdict} on {self.lines} measured lines {self.band[0]:.4g}-{self.band[1]:.4g} rad/s "
            "with good coherence: "
            f"(3.55) ratio {self.max_ratio:.4g} at {self.at_frequency:.4g} rad/s{need}, {cross}"
        )


def _crossings(w: np.ndarray, v: np.ndarray, t: np.ndarray, adjacent: np.ndarray) -> list[tuple[float, float]]:
    """Where ``v`` passes through the positive real axis between adjacent lines, with ``T`` interpolated there."""
    out = []
    flip = (np.sign(v[:-1].imag) != np.sign(v[1:].imag)) & (v[:-1].real > 0) & (v[1:].real > 0) & adjacent
    for i in np.nonzero(flip)[0]:
        f = v[i].imag / (v[i].imag - v[i + 1].imag)
        out.append((float(w[i] + f * (w[i + 1] - w[i])), float((t[i] + f * (t[i + 1] - t[i])).real)))
    return out


def check_measured(problem: Problem, design: Design, *, ratio_required: bool | None = None) -> DataCheck:
    """The data check of ``design`` on the measured base of ``problem`` (``base.measured`` must be set).

    ``ratio_required``: whether the (3.55) ratio on the data counts (the problem requires
    :class:`synth.criteria.ratio.Ratio`); by default, with ``robustness.phase: unknown``.
    """
    folder = problem.base.measured
    assert folder is not None
    data = load_measured(folder)
    idx = np.nonzero(data.good)[0]
    w = data.w[idx]
    s = jw(w)
    gb = Cplx(data.receptance[idx].real, data.receptance[idx].imag)
    q = filter_response(design.sections, s)
    worst, at, found = 0.0, float(w[0]) if w.size else 0.0, []
    adjacent = np.diff(idx) == 1
    seen = set()
    for p, modes, dm in model_designs(plant_of(problem), design):
        key = (p.m, p.mp, dm.kp, dm.kd)
        if key in seen:  # the base models differ only in their modes, replaced here by the data
            continue
        seen.add(key)
        t = replace(terms(p, modes, s), gb=gb)
        c, delta = combine(p.scheme, t, q, dm.kp, dm.kd)
        cc, dd = c.to_complex(), delta.to_complex()
        rad = phase_radius(cc)
        ratio = np.abs(dd) / np.where(rad > 0, rad, np.finfo(float).tiny)
        if ratio.size and float(np.max(ratio)) > worst:
            worst, at = float(np.max(ratio)), float(w[int(np.argmax(ratio))])
        found += _crossings(w, crossing_point(cc, dd), admittance(p, s, c, delta).to_complex(), adjacent)
    band = (float(w[0]), float(w[-1])) if w.size else (0.0, 0.0)
    crossings = tuple(sorted(set(found)))
    if ratio_required is None:
        ratio_required = problem.robustness.phase != Phase.KNOWN
    return DataCheck(folder, int(w.size), band, worst, at, crossings, ratio_required)


class MeasuredData(Criterion):
    """The design's criteria on the measured base FRF (``base.measured``): :func:`check_measured`."""

    key = "measured"
    name = "data check"
    continuous = False

    def examine(self, ev: Evidence) -> DataCheck:
        return check_measured(ev.problem, ev.design, ratio_required=ev.requires("ratio"))

    def holds(self, ev: Evidence) -> bool:
        return ev.of(self).holds

    def failures(self, ev: Evidence) -> list[str]:
        return list(ev.of(self).failures())


#: the built-in instance
MEASURED = MeasuredData()
