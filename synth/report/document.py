"""A report a person can read for one design: ``report.html`` (self-contained) and ``report.md``.

:func:`write_report` takes a ``controller.json`` (or a problem and a design) and
writes, into one folder,

- ``report.html``: one file, every figure embedded as a base64 PNG, no external
  resources; a small inline script marks the page when every image has
  decoded (``data-images`` on ``<body>``) and records any script error
  (``data-errors``), so a headless browser can check it;
- ``report.md``: the same text, its figures as ``report-*.png`` beside it.

Sections: the problem; the design next to the seed's hand design
(:func:`synth.seed.rig.hand_design`) and the loop without Q; Bode plots of
``T`` against ``G_d`` for every base scenario; Bode plots of ``Q`` and of
``H(s)`` against the ``H(z)`` that runs at the runtime's ``Ts``; the Nyquist plot
with frequency marks, arrows along increasing frequency, the negative real axis,
its crossings and ``-1/k_e`` of the walls the sampled loop loses; the (3.55) ratio over frequency with the
bound no filter can beat; the step response; the sampled loop's wall ranges (log axis);
the contact simulation. Frequencies in rad/s, walls in N/m, forces in N.

Terms: *seed*, *(3.55)*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synth.atomic import write_bytes_atomic, write_text_atomic
from synth.controller.file import discrete_for
from synth.criteria.sampled_loop import check_sampled
from synth.interop import to_control
from synth.model.plant import plant_of
from synth.model.stock_law import StockDesign
from synth.problem.kinds import Scheme
from synth.report.figures import block_bode, bode, nyquist, ratio, step, wall_marks, walls
from synth.seed.rig import hand_design
from synth.simulate.contact import simulate
from synth.simulate.shared import without_q
from synth.synthesis.objective import band_of, objective_value
from synth.synthesis.stock import naive_design
from synth.verdict import assess, describe_design
from synth.verify import read_controller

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
            "<style>body{font-family:sans-serif;max-width:1100px;margin:2em "
            "auto;padding:0 1em;color:#222;background:#fff}"
            "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid "
            "#bbb;padding:4px 8px;text-align:left;vertical-align:top}"
            "th{background:#eee}img{max-width:100%;border:1px solid "
            "#ddd}figure{margin:1.5em 0}figcaption{font-size:90%;color:#444}"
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
                    parts.append(
                        f'<figure><img alt="{e(caption)}" data-name="{e(name)}" '
                        f'src="data:image/png;base64,{data}"><figcaption>{e(caption)}</figcaption></figure>'
                    )
            parts.append("</section>")
        parts.append(
            "<script>window.addEventListener('load',function(){var im=document.images,n=0;"
            "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0){n++;}}"
            "document.body.setAttribute('data-images',n+'/'+im.length);});</script>"
        )
        parts.append("</body></html>")
        return "\n".join(parts) + "\n"


def _grid(problem, plant) -> np.ndarray:
    """[rad/s] The report's frequency grid: the problem's, widened to a decade below and 20 times above the first
    base mode."""
    lo = min(problem.grid.w_min, 0.1 * plant.first_mode)
    hi = max(problem.grid.w_max, 20.0 * plant.first_mode)
    return np.geomspace(lo, hi, 3000)


def _problem_section(problem, plant):
    d = problem.desired
    rows = [
        ("scheme", problem.scheme),
        ("manipulator mass m", _mass_text(problem.manipulator)),
        ("desired impedance", f"m_d = {d.mass:g} kg, b_d = {d.damping:g} N s/m, k_d = {d.stiffness:g} N/m"),
    ]
    for j, modes in enumerate(plant.modes):
        rows.append(
            (
                f"base scenario {j}",
                "; ".join(
                    f"1/({mb:g} s^2 + {bb:g} s + {kb:g}) ({np.sqrt(kb / mb):.4g} rad/s, "
                    f"zeta {bb / (2 * np.sqrt(kb * mb)):.3g})"
                    for mb, bb, kb in modes
                ),
            )
        )
    rows.append(("uncertainty factor gamma", f"{problem.base.uncertainty_factor:g}"))
    if problem.scheme == Scheme.POSITION:
        s = problem.servo
        rows.append(
            (
                "servo",
                f"alpha in [{s.alpha.min:g}, {s.alpha.max:g}]"
                if s.alpha is not None
                else f"kp in [{s.kp.min:g}, {s.kp.max:g}] N/m, kd in [{s.kd.min:g}, {s.kd.max:g}] N s/m",
            )
        )
    rows.append(("filter", f"{problem.filter.structure}, {problem.filter.sections} section(s)"))
    rows.append(("objective band", f"{problem.objective.band[0]:g}-{problem.objective.band[1]:g} rad/s"))
    rows.append(("robustness", f"phase {problem.robustness.phase}, target ratio {problem.robustness.max_ratio:g}"))
    rt = problem.runtime
    rows.append(
        (
            "runtime",
            f"Ts = {rt.sample_time:g} s, {rt.delay_samples} sample delay, {rt.method}, "
            f"walls checked {rt.wall_range[0]:g}-{rt.wall_range[1]:g} N/m",
        )
    )
    return (
        "Problem",
        [("p", f"Problem '{problem.name}'. Units SI, frequencies in rad/s."), ("table", (("item", "value"), rows))],
    )


def _design_section(problem, plant, cands, status):
    """The design beside the hand design and no Q; returns the section and the assessments by label."""
    ver = {label: assess(problem, d_) for label, d_, _ in cands}
    rows = []
    for label, d_, _ in cands:
        v = ver[label]
        cert = v.certificate
        cr = sum(len(sc.crossings) for sc in cert.scenarios)
        unstable = "; ".join(f"[{a:.4g}, {b:.4g}]" for sc in cert.scenarios for a, b in sc.unstable_walls) or "none"
        rows.append(
            (
                label,
                describe_design(d_),
                f"{objective_value(plant, d_, band_of(problem)):.4g}",
                f"{cert.ratio.max_ratio:.4g} at {cert.ratio.at_frequency:.4g} rad/s",
                str(cr),
                unstable,
                v.status,
            )
        )
    if isinstance(cands[0][1], StockDesign):
        a = cands[0][1].admittance()
        text = (
            f"Status: {ver['design'].headline}. The stock admittance_controller with "
            f"mass {a['mass']:.6g} kg, damping_ratio "
            f"{a['damping_ratio']:.6g}, stiffness {a['stiffness']:.6g} N/m "
            f"(damping {a['damping']:.6g} N s/m), filter_coefficient "
            f"{a['filter_coefficient']:.6g}; beside it the naive setting: the "
            "desired impedance put straight into it, c = 0.05."
        )
    else:
        text = (
            f"Status: {ver['design'].headline}. The hand design is the seed's rule: Q = "
            "(0.01 s + 1)/(0.1 s + 1) with the servo at its lowest setting."
        )
    if status is not None:
        text += f" The controller file claims status '{status}'; checked here: '{ver['design'].status}'."
    head = ("", "controller", "J", "worst (3.55) ratio", "crossings", "unstable walls (continuous) [N/m]", "status")
    return ("Design", [("p", text), ("table", (head, rows))]), ver


def _block_section(problem, plant, design, w):
    blocks = to_control(problem, design)
    ctrl = discrete_for(problem, design, plant=plant)
    ts = ctrl.sample_time
    how = f"{ctrl.method}" + (f" prewarped at {ctrl.prewarp:.4g} rad/s" if ctrl.prewarp is not None else "")
    return (
        "Bode: Q, and H(s) against H(z)",
        [
            (
                "figure",
                (
                    "bode-q",
                    block_bode("Q", blocks.Q, ctrl.filter.sos, w, ts),
                    f"The filter Q(s), and Q(z) at Ts = {ts:g} s ({how})",
                ),
            ),
            (
                "figure",
                (
                    "bode-h",
                    block_bode("H", blocks.H, ctrl.force_path.sos, w, ts),
                    f"The force path H(s) and the H(z) that runs at Ts = {ts:g} s ({how}), up to the Nyquist frequency",
                ),
            ),
        ],
    )


def _nyquist_section(plant, design, w, sampled):
    ny, found = nyquist(plant, design, w, sampled)
    txt = (
        "No crossing of the negative real axis: contact is stable against every wall (continuous time)."
        if not found
        else "Crossings: "
        + "; ".join(
            f"scenario {j} at {c.w:.4g} rad/s (T = {c.value:.4g} m/N, wall {c.wall_stiffness:.4g} N/m)"
            for j, c in found
        )
    )
    marks = wall_marks(sampled)
    if marks:
        txt += (
            " Marked -1/k_e at the edges of the walls the sampled loop loses: "
            + ", ".join(f"k_e = {k:.4g} N/m" for k, _ in marks)
            + "."
        )
    caption = (
        "Nyquist plot of the design's T: frequency marks at each decade, arrows along increasing frequency, "
        "the negative real axis, its crossings and -1/k_e of the walls the sampled loop loses"
    )
    return ("Nyquist", [("figure", ("nyquist", ny, caption)), ("p", txt)])


def _sampled_section(problem, reps):
    rows = [(label, rep.summary()) for label, rep in reps]
    return (
        "Sampled loop",
        [
            ("figure", ("walls", walls(reps, problem.runtime.wall_range), "Walls the sampled loop holds against")),
            ("table", (("", "sampled loop"), rows)),
            ("p", reps[0][1].statement()),
        ],
    )


def _contact_section(problem, design, simulate_design: bool):
    if not simulate_design:
        return ("Contact simulation", [("p", "The contact simulation was not run.")])
    sim = simulate(problem, design)
    s = sim.summary
    e = problem.experiment
    return (
        "Contact simulation",
        [
            (
                "figure",
                (
                    "contact",
                    sim.figure(),
                    f"Contact test: wall {e.wall_stiffness:g} N/m, set-point {e.initial_penetration:g} m "
                    f"inside, step {e.step:g} m at {e.step_time:g} s",
                ),
            ),
            (
                "table",
                (
                    ("quantity", "value"),
                    [
                        ("settled", str(s["settled"])),
                        ("steady force [N]", f"{s['steady_force']:.6g} (expected {s['expected_steady_force']:.6g})"),
                        ("force peak-to-peak over the last second [N]", f"{s['force_p2p_last_s']:.4g}"),
                        ("contact losses", str(s["contact_losses"])),
                    ],
                ),
            ),
        ],
    )


def _bode_section(plant, cands, w):
    """The Bode section: ``T`` of the design and the hand design against ``G_d`` on ``w`` [rad/s]."""
    caption = "Magnitude and phase of T for the design and the hand design against G_d, per base scenario"
    return ("Bode: T against G_d", [("figure", ("bode", bode(plant, cands[:2], w), caption))])


def _step_section(plant, cands):
    """The step-response section: the figure and the table of final value [m], overshoot and deviation."""
    png, rows = step(plant, cands[:2])
    return (
        "Step response",
        [
            ("figure", ("step", png, "Step responses of G_d and of T")),
            ("table", (("", "final [m]", "overshoot", "max |y - y_Gd| / final"), rows)),
        ],
    )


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
    done = [0]

    def tick(note):
        done[0] += 1
        if progress is not None:
            progress(done[0], STEPS, note)

    plant = plant_of(problem)
    stock = isinstance(design, StockDesign)
    w = _grid(problem, plant)
    sections = [_problem_section(problem, plant)]
    tick("problem")
    if stock:  # the stock law has no Q: beside it the naive stock setting
        cands = [("design", design, "-"), ("naive stock", naive_design(problem), "-.")]
    else:
        hand = hand_design(plant, problem)
        cands = [("design", design, "-"), ("hand design", hand, "-."), ("no Q", without_q(hand), ":")]
    section, ver = _design_section(problem, plant, cands, status)
    sections.append(section)
    tick("certificates")
    sections.append(_bode_section(plant, cands, w))
    if not stock:  # the stock law runs its own update, not a discretised H(z)
        sections.append(_block_section(problem, plant, design, w))
    sampled = check_sampled(plant, design, problem.runtime)
    sections.append(_nyquist_section(plant, design, w, sampled))
    tick("frequency responses")
    caption = "(3.55) ratio over frequency; below 1 is robust; the dashed bound holds for every filter" + (
        " of the seed's law (not a bound of the stock law's)" if stock else ""
    )
    sections.append(
        (
            "Robust phase condition (3.55)",
            [
                ("figure", ("ratio", ratio(plant, cands, w, design.kp, design.kd), caption)),
                ("p", ver["design"].certificate.ratio.method),
            ],
        )
    )
    sections.append(_step_section(plant, cands))
    tick("step response")
    reps = [(label, sampled if d_ is design else check_sampled(plant, d_, problem.runtime)) for label, d_, _ in cands]
    tick("sampled loop")
    sections.append(_sampled_section(problem, reps))
    tick("walls figure")
    sections.append(_contact_section(problem, design, simulate_design))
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
    problem, design, claimed = read_controller(str(source))
    folder = Path(out) if out is not None else Path(source).resolve().parent
    rep = build_report(problem, design, status=claimed, progress=progress, simulate_design=simulate_design)
    paths = [
        write_text_atomic(folder / "report.html", rep.to_html()),
        write_text_atomic(folder / "report.md", rep.to_markdown()),
    ]
    for name, png, _ in rep.figures():
        paths.append(write_bytes_atomic(folder / f"report-{name}.png", png))
    return paths


def _mass_text(man) -> str:
    """``10 kg``, or the range and the law's mass when the arm's mass is a range; for an arm its masses along the
    normal over its poses."""
    if getattr(man, "arm", None) is not None:
        from synth.model.arm import arm_masses

        am = arm_masses(man)
        poses = f"{len(am.check_masses)} poses" if len(am.check_masses) > 1 else "one pose"
        law = "the pose's" if am.law_mass is None else f"{am.law_mass:.6g} kg"
        every = np.r_[am.masses, am.check_masses]
        return (
            f"arm at {poses}, {float(every.min()):.4g}-{float(every.max()):.4g} kg "
            f"along the normal (law built with {law})"
        )
    lo, hi = man.mass_range
    text = f"{lo:g} kg" if lo == hi else f"{lo:g}-{hi:g} kg"
    return text if man.law_mass is None and lo == hi else f"{text} (law built with {man.law_mass_value:.6g} kg)"
