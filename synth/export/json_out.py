"""The ``discrete`` section of ``controller.json``, and reading a controller file back.

``discrete`` records the sampled controller (MATH.md section 7): the settings
(``sample_time`` [s], ``method``, ``prewarp`` [rad/s], ``delay_samples``), and per
block its discrete transfer function (``num``/``den``, descending powers of z), its
second-order sections (``sos``, SciPy layout ``[b0 b1 b2 a0 a1 a2]``) and its state
space (``A``, ``B``, ``C``, ``D``, the sections in cascade, direct form II transposed):

- ``filter``: ``Q(z)``;
- ``prefilter``: ``G_f(z)`` (position scheme) or the force feed-forward (force scheme),
  for a runtime that implements the seed's structure ``F = G_s (G_f F_e - x_rel)``;
- ``servo``: ``kp`` [N/m] and ``kd`` [N s/m] on the measured relative position and the
  measured relative velocity (no derivative filter, nothing to discretise);
- ``force_path``: ``H(z)``, the block the exported runtimes run,
  ``F[k] = H(z) F_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.errors import DesignError, ProblemError
from synth.export.discrete import DiscreteBlock, DiscreteController, discretise_design
from synth.model import Design, Plant, plant_of
from synth.problem import Problem, load_problem

__all__ = [
    "LAW",
    "REALISATION",
    "ControllerFile",
    "discrete_section",
    "discrete_for",
    "load_controller",
    "validate_controller",
    "schema_path",
]

#: The sampled law every exported runtime implements.
LAW = "F[k] = H(z) F_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]"
#: How the runtimes realise ``H(z)``.
REALISATION = "force_path.sos in cascade, each section in direct form II transposed"


def _f(x) -> float:
    x = float(x)
    if not math.isfinite(x):
        raise DesignError(f"the sampled controller has a non-finite coefficient ({x!r}); check the sample time and the prewarp frequency")
    return x


def _vec(a) -> list[float]:
    return [_f(v) for v in np.asarray(a, dtype=float).ravel()]


def _mat(a) -> list[list[float]]:
    a = np.atleast_2d(np.asarray(a, dtype=float))
    return [_vec(row) for row in a]


def _block(b: DiscreteBlock) -> dict:
    return {
        "num": _vec(b.num),
        "den": _vec(b.den),
        "sos": _mat(b.sos) if b.sos.size else [],
        "state_space": {"A": _mat(b.A) if b.A.size else [], "B": _mat(b.B) if b.B.size else [], "C": _mat(b.C) if b.C.size else [], "D": _mat(b.D)},
        "continuous": {"num": _vec(b.continuous[0]), "den": _vec(b.continuous[1])},
    }


def discrete_section(ctrl: DiscreteController) -> dict:
    """The ``discrete`` section of ``controller.json`` for a discretised controller."""
    pre = _block(ctrl.prefilter)
    pre["kind"] = "G_f" if ctrl.scheme == "position" else "force_feedforward"
    h = _block(ctrl.force_path)
    h["form"] = "H = (m s^2 + G_s) G_d / Q - 1" if ctrl.scheme == "position" else "H = (m/m_d)/Q - 1"
    return {
        "sample_time": _f(ctrl.sample_time),
        "method": ctrl.method,
        "prewarp": None if ctrl.prewarp is None else _f(ctrl.prewarp),
        "delay_samples": int(ctrl.delay_samples),
        "law": LAW,
        "realisation": REALISATION,
        "units": {"F": "N", "F_e": "N", "x_rel": "m", "v_rel": "m/s", "x_set": "m"},
        "filter": _block(ctrl.filter),
        "prefilter": pre,
        "servo": {
            "kp": _f(ctrl.kp),
            "kd": _f(ctrl.kd),
            "velocity": ctrl.velocity,
            "form": "kp (x_set - x_rel) - kd v_rel",
            "discretisation": "none: the gains act on the sampled relative position x_rel = x - x_b and the measured relative velocity v_rel",
        },
        "force_path": h,
    }


def discrete_for(problem: Problem, design: Design, *, plant: Plant | None = None, sample_time: float | None = None, method: str | None = None, prewarp: float | None = None) -> DiscreteController:
    """Discretise ``design`` with the problem's ``runtime`` settings, each overridable.

    Parameters
    ----------
    sample_time : float, optional
        [s]; default ``runtime.sample_time``.
    method : {"tustin", "zoh"}, optional
        Default ``runtime.method``.
    prewarp : float, optional
        [rad/s]; default ``runtime.prewarp``, or the first base mode when that is unset.
    """
    rt = problem.runtime
    plant = plant_of(problem) if plant is None else plant
    method = rt.method if method is None else method
    prewarp = rt.prewarp if prewarp is None else prewarp
    return discretise_design(
        plant,
        design,
        sample_time=rt.sample_time if sample_time is None else sample_time,
        method=method,
        prewarp=prewarp if method == "tustin" else None,
        delay_samples=rt.delay_samples,
    )


@dataclass(frozen=True)
class ControllerFile:
    """A ``controller.json`` read back: its content, problem, plant and design (None when infeasible)."""

    path: Path | None
    data: dict
    problem: Problem
    plant: Plant
    design: Design | None

    @property
    def status(self) -> str:
        return str(self.data.get("status"))


def _design_of(data: dict, problem: Problem) -> Design | None:
    """The design of a controller file, exactly as designed; None when the file holds none.

    :func:`synth.verify.design_from_controller` checks the servo, the filter sections
    against ``filter.num``/``den`` and the prefilter; Q is then taken as the one
    section ``filter.num/filter.den``, so that every block has the very coefficients
    the design had (a product of the sections recomputed from their parameters may
    differ in the last digit).
    """
    from synth.verify import design_from_controller

    if data.get("filter") is None and data.get("servo") is None:
        return None
    checked = design_from_controller(data, problem)
    if "num" not in data["filter"]:  # sections only: Q is their product
        return checked
    nq = tuple(float(v) for v in data["filter"]["num"])
    dq = tuple(float(v) for v in data["filter"]["den"])
    sections = () if nq == (1.0,) and dq == (1.0,) else ((nq, dq),)
    return Design(problem.scheme, checked.kp, checked.kd, sections, checked.alpha, checked.structure)


def load_controller(source: str | Path | dict) -> ControllerFile:
    """Read a ``controller.json`` (path or its content) and rebuild its problem and design.

    Raises
    ------
    DesignError
        When the file is missing, is not JSON, or its sections are malformed.
    """
    from synth.verify import load_controller as read_controller

    path = None
    if isinstance(source, dict):
        data = source
    else:
        path = Path(source)
        data = read_controller(path)
    where = str(path) if path is not None else "controller"
    if not isinstance(data.get("problem"), dict):
        raise DesignError(f"{where}: has no 'problem' section; give the controller.json that synth run wrote")
    try:
        problem = load_problem(data["problem"])
    except ProblemError as exc:
        raise DesignError(f"{where}: its problem section is not valid ({exc}); write it again with synth run") from None
    return ControllerFile(path, data, problem, plant_of(problem), _design_of(data, problem))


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
    import jsonschema
    from jsonschema.exceptions import best_match

    schema = json.loads(schema_path().read_text(encoding="utf-8"))
    e = best_match(jsonschema.Draft202012Validator(schema).iter_errors(data))
    if e is not None:
        where = "/".join(str(p) for p in e.absolute_path) or "(top level)"
        msg = e.message if len(e.message) <= 200 else e.message[:200] + "..."
        raise DesignError(f"controller.json {where}: {msg} (schema {schema_path().name})")
