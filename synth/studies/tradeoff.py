"""The price of stiff walls: the best ``J`` against the stiffest wall the sampled loop holds.

For the problem's filter structure and each sample time ``Ts`` [s], the walls
required are ``[runtime.wall_range[0], k_max]`` [N/m] for ``k_max`` on a log grid;
each point is a synthesis with ``runtime.wall_stiffness`` set
(the exact-derivative constraint of :mod:`synth.synthesis.backends._wall_rows`), continued from the point before it
(the first from the continuous optimum; when that fails, from the continuous
optimum, then from the full scan and multi-start, and last with the SLSQP
backend :mod:`synth.synthesis.backends.sampled_scipy`; each verified design is refined
again with the exact derivatives from itself while that lowers ``J``), and every verified point is written as
a ``controller.json``. A design that holds a wider range also holds every
narrower one, so the curve is made monotone: where the next point's verified
design is better, it is re-verified on the narrower range and taken.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synth.atomic import write_bytes_atomic
from synth.errors import ProblemError
from synth.plots import png, pyplot
from synth.problem.section_kinds import Rational, Repeat, structure_named
from synth.problem.spec import Problem, load_problem
from synth.synthesis.analysis import analyze
from synth.synthesis.core import SAMPLED_BACKEND, synthesize

__all__ = ["Tradeoff", "TradeoffPoint", "point_dir", "suggestions", "tradeoff"]


@dataclass(frozen=True)
class TradeoffPoint:
    """One point: sample time [s], stiffest wall required [N/m], and the best verified design found (or None)."""

    sample_time: float
    wall_max: float
    result: object | None
    seconds: float
    path: Path | None = None

    @property
    def verified(self) -> bool:
        return self.result is not None and self.result.status == "verified"

    @property
    def objective(self) -> float | None:
        return float(self.result.objective) if self.verified else None


@dataclass(frozen=True)
class Tradeoff:
    """All points, per sample time, and the continuous optimum beside them."""

    problem: Problem
    points: tuple[TradeoffPoint, ...]
    continuous: object
    notes: tuple[str, ...] = field(default=())

    def table(self) -> str:
        """The table ``synth tradeoff`` prints: ``J`` per sample time (columns) and stiffest wall (rows)."""
        ts = sorted({p.sample_time for p in self.points}, reverse=True)
        walls = sorted({p.wall_max for p in self.points})
        head = ["wall max [N/m]"] + [f"J at Ts={t:g} s" for t in ts]
        rows = [head]
        for k in walls:
            row = [f"{k:.3g}"]
            for t in ts:
                p = next(q for q in self.points if q.sample_time == t and q.wall_max == k)
                row.append(f"{p.objective:.4g}" if p.verified else "not held")
            rows.append(row)
        width = [max(len(r[i]) for r in rows) for i in range(len(head))]
        out = ["  ".join(c.rjust(w) for c, w in zip(r, width)) for r in rows]
        c = self.continuous
        if c is not None and c.design is not None:
            rep = c.sampled_report()
            held = rep.stable_wall_range
            out.append(
                "continuous optimum (no sampled constraint): J = "
                f"{c.objective:.4g}, status {c.status}; its sampled loop at "
                f"Ts = {rep.sample_time:g} s holds walls "
                + ("none from the softest" if held is None else f"[{held[0]:.3g}, {held[1]:.3g}] N/m")
            )
        out += list(self.notes)
        return "\n".join(out)

    def plot(self, path: str | Path) -> Path:
        """Write the curve (J against the stiffest wall held, one line per sample time) as a PNG."""
        fig, ax = pyplot().subplots(figsize=(6.4, 4.2))
        for t in sorted({p.sample_time for p in self.points}, reverse=True):
            pts = [p for p in self.points if p.sample_time == t and p.verified]
            if pts:
                ax.plot([p.wall_max for p in pts], [p.objective for p in pts], "o-", label=f"Ts = {t * 1e3:g} ms")
        c = self.continuous
        if c is not None and c.design is not None:
            ax.axhline(c.objective, color="k", ls="--", lw=0.8, label="continuous optimum")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("stiffest wall held by the sampled loop [N/m]")
        ax.set_ylabel("J (mean |T/G_d - 1|^2 over the band)" if self.problem.objective.type == "band_l2" else "J")
        ax.set_title(
            f"{self.problem.name}: {self.problem.filter.structure} Q, {self.problem.runtime.delay_samples} sample delay"
        )
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
        return write_bytes_atomic(Path(path), png(fig, dpi=120))


def point_dir(out: str | Path, sample_time: float, wall_max: float) -> Path:
    """``out/Ts_<Ts>/wall_<k_max>``: where the controller of one point is written."""
    return Path(out) / f"Ts_{sample_time:.3e}" / f"wall_{wall_max:.3e}"


def _at(problem: Problem, sample_time: float, wall_max: float) -> Problem:
    """``problem`` at one point: ``runtime.sample_time`` [s] and ``runtime.wall_stiffness`` up to ``wall_max`` [N/m].

    Raises
    ------
    ProblemError
        When the problem cannot be a trade-off point (e.g. a grid too large for the sampled
        constraint), naming the point.
    """
    data = problem.model_dump(mode="python")
    lo = problem.runtime.wall_range[0]
    data["runtime"] = {**data["runtime"], "sample_time": sample_time, "wall_stiffness": [lo, wall_max]}
    if data["runtime"].get("prewarp") is not None and data["runtime"]["prewarp"] >= math.pi / sample_time:
        data["runtime"]["prewarp"] = None
    try:
        return load_problem(data)
    except ProblemError as err:
        point = f"at the trade-off point Ts = {sample_time:g} s, runtime.wall_stiffness [{lo:g}, {wall_max:.3g}] N/m"
        raise ProblemError(err.path, f"{err.what} {point}", err.fix) from None


def suggestions(problem: Problem, sample_time: float, wall_max: float) -> str:
    """What to try when no design holds walls up to ``wall_max`` [N/m] at ``sample_time`` [s]: a higher order, a
    shorter sample time, a lower servo scale."""
    f = problem.filter
    rule = structure_named(f.structure)
    higher = (
        f"order: {f.order + 1}"
        if isinstance(rule, Rational)
        else f"sections: {f.sections + 1}"
        if isinstance(rule, Repeat)
        else "structure: rational"
    )
    alpha = ""
    if problem.servo is not None and problem.servo.alpha is not None:
        alpha = f", or a lower servo scale (servo.alpha below {problem.servo.alpha.min:g})"
    return (
        f"no {f.structure} design held walls up to {wall_max:.3g} N/m at Ts = "
        f"{sample_time:g} s; try a higher-order filter ({higher}), "
        f"a shorter sample time (below {sample_time:g} s){alpha}"
    )


def tradeoff(
    problem: Problem | dict | str,
    *,
    wall_max: tuple[float, float],
    sample_times=(1e-3, 5e-4, 2.5e-4),
    points: int = 4,
    out: str | Path | None = None,
    progress=None,
) -> Tradeoff:
    """Best ``J`` against the stiffest wall held, for each sample time.

    Parameters
    ----------
    problem : Problem, dict or path
        Its filter structure, servo and objective are kept; ``runtime.wall_range[0]``
        is the softest wall required [N/m].
    wall_max : (float, float)
        Range [N/m] of the stiffest wall required, ``points`` log-spaced values.
    sample_times : sequence of float
        [s].
    out : path, optional
        Write every verified point to ``point_dir(out, Ts, k_max)/controller.json``.
    progress : callable, optional
        ``progress(done, total, note)`` after each point.

    Returns
    -------
    Tradeoff
    """
    problem = load_problem(problem)
    walls = np.logspace(math.log10(wall_max[0]), math.log10(wall_max[1]), max(1, int(points)))
    at = {(float(ts), float(k)): _at(problem, float(ts), float(k)) for ts in sample_times for k in walls}
    base = problem.model_dump(mode="python")
    base["runtime"] = {**base["runtime"], "wall_stiffness": None}
    continuous = synthesize(load_problem(base))
    pts: list[TradeoffPoint] = []
    notes: list[str] = []
    total = len(sample_times) * walls.size
    for ts in sample_times:
        row: list[TradeoffPoint] = []
        start = continuous.design if continuous.design is not None else None
        for k in walls:
            t0 = time.perf_counter()
            res = _point(at[float(ts), float(k)], start, continuous)
            if res.status == "verified":
                start = res.design
            row.append(TradeoffPoint(float(ts), float(k), res, time.perf_counter() - t0))
            if progress is not None:
                progress(len(pts) + len(row), total, "trade-off points")
        row = _monotone(problem, row)
        held = [p for p in row if p.verified]
        if len(held) < len(row):
            first_bad = next(p for p in row if not p.verified)
            notes.append(suggestions(problem, float(ts), first_bad.wall_max))
        pts += row
    if out is not None:
        pts = _written(pts, out)
    return Tradeoff(problem, tuple(pts), continuous, tuple(notes))


def _point(prob: Problem, start, continuous):
    """The best verified synthesis of one point: from ``start``, the continuous optimum, a multi-start, the SLSQP
    backend; refined while that lowers ``J`` (:func:`_polished`)."""
    res = synthesize(prob, start=start, starts=1) if start is not None else synthesize(prob, starts=1)
    fallbacks = []
    if start is not continuous.design and continuous.design is not None:
        # the continuation lost its way: start again from the continuous optimum
        fallbacks.append(lambda: synthesize(prob, start=continuous.design))
    # then the full scan and multi-start; last, the SLSQP backend's eigenvalue search
    fallbacks += [lambda: synthesize(prob, starts=3), lambda: synthesize(prob, starts=3, backend=SAMPLED_BACKEND)]
    for run in fallbacks:
        if res.status == "verified":
            break
        alt = run()
        res = alt if alt.status == "verified" else res
    return _polished(prob, res) if res.status == "verified" else res


def _polished(prob: Problem, res, rounds: int = 6):
    """``res`` refined again with the exact derivatives from its own design, while that is verified and lowers ``J``.

    The sampled constraint is centred at each solve's start, and a synthesis stops
    re-centring once ``J`` falls by less than 0.1 % a round; a curve point is worth
    the rounds after that, up to ``rounds`` of them, until one gains less than 1e-9
    of ``J``.
    """
    for _ in range(rounds):
        again = synthesize(prob, start=res.design)
        if again.status != "verified" or again.objective > res.objective * (1.0 - 1e-9):
            break
        res = again
    return res


def _monotone(problem: Problem, row: list[TradeoffPoint]) -> list[TradeoffPoint]:
    """The row with each point replaced by the next stiffer one's design when that holds here and is better: a design
    holding the wider range holds the narrower one too."""
    row = list(row)
    for i in range(len(row) - 2, -1, -1):
        nxt = row[i + 1]
        if nxt.verified and (not row[i].verified or nxt.objective < row[i].objective - 1e-12):
            alt = analyze(_at(problem, row[i].sample_time, row[i].wall_max), nxt.result.design)
            if alt.status == "verified":
                row[i] = TradeoffPoint(row[i].sample_time, row[i].wall_max, alt, row[i].seconds)
    return row


def _written(pts, out) -> list[TradeoffPoint]:
    """Every verified point's ``controller.json`` written under ``out`` (:func:`point_dir`), its path recorded."""
    written = []
    for p in pts:
        if p.verified:
            path = p.result.to_json(point_dir(out, p.sample_time, p.wall_max) / "controller.json")
            written.append(TradeoffPoint(p.sample_time, p.wall_max, p.result, p.seconds, path))
        else:
            written.append(p)
    return written
