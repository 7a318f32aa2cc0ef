"""synth identify: modes, intervals and gamma of a measured base, and the data check (docs/theory.md section 12).

The measurements are made here: simulated hammer tests on known bases (synth.identify.hammer),
written with pyuff and read back as a user's file would be. The stated noise: white noise of
0.02 N on the force and 0.2 % of the peak response on the accelerometer, 4-5 hits, a finite
record, the force window of synth.identify.estimate. Tolerances are the task's: natural
frequencies within 1 %, damping ratios within 20 %, modal masses within 5 %.
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
import yaml

from tests.conftest import PROBLEMS, assert_close, assert_one_line_error, dense_recheck, run_cli, seed_dict

pytest.importorskip("pyuff")
pytest.importorskip("sdypy.EMA")

from synth.errors import ProblemError  # noqa: E402
from synth.identify import identify  # noqa: E402
from synth.identify.convert import base_mode, from_receptance, to_receptance, window_corrected  # noqa: E402
from synth.identify.hammer import HammerTest, simulate, write_frf_uff, write_time_uff  # noqa: E402
from synth.identify.measurement import FrfData  # noqa: E402
from synth.problem.spec import read_yaml

#: (modes (mass kg, damping N s/m, stiffness N/m), record length s, hits)
BASES = {
    "one-mode": ([(40.0, 72.0, 4.0e5)], 16.0, 5),  # 100 rad/s, zeta 0.009
    "two-close-modes": ([(20.0, 48.0, 7.2e4), (30.0, 84.0, 1.47e5)], 16.0, 5),  # 60 and 70 rad/s, zeta 0.02
    "seed-plate": ([(15.0, 300.0, 37500.0)], 4.0, 4),  # 50 rad/s, zeta 0.2
}
MEASURED = PROBLEMS / "measured"


def _truth(modes):
    return [(math.sqrt(k / m), b / (2 * math.sqrt(k * m)), m) for m, b, k in modes]


def _receptance(modes, w):
    s = 1j * np.asarray(w)
    return sum(1.0 / (m * s**2 + b * s + k) for m, b, k in modes)


@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    out = {}
    for name, (modes, duration, hits) in BASES.items():
        path = tmp_path_factory.mktemp(name) / "hammer.uff"
        write_time_uff(path, simulate(modes, HammerTest(duration=duration, hits=hits, seed=7)))
        out[name] = identify(path)
    return out


@pytest.mark.parametrize("name", BASES)
def test_identified_modes_recover_the_truth(identified, name):
    ident = identified[name]
    truth = _truth(BASES[name][0])
    assert len(ident.modes) == len(truth)
    for (w, zeta, m), w_i, z_i, (m_i, _, _) in zip(truth, ident.natural_frequencies, ident.damping_ratios, ident.modes):
        assert abs(w_i / w - 1) < 0.01, f"natural frequency {w_i:.5g} vs {w:.5g} rad/s"
        assert abs(z_i / zeta - 1) < 0.20, f"damping ratio {z_i:.4g} vs {zeta:.4g}"
        assert abs(m_i / m - 1) < 0.05, f"modal mass {m_i:.5g} vs {m:.5g} kg"


@pytest.mark.parametrize("name", BASES)
def test_ranges_contain_the_truth(identified, name):
    ident = identified[name]
    modes = BASES[name][0]
    for (w, zeta, m), (mass, damping, stiffness), r, box in zip(_truth(modes), modes, ident.ranges, ident.box):
        assert r.w[0] <= w <= r.w[1] and r.zeta[0] <= zeta <= r.zeta[1] and r.mass[0] <= m <= r.mass[1]
        assert r.damping()[0] <= damping <= r.damping()[1] and r.stiffness()[0] <= stiffness <= r.stiffness()[1]
        for key, true in (("mass", mass), ("damping", damping), ("stiffness", stiffness)):
            lo, hi = box[key]["min"], box[key]["max"]
            if lo < hi:  # the parameters the box leaves free contain the truth
                assert lo <= true <= hi, f"{key} {true:g} outside [{lo:g}, {hi:g}]"


def test_gamma_covers_the_residual_where_the_coherence_is_good(identified):
    from synth.identify.uncertainty import GAMMA_LEVEL

    for ident in identified.values():
        lines = ident.good[ident.in_band]
        data, fit = ident.data.frf[ident.in_band][lines], ident.fitted[lines]
        level = np.abs(fit) >= GAMMA_LEVEL * np.max(np.abs(fit))
        assert ident.gamma >= 1.0
        assert np.all(np.abs(data[level]) <= ident.gamma * np.abs(fit[level]) * (1 + 1e-12))
        assert ident.gamma > 1.0  # noisy data are never matched exactly: gamma is not a constant 1


def test_synth_identify_is_callable_and_a_package():
    import synth
    from synth.identify.pipeline import identify as core_identify

    a = synth.identify(MEASURED / "hammer.uff")
    b = core_identify(MEASURED / "hammer.uff")
    assert a.modes == b.modes and a.box == b.box and a.gamma == b.gamma


def test_base_mode_is_the_modal_term():
    w = np.geomspace(1.0, 1e3, 200)
    s = 1j * w
    constant, w_n, zeta = 0.05, 60.0, 0.03
    m, b, k = base_mode(constant, w_n, zeta)
    assert_close(1.0 / (m * s**2 + b * s + k), constant / (s**2 + 2 * zeta * w_n * s + w_n**2), rtol=1e-12)


@pytest.mark.parametrize("kind", ["receptance", "mobility", "accelerance"])
def test_mobility_and_accelerance_convert_to_the_same_modes(kind):
    modes = BASES["two-close-modes"][0]
    w = np.arange(1, 400) * 0.5  # equally spaced lines [rad/s]
    g = _receptance(modes, w)
    data = FrfData(w, from_receptance(w, g, kind), kind, None)
    assert_close(to_receptance(w, data.frf, kind), g, rtol=1e-12)
    ident = identify(data, band=(30.0, 120.0))
    for (w_t, z_t, m_t), w_i, z_i, (m_i, _, _) in zip(
        _truth(modes), ident.natural_frequencies, ident.damping_ratios, ident.modes
    ):
        assert abs(w_i / w_t - 1) < 1e-4 and abs(z_i / z_t - 1) < 1e-2 and abs(m_i / m_t - 1) < 1e-2


@pytest.mark.parametrize("rate", [512.0, 5120.0])
def test_a_rate_uff_rounds_is_read_as_the_whole_rate(tmp_path, rate):
    """UFF 58 keeps the sampling interval to six digits: 512 Hz is written 1.95312e-3 s (512.0013 Hz)."""
    from synth.identify.read import read_measurement

    modes = BASES["seed-plate"][0]
    test = HammerTest(rate=rate, duration=1.0, hits=2, seed=1)
    path = write_time_uff(tmp_path / "h.uff", simulate(modes, test))
    assert 1.0 / rate != float(f"{1.0 / rate:.5e}")  # the file does not hold the interval exactly
    data = read_measurement(path)
    assert data.rate == rate
    if rate == 512.0:
        ((w, zeta, _),) = _truth(modes)
        ident = identify(path)
        assert abs(ident.natural_frequencies[0] / w - 1) < 1e-3 and abs(ident.damping_ratios[0] / zeta - 1) < 2e-2


#: two modes on lines 0.149123 Hz apart (40 rad/s, zeta 0.1; 160 rad/s, zeta 0.08)
OFF_GRID = [(20.0, 160.0, 32000.0), (8.0, 204.8, 204800.0)]
OFF_DF = 0.149123


def _lines_from(start: float, n: int = 400):
    w = 2 * math.pi * (start + np.arange(n) * OFF_DF)
    return w, _receptance(OFF_GRID, w)


@pytest.mark.parametrize("spacings", [1, 3, 4, 7])
def test_an_frf_from_a_whole_number_of_spacings_above_zero_is_fitted_on_its_own_lines(spacings):
    """An FFT's lines with the lowest ones left out: sdypy-EMA's own padding counted one line too many from 3, 4 or 7
    spacings (29 % residual, modes 2 % off); on exact data the modes must come out exact."""
    w, g = _lines_from(spacings * OFF_DF)
    ident = identify(FrfData(w, g, "receptance"))
    assert_close(ident.natural_frequencies, [40.0, 160.0], rtol=1e-6)
    assert_close(ident.damping_ratios, [0.1, 0.08], rtol=1e-5)


def test_a_csv_that_rounds_its_lines_is_read_on_their_even_grid(tmp_path):
    """Lines printed to 6 decimals [Hz] are uneven by 7e-6 of a spacing: read as the even grid they were."""
    w, g = _lines_from(3 * OFF_DF)
    path = tmp_path / "frf.csv"
    rows = [f"{wi / (2 * math.pi):.6f},{gi.real!r},{gi.imag!r}" for wi, gi in zip(w.tolist(), g.tolist())]
    path.write_text("frequency [Hz],real [m/N],imag [m/N]\n" + "\n".join(rows) + "\n")
    ident = identify(path)
    assert_close(ident.natural_frequencies, [40.0, 160.0], rtol=1e-5)


def test_lines_that_start_between_two_multiples_of_their_spacing_are_refused(tmp_path):
    """0.5 Hz is 3.35 spacings: no FFT gives such lines, and the fit would read them as other frequencies."""
    w, g = _lines_from(0.5)
    with pytest.raises(ProblemError, match=r"first line at 3\.14159 rad/s, 3\.353 of its line spacings"):
        identify(FrfData(w, g, "receptance"))
    path = tmp_path / "frf.csv"
    rows = [f"{wi / (2 * math.pi)!r},{gi.real!r},{gi.imag!r}" for wi, gi in zip(w.tolist(), g.tolist())]
    path.write_text("frequency [Hz],real [m/N],imag [m/N]\n" + "\n".join(rows) + "\n")
    code, out, err = run_cli("identify", path, "--out", tmp_path / "o")
    assert code == 2 and out == "" and not (tmp_path / "o").exists()
    assert_one_line_error(err, r"frf\.csv: has its first line at .*; give the FRF on the lines an FFT gives")


def test_exponential_window_is_corrected(tmp_path):
    modes = BASES["one-mode"][0]
    path = write_time_uff(tmp_path / "h.uff", simulate(modes, HammerTest(duration=16.0, hits=5, seed=3)))
    ident = identify(path, exponential=0.05)
    ((w, zeta, _),) = _truth(modes)
    decay = ident.data.window_decay
    assert decay / (zeta * w) > 0.2  # the window alone would add more than 20 % to the damping
    assert abs(ident.damping_ratios[0] / zeta - 1) < 0.05
    # the correction is exact for a pole moved by -decay
    p = complex(-zeta * w - decay, w * math.sqrt(1 - zeta**2))
    assert window_corrected(abs(p), -p.real / abs(p), decay) == pytest.approx(zeta, rel=1e-12)


def test_command_writes_the_three_files_and_a_usable_base(tmp_path):
    out = tmp_path / "id"
    code, stdout, err = run_cli("identify", MEASURED / "hammer.uff", "--out", out)
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["base.yaml", "identify.json", "identify.png"]
    body = json.loads((out / "identify.json").read_text())
    for key in ("modes", "base", "fit_relative_residual", "coherence", "versions", "measured", "stabilisation"):
        assert key in body
    assert body["versions"]["pyuff"] and body["versions"]["sdypy-EMA"] and body["versions"]["sdypy-FRF"]
    block = yaml.safe_load((out / "base.yaml").read_text())["base"]
    from synth import load_problem

    problem = load_problem({**seed_dict(), "base": block})
    assert problem.base.ranges is not None and problem.base.uncertainty_factor == body["uncertainty_factor"]
    assert "mode 1" in stdout
    again = tmp_path / "again"
    assert run_cli("identify", MEASURED / "hammer.uff", "--out", again)[0] == 0
    for name in ("base.yaml", "identify.png"):  # deterministic, bit for bit
        assert (out / name).read_bytes() == (again / name).read_bytes()


def test_shipped_identification_is_the_shipped_measurement(tmp_path):
    out = tmp_path / "id"
    assert run_cli("identify", MEASURED / "hammer.uff", "--out", out)[0] == 0
    assert (out / "base.yaml").read_text().split("\n", 1)[1] == (
        MEASURED / "identified" / "base.yaml"
    ).read_text().split("\n", 1)[1]


# ---- bad measurements ------------------------------------------------------------------------


def _csv(path, rows, header="frequency [rad/s],real [m/N],imag [m/N]"):
    path.write_text(header + "\n" + "\n".join(",".join(repr(float(v)) for v in r) for r in rows) + "\n")
    return path


def _frf_rows(w, modes=((15.0, 300.0, 37500.0),)):
    g = _receptance(modes, w)
    return [(wi, gi.real, gi.imag) for wi, gi in zip(w, g)]


def _bad(tmp_path, case):
    w = np.arange(1, 200) * 1.0
    if case == "empty":
        p = tmp_path / "m.uff"
        p.write_text("")
        return p, "is empty"
    if case == "truncated":
        good = write_time_uff(tmp_path / "full.uff", simulate(BASES["seed-plate"][0], HammerTest(duration=2.0, hits=2)))
        p = tmp_path / "m.uff"
        text = good.read_text()
        p.write_text(text[: len(text) * 3 // 4])
        return p, "truncated"
    if case == "non-monotone":
        rows = _frf_rows(w)
        rows[50], rows[51] = rows[51], rows[50]
        return _csv(tmp_path / "m.csv", rows), "not increasing"
    if case == "duplicate":
        rows = _frf_rows(w)
        rows[50] = rows[49]
        return _csv(tmp_path / "m.csv", rows), "duplicate frequency"
    if case == "nan":
        rows = _frf_rows(w)
        rows[20] = (rows[20][0], float("nan"), rows[20][2])
        return _csv(tmp_path / "m.csv", rows), "not a number"
    if case == "wrong-function-type":
        import pyuff

        p = tmp_path / "m.uff"
        pyuff.UFF(str(p)).write_sets(
            [
                pyuff.prepare_58(
                    func_type=2,
                    rsp_node=1,
                    rsp_dir=1,
                    ref_node=1,
                    ref_dir=1,
                    data=np.ones(64),
                    x=np.arange(64.0),
                    id1="auto spectrum",
                    abscissa_spacing=1,
                    abscissa_spec_data_type=18,
                    ordinate_spec_data_type=8,
                    orddenom_spec_data_type=13,
                )
            ],
            mode="add",
        )
        return p, "function type 2, neither an FRF"
    if case == "zero-force":
        d = simulate(BASES["seed-plate"][0], HammerTest(duration=2.0, hits=3))
        d.force[1] = 0.0
        return write_time_uff(tmp_path / "m.uff", d), "force channel of hit 1 is zero"
    if case == "low-coherence":
        d = simulate(BASES["seed-plate"][0], HammerTest(duration=2.0, hits=4))
        rng = np.random.default_rng(1)
        d.response[:] = rng.standard_normal(d.response.shape)  # a response unrelated to the force
        return write_time_uff(tmp_path / "m.uff", d), r"coherence is below 0\.9"
    if case == "no-stable-pole":
        rng = np.random.default_rng(2)
        rows = [(wi, 1e-5 * rng.standard_normal(), 1e-5 * rng.standard_normal()) for wi in w]
        return _csv(tmp_path / "m.csv", rows), "no stable pole"
    if case == "negative-mass":
        rows = [(wi, -re, -im) for wi, re, im in _frf_rows(w)]
        return _csv(tmp_path / "m.csv", rows), "negative modal mass"
    if case == "no-kind":
        return _csv(tmp_path / "m.csv", _frf_rows(w), header="frequency [rad/s],real,imag"), "--kind"
    raise AssertionError(case)


BAD = [
    "empty",
    "truncated",
    "non-monotone",
    "duplicate",
    "nan",
    "wrong-function-type",
    "zero-force",
    "low-coherence",
    "no-stable-pole",
    "negative-mass",
    "no-kind",
]


@pytest.mark.parametrize("case", BAD)
def test_bad_measurement_is_one_line_exit_2_nothing_written(tmp_path, case):
    path, pattern = _bad(tmp_path, case)
    out = tmp_path / "out"
    code, stdout, err = run_cli("identify", path, "--out", out)
    assert code == 2, (case, err)
    assert_one_line_error(err, pattern)
    assert not out.exists() and stdout == ""


@pytest.mark.parametrize(
    "args, pattern",
    [(["--band", "300:10"], "--band"), (["--modes", "0"], "--modes"), (["--exp-window", "2"], "--exp-window")],
)
def test_bad_options_are_exit_2(tmp_path, args, pattern):
    code, _, err = run_cli("identify", MEASURED / "hammer.uff", "--out", tmp_path / "o", *args)
    assert code == 2
    assert_one_line_error(err, pattern)
    assert not (tmp_path / "o").exists()


def test_an_frf_file_with_its_coherence_is_read(tmp_path):
    modes = BASES["seed-plate"][0]
    w = np.arange(1, 300) * 1.0
    path = write_frf_uff(
        tmp_path / "frf.uff",
        w,
        from_receptance(w, _receptance(modes, w), "mobility"),
        "mobility",
        np.full(w.size, 0.99),
    )
    ident = identify(path)
    assert ident.data.kind == "mobility" and ident.data.coherence is not None
    assert abs(ident.modes[0][0] / 15.0 - 1) < 1e-2


# ---- base: {measured: DIR} and the data check -------------------------------------------------


def _measured_problem(tmp_path, folder="identified", **base):
    data = {**seed_dict(), "name": "m", "base": {"measured": folder, **base}}
    data["servo"] = {"alpha": {"min": 5.0, "max": 100.0}}
    if not (tmp_path / "identified").exists():
        shutil.copytree(MEASURED / "identified", tmp_path / "identified")
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_measured_base_loads_ranges_and_gamma_relative_to_the_problem(tmp_path):
    from synth import load_problem

    problem = load_problem(_measured_problem(tmp_path))
    block = yaml.safe_load((tmp_path / "identified" / "base.yaml").read_text())["base"]
    assert problem.base.measured == str((tmp_path / "identified").resolve())
    assert problem.base.uncertainty_factor == block["uncertainty_factor"]
    assert [r.mass.min for r in problem.base.ranges] == [r["mass"]["min"] for r in block["ranges"]]
    assert load_problem(problem.model_dump(mode="json")) == problem  # as controller.json stores it
    assert "measured" not in load_problem(seed_dict()).model_dump(mode="json")["base"]


@pytest.mark.parametrize(
    "base, pattern",
    [
        ({"measured": "nowhere"}, r"base\.measured: 'nowhere' is not a synth identify folder"),
        ({"scenarios": [{"modes": [{"mass": 1, "damping": 1, "stiffness": 1}]}]}, "together with scenarios"),
        ({"uncertainty_factor": 1.0}, r"base\.uncertainty_factor: .* below the measured base"),
    ],
)
def test_measured_base_errors(tmp_path, base, pattern):
    from synth import ProblemError, load_problem

    path = _measured_problem(
        tmp_path, **{k: v for k, v in base.items() if k != "measured"}, **({} if "measured" not in base else {})
    )
    if "measured" in base:
        data = read_yaml(path)
        data["base"]["measured"] = base["measured"]
        path.write_text(yaml.safe_dump(data))
    with pytest.raises(ProblemError, match=pattern):
        load_problem(path)


def _folder_with(tmp_path, receptance_modes, w):
    """An identify folder whose measured FRF is the exact receptance of ``receptance_modes`` (coherence 1)."""
    folder = tmp_path / "identified"
    shutil.copytree(MEASURED / "identified", folder)
    body = json.loads((folder / "identify.json").read_text())
    g = _receptance(receptance_modes, w)
    body["measured"] = {
        "w": list(w),
        "receptance_real": list(g.real),
        "receptance_imag": list(g.imag),
        "coherence": [1.0] * len(w),
        "coherence_threshold": 0.9,
    }
    (folder / "identify.json").write_text(json.dumps(body))
    return folder


#: a design verified on the shipped identified plate (alpha = 5, a lag)
DESIGN = dict(taus=[(0.001, 0.00745566)], kp=50.0, kd=70.0, alpha=5.0)


def test_data_check_ratio_is_the_models_on_the_same_base(tmp_path):
    from synth import load_problem
    from synth.criteria.measured import check_measured
    from synth.model.design import Design
    from synth.model.loop import frequency_data
    from synth.model.plant import plant_of

    w = np.geomspace(5.0, 500.0, 400)
    _folder_with(tmp_path, BASES["seed-plate"][0], w)
    problem = load_problem(_measured_problem(tmp_path))
    design = Design.lag("position", DESIGN["taus"], kp=DESIGN["kp"], kd=DESIGN["kd"], alpha=DESIGN["alpha"])
    check = check_measured(problem, design)
    nominal = load_problem({**seed_dict(), "servo": {"alpha": {"min": 5.0, "max": 100.0}}})
    ratio = frequency_data(plant_of(nominal), design, w).worst_ratio  # gamma = 1, the true plate
    assert check.max_ratio == pytest.approx(float(np.max(ratio)), rel=1e-10)
    assert check.lines == w.size and check.holds


def test_design_failing_the_data_check_is_not_verified(tmp_path):
    from synth import load_problem
    from synth.model.design import Design
    from synth.verdict import assess

    w = np.geomspace(5.0, 500.0, 800)
    _folder_with(tmp_path, [(15.0, 60.0, 37500.0)], w)  # the base is five times less damped than identified
    problem = load_problem(_measured_problem(tmp_path))
    design = Design.lag("position", DESIGN["taus"], kp=DESIGN["kp"], kd=DESIGN["kd"], alpha=DESIGN["alpha"])
    verdict = assess(problem, design)
    assert verdict.continuous  # the certificate on the identified box holds
    assert verdict.status == "unverified"
    line = next(d for d in verdict.diagnosis if d.startswith("data check:"))
    ratio, at = (float(x) for x in __import__("re").search(r"is ([0-9.e+]+) >= 1 at ([0-9.e+]+) rad/s", line).groups())
    assert ratio > 1.0 and 40.0 < at < 60.0
    assert "data check" in verdict.report()
    known = load_problem(
        {**yaml.safe_load((tmp_path / "p.yaml").read_text()), "robustness": {"phase": "known"}}, base_dir=tmp_path
    )
    assert assess(known, design).data_check.ratio_required is False


@pytest.mark.slow
def test_design_from_identified_base_holds_on_the_true_base(tmp_path):
    """The shipped example: the design from the identified plate, re-checked on the true plate."""
    from synth import load_problem, synthesize

    problem = load_problem(MEASURED / "plate.yaml")
    result = synthesize(problem)
    assert result.status == "verified", result.diagnosis
    assert result.verdict.data_check is not None and result.verdict.data_check.holds
    true = load_problem(
        {**seed_dict(), "servo": {"alpha": {"min": 5.0, "max": 100.0}}}
    )  # the plate the hammer test was made on
    check = dense_recheck(true, result.design)  # independent of the certificate code
    assert check["max_ratio"] < 1.0


def test_identify_json_output(tmp_path):
    code, stdout, err = run_cli("identify", MEASURED / "hammer.uff", "--out", tmp_path / "o", "--json")
    assert code == 0 and err == ""
    obj = json.loads(stdout)
    assert obj["command"] == "identify" and obj["schema_version"]
    assert len(obj["modes"]) == 1 and obj["base"]["uncertainty_factor"] >= 1.0
    assert sorted(p.rsplit("/", 1)[-1] for p in obj["files"]) == ["base.yaml", "identify.json", "identify.png"]


def test_missing_extra_is_one_line_exit_2(tmp_path, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pyuff", None)  # as if pyuff were not installed
    code, _, err = run_cli("identify", MEASURED / "hammer.uff", "--out", tmp_path / "o")
    assert code == 2
    assert_one_line_error(err, r"pyuff is not installed.*synth-impedance\[identify\]")
    assert not (tmp_path / "o").exists()


def test_csv_time_histories_and_csv_frf_in_hz(tmp_path):
    modes = BASES["seed-plate"][0]
    d = simulate(modes, HammerTest(duration=4.0, hits=3, seed=5))
    t = np.arange(d.force.shape[1]) / d.rate
    cols = [t] + [c for pair in zip(d.force, d.response) for c in pair]
    header = "time [s]," + ",".join("force [N],response [m/s^2]" for _ in range(3))
    path = tmp_path / "hits.csv"
    path.write_text(header + "\n" + "\n".join(",".join(repr(float(v)) for v in row) for row in zip(*cols)) + "\n")
    ident = identify(path)
    assert ident.data.hits == 3 and abs(ident.modes[0][0] / 15.0 - 1) < 0.05
    w = np.arange(1, 300) * 1.0
    g = _receptance(modes, w)
    rows = [(wi / (2 * math.pi), gi.real, gi.imag) for wi, gi in zip(w, g)]
    frf = identify(_csv(tmp_path / "frf.csv", rows, header="frequency [Hz],real [m/N],imag [m/N]"))
    assert_close(frf.data.w, w, rtol=1e-12)
    assert abs(frf.natural_frequencies[0] / 50.0 - 1) < 1e-4 and abs(frf.modes[0][0] / 15.0 - 1) < 1e-3
