"""The verdict on a design: which criteria hold, its status, and one line saying what was proven.

:func:`assess` is the one place the status is decided, for ``synth run``,
``synth verify`` and ``synth export`` alike. It runs

- the continuous certificate of :func:`synth.criteria.certify.certify` for every base
  model: stability of ``T``, the exact crossing test and the unstable wall
  intervals, the (3.55) ratio over all ``w > 0`` [rad/s] with its tails, and the
  stability of ``Q``, ``Q^-1``, ``G_f`` (or the force feed-forward) and ``H``;
- the sampled loop of :func:`synth.criteria.sampled_loop.check_sampled` against the walls of
  ``runtime.wall_range`` [N/m].
- with ``base.measured``, the data check of :func:`synth.criteria.measured.check_measured`
  (the criteria on the measured base FRF); ``verified`` needs it to hold.

``verified`` needs the continuous criterion (with ``robustness.phase: unknown`` the
whole certificate, with ``phase: known`` stability, no crossing and realisable
blocks; with ``robustness.environment: passive`` also passivity) and a sampled loop,
at the runtime's own sample time, stable over the required walls
(:func:`required_walls`): ``runtime.wall_stiffness`` when the problem sets it, else
from the softest wall of ``runtime.wall_range`` up to ``experiment.wall_stiffness``,
the wall the contact test runs against. A controller is never called verified on its
continuous certificate alone. The certificate covers the base scenarios, or with ``base.ranges`` a grid
of the box (:func:`certificate_plant`); the sampled loop is checked for the
scenarios, or the box's centre and corners. It shares the model code with the
optimiser but none of its constraint code.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

from synth.criteria.certify import Certificate, certify
from synth.criteria.criterion import Criterion, Evidence
from synth.criteria.measured import MEASURED, DataCheck
from synth.criteria.registry import diagnosis, imposed_criteria, required_criteria
from synth.criteria.sampled_loop import SampledReport, check_sampled, sampled_margins
from synth.errors import DesignError
from synth.model.design import Design
from synth.model.loop import poly_text
from synth.model.plant import certificate_plant, plant_of
from synth.problem.kinds import Scheme
from synth.problem.spec import Problem

__all__ = [
    "VERIFIED",
    "INFEASIBLE",
    "UNVERIFIED",
    "Verification",
    "assess",
    "sampled_loop",
    "continuous_holds",
    "certificate_plant",
    "criterion_text",
    "headline",
    "limits_assumption",
    "describe_design",
    "required_walls",
    "judged_runtime",
]

VERIFIED = "verified"
INFEASIBLE = "infeasible"
UNVERIFIED = "unverified"


def continuous_holds(
    problem: Problem,
    cert: Certificate,
    design: Design | None = None,
    *,
    criteria: tuple[Criterion, ...] | None = None,
) -> bool:
    """Whether ``cert`` proves the problem's continuous criterion: every continuous one of :func:`required_criteria`.

    ``robustness.phase: unknown``: stability, no crossing, realisable blocks and
    (3.55) over all frequencies; ``phase: known``: the same without (3.55).
    ``robustness.environment: passive`` also needs ``Im T(jw) <= 0`` for all
    ``w > 0`` in every base model (:func:`synth.criteria.certify.passivity`).
    ``design`` is needed only by registered criteria that examine the design themselves. ``criteria``: the
    problem's required criteria when already computed (a synthesis context's), else :func:`required_criteria`.
    """
    crit = required_criteria(problem) if criteria is None else criteria
    ev = Evidence(problem, design, cert, criteria=crit)
    return all(c.holds(ev) for c in crit if c.continuous)


def _criteria(problem: Problem) -> str:
    return ", ".join(c.name for c in required_criteria(problem) if c.continuous)


def criterion_text(problem: Problem) -> str:
    """The robustness criterion the status needs, as ``controller.json`` ``robustness.criterion`` states it.

    The clauses (:attr:`synth.criteria.criterion.Criterion.text`) of the imposed criteria.
    """
    return "; ".join(c.text for c in imposed_criteria(problem) if c.text is not None)


def _n(x: float) -> str:
    """A positive number as ``1e2``, ``2.5e4`` (three significant digits)."""
    e = int(math.floor(math.log10(x)))
    m = round(x / 10.0**e, 2)
    if m >= 10.0:
        m, e = m / 10.0, e + 1
    return f"{m:g}e{e}"


def limits_assumption(problem: Problem) -> str | None:
    """What the (linear) sampled check assumes about the runtime's limits; None when the problem sets none."""
    rt = problem.runtime
    parts = [f"output_limit {rt.output_limit:g} N" for _ in [0] if rt.output_limit is not None]
    parts += [f"rate_limit {rt.rate_limit:g} N/s" for _ in [0] if rt.rate_limit is not None]
    if not parts:
        return None
    return "the sampled check is linear: it assumes the command never reaches the runtime's " + " and ".join(parts)


def required_walls(problem: Problem) -> tuple[tuple[float, float], str]:
    """The walls [N/m] the sampled loop must hold for ``verified``, and the key they come from.

    ``runtime.wall_stiffness`` when the problem sets it; otherwise, by default, every wall
    from the softest of ``runtime.wall_range`` up to ``experiment.wall_stiffness`` (the
    wall of the contact test; the interval is that one wall when it is softer still).
    """
    rt = problem.runtime
    if rt.wall_stiffness is not None:
        return (float(rt.wall_stiffness[0]), float(rt.wall_stiffness[1])), "runtime.wall_stiffness"
    k = float(problem.experiment.wall_stiffness)
    return (min(float(rt.wall_range[0]), k), k), "experiment.wall_stiffness"


def judged_runtime(problem: Problem):
    """``problem.runtime`` with ``wall_stiffness`` set to :func:`required_walls`: the runtime the sampled loop is judged
    on.
    """
    if problem.runtime.wall_stiffness is not None:
        return problem.runtime
    walls, _ = required_walls(problem)
    return problem.runtime.model_copy(update={"wall_stiffness": walls})


def _sampled_text(problem: Problem, sampled: SampledReport | None) -> str:
    if sampled is None:
        return "sampled loop not checked"
    walls = sampled.stable_wall_range
    if walls is not None:
        holds = f"holds walls {_n(walls[0])}-{_n(walls[1])} N/m"
    elif sampled.undecided:  # every eigenvalue decays, but too slowly to tell from the tolerance at this sample time
        holds = f"not proven stable at {_n(sampled.wall_range[0])} N/m (within the numerical tolerance)"
    else:
        holds = f"unstable already at {_n(sampled.wall_range[0])} N/m"
    if sampled.required is None:
        tail = " (not required)"
    else:
        r0, r1 = sampled.required
        by = "" if sampled.required_by == "runtime.wall_stiffness" else f", up to {sampled.required_by} by default"
        tail = f" (required {_n(r0)}-{_n(r1)} N/m{by}: {'held' if sampled.required_holds else 'NOT held'})"
    text = f"sampled loop at {sampled.sample_time * 1e3:g} ms {holds}{tail}"
    if limits_assumption(problem) is not None:
        text += ", if the output and rate limits are not reached"
    return text


def headline(problem: Problem, status: str, continuous: bool, sampled: SampledReport | None) -> str:
    """One line naming what was proven, e.g. ``verified: continuous criteria (...); sampled loop at 1 ms holds walls
    1e2-2.5e4 N/m (not required)``.
    """
    cont = f"continuous criteria ({_criteria(problem)})" + ("" if continuous else " NOT proven")
    return f"{status}: {cont}; {_sampled_text(problem, sampled)}"


def _check_required(problem: Problem, design: Design) -> SampledReport:
    runtime, (_, required_by) = judged_runtime(problem), required_walls(problem)
    return replace(check_sampled(plant_of(problem), design, runtime), required_by=required_by)


@functools.lru_cache(maxsize=64)
def _sampled_loop(problem: Problem, design: Design) -> SampledReport:
    return _check_required(problem, design)


def sampled_loop(problem: Problem, design: Design) -> SampledReport:
    """The sampled loop of ``design`` on ``problem`` (:func:`synth.criteria.sampled_loop.check_sampled` over
    ``runtime.wall_range`` [N/m]).

    Judged against :func:`required_walls` (the checked range is widened to contain them).
    A pure function of its arguments, remembered for the last 64 (problem, design)
    pairs: ``synth run`` asks for it for its status line, its table and its file.
    """
    try:
        return _sampled_loop(problem, design)
    except TypeError:  # a design that cannot be hashed (e.g. sections as lists): computed, not remembered
        return _check_required(problem, design)


def describe_design(d: Design) -> str:
    """The servo and the filter sections on one line (6 significant digits); for a stock design its four parameters."""
    adm = getattr(d, "admittance", None)
    if adm is not None:
        a = adm()
        return (
            f"stock M {a['mass']:.6g} kg, zeta {a['damping_ratio']:.6g}, K {a['stiffness']:.6g} N/m, c "
            f"{a['filter_coefficient']:.6g}; "
            f"servo kp {d.kp:.6g} N/m, kd {d.kd:.6g} N s/m"
        )
    parts = []
    if d.scheme == Scheme.POSITION:
        if d.alpha is not None:
            parts.append(f"alpha {d.alpha:.6g}")
        parts.append(f"kp {d.kp:.6g} N/m, kd {d.kd:.6g} N s/m")
    if not d.sections:
        parts.append("Q = 1")
    else:
        parts.append("Q = " + " ".join(f"({poly_text(n)})/({poly_text(de)})" for n, de in d.sections))
    return ", ".join(parts)


@dataclass(frozen=True)
class Verification:
    """The outcome of :func:`assess`: certificate, sampled loop, status and why.

    Attributes
    ----------
    status : {"verified", "unverified"}
    continuous : bool
        Whether the continuous criterion is proven.
    sampled : SampledReport or None
        None only when :func:`assess` was told not to check a loop nothing requires.
    diagnosis : tuple of str
        One line per failing condition.
    claimed_status : str or None
        The status a controller file claimed, when verifying a file.
    """

    problem: Problem
    design: Design
    certificate: Certificate
    continuous: bool
    sampled: SampledReport | None
    status: str
    diagnosis: tuple[str, ...]
    claimed_status: str | None = None
    #: the criteria on the measured base FRF (``base.measured``), None without one
    data_check: DataCheck | None = None

    @property
    def holds(self) -> bool:
        return self.status == VERIFIED

    @property
    def headline(self) -> str:
        """The status and what it covers, on one line (:func:`headline`)."""
        return headline(self.problem, self.status, self.continuous, self.sampled)

    def statement(self) -> list[str]:
        """Plain statement of what was proven and how."""
        ratio_required = any(c.key == "ratio" for c in required_criteria(self.problem))
        lines = self.certificate.statement(ratio_required=ratio_required)
        if self.sampled is not None:
            lines.append(self.sampled.statement())
        assumption = limits_assumption(self.problem)
        if assumption is not None:
            lines.append(assumption)
        if self.data_check is not None:
            lines.append(f"data check on the measured base FRF ({self.data_check.folder}): {self.data_check.summary()}")
        req, by = required_walls(self.problem)
        why = (
            ""
            if by == "runtime.wall_stiffness"
            else (
                " (runtime.wall_stiffness is not set: by default from the softest wall of runtime.wall_range up to "
                "experiment.wall_stiffness)"
            )
        )
        lines.append(
            f"status needs the continuous certificate and a sampled loop stable for every wall in [{req[0]:.4g}, "
            f"{req[1]:.4g}] N/m{why}"
        )
        return lines

    def report(self) -> str:
        """The text ``synth verify`` prints."""
        p = self.problem
        n_models = len(self.certificate.scenarios)
        rows = [
            (
                "problem",
                f"{p.name} ({p.scheme} scheme, {n_models} base model{'s' if n_models != 1 else ''}, phase "
                f"{p.robustness.phase})",
            ),
            ("design", describe_design(self.design)),
        ]
        if self.claimed_status is not None:
            rows.append(("claimed status", self.claimed_status))
        rows.append(("status", self.headline))
        r = self.certificate.ratio
        rows.append(
            (
                "worst (3.55) ratio",
                f"{r.max_ratio:.6g} at {r.at_frequency:.6g} rad/s   (limits {r.limit_low:.3g} at w->0, "
                f"{r.limit_high:.3g} at w->inf)",
            )
        )
        walls = [
            f"[{lo:.4g}, {'inf' if not math.isfinite(hi) else f'{hi:.4g}'}]"
            for sc in self.certificate.scenarios
            for lo, hi in sc.unstable_walls
        ]
        rows.append(
            (
                "continuous contact",
                "stable against every wall" if not walls else "unstable for walls " + ", ".join(walls) + " N/m",
            )
        )
        rows.append(("sampled loop", "not checked" if self.sampled is None else self.sampled.summary()))
        if self.data_check is not None:
            rows.append(("data check", self.data_check.summary()))
        width = max(len(k) for k, _ in rows)
        out = [f"{k:<{width}}  {v}" for k, v in rows]
        out.append("proven:")
        out += [f"  - {line}" for line in self.statement()]
        out += [f"diagnosis: {line}" for line in self.diagnosis]
        if self.claimed_status is not None and self.claimed_status != self.status:
            out.append(
                f"note: the controller file claims status '{self.claimed_status}' but verification finds "
                f"'{self.status}'"
            )
        return "\n".join(out)


def assess(
    problem: Problem,
    design: Design,
    *,
    certificate: Certificate | None = None,
    continuous: bool | None = None,
    claimed_status: str | None = None,
    margins: bool = False,
) -> Verification:
    """Decide the status of ``design`` on ``problem`` (the shared function of ``run``, ``verify`` and ``export``).

    Parameters
    ----------
    problem : Problem
    design : Design
    certificate : Certificate, optional
        An already computed certificate over :func:`certificate_plant`; computed when omitted.
    continuous : bool, optional
        Whether the continuous criterion holds; :func:`continuous_holds` when omitted.
    claimed_status : str, optional
        Carried into the result (the status a controller file claimed).
    margins : bool
        When ``runtime.wall_stiffness`` is set and those walls hold, add the sampled
        loop's parameter margins (:func:`synth.criteria.sampled_loop.sampled_margins`) to its report.

    Returns
    -------
    Verification

    Raises
    ------
    DesignError
        When the design is for the other scheme.
    """
    if design.scheme != problem.scheme:
        raise DesignError(
            f"design is for the {design.scheme} scheme but the problem is {problem.scheme}-based; use a design of the "
            "problem's scheme"
        )
    report = sampled_loop(problem, design)
    crit = required_criteria(problem)
    cert = certificate
    if cert is None:
        cert = certify(certificate_plant(problem), design, w_min=problem.grid.w_min, w_max=problem.grid.w_max)
    if margins and report.required_holds and problem.runtime.wall_stiffness is not None:
        report = replace(report, margins=sampled_margins(plant_of(problem), design, problem.runtime))
    ev = Evidence(problem, design, cert, report, criteria=crit)
    cont = all(c.holds(ev) for c in crit if c.continuous) if continuous is None else bool(continuous)
    ok = cont and all(c.holds(ev) for c in crit if not c.continuous)
    failures = diagnosis(crit, ev)
    data = ev.of(MEASURED) if MEASURED in crit else None
    status = VERIFIED if ok else UNVERIFIED
    return Verification(problem, design, cert, cont, report, status, failures, claimed_status, data)
