"""python-control in and out: a design's blocks as ``control.TransferFunction``, base modes from them.

Out: :func:`to_control` returns, for a design on its problem,

- ``T``: the contact admittance ``X/F_e`` [m/N] per base scenario (continuous,
  :func:`synth.model.loop.admittance_polys`, not reduced);
- ``Q``: the filter; ``prefilter``: ``G_f`` (position scheme) or the force
  feed-forward ``(m/m_d)/Q - 1`` (force scheme), :func:`synth.model.loop.prefilter_polys`;
- ``H``: the force path that runs, :func:`synth.model.law.force_path`;
- ``Q_d``, ``prefilter_d``, ``H_d``: the same blocks sampled at the runtime's
  ``sample_time`` [s] by :func:`synth.controller.file.discrete_for` (Tustin
  prewarped at the first base mode, or the problem's ``runtime`` settings), so
  ``H_d`` has exactly the ``num``/``den`` that ``controller.json`` records.

In: :func:`mode_from_control` reads a base mode ``1/(m s^2 + b s + k)`` from a
``control.TransferFunction``; :func:`with_base` puts such modes into a problem.

Frequencies are in rad/s; ``TransferFunction`` objects evaluate at ``s = j w`` or
``z = exp(j w Ts)`` with ``tf(1j * w)`` / ``tf(np.exp(1j * w * Ts))``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from synth.controller.file import ControllerFile, discrete_for
from synth.controller.file import load_controller as read_controller_file
from synth.errors import DesignError, ProblemError
from synth.model.law import force_path
from synth.model.loop import admittance_polys, filter_polys, prefilter_polys
from synth.model.plant import plant_of
from synth.problem.kinds import Scheme
from synth.problem.spec import load_problem
from synth.result import Result
from synth.verdict import Verification

__all__ = ["ControlBlocks", "to_control", "mode_from_control", "with_base", "load_controller"]


@dataclass(frozen=True)
class ControlBlocks:
    """The blocks of a design as ``control.TransferFunction`` objects.

    Attributes
    ----------
    T : tuple of TransferFunction
        Contact admittance [m/N], one per base scenario of :func:`synth.model.loop.plant_of`.
    Q, prefilter, H : TransferFunction
        Continuous filter, prefilter (``prefilter_kind``) and force path.
    Q_d, prefilter_d, H_d : TransferFunction
        The same, discrete with ``dt = sample_time``.
    prefilter_kind : {"G_f", "force_feedforward"}
    sample_time : float
        [s].
    method : {"tustin", "zoh"}
    prewarp : float or None
        [rad/s].
    kp, kd : float
        Gains on the measured relative position [N/m] and velocity [N s/m] of the sampled law.
    """

    T: tuple
    Q: Any
    prefilter: Any
    H: Any
    Q_d: Any
    prefilter_d: Any
    H_d: Any
    prefilter_kind: str
    sample_time: float
    method: str
    prewarp: float | None
    kp: float
    kd: float


def load_controller(path: str | Path):
    """Read a ``controller.json`` and rebuild its problem and design.

    The one loader of controller files (:func:`synth.controller.file.load_controller`).

    Returns
    -------
    synth.controller.file.ControllerFile
        ``.data`` the file's content, ``.problem``, ``.plant``, ``.design`` (None when infeasible), ``.status``.

    Raises
    ------
    DesignError
        When the file is missing, is not JSON, or does not describe a controller.
    """
    return read_controller_file(path)


def _problem_and_design(source, design):
    """``(problem, design)`` of a Result, a ControllerFile, a Verification, a controller path, or a problem with a
    design."""
    if design is not None:
        return load_problem(source), design
    if isinstance(source, (str, Path)):
        source = load_controller(source)
    if isinstance(source, (Result, ControllerFile, Verification)):
        if source.design is None:
            raise DesignError("the result holds no design (infeasible); there is nothing to convert")
        return source.problem, source.design
    raise DesignError(
        f"to_control: cannot read a design from {type(source).__name__}; give a "
        "Result, a controller.json path, or a problem and a design"
    )


def to_control(
    source, design=None, *, sample_time: float | None = None, method: str | None = None, prewarp: float | None = None
) -> ControlBlocks:
    """The blocks of a design as python-control transfer functions (see the module docstring).

    Parameters
    ----------
    source : Result, ControllerFile, str, Path, Problem or dict
        A :class:`synth.Result`, a controller file (read or a path), or a problem with ``design``.
    design : Design, optional
        The design, when ``source`` is a problem.
    sample_time : float, optional
        [s]; default the problem's ``runtime.sample_time``.
    method : {"tustin", "zoh"}, optional
        Default ``runtime.method``.
    prewarp : float, optional
        [rad/s]; default ``runtime.prewarp`` or the first base mode.

    Returns
    -------
    ControlBlocks

    Examples
    --------
    >>> blocks = synth.to_control(synth.synthesize("problems/seed-fig3-13.yaml"))  # doctest: +SKIP
    >>> control.bode_plot(blocks.T)                                               # doctest: +SKIP
    """
    import control  # heavy optional library: imported only to build the transfer functions

    problem, design = _problem_and_design(source, design)
    plant = plant_of(problem)
    ctrl = discrete_for(problem, design, plant=plant, sample_time=sample_time, method=method, prewarp=prewarp)
    ts = ctrl.sample_time

    def tf(polys, dt=0):
        num, den = polys
        return control.tf(np.asarray(num, dtype=float), np.asarray(den, dtype=float), dt)

    return ControlBlocks(
        T=tuple(tf(admittance_polys(plant, modes, design)) for modes in plant.modes),
        Q=tf(filter_polys(design)),
        prefilter=tf(prefilter_polys(plant, design)),
        H=tf(force_path(plant, design)),
        Q_d=tf((ctrl.filter.num, ctrl.filter.den), ts),
        prefilter_d=tf((ctrl.prefilter.num, ctrl.prefilter.den), ts),
        H_d=tf((ctrl.force_path.num, ctrl.force_path.den), ts),
        prefilter_kind="G_f" if design.scheme == Scheme.POSITION else "force_feedforward",
        sample_time=ts,
        method=ctrl.method,
        prewarp=ctrl.prewarp,
        kp=ctrl.kp,
        kd=ctrl.kd,
    )


def mode_from_control(tf, where: str = "base mode") -> dict:
    """``{"mass", "damping", "stiffness"}`` of a base mode given as ``1/(m s^2 + b s + k)``.

    Parameters
    ----------
    tf : control.TransferFunction
        Continuous, single-input single-output, a constant numerator over a
        second-order denominator (any common scale: ``2/(2 m s^2 + ...)`` is accepted).
    where : str
        Key path for messages, e.g. ``base.scenarios[0].modes[1]``.

    Raises
    ------
    ProblemError
        For anything that is not such a mode, saying what was found.
    """
    import control  # heavy optional library: imported only to read a transfer function

    fix = (
        "give the compliance of one mode, control.tf([1], [m, b, k]) with "
        "m, k > 0 and b >= 0 (m [kg], b [N s/m], k [N/m])"
    )
    if not isinstance(tf, control.TransferFunction):
        raise ProblemError(where, f"is a {type(tf).__name__}, not a control.TransferFunction", fix)
    if tf.ninputs != 1 or tf.noutputs != 1:
        raise ProblemError(where, f"has {tf.noutputs} outputs and {tf.ninputs} inputs, not one of each", fix)
    if tf.isdtime(strict=True):
        raise ProblemError(where, f"is discrete (dt = {tf.dt}), not continuous", fix)
    num = np.trim_zeros(np.asarray(tf.num[0][0], dtype=float), "f")
    den = np.trim_zeros(np.asarray(tf.den[0][0], dtype=float), "f")
    if num.size != 1 or den.size != 3 or num[0] == 0.0:
        raise ProblemError(
            where,
            f"is of numerator degree {num.size - 1} over denominator degree "
            f"{den.size - 1}, not a constant over a second-order polynomial",
            fix,
        )
    m, b, k = (float(v) for v in den / num[0])
    if not (m > 0 and k > 0 and b >= 0):
        raise ProblemError(where, f"gives mass {m:g} kg, damping {b:g} N s/m, stiffness {k:g} N/m", fix)
    return {"mass": m, "damping": b, "stiffness": k}


def with_base(problem, scenarios):
    """A copy of ``problem`` whose base is the given scenarios of modes.

    Parameters
    ----------
    problem : Problem, dict or path
    scenarios : sequence of sequences
        Per scenario, its modes, each a ``control.TransferFunction`` (see
        :func:`mode_from_control`) or a mapping ``{"mass", "damping", "stiffness"}``.

    Returns
    -------
    Problem
        Validated as any problem; ``base.ranges`` is dropped, ``uncertainty_factor`` kept.
    """
    data = load_problem(problem).model_dump(mode="json")
    if isinstance(scenarios, (str, bytes)) or not hasattr(scenarios, "__iter__"):
        raise ProblemError(
            "base.scenarios",
            f"is a {type(scenarios).__name__}, not a list of mode lists",
            "give e.g. [[control.tf([1], [15, 300, 37500])]]",
        )
    out = []
    for i, modes in enumerate(scenarios):
        if not hasattr(modes, "__iter__") or isinstance(modes, dict):
            raise ProblemError(
                f"base.scenarios[{i}]", "is not a list of modes", "give a list of modes per scenario, e.g. [tf1, tf2]"
            )
        out.append(
            {
                "modes": [
                    m if isinstance(m, dict) else mode_from_control(m, f"base.scenarios[{i}].modes[{j}]")
                    for j, m in enumerate(modes)
                ]
            }
        )
    data["base"]["scenarios"] = out
    data["base"]["ranges"] = None
    return load_problem(data)
