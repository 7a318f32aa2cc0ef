"""The sampled contact loop (docs/theory.md section 7): the controller as it runs, against walls.

Checked against docs/theory.md's numbers for the seed example at Ts = 1 ms with one
sample of delay, against the continuous certificate in the limit of fast
sampling without delay, and against time-domain simulations of the sampled
controller (an independent route: solve_ivp between samples, not eigenvalues).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HAND_ALPHA, HAND_TAUS, seed_dict

from synth import load_problem
from synth.criteria.certify import certify
from synth.criteria.sampled_loop import check_required_walls, check_sampled
from synth.model.closed_loop import loop_laws, loop_models, sigma_tolerance, wall_intervals
from synth.model.design import Design
from synth.model.loop import admittance_polys
from synth.problem.spec import Experiment, Runtime
from synth.simulate.contact import simulate
from synth.verify import assess


def _design(plant, which, seed_result=None):
    if which == "hand":
        return Design.from_alpha(plant, HAND_ALPHA, HAND_TAUS)
    if which == "none":
        return Design.from_alpha(plant, 20.0, [])
    if which == "lag27":  # docs/theory.md section 7: alpha = 20, tau1 = 1 ms, tau2 ~ 27 ms
        return Design.from_alpha(plant, 20.0, [(1e-3, 0.027)])
    return seed_result.design


# ---- an independent sampled loop, written out from docs/theory.md section 7 -----------------------------


def _reference_h(plant, design):
    """``H(s)`` of the law from its definition: ``(m s^2 + G_s) G_d/Q - 1`` or ``(m/m_d)/Q - 1``; and the gains."""
    nq, dq = np.array([1.0]), np.array([1.0])
    for num, den in design.sections:
        nq, dq = np.polymul(nq, num), np.polymul(dq, den)
    zd = np.array([plant.md, plant.bd, plant.kd])
    if design.scheme == "position":
        lead = np.polyadd([plant.m, 0.0, 0.0], [design.kd, design.kp])
        return np.polysub(np.polymul(lead, dq), np.polymul(zd, nq)), np.polymul(zd, nq), (design.kp, design.kd)
    r = plant.m / plant.md
    return np.polysub(r * dq, nq), nq, (r * plant.kd, r * plant.bd)


def _reference_loop(plant, design, runtime):
    """``k_e -> max |z|`` of the sampled loop: scipy's ZOH plant, scipy's Tustin (prewarped) or ZOH ``H(z)``, numpy's
    eigenvalues."""
    import scipy.signal as sg

    ts, d = runtime.sample_time, runtime.delay_samples
    hn, hd, (kp, kd) = _reference_h(plant, design)
    if runtime.method == "tustin":
        w0 = min(float(np.min(np.sqrt(mo[:, 2] / mo[:, 0]))) for mo in plant.modes)
        period = ts if w0 >= 0.5 * np.pi / ts else 2.0 * np.tan(w0 * ts / 2.0) / w0  # s = (2/period)(z-1)/(z+1)
        hz = sg.cont2discrete((hn, hd), period, method="bilinear")
    else:
        hz = sg.cont2discrete((hn, hd), ts, method="zoh")
    ac, bc, cc, dc = sg.tf2ss(np.ravel(hz[0]), hz[1])
    (modes,) = plant.modes

    def max_z(ke):
        nb = len(modes)
        a = np.zeros((2 + 2 * nb, 2 + 2 * nb))
        b = np.zeros((2 + 2 * nb, 1))
        a[0, 1], a[1, 0], b[1, 0] = 1.0, -ke / plant.m, 1.0 / plant.m  # m X'' = F - k_e X
        xr, vr = np.zeros(a.shape[0]), np.zeros(a.shape[0])
        xr[0], vr[1] = 1.0, 1.0
        for i, (mb, bb, kb) in enumerate(modes):  # m_i x_i'' + b_i x_i' + k_i x_i = -F, X_b = sum x_i
            j = 2 + 2 * i
            a[j, j + 1], a[j + 1, j], a[j + 1, j + 1], b[j + 1, 0] = 1.0, -kb / mb, -bb / mb, -1.0 / mb
            xr[j], vr[j + 1] = -1.0, -1.0
        ad, bd, *_ = sg.cont2discrete((a, b, np.eye(a.shape[0]), np.zeros((a.shape[0], 1))), ts, method="zoh")
        fe = np.zeros(a.shape[0])
        fe[0] = -ke
        n_p, n_c = a.shape[0], ac.shape[0]
        force = np.concatenate([dc[0, 0] * fe - kp * xr - kd * vr, cc[0], np.zeros(d)])
        m = np.zeros((n_p + n_c + d, n_p + n_c + d))
        m[:n_p, :n_p] = ad
        m[n_p : n_p + n_c, :n_p] = np.outer(bc[:, 0], fe)
        m[n_p : n_p + n_c, n_p : n_p + n_c] = ac
        if d == 0:
            m[:n_p] += np.outer(bd[:, 0], force)
        else:
            m[:n_p, -1] = bd[:, 0]
            m[n_p + n_c] = force
            for i in range(1, d):
                m[n_p + n_c + i, n_p + n_c + i - 1] = 1.0
        return float(np.max(np.abs(np.linalg.eigvals(m))))

    return max_z


def _reference_unstable_walls(plant, design, runtime):
    """Wall intervals [N/m] of ``runtime.wall_range`` where the reference loop has ``|z| >= exp(-1e-7)``."""
    max_z = _reference_loop(plant, design, runtime)

    def stable(k):
        return max_z(k) < np.exp(-1e-7)

    lo, hi = runtime.wall_range
    grid = np.geomspace(lo, hi, 401)
    verdicts = [stable(k) for k in grid]
    out, start = [], None if verdicts[0] else lo
    for (ka, va), (kb, vb) in zip(zip(grid, verdicts), zip(grid[1:], verdicts[1:])):
        if va == vb:
            continue
        a, b = ka, kb
        while b / a - 1.0 > 1e-9:
            mid = np.sqrt(a * b)
            a, b = (mid, b) if stable(mid) == va else (a, mid)
        edge = float(np.sqrt(a * b))
        if va:
            start = edge
        else:
            out.append((start, edge))
    if start is not None and not verdicts[-1]:
        out.append((start, hi))
    return out


def _same_intervals(got, expected, rel=1e-5) -> bool:
    return len(got) == len(expected) and all(g == pytest.approx(e, rel=rel) for g, e in zip(got, expected))


# ---- docs/theory.md section 7 on the seed example, Ts = 1 ms, one sample of delay ----------------------


@pytest.mark.parametrize(
    "which, method, stated",
    [
        ("hand", "tustin", (7e3, 0.05)),  # docs/theory.md: "up to about 7e3 N/m"
        ("lag27", "tustin", (2.6e4, 0.05)),  # docs/theory.md: "about 2.6e4 N/m" at tau2 ~ 27 ms
        ("optimised", "tustin", None),  # tau2 = 27.9 ms
        ("optimised", "zoh", None),  # a zero-order hold on H costs a third of the range
    ],
)
def test_math_section7_upper_walls(which, method, stated, seed_plant, seed_result):
    design = _design(seed_plant, which, seed_result)
    runtime = Runtime(method=method)
    rep = check_sampled(seed_plant, design, runtime)
    assert rep.sample_time == 1e-3 and rep.delay_samples == 1
    assert rep.stable_wall_range is not None
    lo, hi = rep.stable_wall_range
    ((edge, top),) = _reference_unstable_walls(seed_plant, design, runtime)  # unstable from one wall to 1e7 N/m
    assert lo == 1e2 and hi == pytest.approx(edge, rel=1e-5) and top == 1e7
    if stated is not None:
        assert hi == pytest.approx(stated[0], rel=stated[1])
    assert len(rep.stable_walls) == 1
    assert rep.unstable_walls == ((pytest.approx(hi, rel=1e-12), 1e7),)


def test_zoh_on_h_costs_part_of_the_wall_range(seed_plant, seed_result):
    tustin = check_sampled(seed_plant, seed_result.design, Runtime(method="tustin")).stable_wall_range[1]
    zoh = check_sampled(seed_plant, seed_result.design, Runtime(method="zoh")).stable_wall_range[1]
    assert 0.5 * tustin < zoh < 0.8 * tustin


def test_without_q_unstable_band_and_stiff_walls(seed_plant, seed_problem):
    design = _design(seed_plant, "none")
    rep = check_sampled(seed_plant, design, Runtime())
    (band, stiff) = rep.unstable_walls
    cont = certify(seed_plant, design, w_min=0.1, w_max=1e3).scenarios[0].unstable_walls[0]  # (367.6, 4858)
    # sampling with a delay widens the continuous band a little on both sides
    assert band[0] < cont[0] and band[0] == pytest.approx(cont[0], rel=0.1)
    assert band[1] > cont[1] and band[1] == pytest.approx(cont[1], rel=0.03)
    assert _same_intervals(rep.unstable_walls, _reference_unstable_walls(seed_plant, design, Runtime()))
    assert stiff[1] == 1e7
    assert rep.stable_wall_range == (1e2, pytest.approx(band[0]))


def test_the_walls_one_loop_holds_tile_the_range_and_match_an_independent_loop(seed_plant):
    """:func:`synth.model.closed_loop.wall_intervals` on one loop: its stable and unstable intervals tile the checked
    walls, alternate, and the unstable ones are the reference loop's (written out from docs/theory.md section 7)."""
    design = _design(seed_plant, "none")
    runtime = Runtime()
    ((law_plant, dm, loop, modes),) = loop_models(seed_plant, design)
    ((law, real),) = loop_laws([(law_plant, dm, loop, modes)], runtime).values()
    lo, hi = runtime.wall_range
    walls = wall_intervals(loop, modes, law, real, np.geomspace(lo, hi, 201), sigma_tolerance(law.sample_time))
    pieces = sorted(walls.stable + walls.unstable)
    assert pieces[0][0] == lo and pieces[-1][1] == hi
    assert all(a[1] == b[0] for a, b in zip(pieces[:-1], pieces[1:]))
    assert len(walls.unstable) == 2 and len(walls.stable) == 2
    assert _same_intervals(list(walls.unstable), _reference_unstable_walls(seed_plant, design, runtime))
    assert walls.worst > 0.0  # the stiff walls' loop grows


@pytest.mark.parametrize("which", ["hand", "none", "optimised"])
def test_every_design_fails_against_1e5(which, seed_plant, seed_result):
    rep = check_sampled(seed_plant, _design(seed_plant, which, seed_result), Runtime(wall_range=(1e4, 1e6)))
    assert any(a <= 1e5 <= b for a, b in rep.unstable_walls)


def test_fast_sampling_without_delay_recovers_the_continuous_band(seed_plant):
    design = _design(seed_plant, "none")
    cont = certify(seed_plant, design, w_min=0.1, w_max=1e3).scenarios[0].unstable_walls
    rep = check_sampled(seed_plant, design, Runtime(sample_time=1e-4, delay_samples=0, wall_range=(1e2, 1e5)))
    assert len(rep.unstable_walls) == len(cont) == 1
    assert np.allclose(rep.unstable_walls[0], cont[0], rtol=5e-3)


def test_small_sample_time_keeps_eigenvalues_accurate(seed_plant):
    """At 10 us the closed-loop eigenvalues crowd around z = 1; the verdict must still be right."""
    design = _design(seed_plant, "hand")
    rep = check_sampled(seed_plant, design, Runtime(sample_time=1e-5, wall_range=(1e2, 1e5)))
    assert rep.holds_everywhere, rep.summary()
    assert rep.tolerance == pytest.approx(sigma_tolerance(1e-5)) and rep.tolerance == pytest.approx(1e-2)
    # the slowest closed-loop pole of the continuous loop (from the roots of D + k_e N) is found as it is
    num, den = admittance_polys(seed_plant, seed_plant.modes[0], design)
    slowest = max(float(np.max(np.roots(np.polyadd(den, k * num)).real)) for k in np.geomspace(1e2, 1e5, 121))
    assert max(s.worst_sigma for s in rep.scenarios) == pytest.approx(slowest, abs=5e-3)


# ---- the eigenvalue verdict against the sampled controller in the time domain ----------------------


def test_eigenvalue_verdict_matches_sampled_simulation(seed_problem, seed_plant):
    design = _design(seed_plant, "hand")
    edge = check_sampled(seed_plant, design, Runtime()).stable_wall_range[1]
    small = dict(step=1e-4, step_time=0.2, duration=1.6)
    below = simulate(
        seed_problem, design, sampled=True, experiment=Experiment(wall_stiffness=0.85 * edge, **small)
    ).summary
    above = simulate(
        seed_problem, design, sampled=True, experiment=Experiment(wall_stiffness=1.15 * edge, **small)
    ).summary
    w_below = [w["p2p"] for w in below["force_p2p_windows"]]
    assert below["contact_losses"] == 0 and w_below[-1] < 0.1 * w_below[0]
    assert above["contact_losses"] > 0 and above["force_p2p_last_s"] > 10 * abs(above["force_step"])


# ---- robust in continuous time, not at a coarse sample time --------------------------------------


def _seed_with_runtime(**runtime):
    d = seed_dict()
    d["runtime"] = runtime
    return load_problem(d)


def test_coarse_sample_time_is_reported(seed_result):
    design = seed_result.design
    coarse = _seed_with_runtime(sample_time=0.01)
    v = assess(coarse, design)
    assert v.continuous and v.certificate.holds  # robust in continuous time ...
    rep = v.sampled
    assert not rep.holds_everywhere  # ... and the sampled loop says where it is not
    lo, hi = rep.stable_wall_range
    assert lo == 1e2 and hi < 2e3  # 1.4e3 N/m at 10 ms, 2.5e4 N/m at 1 ms
    assert v.status == "verified"  # no wall range required: reported beside it
    block = rep.to_dict()  # controller.json's "sampled"
    assert block["sample_time"] == 0.01 and block["delay_samples"] == 1 and block["method"] == "tustin"
    assert block["stable_wall_range"] == {"min": 1e2, "max": pytest.approx(hi)}
    assert block["unstable_walls"][0]["min"] == pytest.approx(hi) and block["wall_grid"]["points"] >= 200
    # required walls: the coarse loop fails, the 1 ms loop holds the same range
    v = assess(_seed_with_runtime(sample_time=0.01, wall_stiffness=[1e2, 1e4]), design)
    assert v.status == "unverified" and v.sampled.required_holds is False
    assert any(line.startswith("sampled loop: unstable against walls") for line in v.diagnosis)
    v = assess(_seed_with_runtime(sample_time=0.001, wall_stiffness=[1e2, 1e4]), design)
    assert v.status == "verified" and v.sampled.required_holds is True and not v.diagnosis
    # and the coarse loop does lose contact stability in the time domain, inside its unstable range
    sim = simulate(
        coarse,
        design,
        sampled=True,
        experiment=Experiment(wall_stiffness=3 * hi, step=1e-4, step_time=0.2, duration=3.0),
    ).summary
    assert not sim["settled"] and sim["force_p2p_last_s"] > 10 * abs(sim["force_step"])


def test_required_range_beyond_the_checked_range_is_checked(seed_plant, seed_result):
    rep = check_sampled(seed_plant, seed_result.design, Runtime(wall_range=(1e2, 1e3), wall_stiffness=(1e2, 1e5)))
    assert rep.wall_range == (1e2, 1e5)
    assert rep.required_holds is False


def test_the_required_walls_check_needs_the_walls_and_checks_exactly_them(seed_plant):
    design = Design.from_alpha(seed_plant, HAND_ALPHA, HAND_TAUS)
    with pytest.raises(ValueError, match="runtime.wall_stiffness is not set"):
        check_required_walls(seed_plant, design, Runtime())
    rep = check_required_walls(seed_plant, design, Runtime(wall_stiffness=(1e3, 2e3)))
    assert rep.wall_range == (1e3, 2e3) and rep.required == (1e3, 2e3)
