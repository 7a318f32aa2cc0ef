"""``synth verify``: the full certificate of a controller, rebuilt from controller.json.

It must accept the optimised seed design, reject designs that violate (3.55)
only between the points of their design grid or only beyond ``w_max``, report
the unstable wall band of the seed example without Q, and reject a malformed
controller file with one line and exit status 2.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import HAND_ALPHA, HAND_TAUS, RULED_OUT, assert_one_line_error, read_json, run_cli, seed_dict

from synth import analyze, load_problem
from synth.model.design import Design
from synth.model.loop import admittance_polys, ratio
from synth.model.plant import plant_of
from synth.problem.spec import read_yaml
from synth.verify import assess, design_from_controller, verify


@pytest.fixture(scope="module")
def optimised_json(seed_result, tmp_path_factory):
    path = tmp_path_factory.mktemp("optimised") / "controller.json"
    seed_result.to_json(path)
    return path


def controller_of(problem, design, path):
    """controller.json of any design (written by the same code as ``synth run``)."""
    analyze(problem, design).to_json(path)
    return path


# ---- acceptance ---------------------------------------------------------------------------


def test_accepts_the_optimised_design(optimised_json, seed_result):
    code, out, err = run_cli("verify", optimised_json)
    assert code == 0, out + err
    # the status names what was proven: the seed example sets no wall range, so its sampled loop (holding up to
    # 2.5e4 N/m) must hold the default, every wall up to its experiment's 1e3 N/m
    assert re_line(out, "status") == (
        "verified: continuous criteria (stability, no crossing, (3.55), "
        "realisable blocks); sampled loop at 1 ms holds walls 1e2-2.5e4 N/m "
        "(required 1e2-1e3 N/m, up to experiment.wall_stiffness by default: held)"
    )
    v = verify(optimised_json)
    assert v.holds and v.continuous and v.certificate.holds
    assert v.certificate.realisable and all(b.stable for b in v.certificate.blocks)
    assert {b.name for b in v.certificate.blocks} == {"Q", "Q^-1", "G_f", "H"}
    # the design rebuilt from the file is the one synthesised
    d0, d1 = seed_result.design, v.design
    assert (d1.kp, d1.kd, d1.alpha) == pytest.approx((d0.kp, d0.kd, d0.alpha), rel=1e-15)
    assert np.allclose(np.array(d1.sections, dtype=float), np.array(d0.sections, dtype=float), rtol=1e-15)
    # synth run's status comes from the same assessment
    assert seed_result.status == v.status
    assert seed_result.to_dict()["sampled"]["stable_wall_range"] == v.sampled.to_dict()["stable_wall_range"]
    # the plain statement says what was proven, for all w
    text = "\n".join(v.statement())
    assert "never crosses the negative real axis" in text and "(3.55) holds for every w > 0" in text
    assert "sampled loop" in text


def re_line(out: str, key: str) -> str:
    for line in out.splitlines():
        if line.startswith(key + " "):
            return line[len(key) :].strip()
    raise AssertionError(f"no line {key!r} in {out!r}")


# ---- the seed example without Q: the unstable wall band ---------------------------------------


def test_reports_the_unstable_band_without_q(seed_problem, seed_plant, tmp_path):
    design = Design.from_alpha(seed_plant, 20.0, [])
    path = controller_of(seed_problem, design, tmp_path / "controller.json")
    code, out, err = run_cli("verify", path)
    assert code == 3, out + err
    assert re_line(out, "status").startswith(
        "unverified: continuous criteria (stability, no crossing, (3.55), "
        "realisable blocks) NOT proven; sampled loop at 1 ms"
    )
    v = verify(path)
    (walls,) = [sc.unstable_walls for sc in v.certificate.scenarios]
    assert len(walls) == 1
    lo, hi = walls[0]
    assert lo == pytest.approx(368.0, rel=3e-3) and hi == pytest.approx(4860.0, rel=3e-3)
    assert "unstable for walls [367.6, 4858] N/m" in out
    # the band is where D + k_e N has right-half-plane roots: just inside and just outside it
    num, den = admittance_polys(seed_plant, seed_plant.modes[0], design)
    rhp = lambda k: float(np.max(np.roots(np.polyadd(den, k * num)).real))  # noqa: E731
    assert rhp(0.99 * lo) < 0 < rhp(1.01 * lo) and rhp(0.99 * hi) > 0 > rhp(1.01 * hi)
    assert rhp(1e3) == pytest.approx(2.7, abs=0.05)  # docs/theory.md section 6
    assert any(line.startswith("no-crossing") for line in v.diagnosis)


# ---- (3.55) violated only where the design grid does not look -------------------------------


def _problem_with_grid(**grid):
    d = seed_dict()
    d["grid"].update(grid)
    return load_problem(d)


def test_rejects_violation_between_grid_points():
    problem = _problem_with_grid(points=10)
    plant = plant_of(problem)
    hand = Design.from_alpha(plant, HAND_ALPHA, HAND_TAUS)
    g = problem.grid
    grid = np.logspace(math.log10(g.w_min), math.log10(g.w_max), g.points)
    on_grid = ratio(plant, hand, grid)
    assert np.all(on_grid < 1.0), on_grid  # the design passes on its own grid ...
    v = assess(problem, hand)
    assert v.status == "unverified"  # ... but not over all w
    r = v.certificate.ratio
    assert r.max_ratio > 1.0
    i = np.searchsorted(grid, r.at_frequency)
    assert grid[i - 1] < r.at_frequency < grid[i]
    bad = [line for line in v.diagnosis if line.startswith("(3.55)")]
    assert bad and all(grid[i - 1] < lo <= hi < grid[i] for lo, hi in r.violations)
    assert ratio(plant, hand, np.array([r.at_frequency]))[0] == pytest.approx(r.max_ratio, rel=1e-9)


def test_rejects_violation_beyond_w_max():
    problem = _problem_with_grid(w_max=40.0)
    plant = plant_of(problem)
    hand = Design.from_alpha(plant, HAND_ALPHA, HAND_TAUS)
    dense = np.logspace(math.log10(problem.grid.w_min), math.log10(problem.grid.w_max), 40_000)
    assert np.max(ratio(plant, hand, dense)) < 1.0  # fine everywhere up to w_max
    v = assess(problem, hand)
    assert v.status == "unverified"
    assert v.certificate.ratio.at_frequency > problem.grid.w_max
    assert v.certificate.ratio.max_ratio == pytest.approx(1.007, abs=1e-3)  # docs/theory.md section 6
    assert all(lo > problem.grid.w_max for lo, _ in v.certificate.ratio.violations)


# ---- realisability of the blocks -----------------------------------------------------------------


@pytest.mark.parametrize(
    "num, den, block",
    [([0.001, 1.0], [-0.03, 1.0], "Q"), ([-0.001, 1.0], [0.03, 1.0], "Q^-1")],
    ids=["unstable-Q", "non-minimum-phase-Q"],
)
def test_rejects_unrealisable_filter(optimised_json, num, den, block):
    data = read_json(optimised_json)
    data["filter"] = {"structure": "rational", "num": num, "den": den, "sections": [{"num": num, "den": den}]}
    data["prefilter"] = None  # derived from the design
    v = verify(data)
    assert v.status == "unverified"
    (chk,) = [b for b in v.certificate.blocks if b.name == block]
    assert not chk.stable and chk.max_pole_real > 0
    assert any(line.startswith(f"realisability: block {block} ") for line in v.diagnosis)


# ---- malformed controller files: one line, exit 2 --------------------------------------------------


def _mutations():
    def kp_text(d):
        d["servo"]["kp"] = "stiff"

    def kp_negative(d):
        d["servo"]["kp"] = -200.0

    def no_servo(d):
        d["servo"] = None

    def sections_disagree(d):
        d["filter"]["sections"][0]["tau2"] = 0.05

    def unknown_section(d):
        d["filter"]["sections"][0] = {"type": "wavelet", "scale": 1.0}

    def tampered_kp(d):
        d["servo"]["kp"] = 250.0

    def no_problem(d):
        del d["problem"]

    def bad_problem(d):
        d["problem"]["manipulator"]["mass"] = 0.0

    def no_filter(d):
        d["filter"] = None

    return [
        ("kp-not-number", kp_text, r"servo\.kp must be a finite number \(got 'stiff'\)"),
        ("kp-negative", kp_negative, r"servo\.kp must be positive"),
        ("servo-missing", no_servo, r"servo must be an object with kp"),
        ("sections-vs-polynomials", sections_disagree, r"filter\.sections do not multiply to filter\.num/filter\.den"),
        ("unknown-section", unknown_section, r"filter\.sections\[0\] has unknown type 'wavelet'"),
        ("prefilter-mismatch", tampered_kp, r"prefilter is not the block the servo and filter give"),
        ("problem-missing", no_problem, r"key 'problem' is missing"),
        ("problem-invalid", bad_problem, r"manipulator\.mass: .*greater than 0"),
        ("filter-missing", no_filter, r"filter must be an object"),
    ]


@pytest.mark.parametrize("case", _mutations(), ids=lambda c: c[0])
def test_malformed_controller_is_one_line_exit_2(optimised_json, tmp_path, case):
    _, mutate, pattern = case
    data = read_json(optimised_json)
    mutate(data)
    path = tmp_path / "controller.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    code, out, err = run_cli("verify", path)
    assert code == 2, out + err
    assert out == ""
    assert_one_line_error(err, pattern)


def test_not_json_is_one_line_exit_2(tmp_path):
    path = tmp_path / "controller.json"
    path.write_text('{"status": "verified",', encoding="utf-8")
    code, _, err = run_cli("verify", path)
    assert code == 2
    assert_one_line_error(err, r"is not valid JSON \(line 1, column \d+\)")
    code, _, err = run_cli("verify", tmp_path / "missing.json")
    assert code == 2
    assert_one_line_error(err, r"no such file")


def test_infeasible_controller_has_nothing_to_verify(tmp_path):
    code, _, _ = run_cli("run", RULED_OUT, "--out", tmp_path)
    assert code == 3
    code, out, err = run_cli("verify", tmp_path / "controller.json")
    assert code == 3 and out == ""
    assert "holds no design (status infeasible" in err


def test_problem_override_changes_what_is_checked(optimised_json, tmp_path):
    """--problem replaces the stored problem: here one whose sampled loop must hold walls to 1e6 N/m (the design
    holds 2.5e4)."""
    import yaml

    d = read_json(optimised_json)["problem"]
    d["runtime"].update(wall_stiffness=[1.0e2, 1.0e6])
    path = tmp_path / "coarse.yaml"
    path.write_text(yaml.safe_dump(d), encoding="utf-8")
    code, out, err = run_cli("verify", optimised_json, "--problem", path)
    assert code == 3, out + err
    assert "diagnosis: sampled loop: unstable against walls" in out
    assert "claims status 'verified' but verification finds 'unverified'" in out


def test_design_rebuilt_from_notch_sections(seed_problem):
    """Sections of other structures are rebuilt from their parameters and checked against num/den."""
    w, zn, zd = 50.0, 0.1, 0.7
    sec = ((1 / w**2, 2 * zn / w, 1.0), (1 / w**2, 2 * zd / w, 1.0))
    data = {
        "servo": {"alpha": 20.0, "kp": 200.0, "kd": 280.0},
        "filter": {
            "structure": "notch",
            "num": list(sec[0]),
            "den": list(sec[1]),
            "sections": [{"type": "notch", "w": w, "zeta_num": zn, "zeta_den": zd}],
        },
    }
    d = design_from_controller(data, seed_problem)
    assert np.allclose(np.array(d.sections), np.array((sec,)), rtol=1e-15)
    data["filter"]["sections"][0]["zeta_den"] = 0.6
    from synth.errors import DesignError

    with pytest.raises(DesignError, match=r"do not multiply"):
        design_from_controller(data, seed_problem)


# ---- the one writer and the one reader of controller.json: round trip and refusal ----------------


def _second(w, z):
    return (1.0 / w**2, 2.0 * z / w, 1.0)


def _problem_of(scheme, structure, **filt):
    from conftest import SEED_FORCE

    d = seed_dict() if scheme == "position" else read_yaml(SEED_FORCE)
    d["filter"] = {"structure": structure, **filt}
    d["grid"]["points"] = 200
    d["runtime"] = {"wall_range": [1.0e2, 1.0e3]}  # a short sampled check: this test is about the file
    return load_problem(d)


#: (structure, filter options, sections by their parameters as the file writes them); the polynomials below are written
#: from docs/theory.md's factors
_FILTERS = {
    "lag": (
        {"sections": 2},
        [{"type": "first_order", "tau1": 0.01, "tau2": 0.1}, {"type": "first_order", "tau1": 0.002, "tau2": 0.004}],
        (((0.01, 1.0), (0.1, 1.0)), ((0.002, 1.0), (0.004, 1.0))),
    ),
    "lead_lag": ({}, [{"type": "first_order", "tau1": 0.05, "tau2": 0.01}], (((0.05, 1.0), (0.01, 1.0)),)),
    "notch": (
        {},
        [{"type": "notch", "w": 40.0, "zeta_num": 0.05, "zeta_den": 0.5}],
        ((_second(40.0, 0.05), _second(40.0, 0.5)),),
    ),
    "rational": (
        {"order": 3},
        [
            {"type": "second_order", "w_num": 30.0, "zeta_num": 0.3, "w_den": 60.0, "zeta_den": 0.7},
            {"type": "first_order", "tau1": 0.01, "tau2": 0.1},
        ],
        ((_second(30.0, 0.3), _second(60.0, 0.7)), ((0.01, 1.0), (0.1, 1.0))),
    ),
    "none": ({}, [], ()),
}


def _design_of(problem, structure):
    _, written, sections = _FILTERS[structure]
    params = {"sections": written} if written else {}
    if problem.scheme == "force":
        return Design("force", 0.0, 0.0, sections, None, structure, params=params)
    return Design("position", 200.0, 280.0, sections, 20.0, structure, params=params)


@pytest.mark.parametrize("scheme", ["position", "force"])
@pytest.mark.parametrize("structure", sorted(_FILTERS))
def test_written_file_reads_back_as_the_same_problem_and_design(tmp_path, scheme, structure):
    from synth import load_controller
    from synth.controller.file import load_controller as read_file

    problem = _problem_of(scheme, structure, **_FILTERS[structure][0])
    design = _design_of(problem, structure)
    path = analyze(problem, design).to_json(tmp_path / "controller.json")
    cf = load_controller(path)
    assert cf.problem == problem and cf.stored_problem == problem
    assert cf.design == design  # scheme, gains, alpha, structure and every section polynomial, exactly
    assert cf.design.params == design.params
    assert cf.path == path and cf.claimed_status == read_json(path)["status"]
    # the content reads the same as the file, and the file read back writes the same file
    again = read_file(read_json(path))
    assert (again.problem, again.design) == (cf.problem, cf.design)
    assert analyze(cf.problem, cf.design).to_dict() == read_json(path)


def test_a_synthesised_notch_reads_back_to_rounding(seed_problem, tmp_path):
    """Sections made by the optimiser's parametrisation (exp of logs) read back from their parameters to rounding,
    and verify finds the file whole."""
    from synth.controller.file import load_controller as read_file
    from synth.model.filters import FilterStructure

    problem = _problem_of("position", "notch", sections=2)
    filt = FilterStructure(problem.filter)
    x = np.log([40.0, 0.05, 0.5, 120.0, 0.2, 0.9])
    design = Design(
        "position", 200.0, 280.0, filt.numeric_sections(x), 20.0, "notch", params={"sections": filt.describe(x)}
    )
    path = analyze(problem, design).to_json(tmp_path / "controller.json")
    back = read_file(path).design
    assert back.params == design.params
    assert np.allclose(np.array(back.sections), np.array(design.sections), rtol=1e-14, atol=0.0)
    assert not [line for line in verify(path).diagnosis if line.startswith(("discrete", "servo"))]


def _edits():
    return [
        (
            "section-parameter",
            lambda d: d["filter"]["sections"][0].__setitem__("tau2", 0.05),
            r"filter\.sections do not multiply to filter\.num/filter\.den",
        ),
        (
            "gain",
            lambda d: d["servo"].__setitem__("kp", 250.0),
            r"prefilter is not the block the servo and filter give",
        ),
        (
            "schema-version",
            lambda d: d.__setitem__("schema_version", "2.0"),
            r"schema_version '2\.0' is not one this synth reads",
        ),
        (
            "schema",
            lambda d: d["discrete"].__setitem__("method", "euler"),
            r"controller\.json discrete/method: 'euler' is not one of",
        ),
        (
            "limits",
            lambda d: d["filter"]["sections"].extend([{"tau1": 1.0, "tau2": 2.0}] * 40),
            r"filter\.sections has 41 sections, more than",
        ),
    ]


@pytest.mark.parametrize("edit", _edits(), ids=lambda e: e[0])
def test_an_edited_file_is_refused_by_every_entry_with_one_line(optimised_json, tmp_path, edit):
    """The library's loader, verify's reader, the runtime and export all read through the one reader: the same
    one-line refusal."""
    from synth import load_controller
    from synth.errors import DesignError
    from synth.export import reassess
    from synth.export.runtime import Controller
    from synth.verify import read_controller

    _, mutate, pattern = edit
    data = read_json(optimised_json)
    mutate(data)
    path = tmp_path / "controller.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    messages = set()
    for read in (load_controller, read_controller, Controller.from_json, reassess, verify):
        with pytest.raises(DesignError, match=pattern) as exc:
            read(path)
        messages.add(str(exc.value))
    (message,) = messages
    assert "\n" not in message
    code, out, err = run_cli("verify", path)
    assert code == 2 and out == ""
    assert_one_line_error(err, pattern)


@pytest.mark.parametrize(
    "phase, environment, criterion",
    [
        ("unknown", "rigid", r"^\(3\.55\), base phase unknown$"),
        (
            "known",
            "rigid",
            r"^no crossing of the negative real axis, base phase known \(\(3\.55\) reported, not required\)$",
        ),
        (
            "unknown",
            "passive",
            r"^\(3\.55\), base phase unknown; passivity Im T\(jw\) <= 0 for all w > 0, environment passive$",
        ),
    ],
)
def test_robustness_criterion_states_the_criterion_the_status_needs(tmp_path, phase, environment, criterion):
    """``robustness.criterion`` names what the status was decided on; (3.55) alone decides only with the base phase
    unknown."""
    import re

    d = seed_dict()
    d["robustness"] = {"phase": phase, "environment": environment}
    d["grid"]["points"] = 200
    d["runtime"] = {"wall_range": [1.0e2, 1.0e3]}
    problem = load_problem(d)
    plant = plant_of(problem)
    # a design with (3.55) violated but no crossing: verified exactly when (3.55) is not required
    hand = Design.from_alpha(plant, HAND_ALPHA, ((0.01, 0.03),))
    res = analyze(problem, hand)
    data = res.to_dict()
    assert re.match(criterion, data["robustness"]["criterion"]), data["robustness"]["criterion"]
    cert = res.certificate
    assert not cert.ratio.holds and cert.no_crossing  # the premise: only (3.55) fails
    needs_355 = phase == "unknown"
    expected = (
        cert.stable
        and cert.no_crossing
        and cert.realisable
        and (cert.ratio.holds or not needs_355)
        and (cert.passive or environment != "passive")
    )
    assert (data["status"] == "verified") == expected


def test_a_result_holds_the_verdict_it_was_given(seed_problem, seed_plant, tmp_path):
    """A Result decides nothing: its status, diagnosis and sampled loop are its verdict's, and it refuses a verdict
    of another design."""
    import dataclasses

    from synth.criteria.bounds import no_filter_bound
    from synth.result import Result

    hand = Design.from_alpha(seed_plant, HAND_ALPHA, HAND_TAUS)
    v = assess(seed_problem, hand)
    bound = no_filter_bound(seed_problem, seed_plant)
    r = Result(seed_problem, hand, 1.0, v, bound)
    assert (r.status, r.diagnosis, r.certificate, r.sampled) == (v.status, v.diagnosis, v.certificate, v.sampled)
    before = dataclasses.astuple(r)
    written = read_json(r.to_json(tmp_path / "controller.json"))
    assert dataclasses.astuple(r) == before  # writing the file changes nothing in the result
    assert written["status"] == v.status and written["sampled"] == v.sampled.to_dict()
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.verdict = None  # type: ignore[misc]
    with pytest.raises(ValueError, match="not of this design"):
        Result(seed_problem, Design.from_alpha(seed_plant, 10.0, HAND_TAUS), 1.0, v, bound)
    assert Result.infeasible(seed_problem, bound).status == "infeasible"


def _lossy_second_order_design(problem):
    """A rational design at an optimiser point whose second-order section does not come back to the bit from its
    (w, zeta)."""
    from synth.problem.section_kinds import SecondOrder
    from synth.synthesis.layout import design_from_x, layout_of

    plant = plant_of(problem)
    layout = layout_of(problem, plant)
    lb, ub = layout.bounds()
    rng = np.random.default_rng(3)
    for _ in range(200):
        design = design_from_x(problem, plant, layout, lb + rng.random(lb.size) * (ub - lb))
        sec = design.params["sections"][0]
        values = [sec[k] for k in SecondOrder.keys]
        if sec["type"] == "second_order" and SecondOrder.natural(values)[0] != tuple(map(float, design.sections[0][0])):
            return design
    raise AssertionError("no lossy point found")


def test_a_second_order_section_reads_back_as_the_design_whose_discrete_section_the_file_holds(tmp_path):
    """(w, zeta) alone rebuild 1/w^2 and 2 zeta/w to within a bit; the coefficients written beside them make the
    round trip exact, so verify recomputes the file's own discrete section."""
    data = seed_dict()
    data["filter"] = {"structure": "rational", "order": 2}
    problem = load_problem(data)
    design = _lossy_second_order_design(problem)
    result = analyze(problem, design)
    path = result.to_json(tmp_path / "controller.json")
    written = read_json(path)
    assert "num" in written["filter"]["sections"][0] and "den" in written["filter"]["sections"][0]
    back = design_from_controller(written, problem)
    assert back.sections == design.sections
    v = verify(path)
    assert v.status == result.status
    assert not any("not the design" in d for d in v.diagnosis)


def test_a_section_whose_coefficients_disagree_with_its_values_is_refused(tmp_path):
    data = seed_dict()
    data["filter"] = {"structure": "rational", "order": 2}
    problem = load_problem(data)
    written = json.loads(json.dumps(analyze(problem, _lossy_second_order_design(problem)).to_dict()))
    written["filter"]["sections"][0]["num"][1] *= 1.01
    with pytest.raises(
        Exception, match=r"filter\.sections\[0\]\.num/den are not the section its second_order values give"
    ):
        design_from_controller(written, problem)
