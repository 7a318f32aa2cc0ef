"""``synth reproduce``: the seed's figures, and the numbers behind them checked by independent routes.

The set is regenerated once per session in a temporary folder through the
command line; every check below recomputes a number of ``numbers.json`` with
the plain-NumPy reference model of ``conftest.py`` (or a closed form of the
seed), never by reading the figure.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import ROOT, SEED, RefPlant, brute_radius, ref_block_diagram, ref_closed_form, run_cli, sampled_crossings

from synth.problem.spec import read_yaml

COMMITTED = ROOT / "results" / "seed"
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="session")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("seed")
    code, stdout, stderr = run_cli("reproduce", "--out", out, "--json")
    assert code == 0, stderr
    return out, json.loads(stdout), json.loads((out / "numbers.json").read_text())


@pytest.fixture(scope="session")
def numbers(regenerated):
    return regenerated[2]


@pytest.fixture(scope="session")
def ref():
    from synth import load_problem

    return RefPlant.of(load_problem(SEED))


class _D:
    """A design for the reference model: servo gains and lag sections."""

    def __init__(self, alpha=None, kp=0.0, kd=0.0, taus=(), p=None):
        if alpha is not None:
            kp, kd = alpha * p.m / p.md * p.kd, alpha * p.m / p.md * p.bd
        self.kp, self.kd = kp, kd
        self.sections = tuple(((t1, 1.0), (t2, 1.0)) for t1, t2 in taus)


def _close(a, b, rtol):
    return abs(a - b) <= rtol * abs(b)


#: The files round to six digits: a figure that the closed forms fix reproduces to 1e-5.
ROUNDING = 1e-5
#: Figures of an optimised design (its J, time constants, wall ranges) are fixed by the optimum only to the
#: solver's tolerance: IPOPT stops at a relative KKT error of 1e-8, and on a flat optimum the design moves
#: with the square root of that (1e-4); another BLAS on another machine may stop elsewhere within it.
OPTIMUM = 1e-3
#: The contact runs are integrated by DOP853 at a relative tolerance of 1e-9 (``synth.simulate.shared``):
#: a peak-to-peak of a settled window, or of the rest before a step, is integrator noise of the run's own
#: scale (forces of order 10 N: noise of order 1e-8 N, which differs between machines). Such figures are
#: compared to 1e-6 of the run's largest peak-to-peak of the same kind (600 times the noise seen between
#: two machines, 1.1e-8 N at 29 N; far below every threshold the checks below read, 1e-3 of the step).
NOISE = 1e-6
#: A figure of pure rounding (the relative difference of BA and K at alpha = 1, 7e-16) is compared as zero.
EXACT_ZERO = 1e-12


def _run_scale(run: dict, kind: str) -> float:
    """The largest ``kind`` peak-to-peak (``force_p2p`` [N] or ``acc_p2p`` [m/s^2]) of a contact run's windows."""
    return max((abs(w[kind]) for w in run.get("windows", []) if isinstance(w.get(kind), (int, float))), default=0.0)


def _tolerance(path: tuple, run: dict | None) -> tuple[float, float]:
    """(rtol, atol) for the figure at ``path`` of numbers.json; ``run`` is the contact run holding it, if any."""
    key = str(path[-1])
    if key == "alpha1_max_rel_diff_BA_K":
        return 0.0, EXACT_ZERO
    if run is not None and "p2p" in key:
        kind = "acc_p2p" if key.startswith("acc") else "force_p2p"
        return ROUNDING, NOISE * _run_scale(run, kind)
    if path[:1] == ("designs",) and "optimised" in path:
        return OPTIMUM, 0.0
    return ROUNDING, 0.0


def _compare_numbers(a, b, path=(), run=None, out=None) -> list[str]:
    """Every difference between two numbers.json trees: structure, flags and counts exactly, floats within
    the tolerance of what fixes them (:func:`_tolerance`)."""
    out = [] if out is None else out
    where = ".".join(map(str, path)) or "numbers"
    if isinstance(a, dict):
        if not isinstance(b, dict) or a.keys() != b.keys():
            out.append(f"{where}: keys differ: {sorted(set(a) ^ set(b if isinstance(b, dict) else {}))}")
            return out
        run = a if "windows" in a else run
        for k in a:
            _compare_numbers(a[k], b[k], (*path, k), run, out)
    elif isinstance(a, list):
        if not isinstance(b, list) or len(a) != len(b):
            out.append(f"{where}: lengths differ")
            return out
        for i, (x, y) in enumerate(zip(a, b)):
            _compare_numbers(x, y, (*path, i), run, out)
    elif isinstance(a, float) and isinstance(b, (float, int)) and not isinstance(b, bool):
        rtol, atol = _tolerance(path, run)
        if not abs(a - b) <= atol + rtol * max(abs(a), abs(b)):
            out.append(f"{where}: {a!r} != {b!r} (rtol {rtol:g}, atol {atol:g})")
    elif a != b:
        out.append(f"{where}: {a!r} != {b!r}")
    return out


def test_number_comparison_tells_noise_from_a_change():
    """The comparison accepts integrator noise in a settled window and refuses a change of a figure the
    physics fixes (a crossing frequency, a contact-loss count, a settled flag)."""
    run = {
        "settled": True,
        "contact_losses": 0,
        "windows": [{"force_p2p": 33.7, "acc_p2p": 9.9}, {"force_p2p": 3.92e-8, "acc_p2p": 1.5e-9}],
    }
    noisy = json.loads(json.dumps(run))
    noisy["windows"][1].update(force_p2p=2.82e-8, acc_p2p=0.9e-9)
    assert _compare_numbers({"contact": {"fig4_9": run}}, {"contact": {"fig4_9": noisy}}) == []
    big = json.loads(json.dumps(run))
    big["windows"][1]["force_p2p"] = 1e-3
    assert _compare_numbers({"contact": {"fig4_9": run}}, {"contact": {"fig4_9": big}})
    for change in ({"settled": False}, {"contact_losses": 1}):
        assert _compare_numbers({"r": run}, {"r": {**run, **change}})
    assert _compare_numbers({"fig3_15": {"w": 19.78}}, {"fig3_15": {"w": 19.7802}})
    assert not _compare_numbers({"fig3_15": {"w": 19.78}}, {"fig3_15": {"w": 19.78001}})
    assert not _compare_numbers(
        {"designs": {"x": {"optimised": {"J": 0.1365}}}}, {"designs": {"x": {"optimised": {"J": 0.13651}}}}
    )


# ---- the files ---------------------------------------------------------------------------------


@pytest.mark.slow
def test_every_listed_figure_is_a_png_with_the_json_summary(regenerated):
    from synth.seed.reproduce import FIGURES

    out, summary, numbers = regenerated
    assert set(numbers["figures"]) == set(FIGURES)
    assert {p.split("/")[-1] for p in summary["files"]} == {*FIGURES, "numbers.json"}
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 20_000, name


@pytest.mark.slow
def test_committed_set_equals_a_fresh_regeneration(numbers):
    from synth.seed.reproduce import FIGURES

    committed = json.loads((COMMITTED / "numbers.json").read_text())
    differences = _compare_numbers(committed, numbers)
    assert not differences, "\n".join(differences)
    for name in FIGURES:
        assert (COMMITTED / name).read_bytes().startswith(PNG), name


@pytest.mark.slow
def test_regeneration_is_deterministic(tmp_path, numbers):
    """A second run of the numbers gives the same file content (only the fast chapter-3 part is rerun)."""
    from synth.model.plant import plant_of
    from synth.problem.spec import load_problem
    from synth.seed.figures import fig3_11_12
    from synth.seed.numbers import round_numbers
    from synth.seed.rig import SEED_EXAMPLE

    plant = plant_of(load_problem(SEED_EXAMPLE))
    again = round_numbers(fig3_11_12(plant, np.geomspace(0.1, 1000.0, 4001))[2])
    assert again == numbers["fig3_11"]


def test_seed_example_matches_the_shipped_problem():

    from synth.problem.spec import load_problem
    from synth.seed.reproduce import SEED_EXAMPLE

    assert load_problem(SEED_EXAMPLE) == load_problem(read_yaml(SEED))


def test_rig_matches_the_shipped_lab_rig():

    from synth.seed.reproduce import RIG, rig_problem

    shipped = read_yaml((ROOT / "problems" / "lab-rig.yaml"))
    ours = rig_problem("position")
    assert ours["manipulator"] == shipped["manipulator"] and ours["desired"] == shipped["desired"]
    assert ours["servo"] == shipped["servo"]
    mode = shipped["base"]["scenarios"][0]["modes"][0]
    assert _close(RIG["base_stiffness"], mode["stiffness"], 1e-4) and _close(RIG["base_damping"], mode["damping"], 1e-4)


# ---- chapter 3, against the reference model -----------------------------------------------------


@pytest.mark.slow
def test_fig3_11_crossover_of_ba_and_k(numbers, ref):
    """|BA| > |K| above sqrt(2 (k_d/m_d) alpha/(alpha+1)) for alpha > 1, below it for alpha < 1; BA = K at alpha = 1."""
    n = numbers["fig3_11"]
    assert n["alpha1_max_rel_diff_BA_K"] < 1e-12
    w = np.geomspace(0.1, 1000.0, 200_001)
    s = 1j * w
    k = ref.bd * s + ref.kd
    for a in n["alphas"]:
        ba = k * a * (ref.md * s**2 + k) / (ref.md * s**2 + a * k)  # the seed's closed form
        pred = math.sqrt(2 * ref.kd / ref.md * a / (a + 1))
        assert _close(n["crossover"][f"{a:g}"]["predicted"], pred, 1e-5)
        if a == 1.0:
            assert n["crossover"]["1"]["measured"] is None
            continue
        r = np.abs(ba) / np.abs(k)
        flip = np.flatnonzero(np.sign(r[:-1] - 1) != np.sign(r[1:] - 1))
        assert flip.size == 1
        assert _close(n["crossover"][f"{a:g}"]["measured"], w[flip[0]], 2e-3)
        above = r[w > 2 * pred]
        assert np.all(above > 1) if a > 1 else np.all(above < 1)
    assert _close(n["crossover"]["20"]["predicted"], 1.380, 1e-3)  # docs/theory.md section 6


@pytest.mark.slow
def test_fig3_12_peak_grows_with_alpha_near_the_base_mode(numbers, ref):
    n = numbers["fig3_12"]
    assert n["base_natural_frequency"] == pytest.approx(50.0) and n["base_damping_ratio"] == pytest.approx(0.2)
    w = np.geomspace(0.1, 1000.0, 4001)
    peaks = []
    for a in numbers["fig3_11"]["alphas"]:
        _, delta, _ = ref_closed_form(ref, ref.scenarios[0], _D(a, p=ref), w)
        peaks.append(np.max(np.abs(delta)))
        assert _close(n["peaks"][f"{a:g}"]["peak"], peaks[-1], 1e-5)
        assert 45.0 < n["peaks"][f"{a:g}"]["at"] < 55.0
    assert n["peak_increases_with_alpha"] and np.all(np.diff(peaks) > 0)


@pytest.mark.slow
def test_fig3_13_bound_with_and_without_q(numbers, ref):
    """Q shrinks |delta| at the mode; the (3.55) ratio peaks near 27 without Q and just above 1 with it
    (docs/theory.md section 6)."""
    n = numbers["fig3_13"]
    w = np.geomspace(0.1, 1000.0, 4001)
    for key, taus in (("no_q", ()), ("q", ((0.01, 0.1),))):
        c, delta, _ = ref_closed_form(ref, ref.scenarios[0], _D(20.0, taus=taus, p=ref), w)
        i = int(np.argmax(np.abs(delta)))
        assert _close(n[f"delta_peak_{key}"], abs(delta[i]), 1e-5)
        r = np.abs(delta) / np.array([brute_radius(x) for x in c])
        j = int(np.argmax(r))
        assert _close(n[f"ratio_peak_{key}_grid"], r[j], 1e-4)
        assert _close(n[f"ratio_peak_{key}_at"], w[j], 1e-3)
    assert n["delta_reduction_factor"] > 4
    assert 26.0 < n["ratio_peak_no_q_grid"] < 28.0
    assert 1.0 < n["ratio_peak_q_grid"] < 1.01 and 49 < n["ratio_peak_q_at"] < 53
    assert n["bound_peak"] < 1.0  # a filter may exist: the optimised one gets below 1


@pytest.mark.slow
def test_fig3_14_a_and_aq(numbers, ref):
    n = numbers["fig3_14"]
    w = np.linspace(1.0, 120.0, 1191)
    s = 1j * w
    a = (ref.md * s**2 + ref.bd * s + ref.kd) / (ref.m * s**2)
    aq = a * (0.01 * s + 1) / (0.1 * s + 1)
    assert n["magnitude_reduced_everywhere"] == bool(np.all(np.abs(aq) < np.abs(a))) is True
    assert n["phase_reduced_everywhere"] == bool(np.all(np.angle(aq) < np.angle(a))) is True
    i = int(np.argmin(np.abs(w - 50.0)))
    at = n["at"]["50"]
    assert _close(at["phase_AQ"], math.degrees(np.angle(aq[i])), 1e-5)
    assert _close(at["theta_AQ"], math.degrees(np.angle(1 - aq[i])), 1e-5)
    assert at["theta_AQ"] < 5.0  # theta = angle(1 - AQ) stays far from the 90 degrees the seed aims at


@pytest.mark.slow
def test_fig3_15_crossings_and_walls(numbers, ref):
    n = numbers["fig3_15"]
    w = np.geomspace(1.0, 1e4, 400_001)
    for key, taus in (("no_q", ()), ("q", ((0.01, 0.1),))):
        t = ref_block_diagram(ref, ref.scenarios[0], _D(20.0, taus=taus, p=ref), w[::50])
        xs = sampled_crossings(t, w[::50])
        assert len(xs) == len(n[key]["crossings"])
        for x, c in zip(xs, n[key]["crossings"]):
            assert _close(c["w"], x, 2e-3)
            t_at = ref_block_diagram(ref, ref.scenarios[0], _D(20.0, taus=taus, p=ref), [c["w"]])[0]
            assert _close(c["T"], t_at.real, 1e-4) and abs(t_at.imag) < 1e-4 * abs(t_at)  # w is stored to six digits
            assert _close(c["wall_stiffness"], -1.0 / t_at.real, 1e-4)
    got = [c["w"] for c in n["no_q"]["crossings"]]
    assert got == pytest.approx([19.78, 54.40], rel=1e-3)  # docs/theory.md section 6
    assert n["no_q"]["unstable_walls"] == [pytest.approx([367.64, 4857.7], rel=1e-4)]
    assert n["no_q"]["rightmost_pole_at_1e3"] == pytest.approx(2.7, abs=0.05)
    assert n["q"]["crossings"] == [] and n["q"]["unstable_walls"] == []


@pytest.mark.slow
def test_fig3_16_step_responses(numbers):
    n = numbers["fig3_16"]
    zeta = 1.4 / 2.0
    assert n["G_d"]["overshoot_percent"] == pytest.approx(
        100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-2
    )
    for key in ("G_d", "T_hand", "T_optimised"):
        assert n[key]["final"] == pytest.approx(1.0, abs=2e-4)  # T(0) = G_d(0) = 1/k_d with Q(0) = 1
    assert n["T_hand"]["max_deviation_from_G_d_rel"] < 0.05
    assert n["T_optimised"]["max_deviation_from_G_d_rel"] < n["T_hand"]["max_deviation_from_G_d_rel"]


# ---- what synth adds -----------------------------------------------------------------------------


@pytest.mark.slow
def test_optimised_designs_beside_the_hand_designs(numbers):
    d = numbers["designs"]["seed_example"]
    assert d["status"] == "verified"
    hand, best = d["hand"], d["optimised"]
    assert hand["sections"] == [[0.01, 0.1]] and hand["alpha"] == pytest.approx(20.0)
    assert hand["max_ratio"] > 1.0 > best["max_ratio"]
    assert best["J"] < hand["J"] / 5
    for key in ("rig_force", "rig_position"):
        r = numbers["designs"][key]
        assert r["phase"] == "known" and r["status"] == "verified"
        assert r["no_q"]["crossings"] and not r["hand"]["crossings"] and not r["optimised"]["crossings"]
        assert r["optimised"]["J"] < r["hand"]["J"]


@pytest.mark.slow
def test_sampled_wall_ranges_at_1ms(numbers):
    """The reported ranges agree with single evaluations of the sampled loop inside and outside them, and every edge
    between them is where the verdict changes (single evaluations 0.2 % either side)."""
    from synth.model.closed_loop import decay_rate, sigma_tolerance
    from synth.model.design import Design
    from synth.model.law import discrete_law
    from synth.model.plant import plant_of
    from synth.problem.spec import load_problem
    from synth.seed.rig import SEED_EXAMPLE

    problem = load_problem(SEED_EXAMPLE)
    plant = plant_of(problem)
    rt = problem.runtime
    d = numbers["designs"]["seed_example"]
    best = d["optimised"]
    cases = (
        ("hand", Design.from_alpha(plant, 20.0, [(0.01, 0.1)])),
        ("no_q", Design.from_alpha(plant, 20.0)),
        ("optimised", Design.from_alpha(plant, best["alpha"], [tuple(sec) for sec in best["sections"]])),
    )
    tol = sigma_tolerance(rt.sample_time)
    for key, design in cases:
        law = discrete_law(
            plant,
            design,
            sample_time=rt.sample_time,
            delay_samples=rt.delay_samples,
            method=rt.method,
            prewarp=rt.prewarp,
        )

        def stable(k, law=law):
            return decay_rate(plant, plant.modes[0], law, k) < -tol

        walls = d[key]["sampled_1ms"]
        for a, b in walls["stable_walls"]:
            assert stable(math.sqrt(a * b))
        for a, b in walls["unstable_walls"]:
            assert not stable(math.sqrt(a * b))
        edges = {x for pair in walls["stable_walls"] + walls["unstable_walls"] for x in pair}
        inner = [x for x in edges if rt.wall_range[0] * 1.01 < x < rt.wall_range[1] / 1.01]
        assert inner, key
        for x in inner:
            assert stable(x * (1 - 2e-3)) != stable(x * (1 + 2e-3)), (key, x)


@pytest.mark.slow
@pytest.mark.regression
def test_seed_example_figures_quoted_in_the_results_readme(numbers):
    """Snapshot, not an independent check: the figures of ``results/README.md`` that are synth's own output
    (the optimised lag, the sampled loop's wall ranges), pinned so that a change to them is noticed."""
    d = numbers["designs"]["seed_example"]
    best = d["optimised"]
    assert best["sections"][0][0] == pytest.approx(0.001) and best["sections"][0][1] == pytest.approx(0.0279, rel=0.01)
    assert d["hand"]["sampled_1ms"]["stable_wall_range"][1] == pytest.approx(7.2e3, rel=0.01)
    assert best["sampled_1ms"]["stable_wall_range"][1] == pytest.approx(2.5e4, rel=0.01)
    noq = d["no_q"]["sampled_1ms"]["unstable_walls"]
    assert noq[0] == pytest.approx([338.0, 4907.0], rel=2e-3) and noq[1][0] == pytest.approx(1.548e4, rel=2e-3)


# ---- chapter 4 ------------------------------------------------------------------------------------


@pytest.mark.slow
def test_rig_parameters(numbers):
    r = numbers["rig"]
    assert r["position_desired"]["natural_frequency_hz"] == pytest.approx(2.0, rel=1e-4)
    assert r["position_desired"]["damping_ratio"] == pytest.approx(0.7, rel=1e-4)
    assert r["position_desired_md20"]["natural_frequency_hz"] == pytest.approx(
        math.sqrt(3947.8 / 20) / (2 * math.pi), rel=1e-5
    )
    assert r["force_desired"]["natural_frequency_hz"] == pytest.approx(1.0, rel=1e-4)
    assert r["base_natural_frequency_hz"] == pytest.approx(7.0, rel=1e-5)
    a = r["alpha_md25"]
    assert a["from_kp"] == pytest.approx(25148.0 / (6.0 / 25.0 * 3947.8), rel=1e-5)
    assert a["from_kd"] == pytest.approx(560.3 / (6.0 / 25.0 * 439.82), rel=1e-5)
    assert a["from_kp"] / a["from_kd"] > 4  # not one alpha: docs/theory.md section 8


def _ref_wall_crossing(scheme):
    """Wall stiffness where the no-Q rig's T crosses the negative axis, from the block diagram."""
    from synth.problem.spec import load_problem
    from synth.seed.reproduce import rig_problem

    p = RefPlant.of(load_problem(rig_problem(scheme)))
    d = _D(kp=25148.0, kd=560.3) if scheme == "position" else _D()
    w = np.geomspace(5.0, 500.0, 20001)
    t = ref_block_diagram(p, p.scenarios[0], d, w)
    xs = sampled_crossings(t, w)
    assert len(xs) == 1
    t_at = ref_block_diagram(p, p.scenarios[0], d, xs)[0]
    return -1.0 / t_at.real


@pytest.mark.slow
def test_rig_wall_is_beyond_the_no_q_limit(numbers):
    from synth.seed.reproduce import RIG_WALL

    for scheme in ("force", "position"):
        k = _ref_wall_crossing(scheme)
        assert k < RIG_WALL
        poles = numbers["contact"]["rightmost_pole"][f"rig_{scheme}"]
        assert poles["no_q"] > 0 > poles["q"]
        sam = numbers["designs"][f"rig_{scheme}"]["hand"]["sampled_1ms"]["stable_wall_range"]
        assert sam[0] <= 100.0 and sam[1] > RIG_WALL  # the sampled hand design holds the wall at 1 ms


@pytest.mark.slow
def test_contact_tests_fig4_5_to_4_9(numbers):
    c = numbers["contact"]
    # 4.5: no Q, sustained vibration; 4.6: it dies out after Q is switched on
    assert not c["fig4_5"]["settled"] and c["fig4_5"]["windows"][1]["force_p2p"] > 1.0
    w6 = c["fig4_6"]["windows"]
    assert w6[1]["force_p2p"] < 0.01 * w6[0]["force_p2p"]
    # 4.7: Q from the start, the step settles with contact held
    assert c["fig4_7"]["settled"] and c["fig4_7"]["contact_losses"] == 0
    # 4.8: the step sets off large vibration without Q, gone once Q is on at 6.2 s
    w8 = c["fig4_8"]["windows"]
    assert c["fig4_8"]["initial_force"] == pytest.approx(17.0, rel=0.03)
    assert w8[0]["force_p2p"] < 1e-6 and w8[1]["force_p2p"] > 10.0 and w8[2]["force_p2p"] < 1e-3
    # 4.9: Q from the start, no contact loss, settled at the static force
    assert c["fig4_9"]["settled"] and c["fig4_9"]["contact_losses"] == 0
    assert c["fig4_9"]["steady_force"] == pytest.approx(c["fig4_9"]["expected_steady_force"], rel=1e-6)
    # the seed's example against a 1e3 N/m wall (inside 368-4860 N/m)
    s = c["seed_example"]
    assert s["no_q"]["contact_losses"] > 0 and s["q"]["contact_losses"] == 0
    assert s["q_on"]["windows"][1]["force_p2p"] < 0.01 * s["q_on"]["windows"][0]["force_p2p"]
