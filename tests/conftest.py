"""Shared helpers of the test suite.

- ``assert_close``: element-wise closeness with stated ``rtol``/``atol`` that reports
  the worst entry (works for complex frequency responses).
- A reference model written directly from docs/theory.md sections 1-2 with plain NumPy
  complex arithmetic, independent of ``synth.model.loop``: the closed form ``(c, delta, T)``
  and the block-diagram solution of the loop equations.
- A brute-force ``d(c)`` (docs/theory.md section 4) by sampling the bad set.
- ``dense_recheck``: the re-check of a design on a grid denser than the problem's,
  by routes independent of the certificate.
- ``run_cli``: ``synth.cli.main`` in-process, returning (exit status, stdout, stderr).
- ``--runslow``: the tests marked ``slow`` (whole syntheses, simulations, the seed's figures)
  are skipped unless it is given; ``.ci/run`` runs both sets.

Frequencies are in rad/s throughout; arrays are shaped (scenario, frequency).
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]

# A command prints each note once per user (synth.commands.output.note); the suite remembers its own, never in $HOME.
os.environ["SYNTH_STATE_DIR"] = tempfile.mkdtemp(prefix="synth-test-state-")
PROBLEMS = ROOT / "problems"
SEED = PROBLEMS / "seed-fig3-13.yaml"
SEED_FORCE = PROBLEMS / "seed-force.yaml"
RULED_OUT = PROBLEMS / "ruled-out-light-mode.yaml"

#: the seed's hand design (alpha = 20, Q = (0.01 s + 1)/(0.1 s + 1))
HAND_ALPHA = 20.0
HAND_TAUS = ((0.01, 0.1),)


# ---- the slow set -------------------------------------------------------------------------------


def pytest_addoption(parser):
    parser.addoption(
        "--runslow",
        action="store_true",
        default=False,
        help="also run the tests marked slow (about 20 minutes more on a 2-core machine)",
    )


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow"):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


# ---- assertions -------------------------------------------------------------------------------


def assert_close(actual, desired, *, rtol: float, atol: float = 0.0, what: str = "") -> None:
    """Assert ``|actual - desired| <= atol + rtol |desired|`` element-wise (complex allowed).

    The failure message names the worst entry and its relative error.
    """
    a = np.asarray(actual)
    d = np.asarray(desired)
    a, d = np.broadcast_arrays(a, d)
    err = np.abs(a - d)
    tol = atol + rtol * np.abs(d)
    bad = ~(err <= tol)
    if bad.any():
        excess = np.where(bad, err - tol, -np.inf)
        i = np.unravel_index(int(np.argmax(excess)), a.shape) if a.ndim else ()
        rel = err[i] / max(float(np.abs(d[i])), np.finfo(float).tiny)
        raise AssertionError(
            f"{what or 'values'} differ at {int(bad.sum())} of {a.size} entries (rtol={rtol:g}, atol={atol:g}); "
            f"worst at index {i}: actual {a[i]!r}, desired {d[i]!r}, relative error {rel:.3e}"
        )


def assert_one_line_error(err: str, *patterns: str) -> str:
    """Assert ``err`` is one line starting ``synth: error:``, without a traceback, matching every regex."""
    import re

    text = err.strip("\n")
    assert text, "nothing on stderr"
    assert "\n" not in text, f"message is not one line: {err!r}"
    assert "Traceback" not in text, err
    assert text.startswith("synth: error: "), err
    for pat in patterns:
        assert re.search(pat, text), f"{pat!r} not in {text!r}"
    return text


# ---- problems ---------------------------------------------------------------------------------


def seed_dict() -> dict:
    """The shipped seed problem as a plain dictionary (a fresh copy)."""
    from synth.problem.spec import read_yaml

    return copy.deepcopy(read_yaml(SEED))


def write_yaml(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


# ---- reference model (docs/theory.md sections 1-2, plain NumPy) -----------------------------------


@dataclass(frozen=True)
class RefPlant:
    """Plant numbers: ``scenarios`` is a list of lists of (mass, damping, stiffness)."""

    scheme: str
    m: float
    md: float
    bd: float
    kd: float
    scenarios: tuple
    gamma: float = 1.0

    @staticmethod
    def of(problem) -> "RefPlant":
        scen = tuple(tuple((mo.mass, mo.damping, mo.stiffness) for mo in sc.modes) for sc in problem.base.scenarios)
        d = problem.desired
        return RefPlant(
            problem.scheme,
            problem.manipulator.mass,
            d.mass,
            d.damping,
            d.stiffness,
            scen,
            problem.base.uncertainty_factor,
        )


def ref_q(sections, s):
    """``Q(s)`` of a cascade of (num, den) sections in descending powers of s."""
    q = np.ones_like(s)
    for num, den in sections:
        q = q * np.polyval(np.asarray(num, float), s) / np.polyval(np.asarray(den, float), s)
    return q


def ref_gb(modes, s):
    """``G_b(s) = sum 1/(m_i s^2 + b_i s + k_i)``."""
    return sum(1.0 / (mb * s**2 + bb * s + kb) for mb, bb, kb in modes)


def ref_closed_form(p: RefPlant, modes, design, w):
    """``(c, delta, T)`` of docs/theory.md section 2 (eq. 3.59) at ``s = j w`` for one scenario."""
    s = 1j * np.asarray(w, dtype=float)
    k = p.bd * s + p.kd
    zd = p.md * s**2 + k
    a = zd / (p.m * s**2)  # A = 1/(m s^2 G_d), eq. 3.49
    q = ref_q(design.sections, s)
    gb = ref_gb(modes, s)
    c = a * q
    if p.scheme == "position":
        gs = design.kd * s + design.kp
        b = 1.0 / (1.0 / gs + 1.0 / (p.m * s**2))  # eq. 3.50
        delta = b * a * q * gb
    else:
        delta = k * q * gb
    t = (1.0 + delta) / (p.m * s**2 * (c + delta))
    return c, delta, t


def ref_block_diagram(p: RefPlant, modes, design, w):
    """``T = X/F_e`` solved from the loop equations of docs/theory.md sections 1-2 (unknowns X, X_b, F; F_e = 1)."""
    out = []
    for wi in np.asarray(w, dtype=float):
        s = 1j * wi
        gm = 1.0 / (p.m * s**2)
        gb = ref_gb(modes, s)
        q = ref_q(design.sections, np.array([s]))[0]
        k = p.bd * s + p.kd
        gd = 1.0 / (p.md * s**2 + k)
        # m s^2 X - F = F_e ; X_b + G_b F = 0
        rows = [[1.0 / gm, 0.0, -1.0], [0.0, 1.0, gb]]
        if p.scheme == "position":
            gs = design.kd * s + design.kp
            gf = (1 + gs * gm) / (gs * gm) * gd / q - 1 / gs
            rows.append([gs, -gs, 1.0])  # F = G_s (G_f F_e - X + X_b)
            r3 = gs * gf
        else:
            g = p.m / p.md * k
            rows.append([g, -g, 1.0])  # F = ((m/m_d)/Q - 1) F_e - (m/m_d) K (X - X_b)
            r3 = p.m / p.md / q - 1.0
        x = np.linalg.solve(np.array(rows, dtype=complex), np.array([1.0, 0.0, r3], dtype=complex))
        out.append(x[0])
    return np.array(out)


def ref_ratio(p: RefPlant, design, w):
    """(3.55) ratio ``gamma max_i |delta_i| / d(c)`` from the reference closed form (``d`` by ``phase_radius``)."""
    from synth.model.loop import phase_radius

    cs, gs = [], []
    for modes in p.scenarios:
        c, delta, _ = ref_closed_form(p, modes, design, w)
        cs.append(c)
        gs.append(np.abs(delta))
    g = p.gamma * np.max(gs, axis=0)
    return g / phase_radius(cs[0]), cs[0], g


# ---- brute-force d(c) --------------------------------------------------------------------------


def brute_radius(c: complex) -> float:
    """Distance from 0 to the bad set ``{1 + t (c - 1): t < 0 or t > 1}`` by sampling ``t``.

    The points ``p = -delta`` of that set are exactly those where
    ``(c + delta)/(1 + delta)`` is a positive real number (its closure adds the
    endpoints 1 and c). Two rounds of refinement of the sampled minimum.
    """
    v = complex(c) - 1.0
    tail = np.geomspace(1e-12, 1e12, 40001)
    t = np.sort(np.concatenate([-tail, [0.0, 1.0], 1.0 + tail]))
    best = np.inf
    for _ in range(3):
        d = np.abs(1.0 + t * v)
        i = int(np.argmin(d))
        best = min(best, float(d[i]))
        lo = t[max(i - 1, 0)]
        hi = t[min(i + 1, t.size - 1)]
        lo, hi = min(lo, hi), max(lo, hi)
        t = np.linspace(lo, hi, 20001)
        if t[0] < 1.0 and t[-1] > 0.0:  # stay in the bad set (outside the open segment)
            t = t[(t <= 0.0) | (t >= 1.0)]
    return best


# ---- dense re-check of a design ---------------------------------------------------------------


def local_peaks(r: np.ndarray, n: int) -> np.ndarray:
    """Indices of the ``n`` largest local maxima of a sampled curve (ends included)."""
    rp = np.concatenate([[-np.inf], r, [-np.inf]])
    idx = np.flatnonzero((rp[1:-1] >= rp[:-2]) & (rp[1:-1] >= rp[2:]))
    return idx[np.argsort(-r[idx])][:n]


def sampled_crossings(t: np.ndarray, w: np.ndarray) -> list[float]:
    """Frequencies where sampled ``T(jw)`` changes the sign of ``Im T`` with ``Re T < 0`` on both sides."""
    im, re = np.imag(t), np.real(t)
    flip = (np.sign(im[:-1]) * np.sign(im[1:]) < 0) & (re[:-1] < 0) & (re[1:] < 0)
    return list(np.sqrt(w[:-1] * w[1:])[flip])


def dense_recheck(problem, design, *, factor: int = 10, brute_points: int = 3) -> dict:
    """Re-check ``design`` on ``problem`` without the certificate code; raise AssertionError if it fails.

    - (3.55) ratio < 1 on a log grid ``factor`` times denser than the problem grid, by
      ``synth.model.loop.ratio`` and by the reference closed form (the two agree);
    - at the worst few points, the ratio again with a brute-force ``d(c)``;
    - stability of ``T`` from the roots of its denominator polynomial;
    - no sign change of ``Im T`` with ``Re T < 0`` on the dense grid, in any scenario.
    """
    from synth.model import loop as model

    g = problem.grid
    w = np.logspace(math.log10(g.w_min), math.log10(g.w_max), g.points * factor)
    plant = model.plant_of(problem)
    ref = RefPlant.of(problem)
    r_model = model.ratio(plant, design, w)
    r_ref, c_ref, g_ref = ref_ratio(ref, design, w)
    assert_close(r_model, r_ref, rtol=1e-7, atol=1e-12, what="(3.55) ratio, model vs reference")
    worst = int(np.argmax(r_model))
    assert r_model[worst] < 1.0, f"(3.55) ratio {r_model[worst]:.6g} >= 1 at {w[worst]:.6g} rad/s on the dense grid"
    brute = []
    for i in local_peaks(r_ref, brute_points):
        rb = g_ref[i] / brute_radius(c_ref[i])
        assert_close(rb, r_ref[i], rtol=1e-6, atol=1e-12, what=f"brute-force ratio at {w[i]:.6g} rad/s")
        assert rb < 1.0, f"brute-force (3.55) ratio {rb:.6g} >= 1 at {w[i]:.6g} rad/s"
        brute.append((float(w[i]), float(rb)))
    for i, modes in enumerate(ref.scenarios):
        _, den = model.admittance_polys(plant, plant.modes[i], design)
        poles = np.roots(den)
        assert poles.size and np.all(np.isfinite(poles))
        assert float(np.max(poles.real)) < 0.0, f"scenario {i}: pole with real part {np.max(poles.real):.3g} 1/s"
        _, _, t = ref_closed_form(ref, modes, design, w)
        cross = sampled_crossings(t, w)
        assert not cross, f"scenario {i}: T crosses the negative real axis near {cross} rad/s"
    return {"w": w, "ratio": r_model, "max_ratio": float(r_model[worst]), "at": float(w[worst]), "brute": brute}


def design_from_json(data: dict):
    """Rebuild the :class:`synth.model.loop.Design` a ``controller.json`` describes."""
    from synth.model.design import Design

    taus = [(s["tau1"], s["tau2"]) for s in data["filter"]["sections"]]
    if data["problem"]["scheme"] == "force":
        return Design.lag("force", taus)
    sv = data["servo"]
    return Design.lag("position", taus, kp=sv["kp"], kd=sv["kd"], alpha=sv["alpha"])


# ---- the command line, in-process --------------------------------------------------------------


def run_cli(*args: str) -> tuple[int, str, str]:
    """``synth.cli.main(args)`` in-process: (exit status, stdout, stderr). Any exception propagates."""
    from synth.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse's own errors
            code = exc.code if isinstance(exc.code, int) else 1
    return code, out.getvalue(), err.getvalue()


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))


# ---- fixtures ------------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def seed_problem():
    from synth import load_problem

    return load_problem(SEED)


@pytest.fixture(scope="session")
def seed_plant(seed_problem):
    from synth.model.plant import plant_of

    return plant_of(seed_problem)


@pytest.fixture(scope="session")
def seed_result(seed_problem):
    from synth import synthesize

    return synthesize(seed_problem)


@pytest.fixture(scope="session")
def force_result():
    from synth import load_problem, synthesize

    return synthesize(load_problem(SEED_FORCE))


# ---- bad inputs -------------------------------------------------------------------------------


def _set(path: str, value):
    """Mutation setting ``path`` (dots and [i]) of the seed dictionary to ``value``."""
    import re

    parts = [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", path)]

    def mutate(d):
        for p in parts[:-1]:
            d = d[p]
        d[parts[-1]] = value

    return mutate


def _pop(path: str):
    import re

    parts = [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", path)]

    def mutate(d):
        for p in parts[:-1]:
            d = d[p]
        del d[parts[-1]]

    return mutate


def _both(*fs):
    def mutate(d):
        for f in fs:
            f(d)

    return mutate


_MODE = "base.scenarios[0].modes[0]"
_MODE_RE = r"base\.scenarios\[0\]\.modes\[0\]"

#: (id, mutation of the seed dict or raw file text, regex of "path: what", regex of the fix)
BAD_INPUTS = [
    ("unknown-key", _set("colour", "red"), r"^colour: unknown key", r"remove it or check its spelling"),
    (
        "unknown-nested-key",
        _set(f"{_MODE}.stifness", 1.0),
        rf"{_MODE_RE}\.stifness: unknown key",
        r"check its spelling",
    ),
    ("unknown-grid-key", _set("grid.pionts", 10), r"grid\.pionts: unknown key", r"remove it"),
    ("missing-key", _pop("grid"), r"^grid: missing key", r"add it"),
    ("missing-nested-key", _pop("desired.damping"), r"desired\.damping: missing key", r"add it"),
    ("missing-mode-stiffness", _pop(f"{_MODE}.stiffness"), rf"{_MODE_RE}\.stiffness: missing key", r"add it"),
    ("missing-servo", _pop("servo"), r"servo: missing key", r"servo\.alpha"),
    (
        "zero-mass",
        _set("manipulator.mass", 0),
        r"manipulator\.mass: .*greater than 0 \(got 0\)",
        r"use a value in that range",
    ),
    (
        "negative-desired-mass",
        _set("desired.mass", -1.0),
        r"desired\.mass: .*greater than 0 \(got -1\.0\)",
        r"use a value in that range",
    ),
    (
        "zero-mode-mass",
        _set(f"{_MODE}.mass", 0.0),
        rf"{_MODE_RE}\.mass: .*greater than 0",
        r"use a value in that range",
    ),
    (
        "negative-mode-stiffness",
        _set(f"{_MODE}.stiffness", -37500.0),
        rf"{_MODE_RE}\.stiffness: .*greater than 0",
        r"use a value in that range",
    ),
    (
        "zero-desired-stiffness",
        _set("desired.stiffness", 0),
        r"desired\.stiffness: .*greater than 0",
        r"use a value in that range",
    ),
    (
        "zero-tau-bound",
        _set("filter.tau.min", 0.0),
        r"filter\.tau\.min: .*greater than 0",
        r"use a value in that range",
    ),
    (
        "negative-alpha-bound",
        _set("servo.alpha.min", -5),
        r"servo\.alpha\.min: .*greater than 0",
        r"use a value in that range",
    ),
    ("zero-grid-bound", _set("grid.w_min", 0), r"grid\.w_min: .*greater than 0", r"use a value in that range"),
    (
        "zero-band-edge",
        _set("objective.band", [0, 10.0]),
        r"objective\.band\[0\]: .*greater than 0",
        r"use a value in that range",
    ),
    (
        "gamma-below-one",
        _set("base.uncertainty_factor", 0.5),
        r"base\.uncertainty_factor: .*greater than or equal to 1",
        r"use a value in that range",
    ),
    (
        "alpha-min-above-max",
        _set("servo.alpha", {"min": 100.0, "max": 20.0}),
        r"servo\.alpha\.min: is above max \(100 > 20\)",
        r"swap them or widen the range",
    ),
    (
        "tau-min-above-max",
        _set("filter.tau", {"min": 1.0, "max": 0.01}),
        r"filter\.tau\.min: is above max",
        r"swap them",
    ),
    (
        "grid-min-above-max",
        _set("grid", {"w_min": 2000.0, "w_max": 1000.0, "points": 100}),
        r"grid\.w_min: is not below w_max",
        r"make w_min < w_max",
    ),
    (
        "band-reversed",
        _set("objective.band", [10.0, 0.1]),
        r"objective\.band: lower edge is not below upper edge",
        r"give \[low, high\]",
    ),
    (
        "band-below-grid",
        _set("objective.band", [0.01, 10.0]),
        r"objective\.band: \[0\.01, 10\] rad/s is outside the grid \[0\.1, 1000\]",
        r"narrow the band or widen the grid",
    ),
    (
        "band-above-grid",
        _set("objective.band", [1.0, 1.0e4]),
        r"objective\.band: \[1, 10000\] rad/s is outside the grid",
        r"narrow the band or widen the grid",
    ),
    (
        "servo-in-force-problem",
        _set("scheme", "force"),
        r"servo: is given for a force-based problem",
        r"remove the servo block or set scheme: position",
    ),
    (
        "alpha-and-gains",
        _set("servo.kp", 100.0),
        r"servo: gives both alpha and kp/kd",
        r"give either alpha or kp and kd",
    ),
    (
        "mass-not-a-number",
        _set("manipulator.mass", "heavy"),
        r"manipulator\.mass: must be a number \(got 'heavy'\)",
        r"see the README",
    ),
    (
        "mass-boolean",
        _set("manipulator.mass", True),
        r"manipulator\.mass: must be a number, not a boolean",
        r"see the README",
    ),
    (
        "mass-nan",
        _set("manipulator.mass", float("nan")),
        r"manipulator\.mass: must be a finite number",
        r"see the README",
    ),
    ("points-not-integer", _set("grid.points", "many"), r"grid\.points: .*valid integer", r"see the README"),
    ("points-fractional", _set("grid.points", 2.5), r"grid\.points: .*valid integer", r"see the README"),
    (
        "block-not-mapping",
        _set("manipulator", 5),
        r"manipulator: must be a mapping of keys \(got 5\)",
        r"see the README for its keys",
    ),
    (
        "mode-not-mapping",
        _both(_set("base.scenarios[0].modes", ["x"])),
        rf"{_MODE_RE}: must be a mapping of keys",
        r"see the README",
    ),
    (
        "scheme-unknown",
        _set("scheme", "hybrid"),
        r"scheme: Input should be 'position' or 'force' \(got 'hybrid'\)",
        r"use one of the listed values",
    ),
    ("scenarios-not-list", _set("base.scenarios", "x"), r"base\.scenarios: .*valid tuple", r"give a list"),
    (
        "no-modes",
        _set("base.scenarios[0].modes", []),
        r"base\.scenarios\[0\]\.modes: .*at least 1 item",
        r"give at least 1 entry",
    ),
    ("band-one-edge", _set("objective.band", [1.0]), r"objective\.band\[1\]: missing key", r"add it"),
    ("name-not-text", _set("name", 5), r"name: Input should be a valid string", r"see the README"),
    (
        "not-yaml",
        "name: [unclosed\nscheme: position\n",
        r"problem\.yaml: is not valid YAML at line \d+, column \d+",
        r"fix the YAML syntax",
    ),
    ("not-yaml-tab", "name: x\n\tscheme: position\n", r"problem\.yaml: is not valid YAML", r"fix the YAML syntax"),
    (
        "not-a-mapping-list",
        "- name\n- scheme\n",
        r"the problem must be a mapping of keys, not list",
        r"start the file with 'name:'",
    ),
    ("not-a-mapping-scalar", "42\n", r"the problem must be a mapping of keys, not int", r"start the file with 'name:'"),
    ("empty-file", "", r"problem\.yaml: is empty", r"write the problem's keys"),
]


def bad_input_text(case) -> str:
    """The file text of a BAD_INPUTS entry."""
    _, how, _, _ = case
    if isinstance(how, str):
        return how
    d = seed_dict()
    how(d)
    return yaml.safe_dump(d, sort_keys=False)


# ---- the synthesis with the sampled-loop constraint (seed-sampled-1e5, docs/theory.md section 7) ----------

SEED_1E5 = PROBLEMS / "seed-sampled-1e5.yaml"


def math7_reference(pl):
    """docs/theory.md section 7: Q = (1.02 s + 1)(0.001 s + 1)/((0.0228 s + 1)(0.31 s + 1)) at alpha = 20, as one
    rational section."""
    from synth.model.design import Design
    from synth.model.plant import servo_gains

    kp, kd = servo_gains(pl, 20.0)
    wn, wd = 1 / math.sqrt(1.02 * 0.001), 1 / math.sqrt(0.0228 * 0.31)
    sec = {"type": "second_order", "w_num": wn, "zeta_num": 1.021 * wn / 2, "w_den": wd, "zeta_den": 0.3328 * wd / 2}
    num, den = np.polymul([1.02, 1], [0.001, 1]), np.polymul([0.0228, 1], [0.31, 1])
    return Design("position", kp, kd, ((tuple(num), tuple(den)),), 20.0, "rational", {"sections": [sec]})


@pytest.fixture(scope="session")
def sampled_1e5_result():
    """The shipped problem refined from :func:`math7_reference` with the exact-derivative sampled constraint."""
    from synth import load_problem, synthesize
    from synth.model.plant import plant_of

    prob = load_problem(SEED_1E5)
    return synthesize(prob, start=math7_reference(plant_of(prob)))


def ref_objective(problem, design) -> float:
    """J = max over scenarios of mean over band grid points of ``|T/G_d - 1|^2``, from the reference model
    (``objective.type: band_l2``)."""
    g = problem.grid
    w = np.logspace(math.log10(g.w_min), math.log10(g.w_max), g.points)
    lo, hi = problem.objective.band
    w = w[(w >= lo * (1 - 1e-12)) & (w <= hi * (1 + 1e-12))]
    ref = RefPlant.of(problem)
    s = 1j * w
    gd = 1.0 / (ref.md * s**2 + ref.bd * s + ref.kd)
    return max(
        float(np.mean(np.abs(ref_closed_form(ref, modes, design, w)[2] / gd - 1.0) ** 2)) for modes in ref.scenarios
    )
