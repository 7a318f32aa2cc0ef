"""The sampled loop as an exact-derivative constraint (docs/theory.md section 7), the force sensor's smoothing in the
loop.

The characteristic value the optimiser constrains is checked against the
closed-loop eigenvalues of :mod:`synth.criteria.sampled_loop`; designs are checked by a closed
loop built here, independently of :mod:`synth.criteria.sampled_loop` (SciPy's ``cont2discrete``,
the law's sections realised one by one).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import SEED_1E5, math7_reference

from synth.errors import ProblemError
from synth.model.closed_loop import (
    decay_rates,
    discretised_walls,
    law_realisation,
    loop_from_discrete,
    loop_responses,
)
from synth.model.cplx import Cplx
from synth.model.design import Design
from synth.model.law import characteristic_value, force_path, prewarp_rule, runtime_law, tustin_gain
from synth.model.loop import admittance_from_blocks, admittance_polys, frequency_data
from synth.model.plant import filter_time_constant, plant_of
from synth.problem.spec import ForceFilter, load_problem
from synth.synthesis.core import synthesize

SIGMA_MIN = -0.05


_reference = math7_reference


def _c(v) -> Cplx:
    return Cplx(np.real(v), np.imag(v))


@pytest.mark.parametrize("coefficient", [None, 0.05])
@pytest.mark.parametrize("scheme", ["position", "force"])
def test_characteristic_value_is_the_loop_polynomial(scheme, coefficient):
    """``value * (z + 1)^n * A(z) * (z - 1 + c)`` is ``det(z I - M)`` times one constant, at arbitrary complex z."""
    data = load_problem(SEED_1E5).model_dump(mode="python")
    if scheme == "force":
        data["scheme"] = "force"
        data.pop("servo")
    if coefficient is not None:
        data["runtime"]["force_filter"] = {"coefficient": coefficient}
    prob = load_problem(data)
    pl = plant_of(prob)
    ref = _reference(pl)
    design = ref if scheme == "position" else Design("force", 0.0, 0.0, ref.sections, None, "rational")
    law = runtime_law(pl, design, prob.runtime)
    ts = prob.runtime.sample_time
    phi, gamma, c = discretised_walls(pl, pl.modes[0], np.array([3e4]), ts)[0]
    ev = np.linalg.eigvals(loop_from_discrete(phi, gamma, c, law, law_realisation(law)))
    z = np.array([0.3 + 0.2j, 0.99 * np.exp(0.3j), -0.5 + 0.1j, 1.2j, 0.9999 * np.exp(2.9j)])
    resp = loop_responses(phi, gamma, c, z, coefficient)
    k = tustin_gain(ts, prewarp_rule(pl, ts, "tustin", None))
    value = characteristic_value(
        pl, scheme, design.sections, design.kp, design.kd, _c(k * (z - 1) / (z + 1)), _c(z), tuple(_c(v) for v in resp)
    ).to_complex()
    n = len(force_path(pl, design)[1]) - 1
    full = value * (z + 1) ** n * np.array([np.prod(zi - np.linalg.eigvals(phi)) for zi in z])
    if coefficient is not None:
        full = full * (z - (1 - coefficient))
    ratio = full / np.array([np.prod(zi - ev) for zi in z])
    np.testing.assert_allclose(ratio, ratio[0].real, rtol=1e-7)
    assert ratio[0].real > 0


def test_tustin_gain_is_the_prewarp_of_the_exported_sections():
    """H(z) of the law's sections at z equals the continuous H at s = k (z - 1)/(z + 1): the same map the certified
    H(z) uses."""
    import scipy.signal as sg

    prob = load_problem(SEED_1E5)
    pl = plant_of(prob)
    law = runtime_law(pl, _reference(pl), prob.runtime)
    k = tustin_gain(law.sample_time, law.prewarp)
    z = np.exp(1j * np.array([0.01, 0.3, 2.0]))
    _, hz = sg.sosfreqz(law.sos, worN=np.angle(z))
    num, den = force_path(pl, _reference(pl))
    s = k * (z - 1) / (z + 1)
    np.testing.assert_allclose(hz, np.polyval(num, s) / np.polyval(den, s), rtol=1e-8)


# ---- an independent closed loop -------------------------------------------------------------


def independent_sigma(
    problem, design, walls, *, plant_mass: float | None = None, coefficient: float | None = None
) -> np.ndarray:
    """Worst ``ln|z|/Ts`` [1/s] per wall, from a loop assembled here.

    Plant ``m X'' = F + F_e``, each base mode ``m_i x'' + b_i x' + k_i x = -F``,
    ``F_e = -k_e X``, discretised by :func:`scipy.signal.cont2discrete`; the
    controller's sections realised one by one with :func:`scipy.signal.tf2ss`;
    smoothing ``f[k] = f[k-1] + c (F_e[k] - f[k-1])`` ahead of them; one sample of delay.
    """
    import scipy.signal as sg

    pl = plant_of(problem)
    rt = problem.runtime
    law = runtime_law(pl, design, rt)
    m = pl.m if plant_mass is None else plant_mass
    modes = pl.modes[0]
    out = []
    for ke in walls:
        n = 2 + 2 * len(modes)
        a = np.zeros((n, n))
        b = np.zeros((n, 1))
        a[0, 1], a[1, 0], b[1, 0] = 1.0, -ke / m, 1.0 / m
        rel_x, rel_v = np.zeros(n), np.zeros(n)
        rel_x[0] = rel_v[1] = 1.0
        for i, (mb, bb, kb) in enumerate(modes):
            j = 2 + 2 * i
            a[j, j + 1], a[j + 1, j], a[j + 1, j + 1], b[j + 1, 0] = 1.0, -kb / mb, -bb / mb, -1.0 / mb
            rel_x[j] = rel_v[j + 1] = -1.0
        ad, bd, *_ = sg.cont2discrete((a, b, np.eye(n), np.zeros((n, 1))), rt.sample_time, method="zoh")
        fe = np.zeros(n)
        fe[0] = -ke
        # controller states: smoothing (optional), then each section; input F_e row over the plant state
        blocks = [sg.tf2ss(row[:3], row[3:]) for row in law.sos]
        if coefficient is not None:
            blocks.insert(
                0,
                (
                    np.array([[1 - coefficient]]),
                    np.array([[coefficient]]),
                    np.array([[1 - coefficient]]),
                    np.array([[coefficient]]),
                ),
            )
        nc = sum(blk[0].shape[0] for blk in blocks)
        size = n + nc + 1
        big = np.zeros((size, size))
        big[:n, :n] = ad
        big[:n, -1] = bd[:, 0]  # the force computed one sample ago
        sig_in = np.zeros(size)
        sig_in[:n] = fe
        off = n
        for ab, bb_, cb, db in blocks:
            k_ = ab.shape[0]
            big[off : off + k_, :] += bb_ @ sig_in[None, :]
            big[off : off + k_, off : off + k_] += ab
            nxt = db[0, 0] * sig_in
            nxt[off : off + k_] += cb[0]
            sig_in, off = nxt, off + k_
        force = sig_in.copy()
        force[:n] -= law.kp * rel_x + law.kd * rel_v
        big[-1, :] = force
        out.append(float(np.max(np.log(np.abs(np.linalg.eigvals(big))))) / rt.sample_time)
    return np.array(out)


def test_independent_loop_agrees_with_the_judge():
    """The loop built here and :func:`synth.model.closed_loop.decay_rates` give the same decay rates (with and
    without smoothing)."""
    prob = load_problem(SEED_1E5)
    pl = plant_of(prob)
    walls = np.array([1e2, 3e3, 2e4, 1e5])
    for c in (None, 0.05):
        rt = prob.runtime.model_copy(update={"force_filter": None if c is None else ForceFilter(coefficient=c)})
        p2 = prob.model_copy(update={"runtime": rt})
        law = runtime_law(pl, _reference(pl), rt)
        np.testing.assert_allclose(
            independent_sigma(p2, _reference(pl), walls, coefficient=c),
            decay_rates(pl, pl.modes[0], law, walls),
            rtol=1e-6,
            atol=1e-6,
        )


# ---- synthesis with the constraint ----------------------------------------------------------


@pytest.fixture(scope="module")
def tight(sampled_1e5_result):
    """The shipped problem from docs/theory.md's reference design, refined with the exact-derivative constraint."""
    return sampled_1e5_result


def _relaxed(prob, **changes):
    data = prob.model_dump(mode="python")
    for path, value in changes.items():
        head, key = path.split("__")
        data[head][key] = value
    return load_problem(data)


@pytest.mark.slow
def test_tight_design_holds_on_an_independent_loop(tight):
    assert tight.status == "verified", tight.diagnosis
    assert tight.objective <= 0.1365069  # the SLSQP backend's design on this problem
    walls = np.logspace(2, 5, 301)
    assert np.max(independent_sigma(tight.problem, tight.design, walls)) < SIGMA_MIN * 0.5


@pytest.mark.slow
@pytest.mark.parametrize(
    "change",
    [{"runtime__wall_stiffness": (1e2, 5e4)}, {"robustness__max_ratio": 0.9999}],
    ids=["walls 1e2-5e4", "max_ratio 0.9999"],
)
def test_relaxing_a_requirement_never_raises_j(tight, change):
    relaxed = synthesize(_relaxed(tight.problem, **change), start=tight.design)
    assert relaxed.status == "verified", relaxed.diagnosis
    assert relaxed.objective <= tight.objective * (1 + 1e-12)


@pytest.mark.slow
def test_relaxing_gamma_never_raises_j(tight):
    # the shipped walls, 1e2-1e5 N/m
    assert tight.problem.runtime.wall_stiffness == (1e2, 1e5)
    strict = synthesize(_relaxed(tight.problem, base__uncertainty_factor=1.15))
    assert strict.status == "verified", strict.diagnosis
    loose = synthesize(_relaxed(tight.problem, base__uncertainty_factor=1.0), start=strict.design)
    assert loose.status == "verified"
    assert loose.objective <= strict.objective * (1 + 1e-12)


@pytest.mark.slow
def test_force_filter_walls_agree_with_an_independent_loop(tight):
    """c = 0.05 (19.5 ms of smoothing at 1 kHz): the walls the judge says the synthesised design holds are held, and the
    others are not, on a loop that applies the smoothing.

    On this problem the smoothing's lag pushes T across the negative real axis near
    3 rad/s for every design tried (the continuous criteria then fail), so the
    check is of the sampled loop only.
    """

    data = _relaxed(tight.problem, runtime__wall_stiffness=(1e3, 1e4)).model_dump(mode="python")
    data["runtime"]["force_filter"] = {"coefficient": 0.05}
    prob = load_problem(data)
    res = synthesize(prob, start=tight.design)
    rep = res.sampled
    assert rep.stable_walls
    for a, b in rep.stable_walls:
        inside = np.geomspace(a * 1.01, b / 1.01, 60)
        assert np.max(independent_sigma(prob, res.design, inside, coefficient=0.05)) < 0.0
    for a, b in rep.unstable_walls:
        if b > a * 1.05:
            mid = np.geomspace(a * 1.02, b / 1.02, 20)
            assert np.max(independent_sigma(prob, res.design, mid, coefficient=0.05)) >= -1e-4
    # the smoothing matters: without it in the loop the same design decays differently
    walls = np.logspace(3, 4, 41)
    assert not np.allclose(
        independent_sigma(prob, res.design, walls),
        independent_sigma(prob, res.design, walls, coefficient=0.05),
        rtol=1e-3,
    )


# ---- the arm's mass known only within a range -----------------------------------------------


def test_mass_range_problem_schema():
    data = load_problem(SEED_1E5).model_dump(mode="python")
    data["manipulator"] = {"mass": {"min": 9.5, "max": 10.5}}
    prob = load_problem(data)
    assert prob.manipulator.law_mass_value == pytest.approx(math.sqrt(9.5 * 10.5), rel=1e-15)
    pl = plant_of(prob)
    assert pl.m == prob.manipulator.law_mass_value and pl.mass_range == (9.5, 10.5)
    data["manipulator"] = {"mass": 10.0, "law_mass": 9.0}
    pl = plant_of(load_problem(data))
    assert pl.m == 9.0 and pl.mp == 10.0 and pl.general
    data["manipulator"] = {"mass": {"min": 11.0, "max": 9.0}}

    with pytest.raises(ProblemError, match=r"manipulator\.mass\.min: is above max"):
        load_problem(data)


@pytest.mark.parametrize("scheme", ["position", "force"])
@pytest.mark.parametrize("case", ["filter", "mass"])
def test_general_loop_closed_form_equals_block_diagram(scheme, case):
    """``T`` from the general (c, delta), from the loop equations with the actual blocks, and from its polynomials
    agree."""
    data = load_problem(SEED_1E5).model_dump(mode="python")
    if scheme == "force":
        data["scheme"] = "force"
        data.pop("servo")
    if case == "mass":
        data["manipulator"] = {"mass": 10.0, "law_mass": 8.5}
    pl = plant_of(load_problem(data))
    if case == "filter":
        # a continuous lag ahead of H (the problem's smoothing is judged in the sampled loop only, so set by hand)
        pl = dataclasses.replace(pl, tau_f=filter_time_constant(0.05, 1e-3))
    assert pl.general
    ref = _reference(pl)
    design = ref if scheme == "position" else Design("force", 0.0, 0.0, ref.sections, None, "rational")
    w = np.logspace(-1, 3, 41)
    blocks = admittance_from_blocks(pl, pl.modes[0], design, w)
    closed = frequency_data(pl, design, w).T[0]
    num, den = admittance_polys(pl, pl.modes[0], design)
    np.testing.assert_allclose(closed, blocks, rtol=1e-10)
    np.testing.assert_allclose(np.polyval(num, 1j * w) / np.polyval(den, 1j * w), blocks, rtol=1e-9)
    # and it is not the nominal loop
    nominal = frequency_data(plant_of(load_problem(SEED_1E5)), _reference(plant_of(load_problem(SEED_1E5))), w).T[0]
    if scheme == "position":
        assert np.max(np.abs(closed / nominal - 1)) > 1e-3


@pytest.mark.slow
def test_mass_range_is_held_at_its_ends_and_centre(tight):
    """+-5 % of arm mass: the design holds walls 1e2-1e5 N/m on the independent loop at 9.5, 10.5 kg and the law's
    mass."""
    data = tight.problem.model_dump(mode="python")
    data["manipulator"] = {"mass": {"min": 9.5, "max": 10.5}}
    prob = load_problem(data)
    res = synthesize(prob, start=tight.design)
    assert res.status == "verified", res.diagnosis
    walls = np.logspace(2, 5, 301)
    for mass in (9.5, math.sqrt(9.5 * 10.5), 10.5):
        assert np.max(independent_sigma(prob, res.design, walls, plant_mass=mass)) < 0.0, mass
    # the tight design alone does not hold the whole range: the range changed the design
    assert (
        np.max(independent_sigma(prob, tight.design, walls, plant_mass=9.5)) >= 0.0
        or np.max(independent_sigma(prob, tight.design, walls, plant_mass=10.5)) >= 0.0
    )


@pytest.mark.slow
def test_margins_are_the_edges_of_the_held_walls(tight):
    """The recorded arm-mass margins: just inside holds on the independent loop, just outside does not (unless at the
    cap)."""
    m = tight.sampled.margins
    assert m is not None and set(m["changes"]) == {"arm_mass", "base_mass", "base_stiffness"}
    walls = np.logspace(2, 5, 121)
    for key, sign in (("decrease", -1.0), ("increase", 1.0)):
        e = m["changes"]["arm_mass"][key]
        inside = independent_sigma(tight.problem, tight.design, walls, plant_mass=10.0 * (1 + sign * e * 0.98))
        assert np.max(inside) < 0.0
        if e < m["cap"]:
            outside = independent_sigma(
                tight.problem, tight.design, walls, plant_mass=10.0 * (1 + sign * (e + 2 * m["tolerance"]))
            )
            assert np.max(outside) >= -1e-4
    data = tight.to_dict()
    assert data["sampled"]["margins"] == m
