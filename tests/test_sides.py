"""Sided slots: where ``c(jw)`` crosses the positive real axis, and how a solve is kept from it.

- a loop of ``c`` over the axis (the seed's sampled problem at
  ``base.uncertainty_factor`` 1.2, a design its exchange once stalled on) gets three
  slots inside the loop, pushing ``c`` under the axis; a lone crossing (a lead
  filter on the seed's problem) and a design whose ``c`` never meets the axis get none. Every claim is checked
  on ``c`` from its polynomials (:func:`synth.model.loop.c_polys`) and the crossings
  found here by bracketing ``Im c``, not by the code under test;
- IPOPT keeps the sided rows it is given;
- the seed's sampled problem at ``uncertainty_factor`` 1.2 ends verified, its design
  re-checked on a denser grid and on an independent sampled loop.

Frequencies in rad/s.

Terms: a *slot* is one row of the compiled NLP that imposes the robustness criterion (3.55) at one frequency passed
in as a parameter; the *exchange* solves, checks the design exactly at every frequency, puts the worst frequencies
into slots and solves again. (3.55) fails wherever ``c`` (the loop's term ``A Q``, docs/theory.md section 2) is
positive real, so a slot cannot say on which side of that axis ``c`` belongs; a *sided slot* is a row that also
pushes ``c`` to one side (``u``, the direction it must move) at one frequency.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import SEED_1E5, dense_recheck
from scipy.optimize import brentq

from synth import load_problem, synthesize
from synth.criteria.certify import certify
from synth.model.loop import c_polys
from synth.model.plant import plant_of
from synth.synthesis.backends.base import SidedSlots
from synth.synthesis.backends.ipopt import SIDED, SIDED_MARGIN, IpoptBackend
from synth.synthesis.context import context_of
from synth.synthesis.exchange import initial_slots
from synth.synthesis.objective import grid_of
from synth.synthesis.sides import NO_SIDES, axis_excursions, merge_sided

SAMPLED = SEED_1E5
#: a design of the sampled problem at uncertainty_factor 1.2 whose c loops over the positive real axis
LOOP_X = np.array([2.996, 3.731, 3.912, 1.963, 0.273])
#: a lead filter on the seed's problem: c crosses the positive real axis once
LONE_X = np.array([3.819, 1.846, -5.58])


def _context(problem):
    return context_of(problem, plant_of(problem))


def _sampled_at(factor: float, walls: bool):
    data = load_problem(SAMPLED).model_dump(mode="python")
    data["base"]["uncertainty_factor"] = factor
    if not walls:
        data["runtime"]["wall_stiffness"] = None
    return load_problem(data)


def _c(ctx, design, w):
    cn, cd = c_polys(ctx.plant, design)
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(cn, s) / np.polyval(cd, s)


def _axis_crossings(ctx, design, w):
    """Where Im c changes sign with Re c > 0 on ``w``, each bracketed to the root."""
    c = _c(ctx, design, w)
    idx = np.flatnonzero((np.sign(c.imag[:-1]) != np.sign(c.imag[1:])) & (c.real[:-1] > 0) & (c.real[1:] > 0))
    return np.array([brentq(lambda v: _c(ctx, design, np.array([v]))[0].imag, w[i], w[i + 1], xtol=1e-14) for i in idx])


def _rows(ctx, design, sided: SidedSlots) -> np.ndarray:
    c = _c(ctx, design, sided.w)
    return (c * np.conj(sided.u)).real + SIDED_MARGIN * np.abs(c)


def _sides_of(ctx, x):
    design = ctx.design(x)
    cert = certify(ctx.plant, design, w_min=ctx.problem.grid.w_min, w_max=ctx.problem.grid.w_max)
    return design, axis_excursions(ctx, design, cert)


def test_a_loop_of_c_over_the_axis_gets_three_slots_inside_it_pushing_c_under():
    ctx = _context(_sampled_at(1.2, walls=False))
    design, sided = _sides_of(ctx, LOOP_X)
    crossings = _axis_crossings(ctx, design, np.geomspace(1.0, 10.0, 4001))
    assert crossings.size == 2
    assert sided.w.size == 3 and np.all((sided.w > crossings[0]) & (sided.w < crossings[1]))
    assert np.all(_c(ctx, design, sided.w).imag > 0)
    np.testing.assert_array_equal(sided.u, 1j)
    # the rows fail at the design that has the loop
    assert np.all(_rows(ctx, design, sided) > 0)


def test_a_lone_crossing_gets_no_sided_slot(seed_problem):
    """One crossing is not a loop: keeping c left of the origin there sent exchanges astray (see
    synth.synthesis.sides)."""
    ctx = _context(seed_problem)
    design, sided = _sides_of(ctx, LONE_X)
    assert _axis_crossings(ctx, design, np.geomspace(1e-3, 1e5, 40001)).size == 1
    assert sided.w.size == 0


def test_a_design_whose_c_never_meets_the_positive_axis_has_no_sided_slots(seed_problem, seed_result):
    ctx = _context(seed_problem)
    cert = certify(ctx.plant, seed_result.design, w_min=0.1, w_max=1e3)
    assert axis_excursions(ctx, seed_result.design, cert).w.size == 0
    assert _axis_crossings(ctx, seed_result.design, np.geomspace(1e-4, 1e6, 100001)).size == 0


def test_ipopt_keeps_the_sided_rows_it_is_given():
    ctx = _context(_sampled_at(1.2, walls=False))
    design, sided = _sides_of(ctx, LOOP_X)
    slots = initial_slots(ctx, design, grid_of(ctx.problem))
    out = IpoptBackend().solve(ctx, LOOP_X, slots, sided=sided)
    assert out.status == "Solve_Succeeded"
    after = ctx.design(out.x)
    assert np.all(_rows(ctx, after, sided) <= 1e-9)
    # pushed under the axis where the loop was
    assert np.all(_c(ctx, after, sided.w).imag < 0)
    with pytest.raises(ValueError, match="sided"):
        IpoptBackend().solve(
            ctx, LOOP_X, slots, sided=SidedSlots(np.geomspace(1, 10, SIDED + 1), np.ones(SIDED + 1, dtype=complex))
        )


def test_merged_sided_slots_keep_the_newest_direction_and_the_last_ones():
    old = SidedSlots(np.array([1.0, 2.0, 3.0]), np.array([1j, 1j, 1.0]))
    new = SidedSlots(np.array([2.0, 5.0]), np.array([-1j, 1.0]))
    out = merge_sided(old, new, 8)
    np.testing.assert_array_equal(out.w, [1.0, 3.0, 2.0, 5.0])
    np.testing.assert_array_equal(out.u, [1j, 1.0, -1j, 1.0])
    short = merge_sided(old, new, 2)
    np.testing.assert_array_equal(short.w, [2.0, 5.0])
    assert merge_sided(NO_SIDES, NO_SIDES, 8).w.size == 0


@pytest.mark.slow
def test_the_sampled_problem_at_uncertainty_factor_1_2_is_verified():
    """Its exchange used to stall on the loop of ``LOOP_X``'s kind, round after round."""
    from test_sampled_constraint import independent_sigma

    from synth.synthesis.backends._wall_rows import SIGMA_MIN

    res = synthesize(_sampled_at(1.2, walls=True))
    assert res.status == "verified", res.diagnosis
    dense_recheck(res.problem, res.design)
    assert np.max(independent_sigma(res.problem, res.design, np.logspace(2, 5, 301))) < SIGMA_MIN * 0.5
