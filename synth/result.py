"""The outcome of a synthesis: the design, its objective, the verdict it was given, and the bound.

A :class:`Result` is a frozen value: it holds the :class:`synth.verdict.Verification`
that :func:`synth.verdict.assess` returned for its design (status, certificate,
sampled loop, diagnosis) and decides nothing itself. Its ``controller.json`` is
written by :mod:`synth.controller.file`.

Terms: *certificate*: defined once in :mod:`synth`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from synth.controller.file import SCHEMA_VERSION, controller_dict, write_controller
from synth.criteria.bounds import BoundReport
from synth.criteria.certify import Certificate
from synth.criteria.sampled_loop import SampledReport
from synth.model.design import Design
from synth.problem.spec import Problem
from synth.verdict import INFEASIBLE, UNVERIFIED, VERIFIED, Verification, assess

__all__ = ["Result", "VERIFIED", "INFEASIBLE", "UNVERIFIED", "SCHEMA_VERSION"]


@dataclass(frozen=True)
class Result:
    """What :func:`synth.synthesize` returns.

    Attributes
    ----------
    problem : Problem
    design : Design or None
        None when the problem is infeasible.
    objective : float or None
        ``J`` of the design (dimensionless).
    verdict : Verification or None
        What :func:`synth.verdict.assess` found for the design; None when the
        problem is infeasible.
    bound : BoundReport
    iterations : int
        Exchange rounds of the chosen start.
    stopped_at : float or None
        The time limit [s] that stopped the search (``synthesize(time_limit=...)``);
        None when the search ran to its end.
    search_note : str or None
        A step the search could not take, said in :attr:`diagnosis` (a design again with
        the default walls imposed, refused because the problem is too large for it).
    """

    problem: Problem
    design: Design | None
    objective: float | None
    verdict: Verification | None
    bound: BoundReport
    iterations: int = 0
    stopped_at: float | None = None
    search_note: str | None = None

    def __post_init__(self):
        if (self.design is None) != (self.verdict is None):
            raise ValueError("Result: give a design with its verdict, or neither (infeasible)")
        if self.verdict is not None and (self.verdict.design != self.design or self.verdict.problem != self.problem):
            raise ValueError(
                "Result: the verdict is not of this design on this problem; "
                "assess the design and problem the result holds"
            )

    @staticmethod
    def infeasible(problem: Problem, bound: BoundReport) -> "Result":
        """The result of a problem the bound rules out: no design."""
        return Result(problem, None, None, None, bound, 0)

    @staticmethod
    def from_design(
        problem: Problem,
        design: Design,
        objective: float,
        cert: Certificate,
        bound: BoundReport,
        *,
        iterations: int,
        holds: bool | None = None,
    ) -> "Result":
        """The result of a design with the verdict :func:`synth.verdict.assess` gives it (``holds``: the continuous
        criterion, if already known).

        The sampled loop is checked against the required walls
        (:func:`synth.verdict.required_walls`); its margins are added when
        ``runtime.wall_stiffness`` is set and held.
        """
        verdict = assess(problem, design, certificate=cert, continuous=holds, margins=True)
        return Result(problem, design, float(objective), verdict, bound, iterations)

    @property
    def status(self) -> str:
        """``verified``, ``unverified`` (the verdict's) or ``infeasible`` (no design)."""
        return INFEASIBLE if self.verdict is None else self.verdict.status

    @property
    def diagnosis(self) -> tuple[str, ...]:
        """Why the status is not ``verified``; each line names the condition and band (and a time limit that stopped
        the search)."""
        lines = (self.bound.message(),) if self.verdict is None else self.verdict.diagnosis
        if self.search_note is not None and self.status != VERIFIED:
            lines += (f"search: {self.search_note}",)
        if self.stopped_at is not None:
            more = "a lower J" if self.status == VERIFIED else "a lower J or a verified design"
            lines += (
                f"search: stopped at its time limit of {self.stopped_at:g} s; the design is "
                f"the best it held by then (a longer limit may find {more})",
            )
        return lines

    @property
    def misses_default_walls(self) -> bool:
        """Whether a design made without ``runtime.wall_stiffness`` meets its continuous criterion but not the walls
        the status needs by default (:func:`synth.verdict.required_walls`).
        """
        v = self.verdict
        return (
            v is not None
            and self.problem.runtime.wall_stiffness is None
            and v.continuous
            and v.sampled is not None
            and v.sampled.required_holds is False
        )

    def holds_stiffer_walls(self, other: "Result") -> bool:
        """Of two unverified results of one problem, whether this one meets the continuous criterion and its sampled
        loop holds stiffer walls [N/m] than ``other``'s.
        """

        def held(r: Result) -> float:
            v = r.verdict
            walls = v.sampled.stable_wall_range if v is not None and v.sampled is not None else None
            return 0.0 if walls is None else walls[1]

        return self.verdict is not None and self.verdict.continuous and held(self) > held(other)

    @property
    def certificate(self) -> Certificate | None:
        return None if self.verdict is None else self.verdict.certificate

    @property
    def sampled(self) -> SampledReport | None:
        """The sampled loop against walls (:mod:`synth.criteria.sampled_loop`); None when infeasible.

        The verdict's: judged against the required walls (:func:`synth.verdict.required_walls`).
        """
        return None if self.verdict is None else self.verdict.sampled

    def sampled_report(self) -> SampledReport | None:
        """:attr:`sampled` (kept for callers of the earlier method)."""
        return self.sampled

    @property
    def margins(self) -> dict:
        """Worst (3.55) ratio, where, and the tails; empty for an infeasible result."""
        if self.certificate is None:
            return {}
        r = self.certificate.ratio
        return {
            "max_ratio": r.max_ratio,
            "at_frequency": r.at_frequency,
            "limit_low": r.limit_low,
            "limit_high": r.limit_high,
        }

    def to_dict(self) -> dict:
        """The ``controller.json`` content (:func:`synth.controller.file.controller_dict`)."""
        return controller_dict(self)

    def to_json(self, path: str | Path) -> Path:
        """Write ``controller.json`` to ``path`` atomically (:func:`synth.controller.file.write_controller`); returns
        the path."""
        return write_controller(self, path)
