"""Which criteria a problem requires: :func:`required_criteria`, the one place that decides it.

The rule, in order (the order of the status line and of the diagnosis):

- stability of ``T`` and no crossing of the negative real axis, always;
- the (3.55) ratio with ``robustness.phase: unknown`` (it implies no crossing, so the
  optimisers impose it instead: :func:`imposed_criteria`);
- realisable controller blocks, always;
- passivity with ``robustness.environment: passive``;
- the sampled loop against the required walls, always (:func:`synth.verdict.required_walls`;
  the exchange imposes it with ``runtime.wall_stiffness``);
- the data check with ``base.measured``;
- then every criterion added with :func:`register` whose condition holds for the problem.

A criterion is a :class:`synth.criteria.criterion.Criterion`; see docs/criteria.md.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import contextmanager

from synth.criteria.criterion import Criterion, Evidence
from synth.criteria.crossing import NO_CROSSING
from synth.criteria.measured import MEASURED
from synth.criteria.passivity import PASSIVITY
from synth.criteria.ratio import RATIO
from synth.criteria.realisable import REALISABLE
from synth.criteria.sampled_loop import SAMPLED
from synth.criteria.stability import STABILITY
from synth.problem.kinds import Environment, Phase

__all__ = [
    "required_criteria",
    "imposed_criteria",
    "register",
    "unregister",
    "registered",
    "added",
    "diagnosis",
    "BUILT_IN",
]

#: the built-in criteria, in the order :func:`required_criteria` lists them
BUILT_IN: tuple[Criterion, ...] = (STABILITY, NO_CROSSING, RATIO, REALISABLE, PASSIVITY, SAMPLED, MEASURED)

#: criteria added by :func:`register`: (criterion, the condition on a problem that requires it)
_ADDED: list[tuple[Criterion, Callable]] = []


def required_criteria(problem) -> tuple[Criterion, ...]:
    """The criteria ``problem`` requires for ``verified``, in report order (see the module docstring)."""
    rob = problem.robustness
    out = [STABILITY, NO_CROSSING]
    if rob.phase == Phase.UNKNOWN:
        out.append(RATIO)
    out.append(REALISABLE)
    if rob.environment == Environment.PASSIVE:
        out.append(PASSIVITY)
    out.append(SAMPLED)
    if problem.base.measured is not None:
        out.append(MEASURED)
    out += [c for c, when in _ADDED if when(problem)]
    return tuple(out)


def imposed_criteria(problem) -> tuple[Criterion, ...]:
    """The required criteria the optimisers impose per frequency: those with rows, less those another one implies."""
    req = required_criteria(problem)
    implied = {k for c in req for k in c.subsumes}
    return tuple(c for c in req if c.rows_per_slot and c.key not in implied)


def register(criterion: Criterion, when: Callable = lambda problem: True) -> Criterion:
    """Add ``criterion``: every problem for which ``when(problem)`` is true requires it from now on.

    Raises
    ------
    ValueError
        When a criterion of the same key is registered or built in.
    """
    if not criterion.key or any(c.key == criterion.key for c in BUILT_IN + registered()):
        raise ValueError(f"criterion key '{criterion.key}' is empty or taken; give the criterion a key of its own")
    _ADDED.append((criterion, when))
    return criterion


def unregister(criterion: Criterion) -> None:
    """Remove a criterion added by :func:`register` (nothing when it is not there)."""
    _ADDED[:] = [(c, w) for c, w in _ADDED if c is not criterion]


def registered() -> tuple[Criterion, ...]:
    """The criteria added by :func:`register`, in the order they were added."""
    return tuple(c for c, _ in _ADDED)


@contextmanager
def added(criterion: Criterion, when: Callable = lambda problem: True):
    """:func:`register` ``criterion`` for the duration of a ``with`` block."""
    register(criterion, when)
    try:
        yield criterion
    finally:
        unregister(criterion)


def diagnosis(criteria: tuple[Criterion, ...], ev: Evidence) -> tuple[str, ...]:
    """The failures of ``criteria`` on ``ev``: first the certificate's lines (in its order), then the others'."""
    tags = {c.certificate_tag for c in criteria if c.certificate_tag is not None}
    lines = [f for f in ev.certificate.failures() if f.split(":", 1)[0] in tags]
    for c in criteria:
        if c.certificate_tag is None:
            lines += c.failures(ev)
    return tuple(lines)
