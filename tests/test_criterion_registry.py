"""A criterion added from outside the package, in this one file: required, judged and imposed.

The criterion bounds the contact admittance against the desired one on a band,
``|T(jw)/G_d(jw)| <= kappa`` for ``w`` in ``[w_lo, w_hi]`` [rad/s]: the contact is never more
than ``kappa`` times as compliant as asked. Registered with
:func:`synth.criteria.registry.register`, it is (a) listed by ``required_criteria``, (b) judged by
``synth.verdict.assess`` (a design that breaks it is unverified, the diagnosis names it) and
(c) imposed by the IPOPT backend: the design of lab-rig (peak ``|T/G_d|`` 10.5 at its 35 rad/s
resonance) breaks it without it and meets it with it, checked on a grid 25 times denser than the
criterion's own check.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synth.criteria.criterion import Criterion, Evidence, NlpSlot, model_responses
from synth.criteria.registry import added, imposed_criteria, register, required_criteria, unregister
from synth.model.cplx import Cplx
from synth.model.loop import frequency_data
from synth.model.plant import plant_of
from synth.problem.spec import load_problem

ROOT = Path(__file__).resolve().parents[1]
SEED = ROOT / "problems" / "lab-rig.yaml"

#: points per decade of the criterion's own check (then every local maximum refined)
_PER_DECADE = 2000
#: the NLP keeps |T/G_d| below kappa (1 - _MARGIN), so that the exact check is met with room (as the built-in rows do)
_MARGIN = 1e-3


class BandCompliance(Criterion):
    """``|T/G_d| <= kappa`` on the band ``[w_lo, w_hi]`` [rad/s], in every base model."""

    key = "band_compliance"
    name = "band compliance"
    rows_per_slot = 1

    def __init__(self, kappa: float, band: tuple[float, float], desired):
        self.kappa, self.band = kappa, band
        self.zd = (desired.mass, desired.damping, desired.stiffness)  # Z_d = m_d s^2 + b_d s + k_d

    @property
    def text(self) -> str:
        return f"|T/G_d| <= {self.kappa:g} on [{self.band[0]:g}, {self.band[1]:g}] rad/s"

    def _zd(self, s):
        md, bd, kd = self.zd
        return (md * s + bd) * s + kd

    def profile(self, plant, design, w: np.ndarray) -> np.ndarray:
        """``|T/G_d|`` on ``w``, worst over models."""
        out = np.zeros(w.size)
        for p, s, c, d in model_responses(plant, design, w):
            t = (1.0 + d) / (p.mp * s * s * (c + d))
            out = np.maximum(out, np.abs((t * self._zd(s)).to_complex()))
        return out

    def examine(self, ev: Evidence):
        """The peak of ``|T/G_d|`` on the band: a dense grid, each local maximum refined."""
        from scipy.optimize import minimize_scalar

        plant = ev.model_plant()
        lo, hi = self.band
        w = np.logspace(np.log10(lo), np.log10(hi), int(np.log10(hi / lo) * _PER_DECADE) + 1)
        v = self.profile(plant, ev.design, w)
        k = int(np.argmax(v))
        peak, at = float(v[k]), float(w[k])
        for i in np.flatnonzero((v[1:-1] >= v[:-2]) & (v[1:-1] >= v[2:])) + 1:
            f = lambda lw: -float(self.profile(plant, ev.design, np.array([np.exp(lw)]))[0])  # noqa: E731
            r = minimize_scalar(
                f, bounds=(np.log(w[i - 1]), np.log(w[i + 1])), method="bounded", options={"xatol": 1e-10}
            )
            if -r.fun > peak:
                peak, at = float(-r.fun), float(np.exp(r.x))
        return peak, at

    def holds(self, ev: Evidence) -> bool:
        return ev.of(self)[0] <= self.kappa

    def failures(self, ev: Evidence) -> list[str]:
        peak, at = ev.of(self)
        if peak <= self.kappa:
            return []
        return [f"band compliance: |T/G_d| = {peak:.4g} > {self.kappa:g} at {at:.4g} rad/s"]

    def violation(self, problem, plant, design, w):
        inside = (w >= self.band[0]) & (w <= self.band[1])
        return np.where(inside, self.profile(plant, design, w) - self.kappa, -np.inf)

    def scan_violation(self, problem, pl, t, c, d):
        s = t.s  # complex NumPy arrays here
        inside = (s.imag >= self.band[0]) & (s.imag <= self.band[1])
        tt = (1.0 + d) / (pl.mp * s * s * (c + d))
        return np.where(inside, np.abs(tt * self._zd(s)) - self.kappa, -np.inf)

    def first_frequencies(self, problem, grid):
        return list(self.band)

    def new_frequencies(self, ev: Evidence) -> list[float]:
        peak, at = ev.of(self)
        return [at] if peak > self.kappa else []

    def nlp_rows(self, slot: NlpSlot) -> list:
        ca = slot.ca
        t = (1.0 + slot.delta) / (slot.ms2 * (slot.c + slot.delta))
        row = (t * self._zd(slot.s)).abs2() / (self.kappa * (1.0 - _MARGIN)) ** 2 - 1.0
        w = slot.s.im
        return [ca.if_else(ca.logic_and(w >= self.band[0], w <= self.band[1]), row, -1.0)]


def _criterion(problem, kappa=9.5):
    return BandCompliance(kappa, (10.0, 100.0), problem.desired)


def _dense_peak(crit: BandCompliance, problem, design) -> float:
    """Peak ``|T/G_d|`` on the band, 50000 points a decade, by :func:`synth.model.loop.frequency_data`."""
    lo, hi = crit.band
    w = np.logspace(np.log10(lo), np.log10(hi), int(np.log10(hi / lo) * 50_000) + 1)
    fd = frequency_data(plant_of(problem), design, w)
    return float(np.max(np.abs(fd.T / fd.Gd)))


@pytest.fixture(scope="module")
def seed():
    return load_problem(SEED)


@pytest.fixture(scope="module")
def plain(seed):
    """lab-rig's design without the extra criterion."""
    from synth.synthesis.core import synthesize

    return synthesize(seed)


def test_required_criteria_lists_a_registered_criterion_only_when_its_condition_holds(seed):
    crit = _criterion(seed)
    other = load_problem(ROOT / "problems" / "seed-force.yaml")
    before = required_criteria(seed)
    with added(crit, when=lambda problem: problem.name == "lab-rig"):
        assert required_criteria(seed) == before + (crit,)
        assert crit in imposed_criteria(seed)
        assert crit not in required_criteria(other)
    assert required_criteria(seed) == before


def test_a_context_holds_the_criteria_registered_when_it_was_made(seed):
    """The synthesis's context (remembered per problem) is made again when the registered criteria change."""
    from synth.synthesis.core import _first_context

    crit = _criterion(seed)
    before = _first_context(seed)
    assert crit not in before.required
    with added(crit):
        ctx = _first_context(seed)
        assert ctx.required == required_criteria(seed) and crit in ctx.imposed
    assert _first_context(seed) is before


def test_a_context_judges_with_the_criteria_it_holds(seed, plain):
    """``Context.continuous_holds`` asks the criteria the context holds, not the registry again: the plain design,
    which breaks the added criterion, fails in a context made with it and holds in one made without it."""
    from synth.synthesis.core import _first_context

    crit = _criterion(seed)
    cert = plain.certificate
    without = _first_context(seed)
    with added(crit):
        with_it = _first_context(seed)
        assert without.continuous_holds(plain.design, cert)
        assert not with_it.continuous_holds(plain.design, cert)
    assert not with_it.continuous_holds(plain.design, cert)


def test_a_key_is_registered_once(seed):
    crit = _criterion(seed)
    with added(crit):
        with pytest.raises(ValueError, match="criterion key 'band_compliance' is empty or taken"):
            register(_criterion(seed))
    with pytest.raises(ValueError, match="criterion key 'ratio' is empty or taken"):
        register(type("Ratio2", (Criterion,), {"key": "ratio"})())
    unregister(crit)  # nothing when it is not there


def test_assess_fails_a_design_that_breaks_it_and_names_it(seed, plain):
    from synth.verdict import UNVERIFIED, VERIFIED, assess, criterion_text

    crit = _criterion(seed)
    assert plain.status == VERIFIED
    assert _dense_peak(crit, seed, plain.design) > crit.kappa * 1.01  # the plain design breaks it clearly
    with added(crit):
        v = assess(seed, plain.design)
        assert v.status == UNVERIFIED
        assert v.continuous is False  # it is part of the continuous criterion
        assert any(line.startswith("band compliance: |T/G_d| = ") for line in v.diagnosis), v.diagnosis
        assert "band compliance" in v.headline
        assert criterion_text(seed).endswith("; |T/G_d| <= 9.5 on [10, 100] rad/s")
    assert assess(seed, plain.design).status == VERIFIED


def test_ipopt_imposes_it_checked_on_a_denser_grid(seed, plain):
    from synth.synthesis.core import synthesize
    from synth.verdict import VERIFIED

    crit = _criterion(seed)
    with added(crit):
        bound = synthesize(seed)
        assert bound.status == VERIFIED, bound.verdict.diagnosis
    # an independent route to T/G_d, 25 times denser than the criterion's check; the refined peaks
    # of that check are maxima to xatol 1e-10 in log w, so the dense grid cannot exceed kappa by more
    # than rounding
    assert _dense_peak(crit, seed, bound.design) <= crit.kappa * (1.0 + 1e-9)
    assert _dense_peak(crit, seed, plain.design) > crit.kappa * 1.01
    # the rest of the criterion still holds, and the price is paid in J
    assert bound.objective >= plain.objective


def test_a_backend_without_its_form_says_so(seed):
    from synth.criteria.criterion import CriterionFormError
    from synth.synthesis.core import synthesize

    with added(_criterion(seed)):
        with pytest.raises(CriterionFormError, match="criterion 'band_compliance' has no"):
            synthesize(seed, backend="scipy")


def test_cplx_rows_match_the_numpy_profile(seed, plain):
    """The NLP row on NumPy numbers: ``|T/G_d|^2/(kappa (1 - margin))^2 - 1`` inside the band, -1 outside."""
    crit = _criterion(seed)
    w = np.array([5.0, 30.0, 90.0, 200.0])
    ((p, s, c, d),) = model_responses(plant_of(seed), plain.design, w)

    class _NumpyCa:
        @staticmethod
        def if_else(cond, a, b):
            return np.where(cond, a, b)

        logic_and = staticmethod(np.logical_and)

    slot = NlpSlot(_NumpyCa, s, c, d, p.mp * s * s, None, None, None)
    (row,) = crit.nlp_rows(slot)
    prof = crit.profile(plant_of(seed), plain.design, w)
    inside = (w >= 10.0) & (w <= 100.0)
    np.testing.assert_allclose(row[inside], prof[inside] ** 2 / (crit.kappa * (1.0 - 1e-3)) ** 2 - 1.0, rtol=1e-12)
    assert np.all(row[~inside] == -1.0)  # outside the band the row is slack
    assert isinstance(s, Cplx)
