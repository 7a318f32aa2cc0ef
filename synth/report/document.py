"""A report a person can read for one design: ``report.html`` (self-contained) and ``report.md``.

:func:`write_report` takes a ``controller.json`` (or a problem and a design) and
writes, into one folder,

- ``report.html``: one file, every figure embedded as a base64 PNG, no external
  resources; a small inline script marks the page when every image has
  decoded (``data-images`` on ``<body>``) and records any script error
  (``data-errors``), so a headless browser can check it;
- ``report.md``: the same text, its figures as ``report-*.png`` beside it.

Sections: the problem; the design next to the seed's hand design
(:func:`synth.seed.reproduce.hand_design`) and the loop without Q; Bode plots of
``T`` against ``G_d`` for every base scenario; Bode plots of ``Q`` and of
``H(s)`` against the ``H(z)`` that runs at the runtime's ``Ts``; the Nyquist plot
with frequency marks, arrows along increasing frequency, the negative real axis,
its crossings and ``-1/k_e`` of the walls the sampled loop loses; the (3.55) ratio over frequency with the
bound no filter can beat; the step response; the sampled loop's wall ranges (log axis);
the contact simulation. Frequencies in rad/s, walls in N/m, forces in N.
"""

from __future__ import annotations

import base64
import html
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.atomic import write_bytes_atomic, write_text_atomic

__all__ = ["Report", "build_report", "write_report", "wall_marks", "STEPS"]

#: steps :func:`build_report` reports to its progress callback
STEPS = 7


@dataclass(frozen=True)
class Report:
    """A built report: ordered sections of text, tables and figures.

    ``sections`` is a tuple of ``(title, blocks)``; each block is
    ``("p", text)``, ``("table", (header, rows))`` or ``("figure", (name, png_bytes, caption))``.
    """

    title: str
    sections: tuple

    def figures(self) -> list[tuple[str, bytes, str]]:
        """Every figure ``(name, png, caption)`` in order."""
        return [b[1] for _, blocks in self.sections for b in blocks if b[0] == "figure"]

    def to_markdown(self) -> str:
        """The report as Markdown; figures referenced as ``report-<name>.png``."""
        out = [f"# {self.title}", ""]
        for title, blocks in self.sections:
            out += [f"## {title}", ""]
            for kind, body in blocks:
                if kind == "p":
                    out += [body, ""]
                elif kind == "table":
                    head, rows = body
                    out.append("| " + " | ".join(head) + " |")
                    out.append("|" + "---|" * len(head))
                    out += ["| " + " | ".join(str(c).replace("|", "\\|") for c in r) + " |" for r in rows]
                    out.append("")
                else:
                    name, _, caption = body
                    out += [f"![{caption}](report-{name}.png)", "", f"*{caption}*", ""]
        return "\n".join(out)

    def to_html(self) -> str:
        """The report as one self-contained HTML page (figures as base64 data URIs)."""
        e = html.escape
        parts = [
            "<!DOCTYPE html>",
            '<html lang="en"><head><meta charset="utf-8">',
            f"<title>{e(self.title)}</title>",
            "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;background:#fff}"
            "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:4px 8px;text-align:left;vertical-align:top}"
            "th{background:#eee}img{max-width:100%;border:1px solid #ddd}figure{margin:1.5em 0}figcaption{font-size:90%;color:#444}"
            "h2{border-bottom:2px solid #ccc;padding-bottom:4px}</style>",
            "<script>window.onerror=function(m){var b=document.body||document.documentElement;"
            "b.setAttribute('data-errors',(b.getAttribute('data-errors')||'')+m+';');};</script>",
            "</head><body>",
            f"<h1>{e(self.title)}</h1>",
        ]
        for title, blocks in self.sections:
            parts.append(f"<section><h2>{e(title)}</h2>")
            for kind, body in blocks:
                if kind == "p":
                    parts.append(f"<p>{e(body)}</p>")
                elif kind == "table":
                    head, rows = body
                    parts.append("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in head) + "</tr>")
                    parts += ["<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in r) + "</tr>" for r in rows]
                    parts.append("</table>")
                else:
                    name, png, caption = body
                    data = base64.b64encode(png).decode("ascii")
                    parts.append(f'<figure><img alt="{e(caption)}" data-name="{e(name)}" src="data:image/png;base64,{data}"><figcaption>{e(caption)}</figcaption></figure>')
            parts.append("</section>")
        parts.append(
            "<script>window.addEventListener('load',function(){var im=document.images,n=0;"
            "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0){n++;}}"
            "document.body.setAttribute('data-images',n+'/'+im.length);});</script>"
        )
        parts.append("</body></html>")
        return "\n".join(parts) + "\n"


# ---- figures ----------------------------------------------------------------------------------

def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    _plt().close(fig)
    return buf.getvalue()


def _no_q(design):
    from synth.model.loop import Design

    return Design(design.scheme, design.kp, design.kd, (), design.alpha, "none")


def _describe(design) -> str:
    from synth.verify import _describe as describe

    return describe(design)


def _grid(problem, plant) -> np.ndarray:
    lo = min(problem.grid.w_min, 0.1 * plant.first_mode)
    hi = max(problem.grid.w_max, 20.0 * plant.first_mode)
    return np.geomspace(lo, hi, 3000)


def _bode(plant, designs, w) -> bytes:
    from synth.model.loop import frequency_data

    plt = _plt()
    n = len(plant.modes)
    fig, axes = plt.subplots(2, n, figsize=(min(5.5 * n, 16), 6), sharex=True, squeeze=False, constrained_layout=True)
    for j in range(n):
        ax_m, ax_p = axes[0][j], axes[1][j]
        gd = None
        for label, d, style in designs:
            fd = frequency_data(plant, d, w)
            gd = fd.Gd
            ax_m.loglog(w, np.abs(fd.T[j]), style, lw=1, label=f"T, {label}")
            ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(fd.T[j]))), style, lw=1, label=f"T, {label}")
        ax_m.loglog(w, np.abs(gd), "k-", lw=2, alpha=0.4, label="G_d")
        ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(gd))), "k-", lw=2, alpha=0.4, label="G_d")
        ax_m.set_title(f"scenario {j}", fontsize=9)
        ax_m.set_ylabel("|X/F_e| [m/N]")
        ax_p.set_ylabel("phase [deg]")
        ax_p.set_xlabel("frequency [rad/s]")
        for ax in (ax_m, ax_p):
            ax.grid(True, which="both", alpha=0.3)
        ax_m.legend(fontsize=7)
    return _png(fig)


def wall_marks(report) -> list[tuple[float, float]]:
    """``(k_e, -1/k_e)`` [N/m, m/N] at the edges of every wall interval the sampled loop loses (``report``: a :class:`synth.criteria.sampled.SampledReport`)."""
    edges = sorted({float(k) for pair in report.unstable_walls for k in pair})
    return [(k, -1.0 / k) for k in edges]


def _decade_marks(w: np.ndarray) -> np.ndarray:
    """Indices of ``w`` nearest each power of ten inside it."""
    decades = 10.0 ** np.arange(np.ceil(np.log10(w[0])), np.floor(np.log10(w[-1])) + 1)
    return np.unique([int(np.argmin(np.abs(np.log(w / d)))) for d in decades])


def _nyquist(plant, design, w, sampled) -> tuple[bytes, list]:
    from synth.criteria.certify import crossings
    from synth.model.loop import frequency_data

    fd = frequency_data(plant, design, w)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 5.5), constrained_layout=True)
    found = []
    span = 0.0
    for j, modes in enumerate(plant.modes):
        t = fd.T[j]
        hf = t[w >= 0.5 * plant.first_mode]
        span = max(span, float(np.max(np.abs(hf))))
        (line,) = ax.plot(t.real, t.imag, lw=1, label=f"T(jw), scenario {j}")
        for i in np.linspace(0, w.size - 2, 7).astype(int)[1:-1]:  # the direction of increasing w
            ax.annotate("", xy=(t[i + 1].real, t[i + 1].imag), xytext=(t[i].real, t[i].imag), arrowprops={"arrowstyle": "-|>", "color": line.get_color(), "lw": 1})
        if j == 0:
            for i in _decade_marks(w):
                ax.plot([t[i].real], [t[i].imag], ".", color=line.get_color(), ms=6)
                ax.annotate(f"{w[i]:.3g} rad/s", (t[i].real, t[i].imag), xytext=(4, -10), textcoords="offset points", fontsize=6, color=line.get_color())
        for c in crossings(plant, modes, design):
            found.append((j, c))
            ax.plot([c.value], [0.0], "ko", ms=5)
            ax.annotate(f"{c.w:.4g} rad/s, k_e = {c.wall_stiffness:.4g} N/m", (c.value, 0.0), xytext=(5, 12), textcoords="offset points", fontsize=7)
    marks = wall_marks(sampled)
    if marks:
        label = "-1/k_e, sampled loop lost: k_e = " + ", ".join(f"{k:.3g}" for k, _ in marks) + " N/m"
        ax.plot([m[1] for m in marks], [0.0] * len(marks), "rx", ms=8, mew=2, label=label)
        _wall_inset(ax, fd.T, marks)
    lim = 1.2 * max([span] + [abs(c.value) for _, c in found])
    ax.plot([-lim, 0.0], [0.0, 0.0], "r-", lw=2, alpha=0.5, label="negative real axis")
    ax.axvline(0.0, color="0.5", lw=0.5)
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("Re T [m/N]")
    ax.set_ylabel("Im T [m/N]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"Nyquist of T from {0.5 * plant.first_mode:.3g} rad/s up: {len(found)} crossing(s) of the negative real axis; arrows: increasing w", fontsize=9)
    return _png(fig), found


def _wall_inset(ax, T, marks) -> None:
    """A zoom on the origin of the Nyquist plot, where ``-1/k_e`` of stiff walls lie."""
    r = 2.0 * max(abs(x) for _, x in marks)
    ins = ax.inset_axes([0.6, 0.06, 0.36, 0.36])
    for t in T:
        ins.plot(t.real, t.imag, lw=1)
    ins.plot([-r, 0.0], [0.0, 0.0], "r-", lw=2, alpha=0.5)
    for k, x in marks:
        ins.plot([x], [0.0], "rx", ms=7, mew=2)
        ins.annotate(f"{k:.3g}", (x, 0.0), xytext=(0, 5), textcoords="offset points", fontsize=6, color="r", ha="center")
    ins.set_xlim(-r, r)
    ins.set_ylim(-r, r)
    ins.tick_params(labelsize=6)
    ins.set_title("near the origin (k_e in N/m)", fontsize=6)
    ins.grid(True, alpha=0.3)


def _block_bode(name: str, cont, disc, w, sample_time: float) -> bytes:
    """Bode of a continuous block ``cont`` (control.TransferFunction) against its sections ``disc`` run at ``sample_time``."""
    from synth.model.discretise import sos_response

    plt = _plt()
    nyquist = np.pi / sample_time
    if w[-1] < nyquist:  # up to the Nyquist frequency, where H(z) and H(s) part
        w = np.geomspace(w[0], 0.999 * nyquist, w.size)
    wd = w[w < nyquist]
    hs = np.asarray(cont(1j * w)).ravel()
    hz = sos_response(disc, wd, sample_time)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True, constrained_layout=True)
    ax_m.loglog(w, np.abs(hs), "-", lw=1.5, label=f"{name}(s)")
    ax_m.loglog(wd, np.abs(hz), "--", lw=1, label=f"{name}(z), z = exp(j w Ts)")
    ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(hs))), "-", lw=1.5, label=f"{name}(s)")
    ax_p.semilogx(wd, np.degrees(np.unwrap(np.angle(hz))), "--", lw=1, label=f"{name}(z)")
    for ax in (ax_m, ax_p):
        ax.axvline(nyquist, color="0.4", lw=0.8, ls=":", label=f"Nyquist pi/Ts = {nyquist:.4g} rad/s")
        ax.grid(True, which="both", alpha=0.3)
    ax_m.set_ylabel(f"|{name}|")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    ax_m.legend(fontsize=7)
    ax_m.set_title(f"{name}: continuous and sampled at Ts = {sample_time:g} s", fontsize=9)
    return _png(fig)


def _ratio(plant, designs, w, kp, kd) -> bytes:
    from synth.criteria.bounds import bound_curve
    from synth.model.loop import frequency_data

    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for label, d, style in designs:
        ax.loglog(w, frequency_data(plant, d, w).worst_ratio, style, lw=1, label=label)
    ax.loglog(w, bound_curve(plant, w, kp, kd), "k--", lw=1, label="gamma |delta/c|: no filter can go below")
    ax.axhline(1.0, color="r", lw=0.8, label="1 (robust below)")
    ax.set_xlabel("frequency [rad/s]")
    ax.set_ylabel("(3.55) ratio g/d")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("robust phase condition (3.55): ratio of the uncertainty radius to the admissible radius", fontsize=9)
    return _png(fig)


def _step(plant, designs) -> tuple[bytes, list]:
    import scipy.signal as sg

    from synth.model.loop import admittance_polys

    wn = np.sqrt(plant.kd / plant.md)
    zeta = plant.bd / (2 * np.sqrt(plant.kd * plant.md))
    t_end = 10.0 / (max(zeta, 0.05) * wn)
    t = np.linspace(0.0, t_end, 2001)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    _, y_gd = sg.step((np.array([1.0]), np.array([plant.md, plant.bd, plant.kd])), T=t)
    ax.plot(t, y_gd, "k-", lw=2, alpha=0.5, label="G_d")
    rows = [("G_d", f"{y_gd[-1]:.4g}", f"{100 * (np.max(y_gd) - y_gd[-1]) / y_gd[-1]:.3g} %", "0")]
    for label, d, style in designs:
        _, y = sg.step(admittance_polys(plant, plant.modes[0], d), T=t)
        ax.plot(t, y, style, lw=1, label=f"T, {label}")
        rows.append((label, f"{y[-1]:.4g}", f"{100 * (np.max(y) - y[-1]) / y[-1]:.3g} %", f"{np.max(np.abs(y - y_gd)) / abs(y_gd[-1]):.3g}"))
    ax.set_xlabel("time [s]")
    ax.set_ylabel("X for a unit step of F_e [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("step response of the contact admittance (scenario 0)", fontsize=9)
    return _png(fig), rows


def _walls_figure(reports, wall_range):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 0.8 + 0.6 * len(reports)), constrained_layout=True)
    for i, (label, rep) in enumerate(reports):
        for a, b in rep.stable_walls:
            ax.barh(i, b - a, left=a, color="tab:green", height=0.5)
        for a, b in rep.unstable_walls:
            ax.barh(i, b - a, left=a, color="tab:red", height=0.5)
    ax.set_xscale("log")
    ax.set_yticks(range(len(reports)), [r[0] for r in reports], fontsize=8)
    ax.set_xlim(wall_range[0], wall_range[1])
    ax.set_xlabel("wall stiffness k_e [N/m]  (green stable, red unstable)")
    ax.grid(True, which="both", axis="x", alpha=0.3)
    rep0 = reports[0][1]
    ax.set_title(f"sampled loop at Ts = {rep0.sample_time:g} s, {rep0.delay_samples} sample delay, H(z) by {rep0.method}", fontsize=9)
    return fig


def _walls(reports, wall_range) -> bytes:
    return _png(_walls_figure(reports, wall_range))


# ---- the report --------------------------------------------------------------------------------

def build_report(problem, design, *, status: str | None = None, progress=None, simulate_design: bool = True) -> Report:
    """Compute every section of the report of ``design`` on ``problem``.

    Parameters
    ----------
    problem : Problem
    design : Design
    status : str, optional
        The status claimed by the controller file, shown beside the one found here.
    progress : callable, optional
        ``progress(done, total, note)`` after each of :data:`STEPS` steps.
    simulate_design : bool
        Run the contact simulation (the slowest step).

    Returns
    -------
    Report
    """
    from synth.model.loop import plant_of
    from synth.seed.reproduce import hand_design
    from synth.criteria.sampled import check_sampled
    from synth.verify import assess

    done = [0]

    def tick(note):
        done[0] += 1
        if progress is not None:
            progress(done[0], STEPS, note)

    plant = plant_of(problem)
    hand = hand_design(plant, problem)
    plain = _no_q(hand)
    w = _grid(problem, plant)
    sections = []

    # 1. the problem
    d = problem.desired
    rows = [
        ("scheme", problem.scheme),
        ("manipulator mass m", _mass_text(problem.manipulator)),
        ("desired impedance", f"m_d = {d.mass:g} kg, b_d = {d.damping:g} N s/m, k_d = {d.stiffness:g} N/m"),
    ]
    for j, modes in enumerate(plant.modes):
        rows.append((f"base scenario {j}", "; ".join(f"1/({mb:g} s^2 + {bb:g} s + {kb:g}) ({np.sqrt(kb / mb):.4g} rad/s, zeta {bb / (2 * np.sqrt(kb * mb)):.3g})" for mb, bb, kb in modes)))
    rows.append(("uncertainty factor gamma", f"{problem.base.uncertainty_factor:g}"))
    if problem.scheme == "position":
        s = problem.servo
        rows.append(("servo", f"alpha in [{s.alpha.min:g}, {s.alpha.max:g}]" if s.alpha is not None else f"kp in [{s.kp.min:g}, {s.kp.max:g}] N/m, kd in [{s.kd.min:g}, {s.kd.max:g}] N s/m"))
    rows.append(("filter", f"{problem.filter.structure}, {problem.filter.sections} section(s)"))
    rows.append(("objective band", f"{problem.objective.band[0]:g}-{problem.objective.band[1]:g} rad/s"))
    rows.append(("robustness", f"phase {problem.robustness.phase}, target ratio {problem.robustness.max_ratio:g}"))
    rt = problem.runtime
    rows.append(("runtime", f"Ts = {rt.sample_time:g} s, {rt.delay_samples} sample delay, {rt.method}, walls checked {rt.wall_range[0]:g}-{rt.wall_range[1]:g} N/m"))
    sections.append(("Problem", [("p", f"Problem '{problem.name}'. Units SI, frequencies in rad/s."), ("table", (("item", "value"), rows))]))
    tick("problem")

    # 2. the design beside the hand design
    cands = [("design", design, "-"), ("hand design", hand, "-."), ("no Q", plain, ":")]
    ver = {label: assess(problem, d_, sampled=label == "design") for label, d_, _ in cands}
    from synth.synthesis.core import band_of, objective_value

    rows = []
    for label, d_, _ in cands:
        v = ver[label]
        cert = v.certificate
        cr = sum(len(sc.crossings) for sc in cert.scenarios)
        walls = "; ".join(f"[{a:.4g}, {b:.4g}]" for sc in cert.scenarios for a, b in sc.unstable_walls) or "none"
        rows.append((label, _describe(d_), f"{objective_value(plant, d_, band_of(problem)):.4g}", f"{cert.ratio.max_ratio:.4g} at {cert.ratio.at_frequency:.4g} rad/s", str(cr), walls, v.status))
    text = f"Status: {ver['design'].headline}. The hand design is the seed's rule: Q = (0.01 s + 1)/(0.1 s + 1) with the servo at its lowest setting."
    if status is not None:
        text += f" The controller file claims status '{status}'; checked here: '{ver['design'].status}'."
    sections.append(("Design", [("p", text), ("table", (("", "controller", "J", "worst (3.55) ratio", "crossings", "unstable walls (continuous) [N/m]", "status"), rows))]))
    tick("certificates")

    # 3-6. frequency and step responses
    sections.append(("Bode: T against G_d", [("figure", ("bode", _bode(plant, cands[:2], w), "Magnitude and phase of T for the design and the hand design against G_d, per base scenario"))]))
    from synth.controller.file import discrete_for
    from synth.interop import to_control

    blocks = to_control(problem, design)
    ctrl = discrete_for(problem, design, plant=plant)
    ts = ctrl.sample_time
    how = f"{ctrl.method}" + (f" prewarped at {ctrl.prewarp:.4g} rad/s" if ctrl.prewarp is not None else "")
    sections.append(("Bode: Q, and H(s) against H(z)", [
        ("figure", ("bode-q", _block_bode("Q", blocks.Q, ctrl.filter.sos, w, ts), f"The filter Q(s), and Q(z) at Ts = {ts:g} s ({how})")),
        ("figure", ("bode-h", _block_bode("H", blocks.H, ctrl.force_path.sos, w, ts), f"The force path H(s) and the H(z) that runs at Ts = {ts:g} s ({how}), up to the Nyquist frequency")),
    ]))
    sampled = check_sampled(plant, design, problem.runtime)
    ny, found = _nyquist(plant, design, w, sampled)
    txt = "No crossing of the negative real axis: contact is stable against every wall (continuous time)." if not found else "Crossings: " + "; ".join(
        f"scenario {j} at {c.w:.4g} rad/s (T = {c.value:.4g} m/N, wall {c.wall_stiffness:.4g} N/m)" for j, c in found
    )
    marks = wall_marks(sampled)
    if marks:
        txt += " Marked -1/k_e at the edges of the walls the sampled loop loses: " + ", ".join(f"k_e = {k:.4g} N/m" for k, _ in marks) + "."
    caption = "Nyquist plot of the design's T: frequency marks at each decade, arrows along increasing frequency, the negative real axis, its crossings and -1/k_e of the walls the sampled loop loses"
    sections.append(("Nyquist", [("figure", ("nyquist", ny, caption)), ("p", txt)]))
    tick("frequency responses")
    sections.append(("Robust phase condition (3.55)", [("figure", ("ratio", _ratio(plant, cands, w, design.kp, design.kd), "(3.55) ratio over frequency; below 1 is robust; the dashed bound holds for every filter")), ("p", ver["design"].certificate.ratio.method)]))
    png, rows = _step(plant, cands[:2])
    sections.append(("Step response", [("figure", ("step", png, "Step responses of G_d and of T")), ("table", (("", "final [m]", "overshoot", "max |y - y_Gd| / final"), rows))]))
    tick("step response")

    # 7. sampled loop
    reps = [(label, sampled if d_ is design else check_sampled(plant, d_, problem.runtime)) for label, d_, _ in cands]
    tick("sampled loop")
    rows = [(label, rep.summary()) for label, rep in reps]
    sections.append(("Sampled loop", [("figure", ("walls", _walls(reps, problem.runtime.wall_range), "Walls the sampled loop holds against")), ("table", (("", "sampled loop"), rows)), ("p", reps[0][1].statement())]))
    tick("walls figure")

    # 8. contact simulation
    blocks = []
    if simulate_design:
        from synth.simulate.contact import simulate

        sim = simulate(problem, design)
        s = sim.summary
        e = problem.experiment
        blocks.append(("figure", ("contact", sim._figure(), f"Contact test: wall {e.wall_stiffness:g} N/m, set-point {e.initial_penetration:g} m inside, step {e.step:g} m at {e.step_time:g} s")))
        blocks.append(("table", (("quantity", "value"), [
            ("settled", str(s["settled"])),
            ("steady force [N]", f"{s['steady_force']:.6g} (expected {s['expected_steady_force']:.6g})"),
            ("force peak-to-peak over the last second [N]", f"{s['force_p2p_last_s']:.4g}"),
            ("contact losses", str(s["contact_losses"])),
        ])))
    else:
        blocks.append(("p", "The contact simulation was not run."))
    sections.append(("Contact simulation", blocks))
    tick("contact simulation")
    return Report(f"synth report: {problem.name}", tuple(sections))


def write_report(source, out: str | Path | None = None, *, progress=None, simulate_design: bool = True) -> list[Path]:
    """Write ``report.html`` and ``report.md`` (with its PNG files) for a controller.

    Parameters
    ----------
    source : str or Path
        A ``controller.json`` written by ``synth run``.
    out : str or Path, optional
        Output folder (default: the folder of ``source``).
    progress : callable, optional
        ``progress(done, total, note)``; see :func:`build_report`.
    simulate_design : bool
        Run the contact simulation.

    Returns
    -------
    list of Path
        The files written, ``report.html`` first.
    """
    from synth.verify import read_controller

    problem, design, claimed = read_controller(str(source))
    folder = Path(out) if out is not None else Path(source).resolve().parent
    rep = build_report(problem, design, status=claimed, progress=progress, simulate_design=simulate_design)
    paths = [write_text_atomic(folder / "report.html", rep.to_html()), write_text_atomic(folder / "report.md", rep.to_markdown())]
    for name, png, _ in rep.figures():
        paths.append(write_bytes_atomic(folder / f"report-{name}.png", png))
    return paths


def _mass_text(man) -> str:
    """``10 kg``, or the range and the law's mass when the arm's mass is a range."""
    lo, hi = man.mass_range
    text = f"{lo:g} kg" if lo == hi else f"{lo:g}-{hi:g} kg"
    return text if man.law_mass is None and lo == hi else f"{text} (law built with {man.law_mass_value:.6g} kg)"
