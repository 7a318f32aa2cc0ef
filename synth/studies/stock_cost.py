"""What staying stock costs: the stock admittance_controller designed, the seed's law, and the naive stock setting.

For each ``law: admittance_controller`` problem: the best stock-parameter design
(:func:`synth.synthesis.stock.synthesize_stock`), the seed's law with one lag section on the
same problem (``law: seed``, the same servo, base, runtime and requirement), and the naive
stock setting (the desired impedance put straight into the stock controller, smoothing
``c = 0.05``). Each row: status, ``J``, the walls the sampled loop holds from the softest
checked one up [N/m], the walls where it is unstable [N/m], the worst (3.55) ratio and the
crossings of the negative real axis, and the sampled loop's margins on the arm's mass when
``runtime.wall_stiffness`` is required.

Run ``python -m synth.studies.stock_cost [PROBLEM.yaml ...]`` (default: the shipped
``problems/stock-*.yaml``); it prints a Markdown table.

Terms: *seed*, *(3.55)*, *stock*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from synth.model.plant import plant_of
from synth.problem.spec import Problem, load_problem
from synth.synthesis.core import synthesize
from synth.synthesis.objective import score
from synth.synthesis.stock import naive_design
from synth.verdict import assess

__all__ = ["Row", "seed_law_problem", "rows_of", "table", "main"]


@dataclass(frozen=True)
class Row:
    """One design of one problem (walls in N/m)."""

    problem: str
    design: str
    status: str
    objective: float
    held: tuple[float, float] | None
    unstable: tuple[tuple[float, float], ...]
    max_ratio: float
    crossings: int
    arm_mass: tuple[float, float] | None
    parameters: str


def seed_law_problem(problem: Problem) -> Problem:
    """The same problem with the seed's law: ``law: seed``, no ``admittance``, one lag section."""
    data = problem.model_dump(mode="python")
    data.pop("admittance", None)
    data["law"] = "seed"
    data["name"] = problem.name + "-seed-law"
    data["filter"] = {"structure": "lag", "sections": 1, "tau": {"min": 1e-3, "max": 10.0}}
    return load_problem(data)


def _row(problem: Problem, label: str, design, status: str, objective: float, verdict, sampled=None) -> Row:
    sampled = verdict.sampled if sampled is None else sampled
    cert = verdict.certificate
    margins = None if sampled is None or sampled.margins is None else sampled.margins["changes"]["arm_mass"]
    if hasattr(design, "admittance"):
        a = design.admittance()
        params = (
            f"M {a['mass']:.4g} kg, zeta {a['damping_ratio']:.3g}, K {a['stiffness']:.4g} N/m, "
            f"D {a['damping']:.4g} N s/m, c {a['filter_coefficient']:.3g}"
        )
    else:
        params = f"kp {design.kp:.5g}, kd {design.kd:.5g}, Q " + ", ".join(
            f"({n[0]:.3g} s + 1)/({d[0]:.3g} s + 1)" for n, d in design.sections
        )
    return Row(
        problem.name,
        label,
        status,
        float(objective),
        None if sampled is None else sampled.stable_wall_range,
        () if sampled is None else sampled.unstable_walls,
        float(cert.ratio.max_ratio),
        sum(len(sc.crossings) for sc in cert.scenarios),
        None if margins is None else (margins["decrease"], margins["increase"]),
        params,
    )


def rows_of(problem: Problem) -> list[Row]:
    """The three rows of one ``law: admittance_controller`` problem."""
    stock = synthesize(problem)
    seed_problem = seed_law_problem(problem)
    seed = synthesize(seed_problem)
    naive = naive_design(problem, 0.05)
    nv = assess(problem, naive, sampled=True, margins=True)
    out = [_row(problem, "stock, designed", stock.design, stock.status, stock.objective, stock.verdict, stock.sampled)]
    if seed.design is not None:
        sv = assess(seed_problem, seed.design, sampled=True, margins=True)
        out.append(_row(problem, "seed law (lag Q)", seed.design, seed.status, seed.objective, sv))
    out.append(_row(problem, "stock, naive (c = 0.05)", naive, nv.status, score(problem, naive, plant_of(problem)), nv))
    return out


def _walls(pairs) -> str:
    return ", ".join(f"{a:.3g}-{b:.3g}" for a, b in pairs) or "none"


def table(rows: list[Row]) -> str:
    """The rows as a Markdown table."""
    head = (
        "| problem | design | status | J | walls held from the softest [N/m] | unstable walls "
        "[N/m] | worst (3.55) ratio | crossings | arm mass margin | parameters |"
    )
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        held = "none" if r.held is None else f"{r.held[0]:.3g}-{r.held[1]:.3g}"
        margin = "" if r.arm_mass is None else f"-{100 * r.arm_mass[0]:.3g} % / +{100 * r.arm_mass[1]:.3g} %"
        lines.append(
            f"| {r.problem} | {r.design} | {r.status} | {r.objective:.3g} | {held} | "
            f"{_walls(r.unstable)} | {r.max_ratio:.3g} | {r.crossings} | {margin} | {r.parameters} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Print the table for the problem files given (default: ``problems/stock-*.yaml``)."""
    args = sys.argv[1:] if argv is None else argv
    paths = [Path(a) for a in args] or sorted((Path(__file__).resolve().parents[2] / "problems").glob("stock-*.yaml"))
    rows = [r for p in paths for r in rows_of(load_problem(p))]
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
