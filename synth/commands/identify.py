"""``synth identify MEASUREMENT --out DIR``: the base's modes and their uncertainty from a hammer test or an FRF.

The *base* is the flexible structure the manipulator stands on; a problem models its compliance
as a sum of *modes* ``1/(m s^2 + b s + k)`` (mass [kg], damping [N s/m], stiffness [N/m]). A
*hammer test* strikes the base with an instrumented hammer and records the force and the response
(UFF type 1 time histories); an *FRF* is a measured frequency response (UFF type 4 or CSV), a
receptance, mobility or accelerance (``--kind`` when the file does not say). The fit
(:func:`synth.identify.identify`) gives the modes, an interval for each of their parameters and the
*uncertainty factor* gamma >= 1, the largest ratio of the measured magnitude to the fitted one where
the base matters (a problem's ``base.uncertainty_factor``). The command writes ``base.yaml`` (a
``base:`` block ready for a problem file), ``identify.json`` and ``identify.png`` into ``DIR`` as
one set. Frequencies in rad/s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from synth.commands.output import add_output_options, emit_json, result
from synth.errors import ProblemError

__all__ = ["add_arguments", "run", "parse_band"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "measurement", help="UFF 58 file (FRF, function type 4, or force and response time histories, type 1) or CSV"
    )
    p.add_argument("--out", metavar="DIR", required=True, help="output folder: base.yaml, identify.json, identify.png")
    p.add_argument(
        "--kind",
        choices=("receptance", "mobility", "accelerance"),
        help="what the FRF or response is, when the file does not say",
    )
    p.add_argument(
        "--modes", type=int, metavar="N", help="keep the N most persistent stable modes (default: every stable one)"
    )
    p.add_argument("--band", metavar="LO:HI", help="fitting band [rad/s] (default: where the coherence is good)")
    p.add_argument(
        "--exp-window",
        type=float,
        metavar="P",
        help="exponential window on the response ending at P in (0, 1] (time histories; its damping is taken off)",
    )
    add_output_options(p)


def parse_band(text: str | None) -> tuple[float, float] | None:
    """``"LO:HI"`` [rad/s] as a pair of floats; a :class:`ProblemError` naming ``--band`` otherwise."""
    if text is None:
        return None
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise ProblemError("--band", f"{text!r} is not LO:HI", "give two frequencies [rad/s] such as 10:300") from None
    if not (0.0 < lo < hi < float("inf")):
        raise ProblemError("--band", f"{text!r} is not 0 < LO < HI", "give two increasing positive frequencies [rad/s]")
    return lo, hi


def run(args) -> int:
    from synth.identify import identify
    from synth.identify.write import summary, write_identification

    if args.modes is not None and not 1 <= args.modes <= 8:
        raise ProblemError("--modes", f"must be 1 to 8 (got {args.modes})", "give how many modes to keep")
    if args.exp_window is not None and not 0.0 < args.exp_window <= 1.0:
        raise ProblemError(
            "--exp-window", f"must be in (0, 1] (got {args.exp_window:g})", "give the window's end value, e.g. 0.1"
        )
    ident = identify(
        args.measurement, kind=args.kind, modes=args.modes, band=parse_band(args.band), exponential=args.exp_window
    )
    files = write_identification(ident, Path(args.out))
    lines = [
        f"identified {len(ident.modes)} mode(s) in {ident.band[0]:.4g}-{ident.band[1]:.4g} rad/s "
        f"(fit residual {100 * ident.residual:.2g}%, uncertainty_factor {ident.gamma:.4g})"
    ]
    for i, ((m, b, k), w, z) in enumerate(zip(ident.modes, ident.natural_frequencies, ident.damping_ratios)):
        lines.append(
            f"  mode {i + 1}: {w:.6g} rad/s, zeta {z:.4g}: mass {m:.6g} kg, "
            f"damping {b:.6g} N s/m, stiffness {k:.6g} N/m"
        )
    lines.append(f"box: {ident.fixed}; wrote " + ", ".join(str(f) for f in files))
    result(args, lines)
    emit_json(args, {**summary(ident), "files": [str(f) for f in files]})
    return 0
