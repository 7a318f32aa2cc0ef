"""What a criterion is: one condition a design must meet, with every form the code needs of it.

A *criterion* is one class (one module each: :mod:`synth.criteria.stability`,
:mod:`~synth.criteria.crossing`, :mod:`~synth.criteria.ratio`,
:mod:`~synth.criteria.realisable`, :mod:`~synth.criteria.passivity`,
:mod:`~synth.criteria.sampled_loop`, :mod:`~synth.criteria.measured`); which ones a problem
requires is decided by :func:`synth.criteria.registry.required_criteria` alone. The
forms of a criterion:

- the *verdict* (:mod:`synth.verdict`): :meth:`Criterion.holds` and
  :meth:`Criterion.failures` on the :class:`Evidence` of a design (its exact certificate,
  its sampled loop, and what the criterion examined itself, :meth:`Criterion.examine`);
- the *report*: :attr:`Criterion.name` (in the status line's list of continuous
  criteria), :attr:`Criterion.text` (``controller.json`` ``robustness.criterion``) and
  :attr:`Criterion.key` (its identifier);
- the *exchange* (:mod:`synth.synthesis.exchange`): :meth:`Criterion.violation` on a
  frequency grid (positive fails) that picks the frequencies to impose, and
  :meth:`Criterion.new_frequencies` from a failed certificate;
- the *optimisers*: :meth:`Criterion.nlp_rows` (CasADi expressions at one constraint
  frequency, a *slot*, with exact derivatives; :attr:`Criterion.rows_per_slot` of them)
  for IPOPT and the stock law, and the NumPy forms of the other backends.

A criterion that is *imposed* (:func:`synth.criteria.registry.imposed_criteria`: required and
not implied by another required one, :attr:`Criterion.subsumes`) is what the optimisers
constrain; the others are only judged. Frequencies are in rad/s, arrays shaped
(scenario, frequency) or (scenario, candidate, frequency).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

__all__ = ["Criterion", "Evidence", "NlpSlot", "CriterionFormError", "model_responses"]


class CriterionFormError(ValueError):
    """A required criterion has no form for the code that was asked to impose it."""


@dataclass(frozen=True)
class Evidence:
    """What the verdict knows of one design on one problem.

    Attributes
    ----------
    problem : synth.problem.spec.Problem
    design : synth.model.loop.Design or None
        None where only the certificate is at hand (then criteria that examine the design
        themselves cannot be judged and :meth:`Criterion.holds` of them raises).
    certificate : synth.criteria.certify.Certificate
    sampled : synth.criteria.sampled_loop.SampledReport or None
        The sampled loop against the required walls, when it was checked.
    plant : synth.model.plant.Plant or None
        The models the certificate covers; :func:`synth.model.loop.plant_of` when None.
    criteria : tuple of Criterion
        The criteria the problem requires (:func:`synth.criteria.registry.required_criteria`).
    """

    problem: Any
    design: Any
    certificate: Any
    sampled: Any = None
    plant: Any = None
    criteria: tuple = ()
    _found: dict = field(default_factory=dict, compare=False, repr=False)

    def of(self, criterion: "Criterion"):
        """What ``criterion`` examined itself (:meth:`Criterion.examine`), computed once per evidence."""
        if criterion.key not in self._found:
            if self.design is None:
                raise CriterionFormError(
                    f"criterion '{criterion.key}' examines the design itself; pass the design to judge it"
                )
            self._found[criterion.key] = criterion.examine(self)
        return self._found[criterion.key]

    def requires(self, key: str) -> bool:
        """Whether the problem requires the criterion of ``key``."""
        return any(c.key == key for c in self.criteria)

    def model_plant(self):
        """The plant of the evidence: :attr:`plant`, or the problem's design models."""
        if self.plant is not None:
            return self.plant
        from synth.model.plant import plant_of

        return plant_of(self.problem)


@dataclass(frozen=True)
class NlpSlot:
    """One constraint frequency of an NLP, as CasADi (or NumPy) expressions.

    Attributes
    ----------
    ca : module
        :mod:`casadi` (for ``fmin``, ``sqrt``, ``if_else``).
    s : synth.model.cplx.Cplx
        ``s = jw`` at the slot (``w`` [rad/s] a parameter of the NLP, not a variable).
    c, delta : synth.model.cplx.Cplx
        The loop's pair at ``s = jw`` (docs/theory.md section 2).
    ms2 : synth.model.cplx.Cplx
        ``m_p s^2`` [kg/s^2], the plant mass times ``s^2`` (``T = (1 + delta)/(m_p s^2 (c + delta))``).
    gamma : expression
        The base model's uncertainty factor gamma of (3.55) (dimensionless).
    max_ratio : expression
        ``robustness.max_ratio``, the design target of (3.55).
    crossing_margin : expression
        The relative margin of the no-crossing row (:data:`synth.criteria.crossing.CROSSING_MARGIN`).
    """

    ca: Any
    s: Any
    c: Any
    delta: Any
    ms2: Any
    gamma: Any
    max_ratio: Any
    crossing_margin: Any


def model_responses(plant, design, w: np.ndarray):
    """``(p, s, c, delta)`` of each (mass, base) model of ``plant`` under ``design`` at ``w`` [rad/s].

    ``s = jw``, ``c`` and ``delta`` as :class:`~synth.model.cplx.Cplx` pairs.
    """
    from synth.model.cplx import jw
    from synth.model.loop import c_and_delta, filter_response, model_designs

    s = jw(w)
    q = filter_response(design.sections, s)
    out = []
    for p, modes, dm in model_designs(plant, design):
        c, d = c_and_delta(p, modes, s, q, dm.kp, dm.kd)
        out.append((p, s, c, d))
    return out


class Criterion:
    """One condition on a design; subclasses override the forms they have.

    Class attributes
    ----------------
    key : str
        Identifier (``stability``, ``no_crossing``, ``ratio``, ``realisable``, ``passivity``,
        ``sampled``, ``measured``, or a registered one's).
    name : str
        Short name in the status line (``continuous criteria (stability, ...)``).
    text : str or None
        The clause of ``controller.json`` ``robustness.criterion`` when the criterion is
        imposed; None adds nothing.
    continuous : bool
        Part of the continuous criterion (:attr:`synth.verdict.Verification.continuous`);
        False for the sampled loop and the data check, judged beside it.
    certificate_tag : str or None
        The prefix (before ``:``) of this criterion's lines in
        :meth:`synth.criteria.certify.Certificate.failures`, for criteria the certificate judges.
    subsumes : tuple of str
        Keys of criteria this one implies when imposed (the optimisers then skip theirs).
    rows_per_slot : int
        NLP rows :meth:`nlp_rows` gives at one slot (0: the optimisers impose nothing per frequency).
    filter_bound : bool
        Whether :func:`synth.criteria.bounds.no_filter_bound` can rule the problem out
        (a bound no filter Q can beat).
    sided : bool
        Whether sided slots (:mod:`synth.synthesis.sides`) help the exchange meet it.
    """

    key: ClassVar[str] = ""
    name: ClassVar[str] = ""
    text: ClassVar[str | None] = None
    continuous: ClassVar[bool] = True
    certificate_tag: ClassVar[str | None] = None
    subsumes: ClassVar[tuple[str, ...]] = ()
    rows_per_slot: ClassVar[int] = 0
    filter_bound: ClassVar[bool] = False
    sided: ClassVar[bool] = False

    # ---- verdict ------------------------------------------------------------------------------

    def examine(self, ev: Evidence):
        """The criterion's own check of ``ev.design``, where the certificate and sampled loop lack it (None: none)."""
        return None

    def holds(self, ev: Evidence) -> bool:
        """Whether the design meets the criterion."""
        raise CriterionFormError(f"criterion '{self.key}' does not say when it holds; define holds()")

    def failures(self, ev: Evidence) -> list[str]:
        """One line per failing condition, each starting with the criterion's tag and ``:``."""
        tag = self.certificate_tag
        if tag is None:
            return []
        return [f for f in ev.certificate.failures() if f.startswith(tag + ":")]

    def on_target(self, ev: Evidence) -> bool:
        """Whether the design also meets the optimiser's target (stricter than :meth:`holds` for (3.55))."""
        return True

    def worst_model(self, ev: Evidence) -> int | None:
        """Index into ``ev.plant.models()`` of a model where the criterion fails worst (None: none, or not said).

        The box rounds of :mod:`synth.synthesis.core` add that model to the design models.
        """
        return None

    # ---- exchange -----------------------------------------------------------------------------

    def violation(self, problem, plant, design, w: np.ndarray) -> np.ndarray:
        """Violation on ``w`` [rad/s], worst over models, with no margin: positive fails."""
        raise self._missing("a violation on a frequency grid (violation)")

    def first_frequencies(self, problem, grid: np.ndarray) -> list[float]:
        """Frequencies [rad/s] of ``grid`` the first solve imposes beyond the exchange's own."""
        return []

    def new_frequencies(self, ev: Evidence) -> list[float]:
        """Frequencies [rad/s] where the exact certificate found the criterion failing."""
        return []

    # ---- optimisers ---------------------------------------------------------------------------

    def nlp_rows(self, slot: NlpSlot) -> list:
        """Rows ``<= 0`` at one slot (:attr:`rows_per_slot` of them), smooth, as CasADi expressions."""
        if self.rows_per_slot == 0:
            return []
        raise self._missing("NLP rows (nlp_rows)")

    def constraint(self, problem, plant, design, w: np.ndarray) -> list[np.ndarray]:
        """Rows ``<= 0`` on ``w`` with the optimiser's margin, one array per model or one for all (SLSQP)."""
        raise self._missing("margined rows on a grid (constraint)")

    def scan_violation(self, problem, pl, t, c: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Violation of one model ``pl`` (complex arrays shaped (candidate, frequency)), no margin: the start scan."""
        raise self._missing("a scan violation (scan_violation)")

    def candidate_violation(self, problem, gamma: float, r) -> np.ndarray:
        """Relative violation of candidates ``r`` (:class:`synth.synthesis.backends._common.Responses`), (S, nw)."""
        raise self._missing("a candidate violation (candidate_violation)")

    def candidate_rows(self, problem, gamma: float, r) -> list[np.ndarray]:
        """Smooth rows ``<= 0`` of candidates, each shaped (scenario, S, nw) (differential evolution)."""
        raise self._missing("smooth candidate rows (candidate_rows)")

    def scp_sets(self, problem, gamma: float, r, add) -> None:
        """The SCP backend's linear rows: calls ``add(h, n, scale[, impossible])`` per set."""
        raise self._missing("SCP sets (scp_sets)")

    def stock_violation(self, problem, fd) -> np.ndarray:
        """Violation of the stock law's design on ``fd`` (:class:`synth.model.loop.FrequencyData`), with margin."""
        raise self._missing("a stock-law violation (stock_violation)")

    def _missing(self, what: str) -> CriterionFormError:
        return CriterionFormError(f"criterion '{self.key}' has no {what}; define it, or use a backend that imposes it")

    def __repr__(self) -> str:
        return f"<criterion {self.key}>"
