"""``controller.json``: the one writer and the one reader of the file.

The file stands alone: it carries the validated problem, the controller (servo
gains, filter and prefilter polynomials in descending powers of s, time
constants in s, :mod:`synth.controller.design`), what was proven about it, and
the sampled controller the runtimes run (``discrete``,
:mod:`synth.controller.discrete`). Infinite values (an unbounded wall interval)
are written as ``null``.

- :func:`controller_dict` / :func:`write_controller` write a synthesis result;
- :func:`load_controller` reads a file (or its content) back into a
  :class:`ControllerFile`: bounded JSON (:mod:`synth.controller.file_bounds`), the
  problem, the design rebuilt and checked against its own polynomials, the
  ``schema_version`` and the shipped JSON Schema.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from synth.atomic import write_text_atomic
from synth.controller.arm_section import manipulator_section
from synth.controller.design import design_from_controller, design_sections, json_number, json_numbers
from synth.controller.differences import discrete_differences, file_differences, servo_differences
from synth.controller.discrete import LAW, REALISATION, SIGN, discrete_for, discrete_section
from synth.controller.file_bounds import read_bounded_json
from synth.criteria.bounds import BoundReport
from synth.criteria.certify import Certificate
from synth.errors import DesignError, ProblemError
from synth.model.design import Design
from synth.model.plant import Plant, plant_of
from synth.problem.spec import Problem, load_problem
from synth.verdict import INFEASIBLE, criterion_text

__all__ = [
    "SCHEMA_VERSION",
    "LAW",
    "SIGN",
    "REALISATION",
    "ControllerFile",
    "controller_dict",
    "write_controller",
    "load_controller",
    "read_json",
    "check_schema",
    "validate_controller",
    "schema_path",
    "design_from_controller",
    "discrete_section",
    "discrete_for",
    "discrete_differences",
    "servo_differences",
    "file_differences",
]

#: The version of the layout this module writes; it reads ``1.0`` up to this one.
SCHEMA_VERSION = "1.2"


# ---- writing ------------------------------------------------------------------------------------


def _bound(bound: BoundReport) -> dict:
    return {
        "feasible": bound.feasible,
        "peak": json_number(bound.peak),
        "at_frequency": json_number(bound.at_frequency),
        "band": None if bound.band is None else json_numbers(bound.band),
        "alpha": None if bound.alpha is None else json_number(bound.alpha),
        "alpha_below": None if bound.alpha_below is None else json_number(bound.alpha_below),
        "low_limit": json_number(bound.low_limit),
    }


def _proof(problem: Problem, cert: Certificate) -> dict:
    """The ``robustness``, ``stability``, ``nyquist`` and ``contact`` sections of a certificate."""
    r = cert.ratio
    return {
        "robustness": {
            "criterion": criterion_text(problem),
            "max_ratio": json_number(r.max_ratio),
            "at_frequency": json_number(r.at_frequency),
            "target": problem.robustness.max_ratio,
            "limit_low": json_number(r.limit_low),
            "limit_high": json_number(r.limit_high),
            "holds": r.holds,
            "method": r.method,
        },
        "stability": [
            {"scenario": i, "stable": s.stable, "max_pole_real": json_number(s.max_pole_real)}
            for i, s in enumerate(cert.scenarios)
        ],
        "nyquist": [
            {
                "scenario": i,
                "w": json_number(c.w),
                "T": json_number(c.value),
                "wall_stiffness": json_number(c.wall_stiffness),
            }
            for i, s in enumerate(cert.scenarios)
            for c in s.crossings
        ],
        "contact": {
            "method": "exact: positive real roots of Im N(jw)D(-jw); wall intervals from roots of D + k_e N",
            "unstable_walls": [
                {"scenario": i, "min": json_number(lo), "max": json_number(hi)}
                for i, s in enumerate(cert.scenarios)
                for lo, hi in s.unstable_walls
            ],
        },
    }


def _discrete_or_none(problem: Problem, design: Design, plant: Plant) -> dict | None:
    """The ``discrete`` section at the problem's runtime settings; None if they cannot be used."""
    try:
        return discrete_section(discrete_for(problem, design, plant=plant))
    except DesignError:  # e.g. a prewarp at or above the Nyquist frequency; synth export says why
        return None


def controller_dict(result) -> dict:
    """The ``controller.json`` content of a :class:`synth.result.Result`."""
    out: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "status": result.status,
        "diagnosis": list(result.diagnosis),
        "problem": result.problem.model_dump(mode="json"),
        "bound": _bound(result.bound),
        "sampled": None if result.sampled is None else result.sampled.to_dict(),
    }
    if result.design is None:
        out.update(
            servo=None,
            filter=None,
            prefilter=None,
            objective=None,
            robustness=None,
            stability=None,
            nyquist=[],
            contact=None,
            discrete=None,
        )
        return out
    problem = result.problem
    plant = plant_of(problem)
    out["law"] = problem.law
    out.update(design_sections(result.design, plant))
    out["objective"] = {
        "type": problem.objective.type,
        "value": json_number(result.objective),
        "band": list(problem.objective.band),
    }
    out.update(_proof(problem, result.certificate))
    # the stock law runs its own update (the admittance block), not a discretised H(z)
    out["discrete"] = None if problem.law != "seed" else _discrete_or_none(problem, result.design, plant)
    arm = manipulator_section(result)
    if arm is not None:
        out["manipulator"] = arm
    return out


def write_controller(result, path: str | Path) -> Path:
    """Write the ``controller.json`` of a :class:`synth.result.Result` to ``path`` atomically; returns the path."""
    text = json.dumps(controller_dict(result), indent=2, sort_keys=False, allow_nan=False) + "\n"
    return write_text_atomic(path, text)


# ---- reading ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ControllerFile:
    """A ``controller.json`` read back by :func:`load_controller`.

    Attributes
    ----------
    path : Path or None
        The file, None when read from its content.
    data : dict
        The content as read.
    problem : Problem
        The problem the file is checked against: its own, or the one given instead.
    plant : Plant
        ``plant_of(problem)``.
    design : Design or None
        None when the file holds none (status infeasible).
    stored_problem : Problem or None
        The file's own problem (None only when another was given and the file has none).
    """

    path: Path | None
    data: dict
    problem: Problem
    plant: Plant
    design: Design | None
    stored_problem: Problem | None = None

    @property
    def status(self) -> str:
        """The status the file claims, as text."""
        return str(self.data.get("status"))

    @property
    def claimed_status(self) -> str | None:
        """The status the file claims; None when it has none."""
        status = self.data.get("status")
        return status if isinstance(status, str) else None


def read_json(path: str | Path) -> dict:
    """The JSON object of the file ``path``, read within the bounds of :mod:`synth.controller.file_bounds`;
    :class:`DesignError` otherwise."""
    p = Path(path)
    data = read_bounded_json(p)
    if not isinstance(data, dict):
        raise DesignError(
            f"{p}: must hold a JSON object, not {type(data).__name__}; give the controller.json that synth run wrote"
        )
    return data


def schema_path() -> Path:
    """Location of the JSON Schema of ``controller.json`` shipped with ``synth``."""
    return Path(__file__).resolve().parents[1] / "schemas" / "controller.schema.json"


def validate_controller(data: dict) -> None:
    """Validate ``controller.json`` content against the shipped schema (JSON Schema 2020-12).

    Raises
    ------
    DesignError
        Naming the first offending key path and what is wrong.
    """
    import jsonschema  # heavy optional: loads its format checkers; only a file being read needs it
    from jsonschema.exceptions import best_match

    schema = json.loads(schema_path().read_text(encoding="utf-8"))
    e = best_match(jsonschema.Draft202012Validator(schema).iter_errors(data))
    if e is not None:
        where = "/".join(str(p) for p in e.absolute_path) or "(top level)"
        msg = e.message if len(e.message) <= 200 else e.message[:200] + "..."
        raise DesignError(
            f"controller.json {where}: {msg} (schema {schema_path().name}); write the file again with synth run"
        )


def check_schema(data: dict) -> None:
    """Raise :class:`DesignError` unless ``data`` has a ``schema_version`` this version reads and validates against
    the shipped schema."""
    v = data.get("schema_version")
    major, minor = SCHEMA_VERSION.split(".")
    m = re.fullmatch(r"([0-9]+)\.([0-9]+)", v) if isinstance(v, str) else None
    if m is None or m.group(1) != major or int(m.group(2)) > int(minor):
        raise DesignError(
            f"controller: schema_version {v!r} is not one this synth reads ({major}.0 to "
            f"{SCHEMA_VERSION}, a string); write the file again with synth run"
        )
    validate_controller(data)


def _holds_no_design(data: dict) -> bool:
    return data.get("servo") is None and data.get("filter") is None and data.get("status") == INFEASIBLE


def _stored_problem(stored) -> Problem | None:
    """The file's own problem when another replaces it: None when it has none or it is not valid (nothing is checked
    against it)."""
    if not isinstance(stored, dict):
        return None
    try:
        return load_problem(stored)
    except ProblemError:
        return None


def load_controller(source, *, problem: Problem | dict | str | Path | None = None) -> ControllerFile:
    """Read a ``controller.json`` (a path, its content, or a :class:`ControllerFile`) and rebuild its problem and
    design.

    ``problem``, when given, replaces the problem stored in the file (the
    ``prefilter`` is then not checked: it belongs to the stored problem).
    The checks run in this order: bounded JSON, the problem, the design
    (:func:`synth.controller.design.design_from_controller`), the schema.

    Raises
    ------
    DesignError
        A missing, unreadable or malformed file: one line naming the key and how to fix it.
    ProblemError
        A problem that cannot be used.
    """
    if isinstance(source, ControllerFile):
        path, data = source.path, source.data
    else:
        path = None if isinstance(source, dict) else Path(source)
        data = source if path is None else read_json(path)
    if not isinstance(data, dict):
        raise DesignError(
            f"controller: must be a JSON object, not {type(data).__name__}; "
            "give the controller.json that synth run wrote"
        )
    stored = data.get("problem")
    if problem is None and not isinstance(stored, dict):
        raise DesignError(
            "controller: key 'problem' is missing or not an object; give --problem "
            "PROBLEM.yaml or use a controller.json written by synth run"
        )
    prob = load_problem(stored if problem is None else problem)  # type: ignore[arg-type]  # stored is a dict when no problem is given
    own = prob if problem is None else _stored_problem(stored)
    design = None if _holds_no_design(data) else design_from_controller(data, prob, check_prefilter=problem is None)
    if problem is not None:
        from synth.controller.fixed_parts import check_fixed_parts

        check_fixed_parts(data, prob, own, design)
    check_schema(data)
    return ControllerFile(path, data, prob, plant_of(prob), design, own)
