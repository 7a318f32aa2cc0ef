"""Synthesis on the shipped problems, checked by certificates the test computes itself;
determinism of the output; atomic writing; and a design that violates (3.55) only
between design-grid points, which the certificate must reject.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from conftest import (
    HAND_ALPHA,
    HAND_TAUS,
    SEED,
    SEED_FORCE,
    RefPlant,
    assert_close,
    assert_one_line_error,
    brute_radius,
    dense_recheck,
    read_json,
    ref_objective,
    ref_ratio,
    run_cli,
    seed_dict,
)

import synth.atomic
from synth import analyze, load_problem, synthesize
from synth.criteria.certify import certify
from synth.model import loop as model
from synth.model.design import Design
from synth.synthesis.backends.ipopt import IpoptBackend
from synth.synthesis.context import context_of
from synth.synthesis.exchange import refine
from synth.synthesis.objective import grid_of
from synth.synthesis.search import scan


def within_bounds(problem, design) -> None:
    tol = 1e-12
    f = problem.filter
    for num, den in design.sections:
        t1, t2 = num[0], den[0]
        assert f.tau.min * (1 - tol) <= t1 <= f.tau.max * (1 + tol)
        assert f.tau.min * (1 - tol) <= t2 <= f.tau.max * (1 + tol)
        if f.structure == "lag":
            assert t1 <= t2 * (1 + tol)
    if problem.scheme == "position" and problem.servo.alpha is not None:
        a = problem.servo.alpha
        assert a.min * (1 - tol) <= design.alpha <= a.max * (1 + tol)


# ---- the seed ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_seed_is_verified_and_beats_the_hand_design(seed_problem, seed_result):
    assert seed_result.status == "verified", seed_result.diagnosis
    assert seed_result.certificate.holds and not seed_result.diagnosis
    plant = model.plant_of(seed_problem)
    hand = analyze(seed_problem, Design.from_alpha(plant, HAND_ALPHA, HAND_TAUS))
    assert hand.status == "unverified"  # its (3.55) ratio peaks at about 1.007
    j = ref_objective(seed_problem, seed_result.design)
    j_hand = ref_objective(seed_problem, hand.design)
    assert_close(seed_result.objective, j, rtol=1e-9, what="J of the synthesis")
    assert_close(hand.objective, j_hand, rtol=1e-9, what="J of the hand design")
    assert j * 5 <= j_hand, f"J = {j:.4g} is not 5x below the hand design's {j_hand:.4g}"
    within_bounds(seed_problem, seed_result.design)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["seed", "force"])
def test_design_passes_dense_recheck(which, seed_problem, seed_result, force_result):
    problem, result = (seed_problem, seed_result) if which == "seed" else (load_problem(SEED_FORCE), force_result)
    assert result.status == "verified", result.diagnosis
    check = dense_recheck(problem, result.design)
    # the certificate's worst ratio is no lower than what the dense grid sees, and sits where it says
    cert_max = result.margins["max_ratio"]
    assert cert_max >= check["max_ratio"] * (1 - 1e-9)
    assert_close(
        model.ratio(model.plant_of(problem), result.design, [result.margins["at_frequency"]]),
        cert_max,
        rtol=1e-9,
        what="ratio at the reported frequency",
    )
    # beyond the grid: the tails stay below 1 too, and approach the limits the certificate reports
    plant = model.plant_of(problem)
    far = np.logspace(-6, 8, 14001)
    r = model.ratio(plant, result.design, far)
    assert r.max() < 1.0
    assert_close(r[-1], result.margins["limit_high"], rtol=1e-3, atol=1e-9, what="ratio at 1e8 rad/s vs limit")
    assert_close(r[0], result.margins["limit_low"], rtol=1e-3, atol=1e-9, what="ratio at 1e-6 rad/s vs limit")
    # contact is stable against walls over many decades (roots of D + k_e N)
    for modes in plant.modes:
        num, den = model.admittance_polys(plant, modes, result.design)
        for k in np.logspace(0, 9, 10):
            assert np.max(np.roots(np.polyadd(den, k * num)).real) < 0, f"unstable against {k:g} N/m"
    within_bounds(problem, result.design)
    assert_close(result.objective, ref_objective(problem, result.design), rtol=1e-9, what="J")


@pytest.mark.slow
def test_force_design_is_near_gd():
    problem = load_problem(SEED_FORCE)

    res = synthesize(problem)
    assert res.status == "verified"
    no_q = analyze(problem, Design.lag("force", ()))
    # without Q the force scheme already tracks G_d but is not robust: Q must restore (3.55)
    assert not no_q.certificate.ratio.holds
    assert res.objective < 1e-3
    # the reported J is the design's J, by the reference model of conftest
    assert_close(res.objective, ref_objective(problem, res.design), rtol=1e-9, what="J of the force design")


# ---- determinism and atomic output -----------------------------------------------------------


@pytest.mark.slow
def test_same_problem_twice_gives_identical_bytes(tmp_path):
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        code, _, stderr = run_cli("run", SEED, "--out", out)
        assert code == 0, stderr
    a, b = ((o / "controller.json").read_bytes() for o in outs)
    assert a == b
    assert read_json(outs[0] / "controller.json")["status"] == "verified"


@pytest.fixture
def earlier(tmp_path, seed_result):
    """An output folder holding an earlier controller.json."""
    out = tmp_path / "out"
    path = seed_result.to_json(out / "controller.json")
    return out, path.read_bytes()


def _only_the_result(out):
    assert sorted(p.name for p in out.iterdir()) == ["controller.json"], "temporary files left behind"


@pytest.mark.slow
def test_interrupt_at_rename_keeps_earlier_result(earlier, monkeypatch):
    out, before = earlier

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(synth.atomic.os, "replace", interrupted)
    code, stdout, stderr = run_cli("run", SEED_FORCE, "--out", out)
    assert code == 130
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert (out / "controller.json").read_bytes() == before
    _only_the_result(out)


class _HalfWriter:
    """A file object that writes half of what it is given, then fails."""

    def __init__(self, fh, exc):
        self.fh, self.exc = fh, exc

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.fh.close()
        return False

    def write(self, data):
        self.fh.write(data[: len(data) // 2])
        self.fh.flush()
        raise self.exc

    def __getattr__(self, name):
        return getattr(self.fh, name)


@pytest.mark.slow
@pytest.mark.parametrize(
    "exc", [KeyboardInterrupt(), OSError(28, "No space left on device")], ids=["interrupt", "disk-full"]
)
def test_failure_mid_write_keeps_earlier_result(earlier, monkeypatch, exc, seed_result):
    out, before = earlier

    real_fdopen = os.fdopen
    monkeypatch.setattr(synth.atomic.os, "fdopen", lambda fd, *a, **k: _HalfWriter(real_fdopen(fd, *a, **k), exc))
    with pytest.raises(type(exc)):
        seed_result.to_json(out / "controller.json")
    assert (out / "controller.json").read_bytes() == before
    _only_the_result(out)
    code, _, stderr = run_cli("run", SEED, "--out", out)
    assert code == (130 if isinstance(exc, KeyboardInterrupt) else 2)
    if isinstance(exc, OSError):
        assert_one_line_error(stderr, r"controller\.json", r"No space left on device")
    assert (out / "controller.json").read_bytes() == before
    _only_the_result(out)


@pytest.mark.slow
def test_encoder_failure_keeps_earlier_result(earlier, monkeypatch, seed_result):
    out, before = earlier

    def broken(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(json, "dumps", broken)
    with pytest.raises(KeyboardInterrupt):
        seed_result.to_json(out / "controller.json")
    assert (out / "controller.json").read_bytes() == before
    _only_the_result(out)


# ---- violations the design grid cannot see ---------------------------------------------------


def _coarse_grid_missing(plant, design, lo=0.1, hi=1000.0) -> int:
    """Smallest grid size (log-spaced on [lo, hi]) on which the (3.55) ratio stays below 1."""
    for n in range(20, 400):
        if model.ratio(plant, design, np.logspace(math.log10(lo), math.log10(hi), n)).max() < 1.0:
            return n
    raise AssertionError("no coarse grid misses the violation")


def _lag_with_peak(plant, target: float) -> Design:
    """alpha = 20 and Q = (0.001 s + 1)/(tau2 s + 1) with tau2 chosen so the (3.55) peak equals ``target``."""
    from scipy.optimize import brentq

    w = np.geomspace(30.0, 80.0, 4001)
    peak = lambda lt2: model.ratio(plant, Design.from_alpha(plant, 20.0, [(1e-3, math.exp(lt2))]), w).max() - target  # noqa: E731
    lt2 = brentq(peak, math.log(1e-2), math.log(1e-1), xtol=1e-12)
    return Design.from_alpha(plant, 20.0, [(1e-3, math.exp(lt2))])


@pytest.mark.parametrize("which", ["hand", "tuned-lag"])
def test_violation_between_grid_points_is_rejected(which, seed_plant):
    design = (
        Design.from_alpha(seed_plant, HAND_ALPHA, HAND_TAUS) if which == "hand" else _lag_with_peak(seed_plant, 1.02)
    )
    n = _coarse_grid_missing(seed_plant, design)
    d = seed_dict()
    d["grid"]["points"] = n
    problem = load_problem(d)
    grid = grid_of(problem)
    on_grid = model.ratio(seed_plant, design, grid)
    assert on_grid.max() < 1.0  # a check on the design grid alone would accept it
    cert = certify(seed_plant, design, w_min=problem.grid.w_min, w_max=problem.grid.w_max)
    assert not cert.holds and not cert.ratio.holds
    assert cert.ratio.max_ratio > 1.0
    k = np.searchsorted(grid, cert.ratio.at_frequency)
    assert grid[k - 1] < cert.ratio.at_frequency < grid[k]  # the peak lies between two grid points
    # the peak is real: the reference model with a brute-force d(c) agrees
    r, c, g = ref_ratio(RefPlant.of(problem), design, np.array([cert.ratio.at_frequency]))
    assert_close(g[0] / brute_radius(c[0]), cert.ratio.max_ratio, rtol=1e-7, what="ratio at the certificate's peak")
    res = analyze(problem, design)
    assert res.status == "unverified"
    assert any(line.startswith("(3.55)") and "rad/s" in line for line in res.diagnosis), res.diagnosis


def test_violation_beyond_the_grid_is_rejected(seed_plant):
    """Without Q the ratio stays below 1 up to 10 rad/s but tends to 12 as w -> inf; a grid ending at 10 misses it."""
    design = Design.from_alpha(seed_plant, HAND_ALPHA)
    d = seed_dict()
    d["grid"] = {"w_min": 0.1, "w_max": 10.0, "points": 200}
    problem = load_problem(d)
    assert model.ratio(seed_plant, design, grid_of(problem)).max() < 1.0
    res = analyze(problem, design)
    assert res.status == "unverified"
    assert res.certificate.ratio.limit_high > 1.0
    assert not res.certificate.no_crossing
    assert any("as w -> inf" in line for line in res.diagnosis)
    assert any(line.startswith("no-crossing") for line in res.diagnosis)


@pytest.mark.parametrize(
    ("taus", "fails_on"), [(HAND_TAUS, r"\(3\.55\) ratio 1\.00\d+ >= 1"), ((), r"\(3\.55\) ratio 2\d\.\d+ >= 1")]
)
def test_dense_recheck_rejects_non_robust_designs(seed_problem, seed_plant, taus, fails_on):
    """The re-check used above is itself able to fail: the hand design and no Q do not pass it."""
    with pytest.raises(AssertionError, match=fails_on):
        dense_recheck(seed_problem, Design.from_alpha(seed_plant, HAND_ALPHA, taus))


class _Recording:
    """A backend (the interface of :mod:`synth.synthesis.backends.base`) that passes every solve to IPOPT and keeps
    its answers."""

    name = "ipopt"
    max_slots = IpoptBackend.max_slots
    max_sided = IpoptBackend.max_sided

    def __init__(self):

        self.inner, self.results = IpoptBackend(), []

    def solve(self, ctx, x0, slots, **kw):
        out = self.inner.solve(ctx, x0, slots, **kw)
        self.results.append(out)
        return out


@pytest.mark.slow
def test_exchange_stops_when_ipopt_finds_the_constraints_locally_infeasible():
    """max_ratio 0.1 is out of a lag's reach on the seed problem: IPOPT says so, and the exchange ends at the second
    such answer in a row."""
    data = load_problem(SEED).model_dump(mode="python")
    data["robustness"]["max_ratio"] = 0.1
    problem = load_problem(data)
    ctx = context_of(problem, model.plant_of(problem))
    grid = grid_of(problem)
    x, j, v = scan(ctx, grid)
    backend = _Recording()
    out = refine(ctx, x[int(np.argmin(j + 1e3 * np.maximum(v, 0)))], grid, backend)
    flags = [r.infeasible for r in backend.results]
    assert all(r.status == "Infeasible_Problem_Detected" for r in backend.results if r.infeasible)
    # the exchange stopped right after the first two infeasible answers in a row
    first_pair = next(i for i in range(1, len(flags)) if flags[i - 1] and flags[i])
    assert len(flags) == first_pair + 1 == out.iterations
    # the target is out of reach: the design returned misses it
    assert out.cert.ratio.max_ratio > 0.1 and not ctx.on_target(out.cert)


@pytest.mark.slow
def test_force_scheme_without_a_filter_has_nothing_to_choose(tmp_path):
    """Zero decision variables: the one design (Q = 1) is certified and reported, exit 3 with the (3.55) band, no
    traceback."""
    import yaml

    data = load_problem(SEED_FORCE).model_dump(mode="python")
    data["filter"] = {"structure": "none"}
    r = synthesize(data)
    assert r.design.sections == ()
    assert r.status == "unverified" and r.certificate.ratio.max_ratio > 1.0
    assert any(line.startswith("(3.55)") for line in r.diagnosis)
    path = tmp_path / "force-none.yaml"
    path.write_text(yaml.safe_dump(data))
    code, out, err = run_cli("run", path, "--out", tmp_path / "out")
    assert code == 3, err
    assert "Traceback" not in err and "(3.55)" in out


@pytest.mark.slow
def test_a_later_synthesis_of_an_equal_problem_reuses_the_scan_and_writes_the_same_file():
    import json

    from synth.synthesis import core

    core._context_of_problem.cache_clear()
    fresh = json.dumps(synthesize(load_problem(SEED)).to_dict(), sort_keys=True)
    ctx = core._first_context(load_problem(SEED))  # an equal problem read again: the same context
    scans = [k for k in ctx.memo if k[0] == "scan"]
    assert len(scans) == 1 and not any(a.flags.writeable for a in ctx.memo[scans[0]])
    again = json.dumps(synthesize(load_problem(SEED)).to_dict(), sort_keys=True)
    assert again == fresh
    other = load_problem(SEED).model_copy(update={"name": "another"})
    assert core._first_context(other) is not ctx
