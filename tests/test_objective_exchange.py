"""``band_max`` with its epigraph exchanged (impose the near-worst frequencies, check all) against the full epigraph.

Terms: ``band_max`` minimises the largest ``|T/G_d - 1|`` over the band through an *epigraph* variable ``t`` with a
row ``|T/G_d - 1| <= t`` per frequency; *exchanged*, only the near-worst frequencies get a row in a solve, every
frequency is checked after it, and those that exceed ``t`` join the next solve. Frequencies in rad/s.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import PROBLEMS

from synth.model.plant import plant_of
from synth.problem.spec import load_problem
from synth.synthesis.backends import ipopt
from synth.synthesis.context import context_of
from synth.synthesis.core import synthesize
from synth.synthesis.objective import error_profile


def _band_max(name: str):
    data = load_problem(PROBLEMS / name).model_dump(mode="json", exclude_none=True)
    data["objective"] = {**data["objective"], "type": "band_max"}
    return load_problem(data)


def test_seed_band_max_is_exchanged_and_matches_the_full_epigraph(monkeypatch):
    """The seed problem's band holds 1 000 grid points: the exchanged design's J (on every one) is the full epigraph's.

    Both are IPOPT optima of the same smooth problem (alpha and one lag, 2 variables),
    so they agree to the solver's tolerance (1e-10 on the NLP; 1e-6 on |e|^2 for the
    exchange's stop), far inside 1e-4.
    """
    prob = _band_max("seed-fig3-13.yaml")
    ctx = context_of(prob, plant_of(prob))
    assert ipopt._exchanges_objective(ctx) and ctx.w_obj.size > 10 * ipopt.OBJECTIVE_SLOTS
    exchanged = synthesize(prob)
    monkeypatch.setattr(ipopt, "OBJECTIVE_SLOTS", 10**6)  # every band frequency in the NLP: the full epigraph
    full = synthesize(prob)
    assert exchanged.status == full.status == "verified"
    assert abs(exchanged.objective - full.objective) <= 1e-4 * full.objective
    # J is the maximum over the whole band, computed independently of the solve's frequencies
    assert exchanged.objective == pytest.approx(
        float(np.sqrt(np.max(error_profile(ctx.plant, exchanged.design, ctx.w_obj)))), rel=1e-12
    )


def test_one_exchanged_solve_reaches_the_full_epigraphs_optimum(monkeypatch):
    """One backend solve from the same start and criterion frequencies, exchanged and with every band frequency
    imposed."""
    prob = _band_max("seed-fig3-13.yaml")
    ctx = context_of(prob, plant_of(prob))
    lb, ub = ctx.layout.bounds()
    x0 = 0.5 * (np.asarray(lb) + np.asarray(ub))
    slots = np.geomspace(1.0, 100.0, 6)
    exchanged = ipopt.IpoptBackend().solve(ctx, x0, slots)
    monkeypatch.setattr(ipopt, "OBJECTIVE_SLOTS", 10**6)
    full = ipopt.IpoptBackend().solve(ctx, x0, slots)
    assert exchanged.status.startswith("Solve") and full.status.startswith("Solve")
    assert ctx.objective_of_x(exchanged.x) == pytest.approx(ctx.objective_of_x(full.x), rel=1e-4)
