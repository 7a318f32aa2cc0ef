"""The interface every local solver of the synthesis NLP implements.

A backend is an object with a ``solve`` method (:class:`Backend`). The exchange
(:mod:`synth.synthesis.exchange`) calls it with the synthesis context, a start
and the constraints of this round, all passed in; the backend answers with a
:class:`SolveResult` and changes nothing it was given. Frequencies are in rad/s,
walls in N/m, points in the layout's log coordinates
(:class:`synth.synthesis.layout.Layout`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Protocol

import numpy as np

from synth.synthesis.context import Context

__all__ = ["Backend", "SampledSlots", "SidedSlots", "SolveResult", "NO_WALLS"]


@dataclass(frozen=True)
class SampledSlots:
    """Where a solve constrains the sampled contact loop (``runtime.wall_stiffness``).

    Attributes
    ----------
    walls : ndarray
        Wall stiffnesses [N/m]; empty keeps the sampled constraint's slots open.
    angles : mapping
        ``(plant mass, modes bytes, wall) -> angles`` [rad] on the circle ``|z| = r``
        where earlier solves of the same exchange left an eigenvalue outside it;
        they join that wall's fixed angles.
    """

    walls: np.ndarray
    angles: Mapping[tuple, tuple[float, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class SidedSlots:
    """Where a solve keeps ``c(jw)`` of the first model on one side of a line through the origin.

    (3.55) fails where ``c`` is a positive real number, and at a frequency alone it
    cannot tell on which side of that axis ``c`` should pass: a crossing between the
    criterion's frequencies stays hidden from them. A sided slot asks
    ``Re(c conj(u)) <= -margin |c|`` at its frequency: ``u = +-j`` pushes ``c`` across
    the axis (a loop of ``c`` over it, between two crossings), ``u = 1`` into the left
    half plane.

    Attributes
    ----------
    w : ndarray
        Frequencies [rad/s].
    u : ndarray
        The unit directions (complex), one a frequency.
    """

    w: np.ndarray
    u: np.ndarray


#: the sampled constraint's build with every slot open (the first stage of a wall continuation)
NO_WALLS = SampledSlots(np.zeros(0))


@dataclass(frozen=True)
class SolveResult:
    """What one local solve found.

    Attributes
    ----------
    x : ndarray
        The new point (log coordinates), inside the layout's bounds.
    status : str
        The solver's own word for how it ended (IPOPT's return status, SciPy's message, ...).
    iterations : int
        The solver's iterations (steps of the SCP, generations are not counted).
    infeasible : bool
        Whether the solver found its constraint set locally infeasible: more
        constraints of the same kind will not help.
    """

    x: np.ndarray
    status: str
    iterations: int
    infeasible: bool = False


class Backend(Protocol):
    """A local solver of the synthesis NLP."""

    #: the name ``--backend`` takes
    name: str
    #: the most criterion frequencies one solve imposes (None: any number); the
    #: exchange picks them (:func:`synth.synthesis.exchange.slots_to_impose`)
    max_slots: int | None
    #: the most sided slots (:class:`SidedSlots`) one solve imposes; 0: none
    max_sided: int

    def solve(
        self,
        ctx: Context,
        x0: np.ndarray,
        slots: np.ndarray,
        *,
        sampled: SampledSlots | None = None,
        continues: bool = False,
        sided: SidedSlots | None = None,
    ) -> SolveResult:
        """One solve from ``x0`` with the robustness criterion at ``slots`` [rad/s].

        Parameters
        ----------
        ctx : Context
            The synthesis context (read only).
        x0 : ndarray
            Start (log coordinates).
        slots : ndarray
            Frequencies [rad/s] where the criterion must hold.
        sampled : SampledSlots, optional
            Walls and circle points of the sampled-loop constraint; None: no such
            constraint (a backend that cannot impose one on a problem that asks for
            it raises :class:`synth.errors.ProblemError`).
        continues : bool
            Whether ``x0`` is where this backend's previous solve in the same
            exchange ended (a backend may then skip a global phase).
        sided : SidedSlots, optional
            At most :attr:`max_sided` sided slots; a backend whose ``max_sided`` is 0 is never given any.
        """
        ...
