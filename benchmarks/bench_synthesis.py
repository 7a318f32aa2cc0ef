"""Benchmark of :func:`synth.synthesize` against a plain SciPy SLSQP solve of the same problem.

Run from the repository root::

    python benchmarks/bench_synthesis.py                       # seed problem, 10 repeats
    python benchmarks/bench_synthesis.py --repeat 20 --slsqp-repeat 5 --cli-repeat 3

In one process it

1. times ``import synth``, the first ``synthesize(problem)`` call (it pays the lazy
   imports and the IPOPT solver build) and ``--repeat`` further calls (multi-start,
   exchange and the dense certificate included; the solver built for the problem
   structure is reused), and says where the time of the first call and of a typical
   later call goes;
2. solves the same problem with ``scipy.optimize.minimize(method="SLSQP")``: the same
   variables (log alpha, log tau1, log tau2) and bounds, the same objective
   ``J = max over scenarios of mean over band grid points of |T/G_d - 1|^2``, the (3.55)
   constraint ``ratio <= max_ratio`` at every design-grid point, ``tau1 <= tau2``;
   finite-difference gradients (SLSQP's default) and every frequency response
   evaluated from python-control transfer functions built by ``control.tf``
   arithmetic. It starts from the point the synthesis scan picks first (``--start
   scan``, default) or from the seed's hand design alpha = 20, Q = (0.01 s + 1)/(0.1 s + 1)
   (``--start hand``), and its design is checked by :func:`synth.criteria.certify.certify`;
3. prints the table method / first call / median / J / certified, the speed ratio,
   the targets, and the end-to-end time of ``synth run`` as a subprocess.

Times are wall-clock (``time.perf_counter``). Nothing here asserts on timings.
Units: seconds; frequencies in rad/s.
"""

from __future__ import annotations

import argparse
import builtins
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_PROBLEM = ROOT / "problems" / "seed-fig3-13.yaml"

clock = time.perf_counter


# ---- where the time goes ---------------------------------------------------------------------

#: (module, attribute, label) of the stages of a synthesis; an attribute may be ``Class.method``;
#: missing ones are skipped, so the benchmark keeps working while the internals move (the
#: names of the earlier single-module synthesis are kept, to compare with it)
STAGES = (
    ("synth.synthesis.core", "no_filter_bound", "bound check (synth.criteria.bounds)"),
    ("synth.synthesis.core", "_scan", "Sobol scan (NumPy)"),
    ("synth.synthesis.search", "scan", "Sobol scan (NumPy)"),
    ("synth.synthesis.backends.ipopt", "_build", "IPOPT solver build (CasADi, cached)"),
    ("synth.synthesis.core", "_solver", "IPOPT solver build (CasADi, cached)"),
    ("synth.synthesis.backends.ipopt", "solve", "IPOPT solves"),
    ("synth.synthesis.backends.ipopt", "IpoptBackend.solve", "IPOPT solves"),
    ("synth.synthesis.core", "certify", "certificates"),
    ("synth.synthesis.exchange", "certify", "certificates"),
    ("synth.synthesis.search", "certify", "certificates"),
    ("synth.synthesis.core", "objective_value", "objective evaluations"),
    ("synth.synthesis.context", "objective_value", "objective evaluations"),
    ("synth.synthesis.core", "_initial_slots", "exchange bookkeeping"),
    ("synth.synthesis.core", "_violations", "exchange bookkeeping"),
    ("synth.synthesis.core", "_violating", "exchange bookkeeping"),
    ("synth.synthesis.exchange", "initial_slots", "exchange bookkeeping"),
    ("synth.synthesis.exchange", "_new_frequencies", "exchange bookkeeping"),
    ("synth.verdict", "assess", "final status (synth.verdict.assess)"),
    ("synth.verdict", "check_sampled", "sampled-loop check (synth.criteria.sampled_loop)"),
)
IMPORTS = "imports (lazy, inside the call)"


class Profiler:
    """Exclusive wall time of the stages of ``synthesize`` and of lazy imports.

    Stages are module globals looked up at call time, so replacing them in their
    module is enough; :meth:`restore` puts the originals back. Top-level ``import``
    statements executed inside a call are timed through ``builtins.__import__``.
    Time spent in a nested stage (or import) is charged to it, not to its caller.
    The overhead is a few Python calls per stage.
    """

    def __init__(self):
        self.time = defaultdict(float)
        self.count = defaultdict(int)
        self.loaded: list[tuple[str, float]] = []
        self.first_solve = None  # (ctx, x0) of the first local solve since reset
        self._stack: list[float] = []
        self._orig: list[tuple[object, str, object]] = []
        self._import_depth = 0
        self._import = builtins.__import__

    # exclusive timing with a stack of child-time accumulators
    def _run(self, label, fn, *a, **k):
        self._stack.append(0.0)
        t0 = clock()
        try:
            return fn(*a, **k)
        finally:
            dt = clock() - t0
            child = self._stack.pop()
            self.time[label] += dt - child
            self.count[label] += 1
            if self._stack:
                self._stack[-1] += dt

    def install(self):
        """Wrap the stages. Their modules are imported here if they are not yet (small
        modules of ``synth`` whose heavy dependencies are imported lazily); the time
        that takes is kept in :attr:`preimport` and reported."""
        import importlib

        t0, before = clock(), set(sys.modules)
        for mod_name, attr, label in STAGES:
            try:
                mod = importlib.import_module(mod_name)
            except ImportError:
                continue
            *path, name = attr.split(".")
            owner = mod
            for part in path:
                owner = getattr(owner, part, None)
            fn = getattr(owner, name, None) if owner is not None else None
            if fn is None:
                continue
            self._orig.append((owner, name, fn))
            setattr(owner, name, self._wrap(label, fn, record_start=(name == "solve"), method=bool(path)))

        orig = self._import

        def hook(name, globals=None, locals=None, fromlist=(), level=0):
            if self._import_depth or not self._stack:
                return orig(name, globals, locals, fromlist, level)
            before = len(sys.modules)
            self._import_depth += 1
            t0 = clock()
            try:
                return self._run(IMPORTS, orig, name, globals, locals, fromlist, level)
            finally:
                self._import_depth -= 1
                if len(sys.modules) > before:
                    self.loaded.append((name + ("." + ",".join(fromlist) if fromlist else ""), clock() - t0))

        builtins.__import__ = hook
        self.preimport = (clock() - t0, sorted(m for m in set(sys.modules) - before if m.startswith("synth")))
        return self

    def _wrap(self, label, fn, record_start=False, method=False):
        def wrapper(*a, **k):
            args = a[1:] if method else a  # a method's first argument is the backend
            if record_start and self.first_solve is None and len(args) >= 2:
                self.first_solve = (args[0], args[1])
            return self._run(label, fn, *a, **k)

        wrapper.__wrapped__ = fn
        return wrapper

    def restore(self):
        builtins.__import__ = self._import
        for mod, attr, fn in reversed(self._orig):
            setattr(mod, attr, fn)
        self._orig.clear()

    def reset(self):
        self.time.clear()
        self.count.clear()
        self.loaded.clear()
        self.first_solve = None

    def call(self, fn, *a, **k):
        """``fn(*a, **k)`` timed as the whole; returns (result, seconds)."""
        self._stack.append(0.0)
        t0 = clock()
        try:
            out = fn(*a, **k)
        finally:
            dt = clock() - t0
            self._stack.pop()
        return out, dt

    def report(self, total: float, title: str) -> list[str]:
        labels = [IMPORTS] + list(dict.fromkeys(label for _, _, label in STAGES))
        rows = [
            (lab, self.time.get(lab, 0.0), self.count.get(lab, 0))
            for lab in labels
            if lab == IMPORTS or self.count.get(lab)
        ]
        rows.append(("rest (problem, Result, glue)", total - sum(t for _, t, _ in rows), 0))
        lines = [title]
        for label, t, n in rows:
            calls = f"  ({n} call{'s' if n != 1 else ''})" if n and label != IMPORTS else ""
            lines.append(f"  {label:<34} {t:8.3f} s  {100 * t / total:5.1f} %{calls}")
        lines.append(f"  {'total':<34} {total:8.3f} s")
        return lines


# ---- the SLSQP baseline -----------------------------------------------------------------------


class SlsqpBaseline:
    """The seed problem as a plain SLSQP problem on x = (log alpha, log tau1, log tau2).

    Every response comes from python-control transfer functions built by
    ``control.tf`` arithmetic on the closed form of docs/theory.md section 2:
    ``A = Z_d/(m s^2)``, ``c = A Q``, ``B = G_s m s^2/(m s^2 + G_s)``,
    ``delta = B A Q G_b``, ``T = (1 + delta)/(m s^2 (c + delta))``, evaluated with
    ``sys(1j*w)``. Only the position scheme with a free alpha and one lag section
    is covered (the seed problem).
    """

    def __init__(self, problem):
        import control
        import numpy as np

        from synth.model.loop import phase_radius
        from synth.model.plant import plant_of
        from synth.synthesis.core import band_of, grid_of

        if problem.scheme != "position" or problem.servo.alpha is None or problem.servo.alpha.fixed:
            raise SystemExit("the SLSQP baseline covers the position scheme with a free alpha only")
        if problem.filter.structure != "lag" or problem.filter.sections != 1:
            raise SystemExit("the SLSQP baseline covers one lag section only")
        if (
            getattr(problem.base, "ranges", None) is not None
            or getattr(problem.robustness, "phase", "unknown") != "unknown"
            or getattr(problem.objective, "type", "band_l2") != "band_l2"
        ):
            raise SystemExit("the SLSQP baseline covers the default objective and (3.55) on listed base scenarios only")
        self.np, self.ct, self.phase_radius = np, control, phase_radius
        self.problem = problem
        self.plant = plant_of(problem)
        self.grid = grid_of(problem)
        self.band = band_of(problem)
        self.rho = problem.robustness.max_ratio
        a, t = problem.servo.alpha, problem.filter.tau
        self.bounds = [
            (math.log(a.min), math.log(a.max)),
            (math.log(t.min), math.log(t.max)),
            (math.log(t.min), math.log(t.max)),
        ]
        p = self.plant
        self.ms2 = control.tf([p.m, 0.0, 0.0], [1.0])
        self.zd = control.tf([p.md, p.bd, p.kd], [1.0])
        self.gd = control.tf([1.0], [p.md, p.bd, p.kd])
        self.gbs = []
        for modes in p.modes:
            gb = 0
            for mb, bb, kb in modes:
                gb = gb + control.tf([1.0], [mb, bb, kb])
            self.gbs.append(gb)
        self.nfev = 0

    def blocks(self, x):
        """Transfer functions ``(c, [delta per scenario], [T per scenario])`` at ``x``."""
        ct, p = self.ct, self.plant
        alpha, t1, t2 = (float(v) for v in self.np.exp(x))
        scale = alpha * p.m / p.md
        gs = ct.tf([scale * p.bd, scale * p.kd], [1.0])
        q = ct.tf([t1, 1.0], [t2, 1.0])
        a = self.zd / self.ms2
        c = a * q
        b = gs * self.ms2 / (self.ms2 + gs)
        deltas = [b * a * q * gb for gb in self.gbs]
        ts = [(1 + d) / (self.ms2 * (c + d)) for d in deltas]
        return c, deltas, ts

    def objective(self, x):
        np = self.np
        self.nfev += 1
        _, _, ts = self.blocks(x)
        jw = 1j * self.band
        gd = self.gd(jw)
        return max(float(np.mean(np.abs(t(jw) / gd - 1.0) ** 2)) for t in ts)

    def ratio(self, x):
        """(3.55) ratio ``gamma max_i |delta_i| / d(c)`` at every design-grid point."""
        np = self.np
        c, deltas, _ = self.blocks(x)
        jw = 1j * self.grid
        g = self.plant.gamma * np.max([np.abs(d(jw)) for d in deltas], axis=0)
        return g / np.maximum(self.phase_radius(c(jw)), 1e-300)

    def solve(self, x0):
        from scipy.optimize import minimize

        np = self.np
        self.nfev = 0
        cons = [
            {"type": "ineq", "fun": lambda x: self.rho - self.ratio(x)},
            {"type": "ineq", "fun": lambda x: x[2] - x[1], "jac": lambda x: np.array([0.0, -1.0, 1.0])},
        ]
        return minimize(
            self.objective, np.asarray(x0, dtype=float), method="SLSQP", bounds=self.bounds, constraints=cons
        )


# ---- the command line, end to end -------------------------------------------------------------


def time_cli(problem_path: Path, repeat: int) -> dict:
    """Wall time of ``python -m synth run PROBLEM --out TMP`` and of ``python -c 'import synth'``."""
    walls, inner, codes = [], [], []
    with tempfile.TemporaryDirectory(prefix="synth-bench-") as tmp:
        for i in range(repeat):
            cmd = [sys.executable, "-m", "synth", "run", str(problem_path), "--out", os.path.join(tmp, f"run{i}")]
            t0 = clock()
            proc = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
            walls.append(clock() - t0)
            codes.append(proc.returncode)
            m = re.search(r"^time\s+([0-9.]+) s", proc.stdout, re.M)
            inner.append(float(m.group(1)) if m else float("nan"))
        t0 = clock()
        subprocess.run([sys.executable, "-c", "import synth"], cwd=tmp, check=True)
        bare = clock() - t0
        t0 = clock()
        subprocess.run([sys.executable, "-c", "pass"], cwd=tmp, check=True)
        startup = clock() - t0
    return {
        "cmd": " ".join(["python", "-m", "synth", "run", str(problem_path), "--out", "TMPDIR"]),
        "walls": walls,
        "inner": inner,
        "codes": codes,
        "import": bare,
        "startup": startup,
    }


# ---- main -------------------------------------------------------------------------------------


def _timed_calls(prof: Profiler, fn, n: int, title: str):
    """``n`` calls of ``fn``: times, results, and the breakdown of the call at the median."""
    times, results, reports = [], [], []
    for _ in range(n):
        prof.reset()
        res, dt = prof.call(fn)
        times.append(dt)
        results.append(res)
        reports.append(prof.report(dt, title))
    med = reports[sorted(range(n), key=times.__getitem__)[n // 2]] if n else []
    return times, results, med


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("problem", nargs="?", default=str(DEFAULT_PROBLEM), help="problem file (default: the seed problem)")
    ap.add_argument("--repeat", type=int, default=10, help="synthesize calls after the first (default 10)")
    ap.add_argument("--slsqp-repeat", type=int, default=3, help="SLSQP solves after the first (default 3)")
    ap.add_argument(
        "--start",
        choices=("scan", "hand"),
        default="scan",
        help="SLSQP start: the first start synthesize itself takes, i.e. the scan's best candidate (default), "
        "or the seed's hand design alpha = 20, tau = (0.01, 0.1) s",
    )
    ap.add_argument(
        "--cli-repeat", type=int, default=3, help="end-to-end `synth run` subprocess runs (default 3; 0 skips)"
    )
    args = ap.parse_args(argv)
    args.repeat = max(1, args.repeat)

    t0 = clock()
    import synth  # timed: numpy, pydantic, yaml and the package

    t_import_synth = clock() - t0
    import numpy as np

    from synth.criteria.certify import certify
    from synth.model.design import Design
    from synth.model.plant import plant_of
    from synth.problem.spec import load_problem
    from synth.synthesis.core import band_of, objective_value

    problem = load_problem(args.problem)
    plant = plant_of(problem)
    band = band_of(problem)
    cert_range = dict(w_min=problem.grid.w_min, w_max=problem.grid.w_max)

    # ---- synth: the first call, then the repeats (default starts), then one start per call
    prof = Profiler().install()
    try:
        first, t_first = prof.call(synth.synthesize, problem)
        first_report = prof.report(t_first, "where the first synthesize call goes:")
        first_imports = sorted(prof.loaded, key=lambda kv: -kv[1])
        start = prof.first_solve
        times, results, median_report = _timed_calls(
            prof,
            lambda: synth.synthesize(problem),
            args.repeat,
            "where a later synthesize call goes (the call at the median):",
        )
        times1, results1, _ = _timed_calls(prof, lambda: synth.synthesize(problem, starts=1), args.repeat, "")
    finally:
        prof.restore()
    t_med, t_med1 = statistics.median(times), statistics.median(times1)
    same = all(r.objective == first.objective and r.design == first.design for r in results)

    # ---- the SLSQP baseline
    control_loaded = "control" in sys.modules
    t0 = clock()
    import control

    t_import_control = clock() - t0
    control_txt = (
        "control was already imported by synth"
        if control_loaded
        else f"import control {t_import_control:.3f} s, not part of any call"
    )
    base = SlsqpBaseline(problem)
    if args.start == "scan" and start is not None:
        d0 = start[0].design(start[1])
        x0 = np.log([d0.alpha, d0.sections[0][0][0], d0.sections[0][1][0]])
        start_txt = "the first start synthesize takes: the scan's best candidate"
    else:
        x0 = np.log([20.0, 0.01, 0.1])
        start_txt = "the seed's hand design"
    t0 = clock()
    sol = base.solve(x0)
    t_sl_first = clock() - t0
    sl_nfev = base.nfev
    sl_times = []
    for _ in range(args.slsqp_repeat):
        t0 = clock()
        again = base.solve(x0)
        sl_times.append(clock() - t0)
        if not np.array_equal(again.x, sol.x):
            print("note: SLSQP repeat gave a different point", again.x, sol.x, file=sys.stderr)
    t_sl_med = statistics.median(sl_times) if sl_times else t_sl_first
    alpha_s, t1_s, t2_s = (float(v) for v in np.exp(sol.x))
    sl_design = Design.from_alpha(plant, alpha_s, [(t1_s, t2_s)])
    sl_cert = certify(plant, sl_design, **cert_range)
    sl_j = objective_value(plant, sl_design, band)
    sl_grid_ratio = float(np.max(base.ratio(sol.x)))

    # ---- the command line
    cli = time_cli(Path(args.problem).resolve(), args.cli_repeat) if args.cli_repeat > 0 else None

    # ---- report
    import casadi
    import scipy

    d = first.design
    rc = first.certificate.ratio
    out = [
        f"problem: {args.problem}",
        f"python {sys.version.split()[0]}, numpy {np.__version__}, scipy "
        f"{scipy.__version__}, casadi {casadi.__version__}, "
        f"control {control.__version__}; {os.cpu_count()} CPUs",
        "",
        f"import synth: {t_import_synth:.3f} s (before, not part of, the first call); the timers imported "
        f"{', '.join(prof.preimport[1]) or 'nothing'} beforehand ({prof.preimport[0]:.3f} s, not in the first call)",
        f"synth: alpha = {d.alpha:.6g}, tau1 = {d.sections[0][0][0]:.6g} s, tau2 "
        f"= {d.sections[0][1][0]:.6g} s; status {first.status}; "
        f"worst (3.55) ratio {rc.max_ratio:.6g} at {rc.at_frequency:.5g} rad/s; exchange rounds {first.iterations}",
        f"synth: {len(times)} later calls (3 starts each, the default), all identical to the first: {same}; "
        f"min {min(times):.3f} s, max {max(times):.3f} s",
        f"SLSQP start ({start_txt}): alpha = {math.exp(x0[0]):.6g}, tau1 = "
        f"{math.exp(x0[1]):.6g} s, tau2 = {math.exp(x0[2]):.6g} s",
        f"SLSQP: alpha = {alpha_s:.6g}, tau1 = {t1_s:.6g} s, tau2 = "
        f"{t2_s:.6g} s; success {sol.success} ({sol.message}); "
        f"{sol.nit} iterations, {sl_nfev} objective evaluations",
        f"SLSQP: worst ratio on the design grid {sl_grid_ratio:.6g}; "
        f"certificate: worst ratio {sl_cert.ratio.max_ratio:.6g} "
        f"at {sl_cert.ratio.at_frequency:.5g} rad/s; {len(sl_times)} later solves ({control_txt})",
        "",
    ]
    hdr = f"{'method':<34} {'first call [s]':>14} {'median [s]':>11} {'J':>12} {'certified':>10}"
    out += [hdr, "-" * len(hdr)]
    out.append(
        f"{'synth (IPOPT/CasADi, 3 starts)':<34} {t_first:14.3f} {t_med:11.3f} "
        f"{first.objective:12.6g} {str(first.certificate.holds):>10}"
    )
    out.append(
        f"{'SLSQP (FD, python-control, 1 start)':<34} {t_sl_first:14.3f} "
        f"{t_sl_med:11.3f} {sl_j:12.6g} {str(sl_cert.holds):>10}"
    )
    out.append(
        f"{'synth, starts=1 (for reference)':<34} {'':>14} {t_med1:11.3f} "
        f"{results1[0].objective:12.6g} {str(results1[0].certificate.holds):>10}"
    )
    out.append("")
    speed, speed1 = t_sl_med / t_med, t_sl_med / t_med1
    rel = first.objective / sl_j - 1.0
    out.append(f"ratio SLSQP median / synth median: {speed:.2f}x   (against synth with one start: {speed1:.2f}x)")
    out.append(f"J: synth {first.objective:.8g}, SLSQP {sl_j:.8g}; synth relative to SLSQP {rel:+.2e}")
    out.append(
        "targets: synth median <= 0.2 s: "
        + ("met" if t_med <= 0.2 else "NOT met")
        + "; >= 5x faster than SLSQP: "
        + ("met" if speed >= 5 else "NOT met")
        + "; J no worse: "
        + ("met" if rel <= 0 else f"NOT met (by {rel:.1e} relative)")
    )
    out.append(
        "both designs sit on the (3.55) constraint (max_ratio "
        f"{base.rho:g}); SLSQP imposes it at the design-grid points only. "
        f"Certified peak ratio: synth {rc.max_ratio:.6f}, SLSQP {sl_cert.ratio.max_ratio:.6f}"
    )
    out.append("")
    out += first_report
    if first_imports:
        out.append("  lazy imports: " + ", ".join(f"{n} {t:.3f} s" for n, t in first_imports[:5] if t >= 0.001))
    out += median_report
    if cli is not None:
        out.append("")
        out.append(f"end to end: {cli['cmd']}")
        for i, (w, inner, code) in enumerate(zip(cli["walls"], cli["inner"], cli["codes"])):
            out.append(
                f"  run {i + 1}: {w:.3f} s wall, exit {code} (the CLI's own "
                f"'time' line, load + synthesize + write: {inner:.2f} s)"
            )
        out.append(
            f"  median {statistics.median(cli['walls']):.3f} s; for scale: "
            f"python -c 'import synth' {cli['import']:.3f} s, "
            f"python -c pass {cli['startup']:.3f} s"
        )
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
