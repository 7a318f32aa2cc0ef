"""A design synthesized without the runtime's force smoothing, judged with each smoothing c: prints figures.

    python benchmarks/bench_filter_verdict.py                      # problems/seed-sampled-1e5.yaml
    python benchmarks/bench_filter_verdict.py problems/OTHER.yaml  # a problem with runtime.wall_stiffness

For each c: the (3.55) ratio with the smoothing's continuous equivalent ``1/(tau s + 1)``,
``tau = -Ts/ln(1 - c)`` [s], put in the continuous loop by hand, and the exact sampled loop
(the smoothing ``c z/(z - (1 - c))`` in it) on the required walls [N/m]: whether they hold,
how far from the low end, the worst decay rate [1/s]. The evidence for judging the
smoothing in the sampled loop only (docs/search.md).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    import synth
    from synth.criteria.certify import certify
    from synth.criteria.sampled_loop import check_sampled
    from synth.model.plant import filter_time_constant, plant_of

    args = sys.argv[1:] if argv is None else argv
    base = synth.load_problem(args[0] if args else ROOT / "problems" / "seed-sampled-1e5.yaml")
    design = synth.synthesize(base).design
    for c in (1.0, 0.99, 0.8, 0.5, 0.2, 0.05):
        data = base.model_dump(mode="json", exclude_none=True)
        data["runtime"].pop("force_filter", None)
        if c < 1.0:
            data["runtime"]["force_filter"] = {"coefficient": c}
        prob = synth.load_problem(data)
        lagged = dataclasses.replace(plant_of(prob), tau_f=filter_time_constant(c, prob.runtime.sample_time))
        cert = certify(lagged, design, w_min=prob.grid.w_min, w_max=prob.grid.w_max)
        rep = check_sampled(
            plant_of(prob), design, prob.runtime.model_copy(update={"wall_range": tuple(prob.runtime.wall_stiffness)})
        )
        worst = max(sc.worst_sigma for sc in rep.scenarios)
        held = rep.stable_wall_range
        print(
            f"c = {c:5.2f}  tau = {lagged.tau_f:.4g} s  (3.55) ratio with the lag "
            f"{cert.ratio.max_ratio:.4g} at {cert.ratio.at_frequency:.4g} rad/s"
            f"  | sampled, smoothing exact: required walls {'held' if rep.required_holds else 'NOT held'},"
            f" stable {'nowhere from the low end' if held is None else f'{held[0]:.4g}-{held[1]:.4g} N/m'}, "
            f"worst sigma {worst:.4g} 1/s",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
