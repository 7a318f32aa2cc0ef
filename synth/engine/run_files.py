"""Files of a MuJoCo run: the one-DOF simulator's three, the model, both traces, a picture.

``DIR/timeseries.csv``, ``DIR/contact.png`` and ``DIR/summary.json`` as
:meth:`synth.simulate.shared.Simulation.write` writes them, ``DIR/model.xml`` (the MJCF that
ran), ``DIR/compare.png`` (contact force and base acceleration of the MuJoCo run beside
the one-DOF sampled simulation of the same controller) and, when MuJoCo can open an
OpenGL context (``MUJOCO_GL=egl`` or ``osmesa``), ``DIR/rig.png``: the rig at the
contact pose. ``summary.json`` gains ``one_dof`` (the same keys for the one-DOF run)
and ``agree`` (whether each verdict and figure agrees within the stated tolerance).

Terms: *seed*, *rig*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path

from synth.atomic import write_bytes_atomic, write_text_atomic
from synth.engine.contact_test import EngineRun
from synth.extras import require
from synth.plots import compare_figure, image_png
from synth.simulate.shared import Simulation

__all__ = ["KEYS", "compare_figure", "comparison", "render_rig", "write_engine_run"]

#: the summary keys both simulators report and the comparison covers
KEYS = ("settled", "force_p2p_last_s", "contact_losses", "steady_force")


def comparison(engine: dict, one_dof: dict) -> dict:
    """Per key of :data:`KEYS`: do the two summaries agree?

    ``settled`` and ``contact_losses`` must be equal; ``steady_force`` within 1 % of the
    expected steady force; ``force_p2p_last_s`` within 1 % of the force step or 20 %
    of the larger value.
    """
    step = max(abs(engine["force_step"]), 1e-12)
    p2p_a, p2p_b = engine["force_p2p_last_s"], one_dof["force_p2p_last_s"]
    return {
        "settled": engine["settled"] == one_dof["settled"],
        "contact_losses": engine["contact_losses"] == one_dof["contact_losses"],
        "steady_force": abs(engine["steady_force"] - one_dof["steady_force"])
        <= 0.01 * max(abs(engine["expected_steady_force"]), 1e-12),
        "force_p2p_last_s": abs(p2p_a - p2p_b) <= max(0.01 * step, 0.2 * max(p2p_a, p2p_b)),
    }


def render_rig(run: EngineRun, *, width: int = 640, height: int = 480) -> tuple[bytes | None, str]:
    """PNG of the rig at its contact pose from above, or ``(None, why)`` without an OpenGL backend.

    MuJoCo chooses its OpenGL backend when it is first imported, from ``MUJOCO_GL``; without
    ``MUJOCO_GL=egl`` or ``osmesa`` set before the process starts there is no picture.
    """
    backend = os.environ.get("MUJOCO_GL", "")
    if backend.lower() not in ("egl", "osmesa"):
        return None, "no rig picture: set MUJOCO_GL=egl or MUJOCO_GL=osmesa (headless OpenGL) to render one"
    try:
        mujoco = require("mujoco")  # heavy optional library

        model = mujoco.MjModel.from_xml_string(run.model_xml)
        data = mujoco.MjData(model)
        nb = len(run.summary["engine"]["base_modes"])
        data.qpos[nb:] = run.summary["engine"]["pose"]
        mujoco.mj_forward(model, data)
        with mujoco.Renderer(model, height, width) as renderer:
            renderer.update_scene(data, camera="top")
            pixels = renderer.render()
    except Exception as exc:  # noqa: BLE001 - no GL library, display or device (PyOpenGL, GLFW and MuJoCo raise their own types): the picture is optional
        return (
            None,
            f"no rig picture: MuJoCo could not open an OpenGL context with MUJOCO_GL={backend} ({type(exc).__name__})",
        )
    return image_png(pixels), f"rig picture rendered with MUJOCO_GL={backend}"


def write_engine_run(
    out_dir: str | Path, run: EngineRun, one_dof: Simulation | None = None, *, picture: bool = False
) -> tuple[list[Path], str | None]:
    """Write the run's files into ``out_dir`` atomically; returns the paths and the picture's note."""
    out = Path(out_dir)
    summary = dict(run.summary)
    if one_dof is not None:
        summary["one_dof"] = {k: one_dof.summary[k] for k in KEYS}
        summary["agree"] = comparison(run.summary, one_dof.summary)
    sim = replace(run.simulation, summary=summary)
    paths = sim.write(out)
    paths.append(write_text_atomic(out / "model.xml", run.model_xml))
    if one_dof is not None:
        paths.append(
            write_bytes_atomic(out / "compare.png", compare_figure(run.simulation, one_dof, run.simulation.title))
        )
    note = None
    if picture:
        png, note = render_rig(run)
        if png is not None:
            paths.append(write_bytes_atomic(out / "rig.png", png))
    return paths, note
