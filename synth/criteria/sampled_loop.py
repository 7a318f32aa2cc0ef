"""The sampled-loop criterion: the controller as it runs holds the walls it must, in discrete time.

The loop itself (the law as the runtime runs it, the plant held between samples,
the closed-loop matrix and its decay rate ``sigma = max ln|z| / Ts`` [1/s]) is the
model of :mod:`synth.model.closed_loop`. This module judges it. The loop is
stable against a wall when every eigenvalue ``z`` of the closed-loop matrix lies
inside the unit circle, judged in the continuous-time equivalent ``sigma`` with a
tolerance tied to ``Ts`` (docs/theory.md section 7): stable when
``sigma < -tol``, ``tol = 1e-7 / Ts``.

:func:`check_sampled` scans a log grid of wall stiffnesses [N/m], refines the
local extremes of the worst ``sigma`` nearest the stability boundary between
grid points (to find narrow windows the grid would miss) and bisects every
change of verdict to a relative width of ``1e-7``. A stable window narrower than
0.1 % of its wall stiffness (one the loop can only hold without any margin on
``k_e``) is not counted as stable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.criteria.criterion import Criterion, Evidence
from synth.model.closed_loop import (
    EDGE_RTOL,
    MASS_POINTS,
    decay_rates,
    loop_laws,
    loop_models,
    sigma_tolerance,
    wall_intervals,
)
from synth.model.design import Design
from synth.model.plant import Plant
from synth.problem.spec import Runtime
from synth.threads import one_blas_thread

__all__ = [
    "SampledReport",
    "SampledScenario",
    "check_sampled",
    "check_required_walls",
    "sampled_margins",
]

_MIN_WIDTH = 1e-3  # stable windows narrower than this (relative) are not counted: no margin on k_e


@dataclass(frozen=True)
class SampledScenario:
    """Sampled-loop result for one base scenario: walls [N/m] where the loop is unstable."""

    index: int
    unstable_walls: tuple[tuple[float, float], ...]
    worst_sigma: float


@dataclass(frozen=True)
class SampledReport:
    """What the sampled-loop check established (walls in N/m, times in s, rates in 1/s).

    Attributes
    ----------
    stable_walls : tuple of (min, max)
        Intervals of the checked range where the loop is stable in every scenario.
    stable_wall_range : (min, max) or None
        The stable interval that starts at the softest wall checked; None when
        the loop is unstable already there.
    required : (min, max) or None
        The walls [N/m] the loop must hold: ``runtime.wall_stiffness`` of the runtime checked.
    required_by : str
        The problem key the requirement comes from (``runtime.wall_stiffness``, or
        ``experiment.wall_stiffness`` for the default of :func:`synth.verdict.required_walls`).
    """

    sample_time: float
    delay_samples: int
    method: str
    prewarp: float | None
    wall_range: tuple[float, float]
    points: int
    refined: int
    tolerance: float
    scenarios: tuple[SampledScenario, ...]
    stable_walls: tuple[tuple[float, float], ...]
    required: tuple[float, float] | None = None
    required_by: str = "runtime.wall_stiffness"
    #: :func:`sampled_margins` of the design (None until computed)
    margins: dict | None = None

    @property
    def unstable_walls(self) -> tuple[tuple[float, float], ...]:
        """Union over scenarios of the unstable intervals [N/m]."""
        lo, hi = self.wall_range
        return _complement(self.stable_walls, lo, hi)

    @property
    def holds_everywhere(self) -> bool:
        """True when the loop is stable against every wall in the checked range."""
        return not self.unstable_walls

    @property
    def stable_wall_range(self) -> tuple[float, float] | None:
        lo = self.wall_range[0]
        for a, b in self.stable_walls:
            if a <= lo * (1 + 1e-12):
                return (a, b)
        return None

    @property
    def undecided(self) -> bool:
        """True when no wall is proven stable yet every eigenvalue decays (worst ``sigma`` in ``[-tolerance, 0)``).

        At very short sample times ``|z|`` is so close to 1 that the tolerance on
        ``ln|z|/Ts`` exceeds the loop's slowest decay: the check cannot tell, which is not instability.
        """
        worst = max((s.worst_sigma for s in self.scenarios), default=math.inf)
        return not self.stable_walls and -self.tolerance <= worst < 0.0

    @property
    def required_holds(self) -> bool | None:
        """Whether ``required`` lies inside one stable interval; None without a requirement."""
        if self.required is None:
            return None
        r0, r1 = self.required
        return any(a <= r0 * (1 + 1e-12) and b >= r1 * (1 - 1e-12) for a, b in self.stable_walls)

    def _held_up_to(self) -> float:
        """The stiffest wall [N/m] up to which the loop is stable from the required range's low end (that end when it
        fails there).
        """
        assert self.required is not None  # asked only with a requirement
        r0 = self.required[0]
        return next((b for a, b in self.stable_walls if a <= r0 * (1 + 1e-12) <= b), r0)

    def failures(self) -> list[str]:
        """One line when the required wall range is not held, else nothing."""
        if not self.required_holds and self.required is not None:
            bad = [(a, b) for a, b in self.unstable_walls if b >= self.required[0] and a <= self.required[1]]
            where = ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in bad)
            verdict = (
                "not proven stable (every eigenvalue decays, within the numerical tolerance)"
                if self.undecided
                else "unstable"
            )
            return [
                f"sampled loop: {verdict} against walls {where} N/m inside the walls required by {self.required_by} "
                f"[{self.required[0]:.4g}, {self.required[1]:.4g}] N/m (Ts = {self.sample_time:g} s, "
                f"{self.delay_samples} sample delay); "
                f"held from {self.required[0]:.4g} up to {self._held_up_to():.4g} N/m, worst decay rate "
                f"{max(sc.worst_sigma for sc in self.scenarios):.3g} 1/s over the checked walls "
                f"[{self.wall_range[0]:.4g}, {self.wall_range[1]:.4g}] N/m"
            ]
        return []

    def summary(self) -> str:
        """One line: the walls the sampled loop holds against."""
        lo, hi = self.wall_range
        head = f"Ts = {self.sample_time:g} s, {self.delay_samples} sample delay, H(z) by {self.method}" + (
            f" prewarped at {self.prewarp:.4g} rad/s" if self.prewarp is not None else ""
        )
        if self.holds_everywhere:
            body = f"stable against every wall in [{lo:.4g}, {hi:.4g}] N/m"
        elif not self.stable_walls and self.undecided:
            worst = max(s.worst_sigma for s in self.scenarios)
            body = (
                f"not proven stable against any wall in [{lo:.4g}, {hi:.4g}] N/m: every eigenvalue decays "
                f"(slowest ln|z|/Ts = {worst:.3g} 1/s), but within the tolerance {self.tolerance:.3g} 1/s "
                "the eigenvalues are computed to at this sample time"
            )
        elif not self.stable_walls:
            body = f"unstable against every wall in [{lo:.4g}, {hi:.4g}] N/m"
        else:
            body = (
                "stable for walls "
                + ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in self.stable_walls)
                + " N/m; unstable "
                + ", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in self.unstable_walls)
                + f" N/m (checked [{lo:.4g}, {hi:.4g}])"
            )
        if self.required is not None:
            held = "held" if self.required_holds else "NOT held"
            body += f"; required [{self.required[0]:.4g}, {self.required[1]:.4g}] N/m: {held}"
        if self.margins is not None:
            body += "; held for relative changes of " + ", ".join(
                f"{key.replace('_', ' ')} -{100 * v['decrease']:.3g} %/+{100 * v['increase']:.3g} %"
                for key, v in self.margins["changes"].items()
            )
        return f"{head}: {body}"

    def statement(self) -> str:
        """Plain statement of what was checked and how."""
        lo, hi = self.wall_range
        return (
            f"sampled loop, {self.summary()}. How: the plant and a linear wall discretised exactly with a zero-order "
            "hold, "
            f"the controller as it runs (sampled F_e, X - X_b and its measured velocity, {self.delay_samples} sample "
            f"computation delay); closed-loop eigenvalues on a log grid of {self.points} walls over [{lo:.4g}, "
            f"{hi:.4g}] N/m, "
            + (
                f"the {self.refined} local extremes of the worst ln|z|/Ts nearest the boundary refined between grid "
                "points, "
                if self.refined
                else "no local extreme of the worst ln|z|/Ts to refine between grid points, "
            )
            + f"edges bisected to {EDGE_RTOL:g} relative; stable means ln|z|/Ts < -{self.tolerance:.3g} 1/s for every "
            "eigenvalue, and stable "
            f"windows narrower than {100 * _MIN_WIDTH:g} % are not counted"
        )

    def to_dict(self) -> dict:
        """The ``sampled`` block of ``controller.json`` (infinite values never occur: the range is finite)."""
        iv = lambda pairs: [{"min": float(a), "max": float(b)} for a, b in pairs]  # noqa: E731
        swr = self.stable_wall_range
        return {
            "sample_time": self.sample_time,
            "delay_samples": self.delay_samples,
            "method": self.method,
            "prewarp": self.prewarp,
            "hold": "zero-order",
            "measurements": "sampled F_e, X - X_b and its measured velocity",
            "wall_model": "linear spring k_e on X (no wall damping)",
            "wall_grid": {
                "min": self.wall_range[0],
                "max": self.wall_range[1],
                "points": self.points,
                "spacing": "log",
                "refined_extremes": self.refined,
                "edge_rtol": EDGE_RTOL,
            },
            "sigma_tolerance": self.tolerance,
            "stable_wall_range": None if swr is None else {"min": float(swr[0]), "max": float(swr[1])},
            "stable_walls": iv(self.stable_walls),
            "unstable_walls": iv(self.unstable_walls),
            "scenarios": [
                {"scenario": s.index, "unstable_walls": iv(s.unstable_walls), "worst_sigma": float(s.worst_sigma)}
                for s in self.scenarios
            ],
            "holds_everywhere": self.holds_everywhere,
            "required": None
            if self.required is None
            else {
                "min": self.required[0],
                "max": self.required[1],
                "holds": bool(self.required_holds),
                "by": self.required_by,
            },
            "margins": self.margins,
            "statement": self.statement(),
        }


def _complement(intervals, lo: float, hi: float) -> tuple[tuple[float, float], ...]:
    if not intervals:  # nothing stable: the whole checked range, a single wall (lo == hi) included
        return ((lo, hi),)
    out = []
    cur = lo
    for a, b in sorted(intervals):
        if a > cur * (1 + 1e-12):
            out.append((cur, a))
        cur = max(cur, b)
    if cur < hi * (1 - 1e-12):
        out.append((cur, hi))
    return tuple(out)


@one_blas_thread
def check_sampled(plant: Plant, design: Design, runtime: Runtime, *, points_per_decade: int = 40) -> SampledReport:
    """Check the sampled loop of ``design`` against walls over ``runtime.wall_range`` [N/m].

    Parameters
    ----------
    plant : Plant
        Every scenario in ``plant.modes`` is checked, at every mass pair of
        :func:`loop_models` (an arm's check poses; a range of the arm's mass: its ends and points between).
    design : Design
    runtime : Runtime
        ``sample_time`` [s], ``delay_samples``, ``method`` and ``prewarp``
        [rad/s] of the force path (as :func:`synth.model.law.discrete_law`),
        ``wall_range`` [N/m]; ``wall_stiffness`` [N/m], when set, is required to
        lie in one stable interval (the checked range is widened to contain it).
    points_per_decade : int
        Density of the log grid of walls before refinement.

    Returns
    -------
    SampledReport
    """
    models = loop_models(plant, design)
    laws = loop_laws(models, runtime)
    law = next(iter(laws.values()))[0]
    lo, hi = runtime.wall_range
    if runtime.wall_stiffness is not None:
        lo, hi = min(lo, runtime.wall_stiffness[0]), max(hi, runtime.wall_stiffness[1])
    n = max(2, int(math.ceil(math.log10(hi / lo) * points_per_decade)) + 1) if hi > lo else 1
    grid = np.logspace(math.log10(lo), math.log10(hi), n)
    tol = sigma_tolerance(law.sample_time)
    scen = []
    stable_sets = []
    refined_total = 0
    for i, (law_plant, _, loop, modes) in enumerate(models):
        law_i, real = laws[law_plant.m]
        walls = wall_intervals(loop, modes, law_i, real, grid, tol)
        refined_total += walls.refined
        scen.append(SampledScenario(i, walls.unstable, walls.worst))
        stable_sets.append(list(walls.stable))
    # intersection of the scenarios' stable sets, without windows too narrow to rely on
    common = stable_sets[0]
    for other in stable_sets[1:]:
        common = [(max(a, c), min(b, d)) for a, b in common for c, d in other if min(b, d) > max(a, c)]
    # (a window spanning the whole checked range is kept however narrow: a single wall [k, k] can be held)
    whole = [(a, b) for a, b in common if a <= lo * (1 + 1e-12) and b >= hi * (1 - 1e-12)]
    common = [(a, b) for a, b in common if b > a * (1 + _MIN_WIDTH) or (a, b) in whole]
    return SampledReport(
        float(law.sample_time),
        int(law.delay_samples),
        law.method,
        law.prewarp,
        (float(lo), float(hi)),
        int(n),
        refined_total,
        tol,
        tuple(scen),
        tuple(sorted(common)),
        None
        if runtime.wall_stiffness is None
        else (float(runtime.wall_stiffness[0]), float(runtime.wall_stiffness[1])),
    )


def check_required_walls(plant: Plant, design: Design, runtime: Runtime) -> SampledReport:
    """:func:`check_sampled` over exactly the required walls ``runtime.wall_stiffness`` [N/m] (what a status needs)."""
    walls = runtime.wall_stiffness
    if walls is None:
        raise ValueError("check_required_walls: runtime.wall_stiffness is not set; set the walls the loop must hold")
    return check_sampled(plant, design, runtime.model_copy(update={"wall_range": tuple(walls)}))


#: largest relative change :func:`sampled_margins` looks for, and the width it bisects to
_MARGIN_CAP = 0.5
_MARGIN_TOL = 1e-3


def sampled_margins(plant: Plant, design: Design, runtime: Runtime, *, points_per_decade: int = 20) -> dict:
    """The largest relative changes of arm mass, base mass and base stiffness for which the required walls still hold.

    For each quantity and direction, bisection (to ``1e-3``, capped at 50 %) on
    the change ``e``: the arm's mass times ``1 - e`` (from the low end of a mass
    range) or ``1 + e`` (from its high end), every base mode's mass or stiffness
    times ``1 -/+ e``, the law unchanged; a change holds when the loop decays
    (``ln|z|/Ts < -tol``) against every wall of a log grid of ``points_per_decade``
    walls per decade over ``runtime.wall_stiffness`` [N/m], for every base scenario.

    Returns
    -------
    dict
        ``{"changes": {"arm_mass" | "base_mass" | "base_stiffness": {"decrease", "increase"}}, "cap", "tolerance",
        "method"}``,
        changes as fractions.
    """
    assert runtime.wall_stiffness is not None  # margins are of the required walls; callers ask only when they are given
    lo, hi = runtime.wall_stiffness
    n = max(2, int(math.ceil(math.log10(hi / lo) * points_per_decade)) + 1) if hi > lo else 1
    walls = np.logspace(math.log10(lo), math.log10(hi), n)
    tol = sigma_tolerance(runtime.sample_time)
    checked = plant.check_pairs(MASS_POINTS)
    lightest, heaviest = min(checked, key=lambda pr: pr[1]), max(checked, key=lambda pr: pr[1])
    design_models = loop_models(plant, design, pairs=plant.mass_pairs)
    ends = {False: loop_models(plant, design, pairs=(lightest,)), True: loop_models(plant, design, pairs=(heaviest,))}
    laws = loop_laws(design_models + ends[False] + ends[True], runtime)

    # the wall that failed last is tried first: a change that fails there costs one exponential, not one a wall
    failed = [0]

    def holds(kind: str, factor: float) -> bool:
        for law_plant, _, loop, modes in ends[factor > 1] if kind == "arm_mass" else design_models:
            law, real = laws[law_plant.m]
            mo = np.array(modes, dtype=float)
            if kind == "arm_mass":
                loop = loop.with_plant_mass(loop.mp * factor)
            elif kind == "base_mass":
                mo[:, 0] *= factor
            else:
                mo[:, 2] *= factor
            if decay_rates(loop, mo, law, walls[failed[0] : failed[0] + 1], realisation=real)[0] >= -tol:
                return False
            sig = decay_rates(loop, mo, law, walls, realisation=real)
            if np.max(sig) >= -tol:
                failed[0] = int(np.argmax(sig >= -tol))
                return False
        return True

    out = {}
    for kind in ("arm_mass", "base_mass", "base_stiffness"):
        out[kind] = {
            "decrease": _largest_change(lambda e, kind=kind: holds(kind, 1.0 - e)),
            "increase": _largest_change(lambda e, kind=kind: holds(kind, 1.0 + e)),
        }
    return {
        "changes": out,
        "cap": _MARGIN_CAP,
        "tolerance": _MARGIN_TOL,
        "method": (
            f"bisection on closed-loop eigenvalues against {n} log-spaced walls over [{lo:.4g}, {hi:.4g}] N/m, "
            "law unchanged"
        ),
    }


def _largest_change(holds) -> float:
    """Largest ``e`` in ``[0, cap]`` with ``holds(e)`` (assuming it holds below it), to :data:`_MARGIN_TOL`; 0 when
    ``holds(0)`` fails.
    """
    if not holds(0.0):
        return 0.0
    if holds(_MARGIN_CAP):
        return _MARGIN_CAP
    a, b = 0.0, _MARGIN_CAP
    while b - a > _MARGIN_TOL:
        mid = 0.5 * (a + b)
        a, b = (mid, b) if holds(mid) else (a, mid)
    return a


class SampledLoop(Criterion):
    """The sampled loop, at the runtime's sample time, stable against every required wall.

    Always required by the verdict (:func:`synth.verdict.required_walls` says which walls);
    the exchange imposes it only with ``runtime.wall_stiffness`` (its walls and circle points,
    :mod:`synth.synthesis.exchange`). Judged from :attr:`Evidence.sampled`.
    """

    key = "sampled"
    name = "sampled loop"
    continuous = False

    def holds(self, ev: Evidence) -> bool:
        return ev.sampled is not None and ev.sampled.required_holds is True

    def failures(self, ev: Evidence) -> list[str]:
        return [] if ev.sampled is None else list(ev.sampled.failures())


#: the built-in instance
SAMPLED = SampledLoop()
