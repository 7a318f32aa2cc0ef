"""The stiffest wall the rig holds in MuJoCo, against the sampled loop's prediction.

:func:`predicted_limit` reads :func:`synth.criteria.sampled_loop.check_sampled`: the top of the stable
interval of walls [N/m] that contains a given wall. :func:`measured_limit` bisects the wall
stiffness in log coordinates between a wall at which the MuJoCo run settles (``settled`` of
:func:`synth.engine.contact_test.engine_run`) and one at which it does not, from a bracket around
a starting guess, in a fixed number of runs.

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.criteria.sampled_loop import check_sampled
from synth.engine.contact_test import engine_run
from synth.engine.rig import Rig
from synth.model.design import Design
from synth.model.plant import plant_of
from synth.problem.spec import Experiment, Problem

__all__ = ["WallLimit", "holds", "measured_limit", "predicted_limit"]


def holds(series: dict, summary: dict) -> bool:
    """Whether a run held the wall: it settled, or over its last two seconds contact held and
    the peak-to-peak contact force of the last second is below 3/4 of the second before
    (a decay rate below about -0.29 1/s)."""
    if summary["settled"]:
        return True
    t, force, inside = series["t"], series["contact_force"], series["in_contact"]
    end = t[-1]
    last, before = t >= end - 1.0, (t >= end - 2.0) & (t < end - 1.0)
    if not np.any(before) or not np.all(inside[t >= end - 2.0] > 0.5):
        return False
    return bool(np.ptp(force[last]) < 0.75 * np.ptp(force[before]))


def predicted_limit(problem: Problem, design: Design, wall: float) -> float | None:
    """[N/m] top of the sampled loop's stable interval that contains ``wall`` [N/m]; None when ``wall`` is unstable."""
    rt = problem.runtime.model_copy(
        update={
            "wall_range": (min(problem.runtime.wall_range[0], wall), max(problem.runtime.wall_range[1], 100 * wall))
        }
    )
    report = check_sampled(plant_of(problem), design, rt)
    for lo, hi in report.stable_walls:
        if lo <= wall <= hi:
            return float(hi)
    return None


@dataclass(frozen=True)
class WallLimit:
    """Result of the bisection: walls [N/m].

    Attributes
    ----------
    settles : float
        The stiffest wall a run held (:func:`holds`).
    fails : float
        The softest wall above it that a run did not hold.
    runs : tuple of (wall, settled)
        Every run, in order.
    """

    settles: float
    fails: float
    runs: tuple[tuple[float, bool], ...]

    @property
    def estimate(self) -> float:
        """[N/m] geometric mean of the bracket."""
        return math.sqrt(self.settles * self.fails)


def measured_limit(
    rig: Rig,
    problem: Problem,
    design: Design,
    *,
    guess: float,
    experiment: Experiment | None = None,
    bisections: int = 4,
    expand: int = 3,
    controller_data: dict | None = None,
) -> WallLimit:
    """Bisect the wall stiffness at which the MuJoCo run of ``design`` stops holding the wall (:func:`holds`).

    Parameters
    ----------
    guess : float
        [N/m] start: the bracket is ``[guess/2, 2 guess]``, widened by factors of 4 (at most
        ``expand`` times a side) until one end holds and the other does not.
    bisections : int
        Halvings of the bracket in log coordinates after that (4: a factor of 4^(1/16) ≈ 1.09).

    Raises
    ------
    ValueError
        When the bracket cannot be found (the rig settles or fails at every wall tried).
    """
    runs: list[tuple[float, bool]] = []
    known: dict[float, bool] = {}

    def settles(k: float) -> bool:
        if k not in known:
            run = engine_run(rig.with_wall(k), problem, design, experiment=experiment, controller_data=controller_data)
            known[k] = holds(run.series, run.summary)
            runs.append((k, known[k]))
        return known[k]

    lo, hi = guess / 2.0, guess * 2.0
    for _ in range(expand + 1):
        if settles(lo):
            break
        lo, hi = lo / 4.0, lo
    else:
        raise ValueError(f"the MuJoCo run settles at no wall down to {lo * 4.0:.4g} N/m; give a softer guess")
    for _ in range(expand + 1):
        if not settles(hi):
            break
        lo, hi = hi, hi * 4.0
    else:
        raise ValueError(f"the MuJoCo run settles at every wall up to {hi / 4.0:.4g} N/m; give a stiffer guess")
    for _ in range(bisections):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if settles(mid) else (lo, mid)
    return WallLimit(lo, hi, tuple(runs))
