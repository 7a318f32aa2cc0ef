"""The design in ``controller.json``: the ``servo``, ``filter`` and ``prefilter`` sections, written and read back.

``servo``: ``kp`` [N/m], ``kd`` [N s/m] and, for the servo of eq. 3.57, ``alpha``
(None for the force scheme). ``filter``: ``Q(s)`` as ``num``/``den`` (descending
powers of s) and its ``sections``, each by its ``type`` (a section kind of
:data:`synth.problem.section_kinds.KINDS`) and that kind's parameters (built in:
``first_order`` (``tau1``, ``tau2`` [s]), ``notch`` (``w`` [rad/s], ``zeta_num``,
``zeta_den``), ``second_order`` (``w_num``, ``zeta_num``, ``w_den``, ``zeta_den``)), or
by explicit ``num``/``den`` without a type; an unknown type is refused. ``prefilter``:
``G_f`` (position scheme) or the force feed-forward (force scheme), derived from the
two, written for reference.

Reading rebuilds each section from its parameters by its kind's formula, or,
where the section also carries ``num``/``den`` (written when the parameters do
not give the coefficients back to the bit), takes those after checking that the
parameters describe them; it checks the product against
``filter.num``/``filter.den`` and the stored ``prefilter`` against the block the
design gives.
"""

from __future__ import annotations

import math

import numpy as np

from synth.controller.file_bounds import check_controller
from synth.errors import DesignError
from synth.model.design import Design
from synth.model.loop import filter_polys, prefilter_polys
from synth.model.plant import Plant, plant_of
from synth.model.stock_law import LAW, StockDesign
from synth.problem.kinds import Scheme
from synth.problem.section_kinds import KINDS, FirstOrder, kind_named, structure_named
from synth.problem.spec import Problem

__all__ = ["design_sections", "design_from_controller", "json_number", "json_numbers"]

_REWRITE = "fix it or rewrite the file with synth run"


def json_number(x) -> float | None:
    """``x`` as a float, None when it is not finite (JSON has no infinity)."""
    x = float(x)
    return x if math.isfinite(x) else None


def json_numbers(a) -> list[float | None]:
    """The entries of ``a`` (flattened) as :func:`json_number`."""
    return [json_number(v) for v in np.asarray(a, dtype=float).ravel()]


def design_sections(design: Design, plant: Plant) -> dict:
    """The ``servo``, ``filter`` and ``prefilter`` sections of ``design`` on ``plant``.

    A stock design (:class:`synth.model.stock_law.StockDesign`) has the robot's servo, no Q
    (``filter`` of structure ``none``) and no prefilter; its parameters are the ``admittance`` block.
    """
    d = design
    if isinstance(d, StockDesign):
        servo = {
            "alpha": None,
            "kp": json_number(d.kp),
            "kd": json_number(d.kd),
            "form": "G_s(s) = kd s + kp (the robot's position loop)",
        }
        return {
            "servo": servo,
            "filter": {"structure": "none", "num": [1.0], "den": [1.0], "sections": []},
            "prefilter": None,
            "admittance": {k: json_number(v) for k, v in d.admittance().items()},
        }
    nq, dq = filter_polys(d)
    pn, pd = prefilter_polys(plant, d)
    position = d.scheme == Scheme.POSITION
    servo = {
        "alpha": None if d.alpha is None else json_number(d.alpha),
        "kp": json_number(d.kp),
        "kd": json_number(d.kd),
        "form": "G_s(s) = kd s + kp",
    }
    return {
        "servo": servo if position else None,
        "filter": {
            "structure": d.structure,
            "num": json_numbers(nq),
            "den": json_numbers(dq),
            "sections": _written_sections(d),
        },
        "prefilter": {
            "kind": "G_f" if position else "force_feedforward",
            "form": "G_f = (1 + G_s G_m)/(G_s G_m) G_d / Q - 1/G_s" if position else "(m/m_d)/Q - 1",
            "num": json_numbers(pn),
            "den": json_numbers(pd),
        },
    }


def _written_sections(d: Design) -> list[dict]:
    """The filter sections as written: their natural values, and their coefficients where those values do not give them
    back to the bit.

    A second-order section's coefficients ``1/w^2`` and ``2 zeta/w`` come from the
    optimiser's variables; rebuilt from ``w`` and ``zeta`` they may differ in the
    last bit, and the expanded discrete polynomials magnify that. Writing the
    coefficients beside the values lets a reader rebuild the very design whose
    ``discrete`` section the file holds.
    """
    described = d.params.get("sections")
    if not described or len(described) != len(d.sections):
        return described or [{"tau1": json_number(n[0]), "tau2": json_number(de[0])} for n, de in d.sections]
    out = []
    for i, (sec, (n, de)) in enumerate(zip(described, d.sections)):
        sec = dict(sec)
        if "type" in sec and kind_named(sec["type"]) is None:
            raise DesignError(
                f"design: section {i} has unknown type {sec['type']!r}; describe it by a registered "
                f"section kind ({', '.join(KINDS)}) or by num and den without a type"
            )
        try:
            back = _section(sec, i)
        except DesignError:
            back = None
        if back is None or [list(map(float, p)) for p in back] != [list(map(float, n)), list(map(float, de))]:
            sec.update(num=json_numbers(n), den=json_numbers(de))
        out.append(sec)
    return out


# ---- reading ------------------------------------------------------------------------------------


def _number(value, where: str, *, positive: bool = False, allow_zero: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise DesignError(f"controller: {where} must be a finite number (got {value!r}); {_REWRITE}")
    v = float(value)
    if positive and (v < 0 or (v == 0 and not allow_zero)):
        raise DesignError(f"controller: {where} must be positive (got {v:g}); {_REWRITE}")
    return v


def _poly(value, where: str) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise DesignError(
            f"controller: {where} must be a non-empty list of coefficients (descending powers of s); {_REWRITE}"
        )
    out = np.array([_number(v, f"{where}[{i}]") for i, v in enumerate(value)])
    out = np.trim_zeros(out, "f")
    if out.size == 0:
        raise DesignError(f"controller: {where} is all zeros; give its coefficients in descending powers of s")
    return out


def _section(sec, i: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Section ``i`` of ``filter.sections``: rebuilt by its kind from its values, or its bare ``num``/``den``."""
    where = f"filter.sections[{i}]"
    if not isinstance(sec, dict):
        raise DesignError(f"controller: {where} must be an object; {_REWRITE}")
    name = sec.get("type", FirstOrder.name if "tau1" in sec else None)
    exact = (
        (tuple(_poly(sec["num"], f"{where}.num")), tuple(_poly(sec["den"], f"{where}.den")))
        if "num" in sec and "den" in sec
        else None
    )
    kind = kind_named(name)
    if kind is None:
        if name is None and exact is not None:
            return exact
        listed = ", ".join(k.signature() for k in KINDS.values())
        raise DesignError(
            f"controller: {where} has unknown type {name!r}; use {listed} or give num and den without a type"
        )
    built = kind.natural([_number(sec.get(k), f"{where}.{k}", positive=True, allow_zero=False) for k in kind.keys])
    if exact is not None:
        # the coefficients as written are the design; its values must describe them
        if not (_same_poly(exact[0], built[0]) and _same_poly(exact[1], built[1])):
            raise DesignError(
                f"controller: {where}.num/den are not the section its {kind.name} values give; "
                "make them agree or rewrite the file with synth run"
            )
        return exact
    return built


def _same_poly(a, b) -> bool:
    a, b = np.trim_zeros(np.asarray(a, float), "f"), np.trim_zeros(np.asarray(b, float), "f")
    if a.size != b.size:
        return False
    return bool(np.allclose(a / a[0], b / b[0], rtol=1e-9, atol=1e-12 * max(np.max(np.abs(a / a[0])), 1.0)))


def _servo(servo, scheme: str) -> tuple[float, float, float | None]:
    """``(kp, kd, alpha)`` of the ``servo`` section."""
    if scheme != Scheme.POSITION:
        if servo is not None:
            raise DesignError(
                "controller: servo is given but the problem is force-based; remove it or verify against a "
                "position-based problem"
            )
        return 0.0, 0.0, None
    if not isinstance(servo, dict):
        raise DesignError(
            f"controller: servo must be an object with kp [N/m] and kd [N s/m] for a position-based problem; {_REWRITE}"
        )
    kp = _number(servo.get("kp"), "servo.kp", positive=True, allow_zero=False)
    kd = _number(servo.get("kd"), "servo.kd", positive=True, allow_zero=False)
    alpha = servo.get("alpha")
    return kp, kd, None if alpha is None else _number(alpha, "servo.alpha", positive=True, allow_zero=False)


def _filter(filt) -> tuple[str, list, tuple]:
    """``(structure, sections as written, sections as polynomials)`` of the ``filter`` section, checked against its
    num/den.
    """
    if not isinstance(filt, dict):
        raise DesignError(f"controller: filter must be an object with num, den and sections; {_REWRITE}")
    structure = filt.get("structure", "rational")
    if not isinstance(structure, str):
        raise DesignError(f"controller: filter.structure must be text; {_REWRITE}")
    try:
        structure_named(structure)
    except ValueError as e:
        raise DesignError(f"controller: filter.structure: {e}; {_REWRITE}") from None
    written = filt.get("sections", [])
    if not isinstance(written, list):
        raise DesignError(f"controller: filter.sections must be a list; {_REWRITE}")
    sections = tuple(_section(s, i) for i, s in enumerate(written))
    # a section of a known type is described by its values; coefficients written beside them are not part of the
    # description
    written = [
        {k: v for k, v in s.items() if k not in ("num", "den")}
        if isinstance(s, dict) and (kind_named(s.get("type")) or "tau1" in s)
        else s
        for s in written
    ]
    num = _poly(filt["num"], "filter.num") if "num" in filt else None
    den = _poly(filt["den"], "filter.den") if "den" in filt else None
    if (num is None) != (den is None):
        raise DesignError("controller: filter gives only one of num and den; give both or neither")
    if num is None or den is None:
        return structure, written, sections
    if not sections and not (num.size == 1 and den.size == 1 and num[0] == den[0]):
        sections = ((tuple(num), tuple(den)),)
    nq, dq = filter_polys(Design("position", sections=sections))
    if not (_same_poly(nq, num) and _same_poly(dq, den)):
        raise DesignError(
            "controller: filter.sections do not multiply to filter.num/filter.den; make them agree or rewrite the file "
            "with synth run"
        )
    return structure, written, sections


def _check_prefilter(pre, problem: Problem, design: Design) -> None:
    if not (isinstance(pre, dict) and "num" in pre and "den" in pre):
        return
    pn, pd = prefilter_polys(plant_of(problem), design)
    stored = pre["num"]
    if not np.any(pn):
        same = isinstance(stored, list) and all(isinstance(v, (int, float)) and v == 0 for v in stored)
    else:
        same = _same_poly(pn, _poly(stored, "prefilter.num")) and _same_poly(pd, _poly(pre["den"], "prefilter.den"))
    if not same:
        raise DesignError(
            "controller: prefilter is not the block the servo and filter give for this problem; "
            "rewrite the file with synth run (or drop prefilter and it is derived)"
        )


def _stock_design(data: dict, problem: Problem) -> StockDesign:
    """The stock design of the ``admittance`` and ``servo`` blocks, at the problem's sample time."""
    adm = data.get("admittance")
    if not isinstance(adm, dict):
        raise DesignError(
            "controller: admittance must be an object with mass, damping_ratio, stiffness, filter_coefficient; "
            f"{_REWRITE}"
        )
    kp, kd, _ = _servo(data.get("servo"), Scheme.POSITION)
    vals = {
        k: _number(adm.get(k), f"admittance.{k}", positive=True)
        for k in ("mass", "damping_ratio", "stiffness", "filter_coefficient")
    }
    design = StockDesign(**vals, sample_time=problem.runtime.sample_time, kp=kp, kd=kd)
    if "damping" in adm and not math.isclose(
        _number(adm["damping"], "admittance.damping"), design.damping, rel_tol=1e-12
    ):
        raise DesignError(
            f"controller: admittance.damping is not 2 damping_ratio sqrt(mass stiffness) = {design.damping:.12g} N "
            f"s/m; {_REWRITE}"
        )
    return design


def design_from_controller(data: dict, problem: Problem, *, check_prefilter: bool = True) -> Design:
    """Rebuild the :class:`Design` the ``servo`` and ``filter`` sections describe, checked against their own
    polynomials.

    Each filter section is rebuilt from its parameters (see the module); with no
    sections, ``filter.num``/``filter.den`` is the one section. The product of the
    sections must equal ``filter.num/den`` and, when present and
    ``check_prefilter`` (the file's own problem), the ``prefilter`` must be the
    block the servo and filter give.

    Raises
    ------
    DesignError
        Naming the key that is missing or wrong.
    """
    check_controller(data)
    law = data.get("law", "seed")
    if law != problem.law:
        raise DesignError(
            f"controller: law is {law!r} but the problem's law is {problem.law!r}; verify against the problem the file "
            "was designed for"
        )
    if law == LAW:
        return _stock_design(data, problem)
    servo, filt = data.get("servo"), data.get("filter")
    if servo is None and filt is None and data.get("status") == "infeasible":
        raise DesignError(
            "controller: holds no design (status infeasible: the bound rules the problem out); there is nothing to "
            "verify"
        )
    kp, kd, alpha = _servo(servo, problem.scheme)
    structure, written, sections = _filter(filt)
    design = Design(problem.scheme, kp, kd, sections, alpha, structure, params={"sections": written} if written else {})
    if check_prefilter:
        _check_prefilter(data.get("prefilter"), problem, design)
    return design
