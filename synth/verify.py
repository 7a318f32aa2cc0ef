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

Terms: *certificate*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from synth.controller.design import design_from_controller
from synth.controller.differences import file_differences
from synth.controller.file import ControllerFile, check_schema, read_json
from synth.controller.file import load_controller as load_controller_file
from synth.errors import DesignError
from synth.model.design import Design
from synth.model.plant import check_plant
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
    "verify_file",
    "recomputed_content",
    "claim_differences",
    "CLAIMS",
]

#: the design on one line (:func:`synth.verdict.describe_design`), under its earlier name

#: the JSON object of a controller file, bounded (:func:`synth.controller.file.read_json`), under its earlier name
load_controller = read_json

_NO_DESIGN = (
    "controller: holds no design (status infeasible: the bound rules the problem out); there is nothing to verify"
)


def read_controller(
    source, *, problem: Problem | dict | str | Path | None = None
) -> tuple[Problem, Design, str | None]:
    """The problem, the design and the claimed status of a ``controller.json``
    (:func:`synth.controller.file.load_controller`).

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


#: The claims of a controller file compared with their recomputation: key -> what the claim is, for messages.
CLAIMS = {
    "status": "status",
    "diagnosis": "diagnosis",
    "bound": "bound (no-filter bound)",
    "sampled": "sampled loop (walls held, margins)",
    "objective": "objective",
    "robustness": "robustness ((3.55) ratio, limits)",
    "stability": "stability",
    "nyquist": "nyquist crossings",
    "contact": "contact (unstable wall intervals)",
    "manipulator": "manipulator",
}
#: A line the search adds to the diagnosis that a recomputation cannot know (the time limit that stopped it).
_SEARCH_LINE = "search: stopped at its time limit of "
#: Relative tolerance of a recomputed number: the same code on the same input, so only a different BLAS
#: summation order can move it (a few ulp); anything above this is an edit.
_RTOL = 1e-9
#: The location of a smooth maximum (``at_frequency``) is fixed only to about the square root of the double
#: precision (the function is flat there to second order): a relative 1e-6 covers it with room.
_RTOL_PEAK = 1e-6


def recomputed_content(cf: ControllerFile, verification: Verification | None = None) -> dict:
    """The ``controller.json`` content the writer gives the design of ``cf`` on its problem, every claim computed again.

    The status, the certificate and the sampled loop come from :func:`synth.verdict.assess`
    (as :meth:`synth.result.Result.from_design` asks it), the objective ``J`` from
    :func:`synth.synthesis.objective.objective_value` over the models synthesis scores it on, the
    bound from :func:`synth.criteria.bounds.no_filter_bound`; the content is written by
    :meth:`synth.result.Result.to_dict`, without ``manifest``.

    Parameters
    ----------
    cf : ControllerFile
        The file as read (its design and problem are used, nothing else).
    verification : Verification, optional
        An assessment of that design on that problem with margins, reused when given.
    """
    from synth.criteria.bounds import no_filter_bound
    from synth.result import Result
    from synth.synthesis.objective import objective_value, objective_weights

    if cf.design is None:
        raise DesignError(_NO_DESIGN)
    problem, plant = cf.problem, cf.plant
    v = verification if verification is not None else assess(problem, cf.design, margins=True)
    box = check_plant(problem, plant)
    objective = objective_value(plant if box is None else box, cf.design, *objective_weights(problem, plant))
    bound = no_filter_bound(problem, plant)
    return Result(problem, cf.design, objective, replace(v, claimed_status=None), bound, 0).to_dict()


def _difference(got, want, where: str) -> str | None:
    if isinstance(want, dict) or isinstance(got, dict):
        if not (isinstance(want, dict) and isinstance(got, dict)):
            kind = "an object" if isinstance(got, dict) else type(got).__name__
            return f"{where}: {kind} in the file, {type(want).__name__} recomputed"
        for key in sorted(set(want) | set(got)):
            if key not in got or key not in want:
                return f"{where}.{key}: {'missing in the file' if key not in got else 'not in the recomputation'}"
            d = _difference(got[key], want[key], f"{where}.{key}")
            if d:
                return d
        return None
    if isinstance(want, list) or isinstance(got, list):
        if not (isinstance(want, list) and isinstance(got, list)) or len(got) != len(want):
            n = len(got) if isinstance(got, list) else "no"
            return f"{where}: {n} entries in the file, {len(want) if isinstance(want, list) else 'no'} recomputed"
        return next((d for i, (a, b) in enumerate(zip(got, want)) if (d := _difference(a, b, f"{where}[{i}]"))), None)
    number = (int, float)
    numbers = all(isinstance(v, number) and not isinstance(v, bool) for v in (got, want))
    if numbers:
        rtol = _RTOL_PEAK if where.endswith("at_frequency") else _RTOL
        same = math.isclose(float(got), float(want), rel_tol=rtol, abs_tol=1e-300)
    elif isinstance(want, str) and isinstance(got, str):
        same = str(got) == str(want)
    else:
        same = type(got) is type(want) and got == want
    return None if same else f"{where}: {got!r} in the file, {want!r} recomputed"


def claim_differences(data: dict, want: dict) -> list[str]:
    """One line per claim of ``data`` (:data:`CLAIMS`) that is not its recomputation ``want``.

    ``want`` is :func:`recomputed_content` of the file.

    Numbers may differ by a relative ``1e-9`` (summation order); text and structure must be equal.
    The diagnosis may end with the line the search adds when a time limit stopped it.
    """
    out = []
    for key, what in CLAIMS.items():
        got = data.get(key)
        if key == "diagnosis" and isinstance(got, list):
            got = [line for line in got if not (isinstance(line, str) and line.startswith(_SEARCH_LINE))]
        d = _difference(got, want.get(key), key)
        if d:
            out.append(
                f"claim {what}: {d}; the file does not state what its design gives "
                "(write it again with synth run or synth export)"
            )
    return out


def verify_file(source, *, problem: Problem | dict | str | Path | None = None) -> tuple[Verification, dict]:
    """:func:`verify` of a controller file, and the content the writer gives its design on its own problem.

    The content (:func:`recomputed_content`) is what ``synth verify`` renders the runtime
    files of the set from (:func:`synth.export.proof.check_export_set`). With ``problem`` the
    verification is against that problem and the content against the file's own.

    Raises
    ------
    DesignError
        A malformed controller file, or one that holds no design.
    """
    cf = load_controller_file(source, problem=problem)
    if cf.design is None:
        raise DesignError(_NO_DESIGN)
    v = assess(cf.problem, cf.design, claimed_status=cf.claimed_status, margins=True)
    own = cf.stored_problem
    if (
        own is None
    ):  # another problem was given; the file's own is absent (nothing else to check against) or invalid (say so)
        own = load_problem(cf.data["problem"]) if isinstance(cf.data.get("problem"), dict) else cf.problem
    wrong = file_differences(cf.data, own, cf.design)
    if own is cf.problem:
        want = recomputed_content(cf, v)
    else:
        mine = load_controller_file(cf.data, problem=own)
        want = recomputed_content(mine)
    if cf.stored_problem is not None:
        wrong += claim_differences(cf.data, want)
    if wrong:
        v = replace(v, status=UNVERIFIED, diagnosis=v.diagnosis + tuple(wrong))
    return v, want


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
    return verify_file(source, problem=problem)[0]
