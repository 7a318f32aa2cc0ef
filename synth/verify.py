"""Independent verification of a controller: the full certificate and the sampled loop.

:func:`verify` takes a ``controller.json`` (a path or its content as a
dictionary) or a ``(problem, design)`` pair, rebuilds the design from the
servo gains and the filter sections, and runs

- the continuous certificate of :func:`synth.criteria.certify.certify` for every base
  model: stability of ``T``, the exact crossing test and the unstable wall
  intervals, the (3.55) ratio over all ``w > 0`` [rad/s] with its tails, and the
  stability of ``Q``, ``Q^-1``, ``G_f`` (or the force feed-forward) and ``H``;
- the sampled loop of :func:`synth.criteria.sampled.check_sampled` against the walls of
  ``runtime.wall_range`` [N/m].

:func:`assess` is the one place the status is decided, for ``synth run`` and
``synth verify`` alike: ``verified`` needs the continuous criterion (with
``robustness.phase: unknown`` the whole certificate, with ``phase: known``
stability, no crossing and realisable blocks) and, when the problem sets
``runtime.wall_stiffness``, a sampled loop stable over that whole range.
The certificate covers the base scenarios, or with ``base.ranges`` a grid of
the box (:func:`certificate_plant`); the sampled loop is checked for the
scenarios, or the box's centre and corners. It shares the model code with the optimiser but none of its constraint code.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from synth.criteria.certify import Certificate, certify
from synth.errors import DesignError
from synth.model.loop import Design, filter_polys, plant_of, poly_text, prefilter_polys
from synth.problem.spec import Problem, load_problem
from synth.result import UNVERIFIED, VERIFIED
from synth.criteria.sampled import SampledReport, check_sampled

__all__ = [
    "Verification",
    "assess",
    "verify",
    "continuous_holds",
    "certificate_plant",
    "load_controller",
    "read_controller",
    "design_from_controller",
    "headline",
    "check_schema",
    "file_differences",
    "limits_assumption",
]


def continuous_holds(problem: Problem, cert: Certificate) -> bool:
    """Whether ``cert`` proves the problem's continuous criterion.

    ``robustness.phase: unknown``: stability, no crossing, realisable blocks and
    (3.55) over all frequencies; ``phase: known``: the same without (3.55).
    ``robustness.environment: passive`` also needs ``Im T(jw) <= 0`` for all
    ``w > 0`` in every base model (:func:`synth.criteria.certify.passivity`).
    """
    if problem.robustness.phase == "known":
        ok = cert.stable and cert.no_crossing and cert.realisable
    else:
        ok = cert.holds
    if problem.robustness.environment == "passive":
        ok = ok and cert.passive
    return ok


def _n(x: float) -> str:
    """A positive number as ``1e2``, ``2.5e4`` (three significant digits)."""
    e = int(math.floor(math.log10(x)))
    m = round(x / 10.0**e, 2)
    if m >= 10.0:
        m, e = m / 10.0, e + 1
    return f"{m:g}e{e}"


def _criteria(problem: Problem) -> str:
    names = ["stability", "no crossing"] + (["(3.55)"] if problem.robustness.phase != "known" else []) + ["realisable blocks"]
    if problem.robustness.environment == "passive":
        names.append("passivity")
    return ", ".join(names)


def limits_assumption(problem: Problem) -> str | None:
    """What the (linear) sampled check assumes about the runtime's limits; None when the problem sets none."""
    rt = problem.runtime
    parts = [f"output_limit {rt.output_limit:g} N" for _ in [0] if rt.output_limit is not None]
    parts += [f"rate_limit {rt.rate_limit:g} N/s" for _ in [0] if rt.rate_limit is not None]
    if not parts:
        return None
    return "the sampled check is linear: it assumes the command never reaches the runtime's " + " and ".join(parts)


def headline(problem: Problem, status: str, continuous: bool, sampled: SampledReport | None) -> str:
    """One line naming what was proven, e.g. ``verified: continuous criteria (...); sampled loop at 1 ms holds walls 1e2-2.5e4 N/m (not required)``."""
    cont = f"continuous criteria ({_criteria(problem)})" + ("" if continuous else " NOT proven")
    if sampled is None:
        samp = "sampled loop not checked"
    else:
        rng = sampled.stable_wall_range
        holds = f"holds walls {_n(rng[0])}-{_n(rng[1])} N/m" if rng is not None else f"unstable already at {_n(sampled.wall_range[0])} N/m"
        if sampled.required is None:
            tail = " (not required)"
        else:
            r0, r1 = sampled.required
            tail = f" (required {_n(r0)}-{_n(r1)} N/m: {'held' if sampled.required_holds else 'NOT held'})"
        samp = f"sampled loop at {sampled.sample_time * 1e3:g} ms {holds}{tail}"
        if limits_assumption(problem) is not None:
            samp += ", if the output and rate limits are not reached"
    return f"{status}: {cont}; {samp}"


def certificate_plant(problem: Problem):
    """The base models the continuous certificate covers: the scenarios, or a grid of 5 points per uncertain parameter of ``base.ranges``."""
    return plant_of(problem, box_points=5) if problem.base.ranges is not None else plant_of(problem)


@dataclass(frozen=True)
class Verification:
    """The outcome of :func:`assess`: certificate, sampled loop, status and why.

    Attributes
    ----------
    status : {"verified", "unverified"}
    continuous : bool
        Whether the continuous criterion is proven.
    sampled : SampledReport
    diagnosis : tuple of str
        One line per failing condition.
    claimed_status : str or None
        The status a controller file claimed, when verifying a file.
    """

    problem: Problem
    design: Design
    certificate: Certificate
    continuous: bool
    sampled: SampledReport
    status: str
    diagnosis: tuple[str, ...]
    claimed_status: str | None = None

    @property
    def holds(self) -> bool:
        return self.status == VERIFIED

    @property
    def headline(self) -> str:
        """The status and what it covers, on one line (:func:`headline`)."""
        return headline(self.problem, self.status, self.continuous, self.sampled)

    def statement(self) -> list[str]:
        """Plain statement of what was proven and how."""
        lines = self.certificate.statement(phase=self.problem.robustness.phase)
        lines.append(self.sampled.statement())
        if limits_assumption(self.problem) is not None:
            lines.append(limits_assumption(self.problem))
        req = self.problem.runtime.wall_stiffness
        if req is None:
            lines.append("status needs the continuous certificate only (runtime.wall_stiffness is not set; the sampled loop is reported beside it)")
        else:
            lines.append(f"status needs the continuous certificate and a sampled loop stable for every wall in [{req[0]:.4g}, {req[1]:.4g}] N/m")
        return lines

    def report(self) -> str:
        """The text ``synth verify`` prints."""
        p, d = self.problem, self.design
        n_models = len(self.certificate.scenarios)
        rows = [
            ("problem", f"{p.name} ({p.scheme} scheme, {n_models} base model{'s' if n_models != 1 else ''}, phase {p.robustness.phase})"),
            ("design", _describe(d)),
        ]
        if self.claimed_status is not None:
            rows.append(("claimed status", self.claimed_status))
        rows.append(("status", self.headline))
        r = self.certificate.ratio
        rows.append(("worst (3.55) ratio", f"{r.max_ratio:.6g} at {r.at_frequency:.6g} rad/s   (limits {r.limit_low:.3g} at w->0, {r.limit_high:.3g} at w->inf)"))
        walls = [f"[{lo:.4g}, {'inf' if not math.isfinite(hi) else f'{hi:.4g}'}]" for sc in self.certificate.scenarios for lo, hi in sc.unstable_walls]
        rows.append(("continuous contact", "stable against every wall" if not walls else "unstable for walls " + ", ".join(walls) + " N/m"))
        rows.append(("sampled loop", self.sampled.summary()))
        width = max(len(k) for k, _ in rows)
        out = [f"{k:<{width}}  {v}" for k, v in rows]
        out.append("proven:")
        out += [f"  - {line}" for line in self.statement()]
        out += [f"diagnosis: {line}" for line in self.diagnosis]
        if self.claimed_status is not None and self.claimed_status != self.status:
            out.append(f"note: the controller file claims status '{self.claimed_status}' but verification finds '{self.status}'")
        return "\n".join(out)


def _describe(d: Design) -> str:
    parts = []
    if d.scheme == "position":
        if d.alpha is not None:
            parts.append(f"alpha {d.alpha:.6g}")
        parts.append(f"kp {d.kp:.6g} N/m, kd {d.kd:.6g} N s/m")
    if not d.sections:
        parts.append("Q = 1")
    else:
        parts.append("Q = " + " ".join(f"({poly_text(n)})/({poly_text(de)})" for n, de in d.sections))
    return ", ".join(parts)


def assess(
    problem: Problem,
    design: Design,
    *,
    certificate: Certificate | None = None,
    continuous: bool | None = None,
    claimed_status: str | None = None,
    sampled: bool = True,
) -> Verification:
    """Decide the status of ``design`` on ``problem`` (the shared function of ``run`` and ``verify``).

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
    sampled : bool
        Check the sampled loop even when ``runtime.wall_stiffness`` does not
        require it (it always runs when required).

    Returns
    -------
    Verification
    """
    if design.scheme != problem.scheme:
        raise DesignError(f"design is for the {design.scheme} scheme but the problem is {problem.scheme}-based; use a design of the problem's scheme")
    cert = certificate
    if cert is None:
        cert = certify(certificate_plant(problem), design, w_min=problem.grid.w_min, w_max=problem.grid.w_max)
    cont = continuous_holds(problem, cert) if continuous is None else bool(continuous)
    report = check_sampled(plant_of(problem), design, problem.runtime) if (sampled or problem.runtime.wall_stiffness is not None) else None
    failures = cert.failures()
    if problem.robustness.phase == "known":
        failures = [f for f in failures if not f.startswith("(3.55)")]
    if problem.robustness.environment != "passive":
        failures = [f for f in failures if not f.startswith("passivity:")]
    if report is not None:
        failures += report.failures()
    ok = cont and (report is None or report.required_holds is not False)
    return Verification(problem, design, cert, cont, report, VERIFIED if ok else UNVERIFIED, tuple(failures), claimed_status)


def verify(source, *, problem: Problem | dict | str | Path | None = None) -> Verification:
    """Verify a controller.

    Parameters
    ----------
    source : str, pathlib.Path, dict or (Problem, Design)
        A ``controller.json`` path, its content, or a problem and a design.
    problem : Problem, dict or path, optional
        Verify against this problem instead of the one stored in the file
        (e.g. other base models, walls or sample time).

    Returns
    -------
    Verification

    Raises
    ------
    DesignError
        A malformed controller file (one line: where, what, how to fix).
    ProblemError
        A problem that cannot be used.
    """
    if isinstance(source, tuple):
        if len(source) != 2 or not isinstance(source[1], Design):
            raise DesignError("verify: give a controller.json path or dictionary, or a (problem, Design) pair")
        prob = load_problem(problem if problem is not None else source[0])
        return assess(prob, source[1])
    data = load_controller(source) if isinstance(source, (str, Path)) else source
    prob, design, claimed = read_controller(data, problem=problem)
    v = assess(prob, design, claimed_status=claimed)
    own = prob if problem is None else load_problem(data["problem"])
    wrong = file_differences(data, own, design)
    if wrong:
        v = replace(v, status=UNVERIFIED, diagnosis=v.diagnosis + tuple(wrong))
    return v


def file_differences(data: dict, problem: Problem, design: Design) -> list[str]:
    """What in a controller file is not what its design gives: the servo's alpha against kp and kd, the ``discrete`` section block by block."""
    from synth.controller.file import discrete_differences, servo_differences

    return servo_differences(data, plant_of(problem)) + discrete_differences(data, problem, design)


def check_schema(data: dict) -> None:
    """Raise :class:`DesignError` unless ``data`` has a ``schema_version`` this version reads and validates against the shipped schema."""
    from synth.controller.file import validate_controller
    from synth.result import SCHEMA_VERSION

    v = data.get("schema_version")
    major, minor = SCHEMA_VERSION.split(".")
    m = re.fullmatch(r"([0-9]+)\.([0-9]+)", v) if isinstance(v, str) else None
    if m is None or m.group(1) != major or int(m.group(2)) > int(minor):
        raise DesignError(
            f"controller: schema_version {v!r} is not one this synth reads ({major}.0 to {SCHEMA_VERSION}, a string); write the file again with synth run"
        )
    validate_controller(data)


def read_controller(source, *, problem: Problem | dict | str | Path | None = None) -> tuple[Problem, Design, str | None]:
    """The problem, the design and the claimed status of a ``controller.json`` (a path or its content).

    ``problem``, when given, replaces the problem stored in the file.

    Raises
    ------
    DesignError
        A malformed controller file.
    ProblemError
        A problem that cannot be used.
    """
    data = load_controller(source) if isinstance(source, (str, Path)) else source
    if not isinstance(data, dict):
        raise DesignError(f"controller: must be a JSON object, not {type(data).__name__}; give the controller.json that synth run wrote")
    if problem is not None:
        prob = load_problem(problem)
    else:
        if not isinstance(data.get("problem"), dict):
            raise DesignError("controller: key 'problem' is missing or not an object; give --problem PROBLEM.yaml or use a controller.json written by synth run")
        prob = load_problem(data["problem"])
    claimed = data.get("status") if isinstance(data.get("status"), str) else None
    design = design_from_controller(data, prob, check_prefilter=problem is None)
    check_schema(data)
    return prob, design, claimed


def load_controller(path: str | Path) -> dict:
    """Read a ``controller.json``; :class:`DesignError` when it is missing or not JSON."""
    from synth.controller.limits import read_bounded_json

    p = Path(path)
    data = read_bounded_json(p)  # size, nesting, integers and duplicate keys bounded before use
    if not isinstance(data, dict):
        raise DesignError(f"{p}: must hold a JSON object, not {type(data).__name__}; give the controller.json that synth run wrote")
    return data


def _number(value, where: str, *, positive: bool = False, allow_zero: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise DesignError(f"controller: {where} must be a finite number (got {value!r}); fix it or rewrite the file with synth run")
    v = float(value)
    if positive and (v < 0 or (v == 0 and not allow_zero)):
        raise DesignError(f"controller: {where} must be positive (got {v:g}); fix it or rewrite the file with synth run")
    return v


def _poly(value, where: str) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise DesignError(f"controller: {where} must be a non-empty list of coefficients (descending powers of s); fix it or rewrite the file with synth run")
    out = np.array([_number(v, f"{where}[{i}]") for i, v in enumerate(value)])
    out = np.trim_zeros(out, "f")
    if out.size == 0:
        raise DesignError(f"controller: {where} is all zeros; give its coefficients in descending powers of s")
    return out


def _section(sec, i: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    where = f"filter.sections[{i}]"
    if not isinstance(sec, dict):
        raise DesignError(f"controller: {where} must be an object; fix it or rewrite the file with synth run")
    kind = sec.get("type", "first_order" if "tau1" in sec else None)
    pos = lambda key: _number(sec.get(key), f"{where}.{key}", positive=True, allow_zero=False)  # noqa: E731

    def second(w, z):
        return (1.0 / w**2, 2.0 * z / w, 1.0)

    if kind == "first_order":
        return ((pos("tau1"), 1.0), (pos("tau2"), 1.0))
    if kind == "notch":
        w = pos("w")
        return (second(w, pos("zeta_num")), second(w, pos("zeta_den")))
    if kind == "second_order":
        return (second(pos("w_num"), pos("zeta_num")), second(pos("w_den"), pos("zeta_den")))
    if "num" in sec and "den" in sec:
        return (tuple(_poly(sec["num"], f"{where}.num")), tuple(_poly(sec["den"], f"{where}.den")))
    raise DesignError(
        f"controller: {where} has unknown type {kind!r}; use first_order (tau1, tau2), notch (w, zeta_num, zeta_den), "
        "second_order (w_num, zeta_num, w_den, zeta_den) or give num and den"
    )


def _same_poly(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.trim_zeros(np.asarray(a, float), "f"), np.trim_zeros(np.asarray(b, float), "f")
    if a.size != b.size:
        return False
    return bool(np.allclose(a / a[0], b / b[0], rtol=1e-9, atol=1e-12 * max(np.max(np.abs(a / a[0])), 1.0)))


def design_from_controller(data: dict, problem: Problem, *, check_prefilter: bool = True) -> Design:
    """Rebuild the :class:`Design` a ``controller.json`` describes, checked against its own polynomials.

    The servo comes from ``servo.kp``/``servo.kd`` [N/m, N s/m] (and ``alpha``),
    the filter from ``filter.sections`` (first-order, notch, second-order, or
    explicit ``num``/``den``), or from ``filter.num``/``filter.den`` when there
    are no sections. The product of the sections must equal ``filter.num/den``
    and, when present and ``check_prefilter`` (the file's own problem), the
    ``prefilter`` must be the block the servo and filter give.

    Raises
    ------
    DesignError
        Naming the key that is missing or wrong.
    """
    from synth.controller.limits import check_controller

    check_controller(data)
    scheme = problem.scheme
    servo = data.get("servo")
    filt = data.get("filter")
    if servo is None and filt is None and data.get("status") == "infeasible":
        raise DesignError("controller: holds no design (status infeasible: the bound rules the problem out); there is nothing to verify")
    if scheme == "position":
        if not isinstance(servo, dict):
            raise DesignError("controller: servo must be an object with kp [N/m] and kd [N s/m] for a position-based problem; fix it or rewrite the file with synth run")
        kp = _number(servo.get("kp"), "servo.kp", positive=True, allow_zero=False)
        kd = _number(servo.get("kd"), "servo.kd", positive=True, allow_zero=False)
        alpha = servo.get("alpha")
        alpha = None if alpha is None else _number(alpha, "servo.alpha", positive=True, allow_zero=False)
    else:
        if servo is not None:
            raise DesignError("controller: servo is given but the problem is force-based; remove it or verify against a position-based problem")
        kp = kd = 0.0
        alpha = None
    if not isinstance(filt, dict):
        raise DesignError("controller: filter must be an object with num, den and sections; fix it or rewrite the file with synth run")
    structure = filt.get("structure", "rational")
    if not isinstance(structure, str):
        raise DesignError("controller: filter.structure must be text; fix it or rewrite the file with synth run")
    secs_json = filt.get("sections", [])
    if not isinstance(secs_json, list):
        raise DesignError("controller: filter.sections must be a list; fix it or rewrite the file with synth run")
    sections = tuple(_section(s, i) for i, s in enumerate(secs_json))
    num = _poly(filt["num"], "filter.num") if "num" in filt else None
    den = _poly(filt["den"], "filter.den") if "den" in filt else None
    if (num is None) != (den is None):
        raise DesignError("controller: filter gives only one of num and den; give both or neither")
    if not sections and num is not None and not (num.size == 1 and den.size == 1 and num[0] == den[0]):
        sections = ((tuple(num), tuple(den)),)
    design = Design(scheme, kp, kd, sections, alpha, structure, params={"sections": secs_json} if secs_json else {})
    nq, dq = filter_polys(design)
    if num is not None and not (_same_poly(nq, num) and _same_poly(dq, den)):
        raise DesignError("controller: filter.sections do not multiply to filter.num/filter.den; make them agree or rewrite the file with synth run")
    pre = data.get("prefilter")
    if check_prefilter and isinstance(pre, dict) and "num" in pre and "den" in pre:
        pn, pd = prefilter_polys(plant_of(problem), design)
        zero = not np.any(pn)
        stored = pre["num"]
        if zero:
            same = isinstance(stored, list) and all(isinstance(v, (int, float)) and v == 0 for v in stored)
        else:
            same = _same_poly(pn, _poly(stored, "prefilter.num")) and _same_poly(pd, _poly(pre["den"], "prefilter.den"))
        if not same:
            raise DesignError(
                "controller: prefilter is not the block the servo and filter give for this problem; "
                "rewrite the file with synth run (or drop prefilter and it is derived)"
            )
    return design
