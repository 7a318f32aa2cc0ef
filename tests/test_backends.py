"""The three backends (ipopt, scipy, cvxpy) on the seed problem, and the pieces of the cvxpy one.

- the three agree within 1% of J and every design is re-checked here on a denser grid,
  by the reference model of ``conftest`` and by a denser certificate;
- the geometry behind the cvxpy backend: ``P = 1/Q`` lies in ``S(w)`` exactly when the
  (3.55) ratio reaches the target, and each supporting half-plane misses its piece;
- every accepted cvxpy iterate meets the constraint at the constraint frequencies,
  checked here with ``synth.model.loop.ratio``, also from an infeasible start;
- the layout <-> coefficient maps and the linear structure rows of every filter structure;
- the scipy global search is deterministic; ``--backend`` reaches ``synthesize``.

Frequencies in rad/s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import SEED, dense_recheck, ref_objective, ref_q, run_cli, seed_dict

import synth.synthesis.core
from synth import load_problem, synthesize
from synth.criteria.certify import certify
from synth.criteria.crossing import CROSSING_MARGIN, crossing_measure, crossing_point
from synth.criteria.passivity import PASSIVE_MARGIN, passivity_measure
from synth.errors import ProblemError
from synth.model.cplx import jw
from synth.model.loop import phase_radius, poly_eval, ratio
from synth.model.plant import plant_of
from synth.synthesis.backends import BACKENDS, cvxpy_scp, load, scipy_de, scp_geometry, scp_structure
from synth.synthesis.backends._common import responses, structure_rows
from synth.synthesis.backends.base import SampledSlots, SolveResult
from synth.synthesis.context import Context, context_of
from synth.synthesis.exchange import initial_slots
from synth.synthesis.objective import grid_of
from synth.synthesis.search import scan

#: J of every backend must be within this fraction of IPOPT's
J_RTOL = 0.01
#: the synthesis accepts a design whose worst ratio exceeds the target by this much
TARGET_SLACK = 2e-3


def _context(problem) -> Context:
    return context_of(problem, plant_of(problem))


@pytest.fixture(scope="module")
def backend_results(seed_problem, seed_result):
    out = {"ipopt": seed_result}
    for name in ("scipy", "cvxpy"):
        out[name] = synthesize(seed_problem, backend=name)
    return out


# ---- the three backends on the seed problem ---------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("name", [b for b in BACKENDS if b != "sampled"])  # "sampled" is for wall_stiffness problems
def test_backend_design_is_verified_on_a_denser_grid(name, backend_results, seed_problem):
    result = backend_results[name]
    assert result.status == "verified", result.diagnosis
    design = result.design
    # the reference model of conftest, ten times the design grid, brute-force d(c) at the peaks
    check = dense_recheck(seed_problem, design)
    assert check["max_ratio"] <= seed_problem.robustness.max_ratio + TARGET_SLACK
    # the certificate again, five times denser than the synthesis used
    cert = certify(
        plant_of(seed_problem),
        design,
        w_min=seed_problem.grid.w_min,
        w_max=seed_problem.grid.w_max,
        points_per_decade=2000,
    )
    assert cert.holds, cert.failures()
    assert cert.ratio.max_ratio <= seed_problem.robustness.max_ratio + TARGET_SLACK
    # the reported J is the design's J, by the reference model of conftest
    assert math.isclose(ref_objective(seed_problem, design), result.objective, rel_tol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", ("scipy", "cvxpy"))
def test_backends_agree_with_ipopt_within_one_percent(name, backend_results):
    j_ref = backend_results["ipopt"].objective
    j = backend_results[name].objective
    assert abs(j - j_ref) <= J_RTOL * j_ref, f"{name}: J = {j:.6g}, ipopt J = {j_ref:.6g}"


@pytest.mark.slow
def test_backends_find_the_same_design(backend_results):
    # alpha and tau1 at their lower bounds, tau2 where (3.55) becomes active (about 27.9 ms)
    x = {
        k: (r.design.alpha, r.design.sections[0][0][0], r.design.sections[0][1][0]) for k, r in backend_results.items()
    }
    for name in ("scipy", "cvxpy"):
        np.testing.assert_allclose(x[name], x["ipopt"], rtol=1e-3, err_msg=name)
    assert x["ipopt"][0] == pytest.approx(20.0, rel=1e-9)
    assert x["ipopt"][1] == pytest.approx(1e-3, rel=1e-6)


def test_unknown_backend_is_rejected_with_the_known_names(seed_problem):
    with pytest.raises(
        ProblemError,
        match=r"^backend: is not a known backend \(got 'simplex'\); use one of ipopt, scipy, cvxpy, sampled$",
    ):
        synthesize(seed_problem, backend="simplex")
    assert isinstance(load("cvxpy"), cvxpy_scp.CvxpyBackend) and isinstance(load("scipy"), scipy_de.ScipyBackend)


@pytest.mark.slow
def test_cli_passes_the_backend(monkeypatch, tmp_path, backend_results):
    seen = []

    def fake(problem, *, backend="ipopt", **kw):
        seen.append(backend)
        return backend_results[backend]

    monkeypatch.setattr(synth.synthesis.core, "synthesize", fake)
    code, _, stderr = run_cli("run", SEED, "--out", tmp_path / "out", "--backend", "cvxpy")
    assert code == 0, stderr
    assert seen == ["cvxpy"]
    assert (tmp_path / "out" / "controller.json").is_file()
    code, _, stderr = run_cli("run", SEED, "--out", tmp_path / "bad", "--backend", "simplex")
    assert code == 2 and "invalid choice: 'simplex'" in stderr
    assert not (tmp_path / "bad").exists()


# ---- the geometry of the cvxpy backend ---------------------------------------------------------


def _random_points(rng, n):
    a = (rng.normal(size=n) + 1j * rng.normal(size=n)) * 10 ** rng.uniform(-2, 2, n)
    beta = (rng.normal(size=n) + 1j * rng.normal(size=n)) * np.abs(a) * 10 ** rng.uniform(-3, 0, n) / 3
    p = (rng.normal(size=n) + 1j * rng.normal(size=n)) * np.abs(a) * 10 ** rng.uniform(-2, 1, n)
    return a, beta, p


@pytest.mark.parametrize("rho", [0.99, 0.5])
def test_p_in_bad_set_iff_ratio_reaches_target(rho):
    """P = 1/Q lies in S = union disk(u A, R |1 - u|), R = gamma |beta| / rho, iff gamma |delta| / d(c) >= rho."""
    rng = np.random.default_rng(7)
    gamma = 1.3
    a, beta, p = _random_points(rng, 100_000)
    r = gamma * np.abs(beta / p) / phase_radius(a / p)  # delta = beta/P, c = A/P
    R = gamma * np.abs(beta) / rho
    ok = (R < np.abs(a) * (1 - 1e-9)) & (np.abs(r / rho - 1) > 1e-9)
    h, _ = scp_geometry.bad_set(p[ok], a[ok], R[ok])
    inside = h.min(axis=0) <= 0.0
    assert 0.05 < inside.mean() < 0.95  # both sides sampled
    np.testing.assert_array_equal(inside, r[ok] >= rho)
    # on the boundary ratio == rho the signed distance vanishes
    R_b = gamma * np.abs(beta) / r
    on = R_b < np.abs(a) * (1 - 1e-6)
    h_b, _ = scp_geometry.bad_set(p[on], a[on], R_b[on])
    assert np.max(np.abs(h_b.min(axis=0)) / np.abs(p[on])) < 1e-9


def test_bad_set_on_the_seed_model(seed_problem, seed_plant):
    """The same equivalence with the model's own A, beta and Q, the seed's hand design."""
    ctx = _context(seed_problem)
    x = np.log([20.0, 0.01, 0.1])
    w = grid_of(seed_problem)

    resp = responses(ctx, x[None], w)
    r = ratio(seed_plant, ctx.design(x), w)
    for rho in (0.5, 0.99, 1.0):
        R = seed_plant.gamma * np.abs(resp.beta[0, 0]) / rho
        h, _ = scp_geometry.bad_set(resp.P[0], resp.A, R)
        sel = np.abs(r / rho - 1) > 1e-9
        np.testing.assert_array_equal((h.min(axis=0) <= 0)[sel], (r >= rho)[sel])
    assert (r >= 1.0).any() and (r < 0.99).any()  # the hand design crosses the target (peak about 1.007)


def test_supporting_half_planes_miss_their_piece():
    rng = np.random.default_rng(3)
    A, R = 2.0 + 1.0j, 1.2
    u = np.concatenate([np.linspace(0.0, 1.0, 120), 1.0 + np.geomspace(1e-6, 1e3, 600)])
    ang = np.exp(1j * np.linspace(0, 2 * np.pi, 91))
    fill = np.linspace(0.0, 1.0, 4)
    pts = (u[:, None, None] * A + R * np.abs(1 - u)[:, None, None] * ang[None, :, None] * fill[None, None, :]).ravel()
    piece = np.repeat(np.where(u <= 1.0, 0, 1), ang.size * fill.size)
    P = (rng.normal(size=400) + 1j * rng.normal(size=400)) * 4.0
    h, n = scp_geometry.bad_set(P, A, R)
    for k in (0, 1):
        q = P - h[k] * n[k]  # boundary points
        mine = pts[piece == k]
        out = h[k] > 0
        assert out.sum() > 20 and (~out).sum() > 20
        for i in range(P.size):
            sep = np.real(np.conj(n[k, i]) * (mine - q[i]))
            assert sep.max() <= 1e-9, f"piece {k}: a point beyond the supporting line of P = {P[i]}"
            if out[i]:  # outside, h is the distance to the piece (up to the sampling of the piece)
                d = np.min(np.abs(P[i] - mine))
                assert h[k, i] - 1e-9 <= d <= h[k, i] + 0.05


def test_crossing_set_matches_the_crossing_measure():
    rng = np.random.default_rng(11)
    a, beta, p = _random_points(rng, 50_000)
    v = (a + beta) / (p + beta)  # (c + delta)/(1 + delta) with c = A/P, delta = beta/P
    meas = crossing_measure(v, CROSSING_MARGIN)
    # the measure is min(Re v, Im v + eps |v|)/|v|, and v the crossing point of c = A/P, delta = beta/P
    np.testing.assert_allclose(
        meas, np.minimum(v.real, v.imag + CROSSING_MARGIN * np.abs(v)) / np.abs(v), rtol=1e-12, atol=1e-15
    )
    np.testing.assert_allclose(crossing_point(a / p, beta / p), v, rtol=1e-12)
    h, n = scp_geometry.crossing_set(p + beta, a + beta, CROSSING_MARGIN)
    sel = np.abs(meas) > 1e-9
    np.testing.assert_array_equal((h[0] > 0)[sel], (meas <= 0)[sel])
    assert np.allclose(np.abs(n), 1.0)


def test_passive_set_matches_the_passivity_measure():
    """Im T <= -eps |T| iff P + beta lies on the passive side of both lines (T = -(P + beta)/(m w^2 (A + beta)))."""
    rng = np.random.default_rng(13)
    a, beta, p = _random_points(rng, 50_000)
    w = rng.uniform(0.1, 100.0, a.size)
    t = (1.0 + beta / p) / (-10.0 * w**2 * (a / p + beta / p))  # (1 + delta)/(m s^2 (c + delta)), m = 10
    meas = passivity_measure(t, PASSIVE_MARGIN)
    np.testing.assert_allclose(meas, (t.imag + PASSIVE_MARGIN * np.abs(t)) / np.abs(t), rtol=1e-12, atol=1e-15)
    h, n = scp_geometry.passive_set(p + beta, a + beta, PASSIVE_MARGIN)
    sel = np.abs(meas) > 1e-9
    assert 0.2 < (meas <= 0).mean() < 0.8
    np.testing.assert_array_equal((h.min(axis=0) >= 0)[sel], (meas <= 0)[sel])
    np.testing.assert_allclose(h, np.real(np.conj(n) * (p + beta)), rtol=1e-12)  # linear in P: each row exact


@pytest.mark.slow
def test_backends_refuse_the_sampled_loop_constraint():
    from conftest import PROBLEMS

    problem = load_problem(PROBLEMS / "seed-sampled-1e5.yaml")
    assert problem.runtime.wall_stiffness is not None
    for name in ("scipy", "cvxpy"):
        with pytest.raises(
            ProblemError,
            match=r"^runtime\.wall_stiffness: is a sampled-loop constraint the "
            rf"{name} backend does not impose; use the default backend",
        ):
            synthesize(problem, backend=name)


# ---- the iterates of the cvxpy backend ----------------------------------------------------------


def _scan_start(ctx):
    grid = grid_of(ctx.problem)
    x, j, v = scan(ctx, grid)
    k = int(np.lexsort((j, v > 0))[0])
    return x[k], initial_slots(ctx, ctx.design(x[k]), grid)


def _check_iterates(ctx, run, *, from_step: int = 0):
    rho = ctx.problem.robustness.max_ratio
    js = []
    for st in run.steps[from_step:]:
        r = ratio(ctx.plant, ctx.design(np.array(st.x)), run.w_con)
        assert r.max() <= rho * (1 + 1e-6), (
            f"iterate with ratio {r.max():.9g} > {rho} at {run.w_con[np.argmax(r)]:.5g} rad/s"
        )
        js.append(ctx.objective_of_x(np.array(st.x)))
    assert np.all(np.diff(js) <= 1e-12 * js[0]), "J went up along the feasible iterates"
    return js


def test_cvxpy_iterates_stay_feasible(seed_problem):
    ctx = _context(seed_problem)
    x0, slots = _scan_start(ctx)
    assert ratio(ctx.plant, ctx.design(x0), grid_of(seed_problem)).max() <= 0.99  # a feasible start
    run = cvxpy_scp.scp(ctx, x0, slots)
    assert len(run.steps) >= 2 and run.feasible
    js = _check_iterates(ctx, run)
    assert js[-1] < 0.2 * js[0]
    assert run.w_con.size >= seed_problem.grid.points and np.isin(slots, run.w_con).all()


def test_cvxpy_fixed_numerator_and_servo(seed_problem):
    """``hold``: only the denominator moves, every step exact in J and feasible by construction."""
    ctx = _context(seed_problem)
    x0, slots = _scan_start(ctx)
    run = cvxpy_scp.scp(ctx, x0, slots, hold=True)
    assert run.rejected == 0
    _check_iterates(ctx, run)
    xs = np.array([st.x for st in run.steps])
    np.testing.assert_array_equal(xs[:, :2], np.tile(x0[:2], (len(xs), 1)))  # alpha and tau1 held
    assert xs[-1, 2] != xs[0, 2]
    # it is the best tau2 for the held alpha and tau1: the constraint is active and a longer tau2 costs J
    w = run.w_con
    assert ratio(ctx.plant, ctx.design(np.array(run.x)), w).max() == pytest.approx(0.99, abs=1e-5)
    step = np.array([0.0, 0.0, 1e-3])
    assert ctx.objective_of_x(np.array(run.x) + step) > run.J
    assert ratio(ctx.plant, ctx.design(np.array(run.x) - step), w).max() > 0.99


def test_cvxpy_restores_an_infeasible_start(seed_problem):
    """A start violating (3.55) at a slot: the violation falls at every step until it is met, then stays met."""
    ctx = _context(seed_problem)
    x0 = np.log([20.0, 0.01, 0.1])  # the seed's hand design: ratio about 1.007 near 51 rad/s
    w = grid_of(seed_problem)
    slots = np.array([w[np.argmax(ratio(ctx.plant, ctx.design(x0), w))]])
    run = cvxpy_scp.scp(ctx, x0, slots)
    assert run.steps[0].violation > 0.01 and run.feasible
    viol = [st.violation for st in run.steps]
    first = next(i for i, v in enumerate(viol) if v <= 1e-7)
    assert np.all(np.diff(viol[: first + 1]) < 0)
    _check_iterates(ctx, run, from_step=first)
    assert run.steps[first].restoring


# ---- blocks and structure rows for every filter structure ---------------------------------------


def _every_structure():
    """Every structure of the registry with sections: two of a repeated kind, a rational filter of odd order (both
    kinds).
    """
    from synth.problem.section_kinds import STRUCTURES as RULES
    from synth.problem.section_kinds import Rational, Repeat

    out = [{"structure": str(name), "sections": 2} for name, rule in RULES.items() if isinstance(rule, Repeat)]
    return out + [{"structure": str(name), "order": 3} for name, rule in RULES.items() if isinstance(rule, Rational)]


STRUCTURES = _every_structure()


def _problem_with(filt):
    d = seed_dict()
    d["filter"] = {**filt, "tau": {"min": 0.001, "max": 10.0}, "damping": {"min": 0.05, "max": 5.0}}
    return load_problem(d)


@pytest.mark.parametrize("filt", STRUCTURES, ids=lambda f: f["structure"])
def test_blocks_map_coefficients_both_ways(filt):
    problem = _problem_with(filt)
    ctx = _context(problem)
    lb, ub = ctx.layout.bounds()
    rng = np.random.default_rng(5)
    x = lb + rng.random(lb.size) * (ub - lb)
    w = np.geomspace(0.1, 1e3, 50)
    secs = ctx.layout.filt.numeric_sections(x[ctx.layout.n_servo :])
    for block in scp_structure.blocks_of(ctx.layout):
        d = block.coeffs(x)
        np.testing.assert_allclose(block.x_of(x, d), x, rtol=0, atol=1e-12)
        # the section's denominator is 1 + sum d_k s^p_k (+ the s^2 term a notch shares with its numerator)
        den = poly_eval(secs[block.section][1], jw(w)).to_complex()
        expected = 1.0 + sum(dk * (1j * w) ** p for dk, p in zip(d, block.powers))
        if any(block.E):
            expected = expected + secs[block.section][1][0] * (1j * w) ** 2
        np.testing.assert_allclose(den, expected, rtol=1e-12)
        # new coefficients change that section's denominator only
        x2 = block.x_of(x, d * 1.3)
        secs2 = ctx.layout.filt.numeric_sections(x2[ctx.layout.n_servo :])
        for i, (a, b) in enumerate(zip(secs, secs2)):
            if i != block.section:
                assert a == b
        assert secs2[block.section][0] == secs[block.section][0]


@pytest.mark.parametrize("filt", STRUCTURES, ids=lambda f: f["structure"])
def test_linear_structure_rows_imply_the_exact_ones(filt):
    """Every z the linear rows admit inside the trust region keeps the layout's bounds and the order within sections.

    (The order between sections only breaks the cascade's symmetry; the backend sorts its result instead.)
    """

    problem = _problem_with(filt)
    ctx = _context(problem)
    lb, ub = ctx.layout.bounds()
    lay = ctx.layout
    rng = np.random.default_rng(9)
    sec = scp_structure.section_of(lay)
    rows_full = np.array([r for r in structure_rows(ctx) if np.unique(sec[r != 0]).size == 1]).reshape(-1, lay.n)
    if filt["structure"] in ("lag", "notch"):
        assert rows_full.shape[0] == filt["sections"]  # tau1 <= tau2, or zeta_num <= zeta_den, per section
    x = np.r_[lb[: lay.n_servo], lay.filt.project((lb + rng.random(lb.size) * (ub - lb))[None, lay.n_servo :])[0]]
    x = np.clip(x, lb, ub)
    for block in scp_structure.blocks_of(lay):
        rows = scp_structure.block_structure_rows(ctx, block)
        n_d = len(block.powers)
        free = ub > lb
        free[list(block.idx)] = False
        r_theta = 0.3
        reach = np.r_[np.full(n_d, cvxpy_scp._R_ZETA), np.where(free, r_theta, 0.0)]
        A, b = scp_structure.structure_linear(rows, x, n_d, reach)
        assert np.all(b >= -1e-12)  # z = 0 is admitted
        lo_t, hi_t = np.maximum(lb - x, -r_theta), np.minimum(ub - x, r_theta)
        z = np.concatenate(
            [
                rng.uniform(-cvxpy_scp._R_ZETA, cvxpy_scp._R_ZETA, (20000, n_d)),
                rng.uniform(lo_t, hi_t, (20000, lb.size)) * free,
            ],
            axis=1,
        )
        ok = np.all(z @ A.T <= b + 1e-12, axis=1)
        assert ok.sum() > 100
        for zz in z[ok][:2000]:
            xn = block.x_of(np.clip(x + zz[n_d:], lb, ub), block.coeffs(x) * (1 + zz[:n_d]))
            assert np.all(xn >= lb - 1e-9) and np.all(xn <= ub + 1e-9)
            if rows_full.size:
                assert np.all(rows_full @ xn <= np.maximum(rows_full @ x, 0.0) + 1e-9)


def test_cvxpy_solve_returns_the_layouts_section_order():
    problem = _problem_with({"structure": "lag", "sections": 2})
    ctx = _context(problem)
    x0 = np.log([20.0, 0.002, 0.05, 0.001, 0.02])  # sections in the wrong order (tau2 falling)
    w = grid_of(problem)
    slots = np.array([w[np.argmax(ratio(ctx.plant, ctx.design(x0), w))]])
    x = cvxpy_scp.CvxpyBackend().solve(ctx, x0, slots).x
    assert np.all(ctx.layout.filt.linear_constraints() @ x[1:] <= 1e-12)
    run = cvxpy_scp.scp(ctx, x0, slots)
    # the same Q (its sections sorted): equal responses, by the reference Q of conftest
    s = 1j * w
    np.testing.assert_allclose(ref_q(ctx.design(x).sections, s), ref_q(ctx.design(run.x).sections, s), rtol=1e-12)


# ---- the scipy backend --------------------------------------------------------------------------


@pytest.mark.slow
def test_scipy_global_search_is_deterministic_and_cached(seed_problem, seed_result):
    a, b = _context(seed_problem), _context(seed_problem)
    xa = scipy_de.global_search(a)
    xb = scipy_de.global_search(b)
    np.testing.assert_array_equal(xa, xb)
    lb, ub = a.layout.bounds()
    assert np.all(xa >= lb) and np.all(xa <= ub)
    # near the optimum already (the polish only finishes it)
    assert a.objective_of_x(xa) <= 1.05 * seed_result.objective
    # a second call returns the same point, and what a caller does with its copy changes nothing
    xa[:] = 0.0
    np.testing.assert_array_equal(scipy_de.global_search(a), xb)


@pytest.mark.parametrize("name", [b for b in BACKENDS if b != "sampled"])
def test_a_solve_answers_through_its_result_and_changes_nothing_it_was_given(name, seed_problem):
    """The backend interface: a :class:`SolveResult` inside the bounds, the start, slots and context left as they
    were."""
    ctx = _context(seed_problem)
    x0, slots = _scan_start(ctx)
    x0_before, slots_before = x0.copy(), slots.copy()
    out = load(name).solve(ctx, x0, slots)
    assert isinstance(out, SolveResult) and out.status and out.iterations >= 0 and not out.infeasible
    lb, ub = ctx.layout.bounds()
    assert np.all(out.x >= lb) and np.all(out.x <= ub)
    np.testing.assert_array_equal(x0, x0_before)
    np.testing.assert_array_equal(slots, slots_before)
    assert (
        ctx.objective_of_x(out.x) < ctx.objective_of_x(x0)
        or ratio(ctx.plant, ctx.design(x0), grid_of(seed_problem)).max() > 0.99
    )
    with pytest.raises(AttributeError):
        ctx.plant = None  # the context is frozen
    with pytest.raises(AttributeError):
        SampledSlots(np.zeros(0)).walls = np.ones(1)


def test_a_backend_module_is_imported_when_its_backend_is_loaded():
    import subprocess
    import sys

    script = (
        "import sys, synth\n"
        "from synth.synthesis.backends import load\n"
        "mods = lambda: sorted(m.rsplit('.', 1)[1] for m in sys.modules if m in "
        "{'synth.synthesis.backends.' + n for n in ('cvxpy_scp', 'scipy_de', 'sampled_scipy')})\n"
        "print(mods()); load('cvxpy'); print(mods()); print(type(load('scipy')).__name__)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["[]", "['cvxpy_scp']", "ScipyBackend"]


def test_a_solver_with_fixed_slots_is_given_the_newest_frequencies_and_refuses_more():
    """More criterion frequencies than IPOPT's slots: the exchange imposes the last ones gathered, in their order."""
    from synth.synthesis.backends.ipopt import SLOTS, IpoptBackend
    from synth.synthesis.exchange import slots_to_impose

    ctx = _context(load_problem(seed_dict()))
    slots = grid_of(ctx.problem)[::37][::-1]  # not sorted: the order given must be kept
    assert slots.size > SLOTS
    np.testing.assert_array_equal(slots_to_impose(slots, IpoptBackend.max_slots), slots[-SLOTS:])
    np.testing.assert_array_equal(slots_to_impose(slots, None), slots)
    np.testing.assert_array_equal(slots_to_impose(slots[:SLOTS], SLOTS), slots[:SLOTS])
    with pytest.raises(ValueError, match="slots"):
        IpoptBackend().solve(ctx, np.zeros(ctx.layout.n), slots)
