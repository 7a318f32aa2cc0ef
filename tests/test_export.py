"""Export: the discretised blocks are the designed ones, the files are what the schema says.

Tolerances, stated once (``w`` up to a tenth of the Nyquist frequency ``pi/Ts``,
``D`` a block's high-frequency gain):

- Tustin: ``|B(z)/B(jw) - 1| <= 1e-3 + (w Ts)^2 / 8`` (frequency warping is second
  order in ``w Ts``; 1e-3 covers the warp of the low band by a prewarp at the base mode);
  at the prewarp frequency itself ``|B(z)/B(jw) - 1| <= 1e-9``;
  and at the warped frequency ``(w0/tan(w0 Ts/2)) tan(w Ts/2)`` equal to 1e-8 up to 0.9 Nyquist,
  second-order filters included;
- zero-order hold: ``|B(z) - B(jw)| <= w Ts |B(jw) - D| + 1e-9 |B(jw)|`` (the hold acts as
  half a sample of delay on the dynamic part; twice that), and step invariance exactly:
  the sampled step response equals the continuous one at the samples to 1e-9.

Frequencies in rad/s, times in s.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from conftest import RULED_OUT, SEED, SEED_FORCE, assert_close, read_json, run_cli, seed_dict, write_yaml

from synth.commands.run import write_run_set
from synth.controller.file import load_controller, validate_controller
from synth.errors import DesignError
from synth.export import rediscretise, write_exports
from synth.export.runtime import Controller
from synth.model.design import Design
from synth.model.discretise import check_settings, discretise_design, sos_response, sos_state_space
from synth.model.law import discrete_law, force_path
from synth.model.loop import filter_polys, prefilter_polys
from synth.model.plant import plant_of
from synth.problem.spec import load_problem

TS = 1e-3


def _designs():
    """(id, problem path, design factory) of the designs the block tests cover."""
    return [
        ("seed-lag", SEED, lambda pl: Design.from_alpha(pl, 20.0, [(0.001, 0.0278854)])),
        ("seed-hand", SEED, lambda pl: Design.from_alpha(pl, 20.0, [(0.01, 0.1)])),
        # docs/theory.md section 7: two sections at alpha = 20
        (
            "two-sections",
            SEED,
            lambda pl: Design.lag("position", [(1.02, 0.0228), (0.001, 0.31)], kp=200.0, kd=280.0, alpha=20.0),
        ),
        ("no-filter", SEED, lambda pl: Design.from_alpha(pl, 20.0, [])),
        ("force-lag", SEED_FORCE, lambda pl: Design.lag("force", [(0.002, 0.05)])),
    ]


def _second(w, z):
    return (1.0 / w**2, 2.0 * z / w, 1.0)


DESIGNS = _designs()
#: second-order filters: a light notch at the base mode, and a rational Q of order 8 with corners up to 324 rad/s
EXACT_DESIGNS = DESIGNS + [
    (
        "notch",
        SEED,
        lambda pl: Design("position", 200.0, 280.0, ((_second(50.0, 0.05), _second(50.0, 0.7)),), 20.0, "notch"),
    ),
    (
        "rational-8",
        SEED,
        lambda pl: Design(
            "position",
            200.0,
            280.0,
            tuple((_second(10.0 * 3**i, 0.3), _second(12.0 * 3**i, 0.9)) for i in range(4)),
            20.0,
            "rational",
        ),
    ),
]
BLOCKS = ("force_path", "filter", "prefilter")


def _continuous(plant, design, block):
    if block == "force_path":
        return force_path(plant, design)
    if block == "filter":
        return filter_polys(design)
    return prefilter_polys(plant, design)


def _resp(num, den, w):
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def _case(case_id):
    _, path, make = next(d for d in EXACT_DESIGNS if d[0] == case_id)
    problem = load_problem(path)
    plant = plant_of(problem)
    return problem, plant, make(plant)


def _band(ts):
    return np.logspace(-1, math.log10(0.1 * math.pi / ts), 600)


@pytest.mark.parametrize("block", BLOCKS)
@pytest.mark.parametrize("case_id", [d[0] for d in DESIGNS])
def test_tustin_block_matches_continuous_to_a_tenth_of_nyquist(case_id, block):
    _, plant, design = _case(case_id)
    d = discretise_design(plant, design, sample_time=TS, method="tustin")
    blk = getattr(d, block)
    w = _band(TS)
    hc = _resp(*_continuous(plant, design, block), w)
    hd = sos_response(blk.sos, w, TS)
    err = np.abs(hd / hc - 1.0)
    tol = 1e-3 + (w * TS) ** 2 / 8
    worst = int(np.argmax(err / tol))
    assert np.all(err <= tol), (
        f"{block}: |B(z)/B(jw) - 1| = {err[worst]:.3e} > {tol[worst]:.3e} at {w[worst]:.4g} rad/s"
    )


@pytest.mark.parametrize("prewarp", [None, 5.0, 300.0])
@pytest.mark.parametrize("block", BLOCKS)
@pytest.mark.parametrize("case_id", ["seed-lag", "two-sections", "force-lag"])
def test_tustin_block_is_exact_at_the_prewarp_frequency(case_id, block, prewarp):
    _, plant, design = _case(case_id)
    d = discretise_design(plant, design, sample_time=TS, method="tustin", prewarp=prewarp)
    w0 = plant.first_mode if prewarp is None else prewarp
    assert d.prewarp == w0
    hc = _resp(*_continuous(plant, design, block), [w0])
    hd = sos_response(getattr(d, block).sos, [w0], TS)
    assert_close(hd, hc, rtol=1e-9, what=f"{block} at the prewarp frequency {w0:g} rad/s")


# python-control's route to num/den (companion form) is ill-conditioned for the order-8 filter and says so;
# the sections under test do not go through it
_QUIET = pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")


@_QUIET
@pytest.mark.parametrize("block", BLOCKS)
@pytest.mark.parametrize("case_id", [d[0] for d in EXACT_DESIGNS])
def test_tustin_block_is_the_continuous_block_at_the_warped_frequency(case_id, block):
    """Tustin prewarped at ``w0`` maps ``z = exp(j w Ts)`` to ``s = j (w0 / tan(w0 Ts/2)) tan(w Ts/2)``: exact up to
    Nyquist."""
    _, plant, design = _case(case_id)
    d = discretise_design(plant, design, sample_time=TS, method="tustin")
    w = np.logspace(-1, math.log10(0.9 * math.pi / TS), 300)
    warped = d.prewarp / math.tan(d.prewarp * TS / 2) * np.tan(w * TS / 2)
    hc = _resp(*_continuous(plant, design, block), warped)
    assert_close(sos_response(getattr(d, block).sos, w, TS), hc, rtol=1e-8, what=f"{block} at the warped frequencies")


def test_a_wrong_prewarp_is_detected():
    """The exactness test can fail: sections prewarped at 5 rad/s are not exact at the base mode."""
    _, plant, design = _case("seed-lag")
    d = discretise_design(plant, design, sample_time=TS, method="tustin", prewarp=5.0)
    w0 = plant.first_mode
    hc = _resp(*force_path(plant, design), [w0])
    with pytest.raises(AssertionError, match="relative error"):
        assert_close(sos_response(d.force_path.sos, [w0], TS), hc, rtol=1e-9)


@pytest.mark.parametrize("block", BLOCKS)
@pytest.mark.parametrize("case_id", ["seed-lag", "two-sections", "force-lag", "no-filter"])
def test_zoh_block_matches_continuous_within_the_hold_delay(case_id, block):
    _, plant, design = _case(case_id)
    d = discretise_design(plant, design, sample_time=TS, method="zoh")
    assert d.prewarp is None
    num, den = _continuous(plant, design, block)
    w = _band(TS)
    hc = _resp(num, den, w)
    hd = sos_response(getattr(d, block).sos, w, TS)
    high = num[0] / den[0] if len(np.trim_zeros(num, "f")) == len(den) else 0.0
    tol = w * TS * np.abs(hc - high) + 1e-9 * np.abs(hc)
    err = np.abs(hd - hc)
    worst = int(np.argmax(err / tol))
    assert np.all(err <= tol), f"{block}: |B(z) - B(jw)| = {err[worst]:.3e} > {tol[worst]:.3e} at {w[worst]:.4g} rad/s"


@_QUIET
@pytest.mark.parametrize("block", BLOCKS)
@pytest.mark.parametrize("case_id", ["seed-lag", "two-sections", "force-lag", "notch", "rational-8"])
def test_zoh_block_is_step_invariant(case_id, block):
    import scipy.signal as sig

    _, plant, design = _case(case_id)
    d = discretise_design(plant, design, sample_time=TS, method="zoh")
    num, den = _continuous(plant, design, block)
    n = 3000
    t = np.arange(n) * TS
    _, yc = sig.step(sig.lti(num, den), T=t)
    yd = sig.sosfilt(getattr(d, block).sos, np.ones(n))
    assert_close(yd, yc, rtol=0.0, atol=1e-9 * np.max(np.abs(yc)), what=f"{block} step response")


@pytest.mark.parametrize("method", ["tustin", "zoh"])
@pytest.mark.parametrize("case_id", [d[0] for d in DESIGNS])
def test_sections_are_the_law_the_sampled_check_analyses(case_id, method):
    """``DiscreteLaw.sos`` multiplied out is ``DiscreteLaw.num/den`` (python-control's), to rounding."""
    _, plant, design = _case(case_id)
    law = discrete_law(plant, design, sample_time=TS, method=method)
    d = discretise_design(plant, design, sample_time=TS, method=method)
    assert np.array_equal(d.force_path.sos, law.sos)
    assert np.array_equal(d.force_path.num, law.num) and np.array_equal(d.force_path.den, law.den)
    num, den = np.array([1.0]), np.array([1.0])
    for row in law.sos:
        num, den = np.polymul(num, row[:3]), np.polymul(den, row[3:])
    size = law.den.size
    num, den = num[:size], den[:size]  # sections are written in z^-1; trailing zeros beyond the order
    np.testing.assert_array_equal(np.asarray(law.sos)[:, 3], 1.0)
    assert_close(den, law.den, rtol=0.0, atol=1e-12 * np.max(np.abs(law.den)), what="denominator")
    assert_close(
        num,
        np.concatenate([np.zeros(size - law.num.size), law.num]),
        rtol=0.0,
        atol=1e-12 * np.max(np.abs(law.num)),
        what="numerator",
    )


@pytest.mark.parametrize("block", BLOCKS)
def test_state_space_is_the_cascade_the_runtime_runs(block):
    _, plant, design = _case("two-sections")
    blk = getattr(discretise_design(plant, design, sample_time=TS), block)
    A, B, C, D = blk.A, blk.B, blk.C, blk.D
    assert A.shape[0] == sum(2 if (r[2] or r[5]) else 1 for r in blk.sos)
    rng = np.random.default_rng(4)
    u = np.sin(np.arange(400) * 0.05) + 0.1 * rng.standard_normal(400)
    x = np.zeros(A.shape[0])
    ys = []
    for uk in u:
        ys.append((C @ x + D[:, 0] * uk)[0])
        x = A @ x + B[:, 0] * uk
    run = Controller(blk.sos, 0.0, 0.0, sample_time=TS)
    yr = np.array(run.run(list(u), [0.0] * u.size, [0.0] * u.size))
    assert_close(np.array(ys), yr, rtol=1e-10, atol=1e-12 * np.max(np.abs(yr)), what="state space vs sections")
    w = np.array([0.5, 5.0, 50.0, 300.0])
    z = np.exp(1j * w * TS)
    hss = np.array([(C @ np.linalg.solve(zi * np.eye(A.shape[0]) - A, B) + D)[0, 0] for zi in z])
    assert_close(hss, sos_response(blk.sos, w, TS), rtol=1e-8, what="state-space frequency response")


def test_gain_block_and_cascade_of_nothing():
    A, B, C, D = sos_state_space(np.array([[2.5, 0.0, 0.0, 1.0, 0.0, 0.0]]))
    assert A.shape == (0, 0) and B.shape == (0, 1) and C.shape == (1, 0) and D[0, 0] == 2.5
    _, plant, design = _case("no-filter")
    q = discretise_design(plant, design, sample_time=TS).filter
    np.testing.assert_array_equal(q.sos, [[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])


@pytest.mark.parametrize(
    "ts, method, prewarp, pattern",
    [
        (
            1e-3,
            "tustin",
            4000.0,
            r"prewarp frequency 4000 rad/s is not between 0 and the Nyquist "
            r"frequency 3141\.59 rad/s.*give a lower prewarp",
        ),
        (-1e-3, "tustin", None, r"sample time -0\.001 s is not a positive number"),
        (1e-3, "euler", None, r"discretisation method 'euler' is unknown; use tustin or zoh"),
    ],
)
def test_unusable_settings_are_refused(ts, method, prewarp, pattern):
    with pytest.raises(DesignError, match=pattern):
        check_settings(ts, method, prewarp)


def test_default_prewarp_above_nyquist_falls_back_to_plain_tustin_and_an_explicit_one_is_refused():
    _, plant, design = _case("seed-lag")
    # base mode 50 rad/s above half the Nyquist frequency 31.4 rad/s: the one prewarp rule drops it
    assert discretise_design(plant, design, sample_time=0.1).prewarp is None
    with pytest.raises(DesignError, match=r"Nyquist frequency 31\.4159 rad/s of the sample time 0\.1 s"):
        discretise_design(plant, design, sample_time=0.1, prewarp=50.0)


# ---- controller.json: the discrete section and the schema ----------------------------------------


@pytest.fixture(scope="module")
def seed_json(tmp_path_factory, seed_result):
    path = seed_result.to_json(tmp_path_factory.mktemp("seed") / "controller.json")
    return path


def test_written_controller_json_validates_and_has_the_discrete_law(seed_json, seed_result, seed_plant):
    data = read_json(seed_json)
    validate_controller(data)
    disc = data["discrete"]
    rt = seed_result.problem.runtime
    assert (disc["sample_time"], disc["method"], disc["delay_samples"]) == (rt.sample_time, rt.method, rt.delay_samples)
    assert disc["prewarp"] == seed_plant.first_mode
    assert disc["servo"]["velocity"] == "measured"
    law = discrete_law(
        seed_plant,
        seed_result.design,
        sample_time=rt.sample_time,
        delay_samples=rt.delay_samples,
        method=rt.method,
        prewarp=rt.prewarp,
    )
    assert disc["force_path"]["num"] == law.num.tolist() and disc["force_path"]["den"] == law.den.tolist()
    assert disc["force_path"]["sos"] == law.sos.tolist()
    assert (disc["servo"]["kp"], disc["servo"]["kd"]) == (law.kp, law.kd)


def test_infeasible_and_force_results_validate(tmp_path, force_result):
    from synth import synthesize

    bad = synthesize(load_problem(RULED_OUT))
    assert bad.status == "infeasible"
    for i, res in enumerate((bad, force_result)):
        data = read_json(res.to_json(tmp_path / f"c{i}.json"))
        validate_controller(data)
    assert read_json(tmp_path / "c0.json")["discrete"] is None
    assert read_json(tmp_path / "c1.json")["discrete"]["prefilter"]["kind"] == "force_feedforward"


@pytest.mark.parametrize(
    "mutate, pattern",
    [
        (lambda d: d["discrete"]["force_path"]["sos"][0].__setitem__(3, 2.0), r"discrete/force_path/sos/0/3"),
        (lambda d: d["discrete"]["servo"].__setitem__("velocity", "differenced"), r"discrete/servo/velocity"),
        (lambda d: d["discrete"].__setitem__("method", "zoh"), r"discrete/prewarp"),  # a zero-order hold has no prewarp
        (lambda d: d["discrete"].__setitem__("prewarp", -1.0), r"discrete/prewarp"),
        (lambda d: d["discrete"]["filter"].__setitem__("extra", 1), r"discrete/filter: Additional properties"),
        (lambda d: d.__delitem__("schema_version"), r"\(top level\): 'schema_version' is a required property"),
        (lambda d: d.__setitem__("sampled", 3), r"sampled: 3 is not of type"),
    ],
)
def test_schema_rejects_a_malformed_file(seed_json, mutate, pattern):
    data = read_json(seed_json)
    mutate(data)
    with pytest.raises(DesignError, match=pattern):
        validate_controller(data)


def test_design_read_back_gives_identical_blocks(seed_json, seed_result):
    cf = load_controller(seed_json)
    assert cf.design is not None and cf.status == "verified"
    again, notes = rediscretise(cf)
    assert again["discrete"] == read_json(seed_json)["discrete"], (
        "export from the file must reproduce run's numbers exactly"
    )
    assert notes == []


# ---- the command line ---------------------------------------------------------------------------


def test_export_command_writes_every_format(seed_json, tmp_path):
    out = tmp_path / "out"
    code, stdout, stderr = run_cli("export", seed_json, "--out", out, "-v")
    assert code == 0, stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "controller.json",
        "seed_fig3_13_controller.c",
        "seed_fig3_13_controller.h",
        "seed_fig3_13_ros2.yaml",
    ]
    data = read_json(out / "controller.json")
    validate_controller(data)
    for row in data["discrete"]["force_path"]["sos"]:
        assert "[" + ", ".join(f"{v: .17g}" for v in row) + "]" in stdout
    assert stderr == "", (
        "the seed-law ROS 2 file says in its header that the stock "
        "controller does not run it; the run does not repeat it"
    )
    for p in out.iterdir():
        assert f"wrote {p}" in stdout


@pytest.mark.parametrize(
    "args, expect",
    [
        (("--method", "zoh"), {"method": "zoh", "prewarp": None, "sample_time": 1e-3}),
        (("--sample-time", "0.002", "--prewarp", "20"), {"method": "tustin", "prewarp": 20.0, "sample_time": 0.002}),
    ],
)
def test_export_command_settings(seed_json, tmp_path, args, expect):
    code, stdout, stderr = run_cli("export", seed_json, "--format", "json", "--out", tmp_path, "-v", *args)
    assert code == 0, stderr
    data = read_json(tmp_path / "controller.json")
    validate_controller(data)
    assert {k: data["discrete"][k] for k in expect} == expect
    assert "problem.runtime in the written controller.json has these settings" in stderr
    assert {k: data["problem"]["runtime"][k] for k in expect} == expect, "the status is for the settings written"
    assert data["sampled"]["sample_time"] == expect["sample_time"]
    assert [p.name for p in tmp_path.iterdir()] == ["controller.json"]


def test_export_command_errors_are_one_line(seed_json, tmp_path):
    from conftest import assert_one_line_error

    code, out, err = run_cli("export", tmp_path / "missing.json")
    assert code == 2
    assert_one_line_error(err, r"missing\.json: no such file")
    code, out, err = run_cli("export", seed_json, "--prewarp", "1e4", "--out", tmp_path / "x")
    assert code == 2
    assert_one_line_error(err, r"prewarp: 10000 rad/s is not below the Nyquist frequency")
    assert not (tmp_path / "x").exists()
    code, out, err = run_cli("export", seed_json, "--format", "pdf")
    assert code == 2 and "unknown format 'pdf'" in err
    infeasible = tmp_path / "infeasible.json"
    from synth import synthesize

    synthesize(load_problem(RULED_OUT)).to_json(infeasible)
    code, out, err = run_cli("export", infeasible)
    assert code == 2
    assert_one_line_error(err, r"holds no design \(status infeasible\); nothing to export")


def test_run_of_an_unverified_design_writes_no_runtime_file_and_force_stamps_them(tmp_path):
    d = seed_dict()
    d["name"] = "q-one"
    d["servo"] = {"alpha": 20.0}
    d["filter"] = {"structure": "none"}
    d["grid"]["points"] = 200
    d["runtime"] = {"wall_range": [1.0e2, 1.0e3]}  # a short sampled check: this test is about the files
    problem = write_yaml(tmp_path / "q.yaml", d)
    out = tmp_path / "res"
    code, stdout, stderr = run_cli("run", problem, "--out", out)
    assert code == 3, stderr  # without Q the seed loop crosses the negative real axis
    assert sorted(p.name for p in out.iterdir()) == ["controller.json"]
    assert "runtime files not written: the design is not verified; synth export --force" in stderr
    data = read_json(out / "controller.json")
    validate_controller(data)
    assert data["discrete"]["filter"]["sos"] == [[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]]
    assert data["manifest"] == {"files": [], "forced": False}
    code, stdout, stderr = run_cli("export", out / "controller.json")
    assert code == 3 and "no runtime file was written" in stderr and "unverified: continuous criteria" in stderr
    assert sorted(p.name for p in out.iterdir()) == ["controller.json"]
    code, stdout, stderr = run_cli("export", out / "controller.json", "--force")
    assert code == 3, stderr
    names = ["q_one_controller.c", "q_one_controller.h", "q_one_ros2.yaml"]
    assert sorted(p.name for p in out.iterdir()) == ["controller.json", *names]
    for name in names:
        assert f"wrote {out / name}" in stdout
        assert "NOT VERIFIED" in (out / name).read_text(encoding="utf-8")
    forced = read_json(out / "controller.json")
    assert forced["status"] == "unverified" and forced["manifest"]["forced"] is True
    assert forced["manifest"]["stamp"].startswith("NOT VERIFIED (unverified): ")


def test_run_set_of_an_infeasible_result_is_controller_json_alone(tmp_path):
    from synth import synthesize

    lines = write_run_set(synthesize(load_problem(RULED_OUT)), tmp_path)
    assert lines == [f"wrote {tmp_path / 'controller.json'}"]
    assert [p.name for p in tmp_path.iterdir()] == ["controller.json"]


def test_run_set_at_a_slow_sample_time_is_the_certified_plain_tustin_law(seed_result, tmp_path):
    from synth.model.law import runtime_law
    from synth.result import Result
    from synth.verdict import assess

    raw = seed_result.problem.model_dump(mode="json")
    raw["runtime"]["sample_time"] = 0.1  # base mode 50 rad/s above the Nyquist frequency 31.4 rad/s
    problem = load_problem(raw)
    d = seed_result.design
    res = Result(
        problem, d, seed_result.objective, assess(problem, d, certificate=seed_result.certificate), seed_result.bound
    )
    lines = write_run_set(res, tmp_path)
    assert not any("prewarp" in ln for ln in lines), lines
    disc = read_json(tmp_path / "controller.json")["discrete"]
    law = runtime_law(plant_of(problem), d, problem.runtime)
    assert disc["prewarp"] is None and law.prewarp is None
    assert disc["force_path"]["num"] == law.num.tolist() and disc["force_path"]["den"] == law.den.tolist()


def test_write_exports_refuses_unknown_formats_and_missing_discrete(seed_json, tmp_path):
    data = read_json(seed_json)
    with pytest.raises(DesignError, match=r"unknown export format 'pdf'; use json, c, cpp, ros2"):
        write_exports(data, tmp_path, formats=("pdf",))
    empty = copy.deepcopy(data)
    empty["discrete"] = None
    with pytest.raises(DesignError, match=r"has no discrete section"):
        write_exports(empty, tmp_path, formats=("c",))
