"""Writing an identification: ``base.yaml``, ``identify.json`` and ``identify.png``, as one atomic set.

``base.yaml`` is a ``base:`` block ready for a problem file; ``identify.json`` holds the poles,
modal constants, intervals, fit error, coherence summary, library versions and the measured
FRF as a receptance (what ``base: {measured: DIR}`` reads back, :mod:`synth.identify.store`).
Frequencies in rad/s.
"""

from __future__ import annotations

import json
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from synth.atomic import write_set_atomic
from synth.identify import fit as fit_rules
from synth.identify.convert import to_receptance
from synth.identify.figure import identify_figure
from synth.identify.pipeline import GOOD_FRACTION, Identification
from synth.identify.uncertainty import COHERENCE_GOOD, GAMMA_LEVEL

__all__ = ["FILES", "FORMAT", "summary", "write_identification"]

FILES = ("base.yaml", "identify.json", "identify.png")
#: version of identify.json's layout
FORMAT = "1.0"


def _versions() -> dict:
    out = {}
    for dist in ("synth-impedance", "pyuff", "sdypy-FRF", "sdypy-EMA", "numpy", "scipy"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = None
    return out


def _coherence(ident: Identification) -> dict:
    c = ident.data.coherence
    if c is None:
        return {"given": False, "threshold": COHERENCE_GOOD}
    band = c[ident.in_band]
    return {
        "given": True,
        "threshold": COHERENCE_GOOD,
        "good_fraction_in_band": float(np.mean(band >= COHERENCE_GOOD)),
        "min_in_band": float(np.min(band)),
        "median_in_band": float(np.median(band)),
        "refused_below_fraction": GOOD_FRACTION,
    }


def summary(ident: Identification) -> dict:
    """The content of ``identify.json`` (without the measured FRF)."""
    modes = []
    for i, ((m, b, k), r) in enumerate(zip(ident.modes, ident.ranges)):
        p = ident.poles[i]
        modes.append(
            {
                "natural_frequency": float(np.sqrt(k / m)),
                "damping_ratio": float(b / (2 * np.sqrt(k * m))),
                "pole": [float(p.real), float(p.imag)],
                "modal_constant": float(ident.constants[i]),
                "mass": m,
                "damping": b,
                "stiffness": k,
                "stable_orders": ident.pole_fit.groups[i].count,
                "ranges": {
                    "natural_frequency": list(r.w),
                    "damping_ratio": list(r.zeta),
                    "mass": list(r.mass),
                    "damping": list(r.damping()),
                    "stiffness": list(r.stiffness()),
                },
            }
        )
    rules = {
        name: getattr(fit_rules, name)
        for name in ("ORDERS", "ZETA_MAX", "FREQUENCY_TOLERANCE", "DAMPING_TOLERANCE", "PERSISTENCE", "EDGE")
    }
    return {
        "format": FORMAT,
        "source": ident.source,
        "kind": ident.data.kind,
        "hits": ident.data.hits,
        "band": list(ident.band),
        "window_decay": ident.data.window_decay,
        "modes": modes,
        "base": ident.base_block(),
        "fixed_in_box": ident.fixed,
        "uncertainty_factor": ident.gamma,
        "gamma_level": GAMMA_LEVEL,
        "fit_relative_residual": ident.residual,
        "coherence": _coherence(ident),
        "stabilisation": {k.lower(): v for k, v in rules.items()},
        "versions": _versions(),
    }


def _measured(ident: Identification) -> dict:
    d = ident.data
    g = to_receptance(d.w, d.frf, d.kind)
    return {
        "w": d.w.tolist(),
        "receptance_real": g.real.tolist(),
        "receptance_imag": g.imag.tolist(),
        "coherence": None if d.coherence is None else d.coherence.tolist(),
        "coherence_threshold": COHERENCE_GOOD,
    }


def _yaml(ident: Identification) -> str:
    import yaml  # heavy import

    head = (
        f"# identified by synth identify from {Path(ident.source).name}: "
        "modes by LSCF/LSFD, intervals and gamma as in identify.json\n"
    )
    return head + yaml.safe_dump({"base": ident.base_block()}, sort_keys=False)


def write_identification(ident: Identification, out: str | Path) -> list[Path]:
    """Write ``base.yaml``, ``identify.json`` and ``identify.png`` into ``out`` (one atomic set)."""
    text = json.dumps({**summary(ident), "measured": None}, indent=1, allow_nan=False)
    # the measured FRF's long arrays on one line each
    measured = ",\n  ".join(f"{json.dumps(k)}: {json.dumps(v, allow_nan=False)}" for k, v in _measured(ident).items())
    text = text.replace('"measured": null', '"measured": {\n  ' + measured + "\n }")
    files = {
        "base.yaml": _yaml(ident).encode(),
        "identify.png": identify_figure(ident),
        "identify.json": (text + "\n").encode(),
    }
    return write_set_atomic(out, files, last="identify.json")
