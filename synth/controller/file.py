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
from synth.model.discretise import DiscreteBlock, DiscreteController, discretise_design
from synth.model.loop import Design, Plant, plant_of
from synth.problem.spec import Problem, load_problem

__all__ = [
    "LAW",
    "SIGN",
    "REALISATION",
    "ControllerFile",
    "discrete_section",
    "discrete_for",
    "load_controller",
    "validate_controller",
    "schema_path",
    "discrete_differences",
    "servo_differences",
]

#: The sampled law every exported runtime implements.
LAW = "F[k] = H(z) f[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k], f[k] = f[k-1] + c (F_e[k] - f[k-1]) (f = F_e without force_filter), then |F[k]| <= output_limit and |F[k] - F[k-1]| <= rate_limit sample_time"
#: The sign of the measured force every runtime expects.
SIGN = "F_e is the force the environment exerts on the arm along the contact normal X, X pointing from the robot into the environment (m s^2 X = F + F_e): a wall the tool presses into pushes back, F_e < 0"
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
        "units": {"F": "N", "F_e": "N", "x_rel": "m", "v_rel": "m/s", "x_set": "m", "output_limit": "N", "rate_limit": "N/s"},
        "f_e_sign": SIGN,
        "force_filter": None if ctrl.force_filter is None else {"coefficient": _f(ctrl.force_filter)},
        "output_limit": None if ctrl.output_limit is None else _f(ctrl.output_limit),
        "rate_limit": None if ctrl.rate_limit is None else _f(ctrl.rate_limit),
        "fault": "a non-finite input, state or command holds the last good command and sets the fault flag until reset",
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
        force_filter=None if rt.force_filter is None else rt.force_filter.coefficient,
        output_limit=rt.output_limit,
        rate_limit=rt.rate_limit,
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
    design = _design_of(data, problem)
    from synth.verify import check_schema

    check_schema(data)
    return ControllerFile(path, data, problem, plant_of(problem), design)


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
        raise DesignError(f"controller.json {where}: {msg} (schema {schema_path().name}); write the file again with synth run")


def _leaf_differs(got, want, rtol: float) -> bool:
    if isinstance(want, (int, float)) and not isinstance(want, bool):
        if isinstance(got, bool) or not isinstance(got, (int, float)):
            return True
        return not math.isclose(float(got), float(want), rel_tol=rtol, abs_tol=1e-300)
    return got != want


def _first_difference(got, want, where: str, rtol: float) -> str | None:
    """Path and values of the first entry of ``got`` that differs from ``want`` beyond ``rtol`` (numbers scaled by their array)."""
    if isinstance(want, dict):
        if not isinstance(got, dict):
            return f"{where}: is {type(got).__name__}, the design gives an object"
        for key in sorted(set(want) | set(got)):
            if key not in got or key not in want:
                return f"{where}.{key}: {'missing' if key not in got else 'not part of the design'}"
            d = _first_difference(got[key], want[key], f"{where}.{key}", rtol)
            if d:
                return d
        return None
    if isinstance(want, list):
        if not isinstance(got, list) or len(got) != len(want):
            return f"{where}: has {len(got) if isinstance(got, list) else 'no'} entries, the design gives {len(want)}"
        try:
            w = np.asarray(want, dtype=float)
            g = np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            w = g = None
        if w is not None and g is not None and g.shape == w.shape and w.size:
            scale = float(np.max(np.abs(w))) or 1.0
            bad = np.argwhere(~(np.abs(g - w) <= rtol * scale))
            if bad.size:
                i = tuple(int(v) for v in bad[0])
                return f"{where}{''.join(f'[{v}]' for v in i)}: {g[i]!r} in the file, {w[i]!r} from the design"
            return None
        for i, (a, b) in enumerate(zip(got, want)):
            d = _first_difference(a, b, f"{where}[{i}]", rtol)
            if d:
                return d
        return None
    return f"{where}: {got!r} in the file, {want!r} from the design" if _leaf_differs(got, want, rtol) else None


def discrete_differences(data: dict, problem: Problem, design: Design, *, rtol: float = 1e-9) -> list[str]:
    """Where the file's ``discrete`` section differs from the one the design gives by the one discretisation rule.

    The section is recomputed with :func:`discrete_for` at the problem's runtime
    settings and compared block by block (``filter``, ``prefilter``, ``force_path``,
    ``servo`` and the settings); numbers may differ by ``rtol`` of the largest
    entry of their array (rounding). Returns one line per differing block; empty
    when the file has no ``discrete`` section (nothing in it runs).
    """
    disc = data.get("discrete")
    if disc is None:
        return []
    try:
        want = discrete_section(discrete_for(problem, design))
    except DesignError as exc:
        return [f"discrete: the design cannot be discretised at the problem's runtime settings ({exc})"]
    if not isinstance(disc, dict):
        return ["discrete: is not an object"]
    out = []
    for key in want:
        d = _first_difference(disc.get(key), want[key], f"discrete.{key}", rtol) if key in disc else f"discrete.{key}: missing"
        if d:
            block = key if isinstance(want[key], dict) else "settings"
            out.append(f"discrete {block}: {d}; the runtimes would run a controller that is not the design (export it again with synth export)")
    extra = sorted(set(disc) - set(want))
    if extra:
        out.append(f"discrete: keys {', '.join(extra)} are not part of the design's sampled controller; export it again with synth export")
    return out


def servo_differences(data: dict, plant: Plant, *, rtol: float = 1e-9) -> list[str]:
    """Where ``servo.kp``/``servo.kd`` are not the gains its ``alpha`` gives (eq. 3.57), or ``discrete.servo`` not ``servo``."""
    from synth.model.loop import servo_gains

    servo = data.get("servo")
    if not isinstance(servo, dict):
        return []
    out = []
    alpha = servo.get("alpha")
    if alpha is not None:
        kp, kd = servo_gains(plant, float(alpha))
        for key, want in (("kp", kp), ("kd", kd)):
            if _leaf_differs(servo.get(key), want, rtol):
                out.append(f"servo: {key} = {servo.get(key)!r} is not the gain alpha = {alpha!r} gives ({want!r}); the servo's alpha, kp and kd must agree")
    return out
