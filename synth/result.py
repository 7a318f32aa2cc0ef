"""The outcome of a synthesis: status, design, objective, certificate, and its JSON form.

``controller.json`` stands alone: it carries the validated problem, the
controller (servo gains, filter and prefilter polynomials in descending powers
of s, time constants in s) and what was proven about it. Infinite values
(an unbounded wall interval) are written as ``null``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from synth.atomic import write_text_atomic
from synth.criteria.bounds import BoundReport
from synth.criteria.certify import Certificate
from synth.model.loop import Design, filter_polys, plant_of, prefilter_polys
from synth.problem.spec import Problem

if TYPE_CHECKING:
    from synth.criteria.sampled import SampledReport

__all__ = ["Result", "VERIFIED", "INFEASIBLE", "UNVERIFIED", "SCHEMA_VERSION"]

VERIFIED = "verified"
INFEASIBLE = "infeasible"
UNVERIFIED = "unverified"
SCHEMA_VERSION = "1.2"


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _list(a):
    return [_num(v) for v in np.asarray(a, dtype=float).ravel()]


def _discrete(problem: Problem, design: Design, plant) -> dict | None:
    """The ``discrete`` section (:mod:`synth.controller.file`) at the problem's runtime settings; None if they cannot be used."""
    from synth.errors import DesignError
    from synth.controller.file import discrete_for, discrete_section

    try:
        return discrete_section(discrete_for(problem, design, plant=plant))
    except DesignError:  # e.g. a prewarp at or above the Nyquist frequency; synth export says why
        return None


@dataclass(frozen=True)
class Result:
    """What :func:`synth.synthesize` returns.

    Attributes
    ----------
    status : {"verified", "infeasible", "unverified"}
    problem : Problem
    design : Design or None
        None when the problem is infeasible.
    objective : float or None
        ``J`` of the design (dimensionless).
    certificate : Certificate or None
    bound : BoundReport
    diagnosis : tuple of str
        Why the status is not ``verified``; each line names the condition and band.
    iterations : int
        Exchange rounds of the chosen start.
    sampled : SampledReport or None
        The sampled loop against walls (:mod:`synth.criteria.sampled`); None when
        infeasible. :func:`synth.synthesize` runs that check only when
        ``runtime.wall_stiffness`` requires it; :meth:`sampled_report` (and so
        ``to_dict``/``to_json``) runs it on first use otherwise.
    """

    status: str
    problem: Problem
    design: Design | None
    objective: float | None
    certificate: Certificate | None
    bound: BoundReport
    diagnosis: tuple[str, ...] = field(default=())
    iterations: int = 0
    sampled: SampledReport | None = None

    @staticmethod
    def infeasible(problem: Problem, bound: BoundReport) -> "Result":
        return Result(INFEASIBLE, problem, None, None, None, bound, (bound.message(),), 0)

    @staticmethod
    def from_design(
        problem: Problem, design: Design, objective: float, cert: Certificate, bound: BoundReport, *, iterations: int, holds: bool | None = None
    ) -> "Result":
        """Result of a design; the status comes from :func:`synth.verify.assess` (``holds``: the continuous criterion, if already known)."""
        from synth.verify import assess

        v = assess(problem, design, certificate=cert, continuous=holds, sampled=False)
        report = v.sampled
        if report is not None and report.required_holds:
            import dataclasses

            from synth.criteria.sampled import sampled_margins

            report = dataclasses.replace(report, margins=sampled_margins(plant_of(problem), design, problem.runtime))
        return Result(v.status, problem, design, float(objective), cert, bound, v.diagnosis, iterations, report)

    def sampled_report(self):
        """The sampled-loop report, computed on first use when synthesis did not need it."""
        if self.sampled is None and self.design is not None:
            from synth.model.loop import plant_of
            from synth.criteria.sampled import check_sampled

            object.__setattr__(self, "sampled", check_sampled(plant_of(self.problem), self.design, self.problem.runtime))
        return self.sampled

    @property
    def margins(self) -> dict:
        """Worst (3.55) ratio, where, and the tails; empty for an infeasible result."""
        if self.certificate is None:
            return {}
        r = self.certificate.ratio
        return {"max_ratio": r.max_ratio, "at_frequency": r.at_frequency, "limit_low": r.limit_low, "limit_high": r.limit_high}

    def to_dict(self) -> dict:
        """The ``controller.json`` content."""
        out = {
            "schema_version": SCHEMA_VERSION,
            "status": self.status,
            "diagnosis": list(self.diagnosis),
            "problem": self.problem.model_dump(mode="json"),
            "bound": {
                "feasible": self.bound.feasible,
                "peak": _num(self.bound.peak),
                "at_frequency": _num(self.bound.at_frequency),
                "band": None if self.bound.band is None else _list(self.bound.band),
                "alpha": None if self.bound.alpha is None else _num(self.bound.alpha),
                "alpha_below": None if self.bound.alpha_below is None else _num(self.bound.alpha_below),
                "low_limit": _num(self.bound.low_limit),
            },
        }
        report = self.sampled_report()
        out["sampled"] = None if report is None else report.to_dict()
        if self.design is None:
            out.update(servo=None, filter=None, prefilter=None, objective=None, robustness=None, stability=None, nyquist=[], contact=None, discrete=None)
            return out
        d = self.design
        plant = plant_of(self.problem)
        nq, dq = filter_polys(d)
        pn, pd = prefilter_polys(plant, d)
        out["servo"] = (
            None if d.scheme == "force" else {"alpha": None if d.alpha is None else _num(d.alpha), "kp": _num(d.kp), "kd": _num(d.kd), "form": "G_s(s) = kd s + kp"}
        )
        out["filter"] = {
            "structure": d.structure,
            "num": _list(nq),
            "den": _list(dq),
            "sections": d.params.get("sections") or [{"tau1": _num(n[0]), "tau2": _num(de[0])} for n, de in d.sections],
        }
        out["prefilter"] = {
            "kind": "G_f" if d.scheme == "position" else "force_feedforward",
            "form": "G_f = (1 + G_s G_m)/(G_s G_m) G_d / Q - 1/G_s" if d.scheme == "position" else "(m/m_d)/Q - 1",
            "num": _list(pn),
            "den": _list(pd),
        }
        out["objective"] = {"type": self.problem.objective.type, "value": _num(self.objective), "band": list(self.problem.objective.band)}
        cert = self.certificate
        r = cert.ratio
        out["robustness"] = {
            "criterion": "(3.55), base phase unknown",
            "max_ratio": _num(r.max_ratio),
            "at_frequency": _num(r.at_frequency),
            "target": self.problem.robustness.max_ratio,
            "limit_low": _num(r.limit_low),
            "limit_high": _num(r.limit_high),
            "holds": r.holds,
            "method": r.method,
        }
        out["stability"] = [{"scenario": i, "stable": s.stable, "max_pole_real": _num(s.max_pole_real)} for i, s in enumerate(cert.scenarios)]
        out["nyquist"] = [
            {"scenario": i, "w": _num(c.w), "T": _num(c.value), "wall_stiffness": _num(c.wall_stiffness)}
            for i, s in enumerate(cert.scenarios)
            for c in s.crossings
        ]
        out["contact"] = {
            "method": "exact: positive real roots of Im N(jw)D(-jw); wall intervals from roots of D + k_e N",
            "unstable_walls": [{"scenario": i, "min": _num(lo), "max": _num(hi)} for i, s in enumerate(cert.scenarios) for lo, hi in s.unstable_walls],
        }
        out["discrete"] = _discrete(self.problem, d, plant)
        return out

    def to_json(self, path: str | Path) -> Path:
        """Write ``controller.json`` to ``path`` atomically; returns the path."""
        text = json.dumps(self.to_dict(), indent=2, sort_keys=False, allow_nan=False) + "\n"
        return write_text_atomic(path, text)
