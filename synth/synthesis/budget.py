"""A time limit on one synthesis: the wall-clock deadline its search stops at (opt-in; none by default).

:func:`time_limit` sets the deadline of the calling thread for the duration of a
``with`` block. The search asks :func:`expired` between its steps (exchange rounds,
starts, wall-continuation stages, base-box rounds) and stops there; IPOPT is
stopped at its next iteration by a callback (``User_Requested_Stop``), so one solve
outlives the deadline by at most one of its iterations. What the search holds then
is certified as always: a design is ``verified`` only when its certificate proves it.

Without a limit nothing here runs, and the same problem gives the same controller bit
for bit. A limit that stops the search makes the design depend on the machine's speed;
:attr:`Budget.stopped` says that it did. Seconds throughout.

Terms: *certificate*, *exchange*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Iterator

__all__ = ["Budget", "time_limit", "expired", "active", "check_seconds"]

_state = threading.local()


class Budget:
    """The time limit of one synthesis: ``seconds`` [s] from its start; ``stopped`` once a step found it spent."""

    def __init__(self, seconds: float):
        self.seconds = float(seconds)
        self.deadline = time.monotonic() + self.seconds
        self.stopped = False

    def spent(self) -> bool:
        """Whether the deadline has passed (and so, from now on, :attr:`stopped`)."""
        if time.monotonic() >= self.deadline:
            self.stopped = True
        return self.stopped


def check_seconds(seconds, what: str = "time_limit") -> float | None:
    """``seconds`` as a float [s], None for no limit; a ValueError naming ``what`` unless positive and finite."""
    if seconds is None:
        return None
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not math.isfinite(seconds) or seconds <= 0:
        raise ValueError(f"{what}: must be a positive number of seconds (got {seconds!r})")
    return float(seconds)


@contextlib.contextmanager
def time_limit(seconds: float | None) -> Iterator[Budget | None]:
    """Run the block with the search limited to ``seconds`` [s] (None: no limit); yields the :class:`Budget` (or
    None)."""
    seconds = check_seconds(seconds)
    if seconds is None:
        yield None
        return
    outer = getattr(_state, "budget", None)
    budget = Budget(seconds)
    if outer is not None and outer.deadline < budget.deadline:
        budget.deadline = outer.deadline  # a nested limit never outlasts the one around it
    _state.budget = budget
    try:
        yield budget
    finally:
        _state.budget = outer
        if outer is not None and budget.stopped:
            outer.stopped = True


def active() -> Budget | None:
    """The calling thread's budget, None without a limit."""
    return getattr(_state, "budget", None)


def expired() -> bool:
    """Whether the calling thread has a limit and it is spent (False without one)."""
    budget = active()
    return budget is not None and budget.spent()
