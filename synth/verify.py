"""Verification of a controller file: its design proven again, and the file checked against its recomputation.

:func:`verify` takes a ``controller.json`` (a path or its content as a
dictionary) or a ``(problem, design)`` pair, reads it with the one reader
(:func:`synth.controller.file.load_controller`: the servo gains and the filter
sections rebuilt and checked), decides its status with
:func:`synth.verdict.assess` (continuous certificate, sampled loop), and for a
file also recomputes its ``discrete`` section and its servo's ``alpha``/``kp``/``kd``
(:func:`synth.controller.differences.file_differences`): a file whose runtimes
would run anything but its design is ``unverified``.

The names of the verdict (:func:`assess`, :class:`Verification`, :func:`headline`,
...) and of the reader are importable from here as before.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from synth.controller.design import design_from_controller
from synth.controller.differences import file_differences
from synth.controller.file import ControllerFile, check_schema, read_json
from synth.controller.file import load_controller as load_controller_file
from synth.errors import DesignError
from synth.model.loop import Design
from synth.problem.spec import Problem, load_problem
from synth.verdict import (
    UNVERIFIED,
    Verification,
    assess,
    certificate_plant,
    continuous_holds,
    headline,
    limits_assumption,
)

__all__ = [
    "Verification",
    "assess",
    "verify",
    "continuous_holds",
    "certificate_plant",
    "load_controller",
    "read_controller",
    "design_from_controller",
    "headline",
    "check_schema",
    "file_differences",
    "limits_assumption",
]

#: the design on one line (:func:`synth.verdict.describe_design`), under its earlier name

#: the JSON object of a controller file, bounded (:func:`synth.controller.file.read_json`), under its earlier name
load_controller = read_json

_NO_DESIGN = "controller: holds no design (status infeasible: the bound rules the problem out); there is nothing to verify"


def read_controller(source, *, problem: Problem | dict | str | Path | None = None) -> tuple[Problem, Design, str | None]:
    """The problem, the design and the claimed status of a ``controller.json`` (:func:`synth.controller.file.load_controller`).

    Raises
    ------
    DesignError
        A malformed controller file, or one that holds no design.
    ProblemError
        A problem that cannot be used.
    """
    cf = load_controller_file(source, problem=problem)
    if cf.design is None:
        raise DesignError(_NO_DESIGN)
    return cf.problem, cf.design, cf.claimed_status


def _verify_file(cf: ControllerFile) -> Verification:
    if cf.design is None:
        raise DesignError(_NO_DESIGN)
    v = assess(cf.problem, cf.design, claimed_status=cf.claimed_status)
    own = cf.stored_problem
    if own is None:  # another problem was given; the file's own is absent (nothing else to check against) or invalid (say so)
        own = load_problem(cf.data["problem"]) if isinstance(cf.data.get("problem"), dict) else cf.problem
    wrong = file_differences(cf.data, own, cf.design)
    if wrong:
        v = replace(v, status=UNVERIFIED, diagnosis=v.diagnosis + tuple(wrong))
    return v


def verify(source, *, problem: Problem | dict | str | Path | None = None) -> Verification:
    """Verify a controller.

    Parameters
    ----------
    source : str, pathlib.Path, dict, ControllerFile or (Problem, Design)
        A ``controller.json`` path, its content, the file as read, or a problem and a design.
    problem : Problem, dict or path, optional
        Verify against this problem instead of the one stored in the file
        (e.g. other base models, walls or sample time).

    Returns
    -------
    Verification

    Raises
    ------
    DesignError
        A malformed controller file (one line: where, what, how to fix).
    ProblemError
        A problem that cannot be used.
    """
    if isinstance(source, tuple):
        if len(source) != 2 or not isinstance(source[1], Design):
            raise DesignError("verify: give a controller.json path or dictionary, or a (problem, Design) pair")
        return assess(load_problem(problem if problem is not None else source[0]), source[1])
    return _verify_file(load_controller_file(source, problem=problem))
