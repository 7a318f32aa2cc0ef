"""The contact model against docs/theory.md: the seed's checkable claims (section 6), the
three routes to ``T`` (block diagram, closed form, polynomials) and the exact
radius ``d(c)`` of (3.55) against a brute-force search of the bad set.

Frequencies in rad/s, stiffness in N/m, T in m/N.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import (
    HAND_ALPHA,
    HAND_TAUS,
    RefPlant,
    assert_close,
    brute_radius,
    local_peaks,
    ref_block_diagram,
    ref_closed_form,
    ref_ratio,
    sampled_crossings,
)

from synth.criteria import certify
from synth.model import loop as model
from synth.model.cplx import jw
from synth.model.design import Design
from synth.model.plant import Plant

SEED_MODE = np.array([[15.0, 300.0, 37500.0]])


def seed_plant_of(
    scheme: str = "position", modes=(SEED_MODE,), gamma: float = 1.0, m=10.0, md=1.0, bd=1.4, kd=1.0
) -> Plant:
    return Plant(scheme, m, md, bd, kd, tuple(np.asarray(mo, float) for mo in modes), gamma)


def ref_of(plant: Plant) -> RefPlant:
    return RefPlant(
        plant.scheme,
        plant.m,
        plant.md,
        plant.bd,
        plant.kd,
        tuple(tuple(map(tuple, mo)) for mo in plant.modes),
        plant.gamma,
    )


def delta_of(plant: Plant, design: Design, w) -> np.ndarray:
    s = jw(np.asarray(w, float))
    q = model.filter_response(design.sections, s)
    _, d = model.c_and_delta(plant, plant.modes[0], s, q, design.kp, design.kd)
    return d.to_complex()


# ---- docs/theory.md section 6 ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "params", [dict(), dict(m=3.0, md=25.0, bd=31.4, kd=3948.0), dict(m=200.0, md=0.5, bd=0.01, kd=1e4)]
)
@pytest.mark.parametrize("taus", [(), HAND_TAUS, ((0.3, 0.002), (0.05, 0.07))])
def test_alpha_one_gives_ba_equal_k(params, taus):
    """(3.53): at alpha = 1, B A = K exactly, so the position scheme equals the force scheme."""
    w = np.logspace(-2, 4, 301)
    s = 1j * w
    pos = seed_plant_of("position", **params)
    force = seed_plant_of("force", **params)
    k = pos.bd * s + pos.kd
    gs = 1.0 * pos.m / pos.md * k
    b = 1.0 / (1.0 / gs + 1.0 / (pos.m * s**2))
    a = (pos.md * s**2 + k) / (pos.m * s**2)
    assert_close(b * a, k, rtol=1e-12, what="B A at alpha = 1 (formula)")
    dp = Design.from_alpha(pos, 1.0, taus)
    df = Design.lag("force", taus)
    assert_close(delta_of(pos, dp, w), delta_of(force, df, w), rtol=1e-12, what="delta, position at alpha=1 vs force")
    tp = model.frequency_data(pos, dp, w).T
    tf = model.frequency_data(force, df, w).T
    assert_close(tp, tf, rtol=1e-11, what="T, position at alpha=1 vs force")


# the seed's alpha = 20 in the default set; every other case (each a few seconds of scalar evaluations) in the slow set
@pytest.mark.parametrize(
    "alpha",
    [
        pytest.param(1.5, marks=pytest.mark.slow),
        pytest.param(2.0, marks=pytest.mark.slow),
        20.0,
        pytest.param(100.0, marks=pytest.mark.slow),
    ],
)
@pytest.mark.parametrize(
    "params", [dict(), pytest.param(dict(m=3.0, md=25.0, bd=31.4, kd=3948.0), marks=pytest.mark.slow)]
)
def test_crossover_of_ba_and_k(alpha, params):
    """For alpha > 1, |BA| > |K| exactly above w = sqrt(2 (k_d/m_d) alpha/(alpha+1))."""
    from scipy.optimize import brentq

    plant = seed_plant_of("position", **params)
    force = seed_plant_of("force", **params)
    design = Design.from_alpha(plant, alpha)
    wc = math.sqrt(2 * plant.kd / plant.md * alpha / (alpha + 1))
    # |BA|/|K| is |delta_position / delta_force| with the same Q and G_b

    def excess(w):
        return float(np.abs(delta_of(plant, design, [w])[0] / delta_of(force, Design.lag("force", ()), [w])[0])) - 1.0

    w = wc * np.logspace(-3, 3, 601)
    e = np.array([excess(x) for x in w])
    assert np.all(e[w < wc * (1 - 1e-3)] < 0) and np.all(e[w > wc * (1 + 1e-3)] > 0)
    found = brentq(excess, wc / 2, wc * 2, xtol=1e-14, rtol=1e-14)
    assert_close(found, wc, rtol=1e-9, what="crossover frequency")
    if alpha == 20.0 and not params:
        assert_close(wc, 1.380, rtol=5e-4, what="seed crossover at alpha = 20")


@pytest.fixture(scope="module")
def seed_no_q():
    plant = seed_plant_of()
    return plant, Design.from_alpha(plant, HAND_ALPHA)


@pytest.fixture(scope="module")
def seed_hand():
    plant = seed_plant_of()
    return plant, Design.from_alpha(plant, HAND_ALPHA, HAND_TAUS)


def test_seed_without_q_crosses_at_stated_frequencies(seed_no_q):
    plant, design = seed_no_q
    _, den = model.admittance_polys(plant, plant.modes[0], design)
    assert certify.is_stable(den)[0]
    assert np.max(np.roots(den).real) < 0
    cr = certify.crossings(plant, plant.modes[0], design, model.admittance_polys(plant, plant.modes[0], design))
    assert len(cr) == 2
    assert_close([c.w for c in cr], [19.78, 54.40], rtol=5e-4, what="crossing frequencies [rad/s]")
    assert_close([c.value for c in cr], [-2.72e-3, -2.06e-4], rtol=5e-3, what="T at the crossings [m/N]")
    # each reported crossing is a real negative value of T from the reference closed form
    ref = ref_of(plant)
    _, _, t = ref_closed_form(ref, ref.scenarios[0], design, np.array([c.w for c in cr]))
    assert np.all(np.abs(t.imag) <= 1e-9 * np.abs(t))
    assert_close(t.real, [c.value for c in cr], rtol=1e-9, what="T at the crossings, reference")
    # and a dense sampling sees the same two sign changes and no others
    w = np.logspace(-3, 6, 90001)
    _, _, td = ref_closed_form(ref, ref.scenarios[0], design, w)
    seen = sampled_crossings(td, w)
    assert_close(seen, [c.w for c in cr], rtol=1e-4, what="sampled crossings")


def test_seed_without_q_unstable_wall_band(seed_no_q):
    plant, design = seed_no_q
    cr = certify.crossings(plant, plant.modes[0], design, model.admittance_polys(plant, plant.modes[0], design))
    walls = certify.unstable_walls(cr, model.admittance_polys(plant, plant.modes[0], design))
    assert len(walls) == 1
    lo, hi = walls[0]
    assert_close([lo, hi], [368.0, 4860.0], rtol=3e-3, what="unstable wall band [N/m]")
    num, den = model.admittance_polys(plant, plant.modes[0], design)
    rightmost = lambda k: float(np.max(np.roots(np.polyadd(den, k * num)).real))  # noqa: E731
    assert_close(rightmost(1e3), 2.7, rtol=2e-2, what="rightmost closed-loop pole at 1e3 N/m [1/s]")
    for k in (1.0, 100.0, 300.0, 6e3, 1e4, 1e6, 1e8):
        assert rightmost(k) < 0, f"contact against {k:g} N/m should be stable"
    for k in (400.0, 1e3, 3e3, 4.5e3):
        assert rightmost(k) > 0, f"contact against {k:g} N/m should be unstable"


def test_seed_q_removes_the_crossings(seed_hand):
    plant, design = seed_hand
    assert certify.crossings(plant, plant.modes[0], design, model.admittance_polys(plant, plant.modes[0], design)) == ()
    _, den = model.admittance_polys(plant, plant.modes[0], design)
    assert np.max(np.roots(den).real) < 0
    ref = ref_of(plant)
    w = np.logspace(-3, 6, 90001)
    _, _, t = ref_closed_form(ref, ref.scenarios[0], design, w)
    assert sampled_crossings(t, w) == []
    num, den = model.admittance_polys(plant, plant.modes[0], design)
    for k in (1.0, 1e2, 1e3, 1e4, 1e5, 1e7):
        assert np.max(np.roots(np.polyadd(den, k * num)).real) < 0, f"unstable against {k:g} N/m"


def test_seed_hand_design_ratio(seed_hand):
    """The seed's hand design: (3.55) ratio peaks at about 1.007 near 51 rad/s."""
    plant, design = seed_hand
    rc = certify.ratio_certificate(plant, design, w_min=0.1, w_max=1000.0, polys=model.certificate_polys(plant, design))
    assert_close(rc.max_ratio, 1.007, rtol=1e-3, what="peak ratio")
    assert 49.0 < rc.at_frequency < 53.0
    assert not rc.holds
    # the same peak from a dense grid of the reference model and a brute-force d(c)
    w = np.linspace(45.0, 57.0, 12001)
    r, c, g = ref_ratio(ref_of(plant), design, w)
    i = int(np.argmax(r))
    assert_close(r[i], rc.max_ratio, rtol=1e-6, what="dense peak vs certificate")
    assert_close(g[i] / brute_radius(c[i]), r[i], rtol=1e-8, what="brute-force ratio at the peak")


def test_seed_without_q_ratio_and_tail(seed_no_q):
    plant, design = seed_no_q
    rc = certify.ratio_certificate(plant, design, w_min=0.1, w_max=1000.0, polys=model.certificate_polys(plant, design))
    assert_close(rc.max_ratio, 27.0, rtol=2e-2, what="peak ratio without Q")
    assert_close(rc.limit_high, 12.0, rtol=1e-6, what="ratio limit as w -> inf")
    far = model.ratio(plant, design, np.array([1e6, 1e8]))
    assert_close(far, 12.0, rtol=1e-3, what="ratio at very high frequency")
    assert rc.settled and not rc.holds


# ---- three routes to T -------------------------------------------------------------------------

SCENARIOS = {
    "seed": [SEED_MODE],
    "light": [np.array([[15.0, 30.0, 37500.0]])],
    "two-modes": [np.array([[15.0, 300.0, 37500.0], [2.0, 4.0, 8e5]])],
    "two-scenarios": [SEED_MODE, np.array([[40.0, 80.0, 1e4], [1e3, 1e3, 1e7]])],
    "heavy-slow": [np.array([[1e3, 20.0, 10.0]])],
}


def designs_for(plant: Plant):
    """Designs exercising no Q, a lag, two sections, second-order sections and fixed gains."""
    out = {
        "no-Q": Design.lag(plant.scheme, (), kp=0.0, kd=0.0),
        "lag": Design.lag(plant.scheme, HAND_TAUS),
        "two-sections": Design.lag(plant.scheme, ((0.3, 0.002), (0.05, 0.07))),
        "second-order": Design(
            plant.scheme,
            0.0,
            0.0,
            (((1 / 2500, 0.004, 1.0), (1 / 2500, 0.04, 1.0)), ((0.02, 1.0), (0.2, 1.0))),
            None,
            "custom",
        ),
    }
    if plant.scheme == "position":
        kp, kd = model.servo_gains(plant, 20.0)
        out = {k: Design(v.scheme, kp, kd, v.sections, 20.0, v.structure) for k, v in out.items()}
        out["seed-experiment-servo"] = Design.lag("position", HAND_TAUS, kp=25148.0, kd=560.3)
    return out


CASES = [
    (scheme, sc, dn)
    for scheme in ("position", "force")
    for sc in SCENARIOS
    for dn in ("no-Q", "lag", "two-sections", "second-order", "seed-experiment-servo")
    if not (scheme == "force" and dn == "seed-experiment-servo")
]


@pytest.mark.parametrize(("scheme", "scenario", "design_name"), CASES)
def test_three_routes_to_T_agree(scheme, scenario, design_name):
    """Block diagram == closed form (3.59) == polynomial N/D, for every scenario."""
    plant = seed_plant_of(scheme, SCENARIOS[scenario])
    design = designs_for(plant)[design_name]
    nat = np.concatenate([np.sqrt(mo[:, 2] / mo[:, 0]) for mo in plant.modes])
    w = np.unique(np.concatenate([np.logspace(-2, 4.5, 261), nat, nat * 1.001]))
    closed = model.frequency_data(plant, design, w).T
    ref = ref_of(plant)
    for i, modes in enumerate(plant.modes):
        blocks = model.admittance_from_blocks(plant, modes, design, w)
        num, den = model.admittance_polys(plant, modes, design)
        poly = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
        assert_close(blocks, closed[i], rtol=1e-9, what=f"block diagram vs closed form, scenario {i}")
        assert_close(poly, closed[i], rtol=1e-8, what=f"polynomials vs closed form, scenario {i}")
        # the test's own transcription of docs/theory.md
        assert_close(
            ref_block_diagram(ref, ref.scenarios[i], design, w), closed[i], rtol=1e-9, what="reference block diagram"
        )
        assert_close(
            ref_closed_form(ref, ref.scenarios[i], design, w)[2], closed[i], rtol=1e-10, what="reference closed form"
        )


@pytest.mark.parametrize(("scheme", "scenario", "design_name"), CASES)
def test_factored_error_is_the_deviation_from_g_d(scheme, scenario, design_name):
    """The division-free form the optimiser differentiates equals ``|T/G_d - 1|^2`` of the reference closed form."""
    plant = seed_plant_of(scheme, SCENARIOS[scenario])
    design = designs_for(plant)[design_name]
    w = np.logspace(-2, 4.5, 261)
    s = jw(w)
    n = d = 1.0 + 0.0 * s
    for num, den in design.sections:
        n, d = n * model.poly_eval(num, s), d * model.poly_eval(den, s)
    gs = design.kd * s + design.kp if scheme == "position" else None
    ref = ref_of(plant)
    gd = 1.0 / (plant.md * (1j * w) ** 2 + plant.bd * 1j * w + plant.kd)
    for i, modes in enumerate(plant.modes):
        got = model.fidelity_error_abs2(model.error_factors(scheme, model.terms(plant, modes, s)), n, d, gs)
        want = np.abs(ref_closed_form(ref, ref.scenarios[i], design, w)[2] / gd - 1.0) ** 2
        assert_close(got, want, rtol=1e-8, what=f"factored |T/G_d - 1|^2, scenario {i}")


@pytest.mark.parametrize("scheme", ["position", "force"])
@pytest.mark.parametrize("taus", [(), HAND_TAUS, ((0.3, 0.002),)])
def test_rigid_base_gives_gd_over_q(scheme, taus):
    """With G_b -> 0 both schemes give T = G_d / Q."""
    plant = seed_plant_of(scheme, [np.array([[1.0, 1.0, 1e15]])])
    design = Design.from_alpha(plant, 20.0, taus) if scheme == "position" else Design.lag("force", taus)
    w = np.logspace(-2, 3, 101)
    s = 1j * w
    gd = 1.0 / (plant.md * s**2 + plant.bd * s + plant.kd)
    t = model.frequency_data(plant, design, w).T[0]
    assert_close(t, gd / ref_q_of(design, s), rtol=1e-6, what="T vs G_d/Q on a rigid base")


def ref_q_of(design, s):
    from conftest import ref_q

    return ref_q(design.sections, s)


@pytest.mark.parametrize("scheme", ["position", "force"])
def test_prefilter_polynomials_match_their_formula(scheme):
    plant = seed_plant_of(scheme)
    design = Design.from_alpha(plant, 20.0, HAND_TAUS) if scheme == "position" else Design.lag("force", HAND_TAUS)
    num, den = model.prefilter_polys(plant, design)
    w = np.logspace(-2, 4, 61)
    s = 1j * w
    q = ref_q_of(design, s)
    if scheme == "position":
        gs = design.kd * s + design.kp
        gm = 1.0 / (plant.m * s**2)
        gd = 1.0 / (plant.md * s**2 + plant.bd * s + plant.kd)
        want = (1 + gs * gm) / (gs * gm) * gd / q - 1 / gs
    else:
        want = plant.m / plant.md / q - 1.0
    assert_close(np.polyval(num, s) / np.polyval(den, s), want, rtol=1e-9, what="prefilter")


# ---- the exact radius d(c) ---------------------------------------------------------------------


def random_c(seed: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    mag = 10.0 ** rng.uniform(-3, 3, n)
    ang = rng.uniform(-np.pi, np.pi, n)
    return mag * np.exp(1j * ang)


@pytest.mark.parametrize("seed", [0, *(pytest.param(s, marks=pytest.mark.slow) for s in range(1, 5))])
def test_phase_radius_matches_brute_force(seed):
    c = random_c(seed, 40)
    exact = model.phase_radius(c)
    brute = np.array([brute_radius(x) for x in c])
    assert_close(exact, brute, rtol=1e-9, atol=1e-13, what="d(c) vs brute force")
    assert np.all(exact <= np.minimum(1.0, np.abs(c)) * (1 + 1e-12))


@pytest.mark.parametrize(
    ("c", "d"),
    [
        (-2.0, 1.0),  # segment [c, 1] contains 0: nearest bad points are its ends
        (-0.25, 0.25),
        (0.5, 0.0),  # 0 lies on the ray from c away from 1
        (3.0, 0.0),  # 0 lies on the ray from 1 away from c
        (1j, 1.0),  # foot of the perpendicular lies on the segment: the ends are nearest
        (2 + 2j, math.sqrt(0.8)),  # foot on the ray from 1: distance |sin angle(1 - c)|
        (1 - 1j, 1.0),  # line Re = 1: nearest point is 1 itself
        (0.5 + 0.5j, math.sqrt(0.5)),  # on the circle Re c = |c|^2: both formulas of the ray from c agree
    ],
)
def test_phase_radius_special_values(c, d):
    assert_close(model.phase_radius(np.array([c])), d, rtol=1e-12, atol=1e-15, what=f"d({c})")


@pytest.mark.parametrize("seed", range(3))
def test_bad_set_is_where_the_ratio_is_positive_real(seed):
    """Points -delta on the line through 1 and c outside the segment make (c+delta)/(1+delta) > 0; inside, <= 0."""
    c = random_c(100 + seed, 20)
    t_out = np.concatenate([-np.geomspace(1e-3, 1e3, 7), 1 + np.geomspace(1e-3, 1e3, 7)])
    t_in = np.linspace(0.01, 0.99, 9)
    for ci in c:
        for t, positive in ((t_out, True), (t_in, False)):
            delta = -(1.0 + t * (ci - 1.0))
            f = (ci + delta) / (1.0 + delta)
            assert np.all(np.abs(f.imag) <= 1e-9 * np.abs(f))
            assert np.all(f.real > 0) if positive else np.all(f.real <= 1e-12)
    # and a disk of radius just below d(c) around 0 never meets the bad set
    d = model.phase_radius(c)
    ang = np.linspace(0, 2 * np.pi, 721)
    for ci, di in zip(c, d):
        for rad in (0.999 * di, 0.5 * di):
            delta = rad * np.exp(1j * ang)
            f = (ci + delta) / (1.0 + delta)
            positive_real = (np.abs(f.imag) < 1e-12 * np.abs(f)) & (f.real > 0)
            assert not positive_real.any()


def test_ratio_is_gamma_times_delta_over_radius():
    plant = seed_plant_of(gamma=2.5, modes=SCENARIOS["two-scenarios"])
    design = Design.from_alpha(plant, 20.0, HAND_TAUS)
    w = np.logspace(-1, 3, 401)
    fd = model.frequency_data(plant, design, w)
    r, c, g = ref_ratio(ref_of(plant), design, w)
    assert_close(fd.worst_ratio, r, rtol=1e-9, what="worst ratio vs reference")
    for i in local_peaks(r, 3):
        assert_close(g[i] / brute_radius(c[i]), r[i], rtol=1e-8, what="brute-force ratio")


def test_ratio_certificate_finds_the_spike_where_c_is_positive_real():
    """A notch high up makes ``c = A Q`` cross the positive real axis, where ``d(c) = 0``:
    a spike of the (3.55) ratio narrower than the dense grid. The certificate must
    report it, as the exact no-crossing test does (ratio < 1 everywhere implies no crossing)."""
    plant = Plant(
        "position", 10.34231, 8.594487, 1.921131, 0.1952592, (np.array([[5.488122, 304.4248, 395849.1]]),), 1.5
    )
    kp, kd = model.servo_gains(plant, 1.0755)
    sec = ((5.23857e-06, 4.88427e-05, 1.0), (5.23857e-06, 8.46467e-05, 1.0))
    design = Design("position", kp, kd, (sec,), 1.0755, "notch")
    cert = certify.certify(plant, design, w_min=0.01, w_max=1e4)
    crossings = [cr.w for sc in cert.scenarios for cr in sc.crossings]
    assert crossings, "the exact test finds the crossing"
    w = np.logspace(-2, 4, 2401)  # a grid alone steps over the spike
    assert model.ratio(plant, design, w).max() < 1.0
    r = cert.ratio
    assert not r.holds and r.max_ratio > 1e3
    assert any(a * 0.99 <= crossings[0] <= b * 1.01 for a, b in r.violations)
    assert abs(math.log(r.at_frequency / crossings[0])) < 1e-2


# ---- designs: immutable, of the structure asked for ------------------------------------------------


def test_from_alpha_builds_the_structure_it_is_asked_for():
    plant = seed_plant_of()
    w, zn, zd = 50.0, 0.1, 0.7
    notch = Design.from_alpha(plant, 20.0, [(w, zn, zd)], structure="notch")
    assert notch.structure == "notch" and notch.alpha == 20.0
    # Q(jw) at the notch frequency is zn/zd, written out from its definition
    ((num, den),) = notch.sections
    q = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    assert q == pytest.approx(zn / zd, rel=1e-12)
    assert notch.params["sections"] == [{"type": "notch", "w": w, "zeta_num": zn, "zeta_den": zd}]
    lead = Design.from_alpha(plant, 20.0, [(0.1, 0.01)], structure="lead_lag")
    assert lead.structure == "lead_lag" and lead.sections == (((0.1, 1.0), (0.01, 1.0)),)
    assert Design.from_alpha(plant, 20.0, [], structure="none").sections == ()
    rational = Design.from_alpha(plant, 20.0, [(30.0, 0.2, 60.0, 0.9), (0.01, 0.02)], structure="rational")
    assert [s["type"] for s in rational.params["sections"]] == ["second_order", "first_order"]


@pytest.mark.parametrize(
    ("structure", "values", "match"),
    [
        (
            "notch",
            [(0.01, 0.1)],
            r"section 0 of a notch filter has 2 values; a notch filter takes \(w, zeta_num, zeta_den\)",
        ),
        ("lag", [(1.0, 2.0, 3.0)], r"a lag filter takes \(tau1, tau2\)"),
        ("none", [(0.01, 0.1)], r"a none filter takes no sections"),
    ],
)
def test_from_alpha_refuses_values_of_another_structure(structure, values, match):
    with pytest.raises(ValueError, match=match):
        Design.from_alpha(seed_plant_of(), 20.0, values, structure=structure)


def test_design_is_immutable_and_its_params_are_a_copy():
    import dataclasses
    import pickle

    d = Design(
        "force",
        sections=(((0.01, 1.0), (0.1, 1.0)),),
        params={"sections": [{"type": "first_order", "tau1": 0.01, "tau2": 0.1}]},
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.kp = 1.0  # type: ignore[misc]
    p = d.params
    p["sections"][0]["tau1"] = 5.0
    p["sections"].append({})
    assert d.params == {"sections": [{"type": "first_order", "tau1": 0.01, "tau2": 0.1}]}
    assert pickle.loads(pickle.dumps(d)).params == d.params
    assert dataclasses.replace(d, kp=2.0).params == d.params
    assert Design("force").params == {}


@pytest.mark.parametrize(("scheme", "scenario"), [(s, sc) for s in ("position", "force") for sc in SCENARIOS])
def test_the_scans_complex_route_is_the_reference_c_and_delta(scheme, scenario):
    """The scan's NumPy-complex route (``Terms.to_complex``, ``cascade_response`` over candidate rows, ``combine``)
    and ``first_model_c`` give the reference closed form's ``c`` and ``delta`` of every candidate."""
    plant = seed_plant_of(scheme, SCENARIOS[scenario])
    kp, kd = model.servo_gains(plant, 20.0) if scheme == "position" else (0.0, 0.0)
    taus = (((0.3, 0.002), (0.05, 0.07)), ((0.01, 0.1), (0.2, 0.004)), ((1.0, 1.0), (0.02, 0.3)))
    candidates = [Design.lag(scheme, t, kp=kp, kd=kd) for t in taus]
    # each coefficient of a section as a column over the candidates (one candidate a row)
    columns = [
        tuple(tuple(np.array([[d.sections[i][k][j]] for d in candidates]) for j in range(2)) for k in (0, 1))
        for i in range(2)
    ]
    w = np.logspace(-2, 4.5, 97)
    n, d = model.cascade_response(columns, w, len(candidates))
    one_n, one_d = model.cascade_response([], w, len(candidates))
    assert one_n.shape == (len(candidates), w.size) and np.all(one_n == 1.0) and np.all(one_d == 1.0)
    ref = ref_of(plant)
    for i, modes in enumerate(plant.modes):
        t = model.terms(plant, modes, jw(w[None, :])).to_complex()
        assert all(np.iscomplexobj(v) and isinstance(v, np.ndarray) for v in (t.s, t.k, t.zd, t.ms2, t.a, t.gb))
        c, delta = model.combine(plant.scheme, t, n / d, kp, kd)
        for row, design in enumerate(candidates):
            want_c, want_delta, _ = ref_closed_form(ref, ref.scenarios[i], design, w)
            assert_close(np.broadcast_to(c, n.shape)[row], want_c, rtol=1e-10, what=f"c, candidate {row}, model {i}")
            assert_close(
                np.broadcast_to(delta, n.shape)[row], want_delta, rtol=1e-10, what=f"delta, candidate {row}, model {i}"
            )
    for design in [*candidates, *designs_for(plant).values()]:
        want_c = ref_closed_form(ref, ref.scenarios[0], design, w)[0]
        assert_close(model.first_model_c(plant, design, w), want_c, rtol=1e-10, what="c of the first model")
