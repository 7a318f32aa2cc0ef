"""Per-block discretisation of a design: transfer function, second-order sections, state space.

Blocks (polynomials in descending powers of s, continuous; of z, discrete):

- ``filter``: the filter ``Q``;
- ``prefilter``: ``G_f`` (position scheme) or the force feed-forward ``(m/m_d)/Q - 1``
  (force scheme), as :func:`synth.model.loop.prefilter_polys` gives them;
- ``force_path``: ``H`` of :mod:`synth.model.law`, the block that runs,
  ``F[k] = H(z) F_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]``;
- ``servo``: the gains ``kp`` [N/m] and ``kd`` [N s/m] on the measured relative
  position and the *measured* relative velocity: nothing to discretise.

Each block is discretised by Tustin (optionally prewarped; default:
:func:`synth.model.law.prewarp_rule`, the rule the certificate and every runtime use)
or by a zero-order hold, with :mod:`synth.model.sections`:

- ``num``/``den``: :func:`synth.model.sections.discretise` (python-control ``sample_system``),
  so the force path's are exactly those of :func:`synth.model.law.discrete_law`, and so
  are its sections (``DiscreteLaw.sos``, computed by :func:`synth.model.sections.to_sos`);
- ``sos``: the same discrete transfer function as second-order sections ``[b0 b1 b2 1 a1 a2]``,
  built from the continuous poles and zeros (:func:`synth.model.sections.to_sos`);
- ``state space`` ``(A, B, C, D)``: the cascade of the sections, each in direct
  form II transposed, with exactly the states :class:`synth.export.runtime.Controller`
  and the exported C code keep (:func:`synth.model.sections.sos_state_space`).

Units: ``sample_time`` [s], ``prewarp`` [rad/s].

Terms: *certificate*: defined once in :mod:`synth`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.errors import DesignError
from synth.model.design import Design
from synth.model.law import DiscreteLaw, discrete_law, feedback_gains, force_path, prewarp_rule
from synth.model.loop import filter_polys, prefilter_polys
from synth.model.plant import Plant
from synth.model.sections import discretise, sos_response, sos_state_space, to_sos
from synth.problem.kinds import Method

__all__ = [
    "DiscreteBlock",
    "DiscreteController",
    "discretise_block",
    "discretise_design",
    "check_settings",
    "to_sos",
    "sos_state_space",
    "sos_response",
    "VELOCITY",
]

#: How the runtime obtains the relative velocity ``v_rel``: measured, no derivative filter.
VELOCITY = "measured"


@dataclass(frozen=True)
class DiscreteBlock:
    """One discretised block.

    Attributes
    ----------
    num, den : ndarray
        Discrete transfer function in descending powers of z, ``den[0] == 1``.
    sos : ndarray, shape (n_sections, 6)
        The same transfer function as sections ``[b0 b1 b2 1 a1 a2]``.
    A, B, C, D : ndarray
        State space of the sections in cascade, direct form II transposed each.
    continuous : (ndarray, ndarray)
        The continuous block ``(num, den)`` in descending powers of s.
    """

    num: np.ndarray
    den: np.ndarray
    sos: np.ndarray
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    continuous: tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class DiscreteController:
    """The sampled controller of a design, block by block.

    ``law`` is :func:`synth.model.law.discrete_law` of the design with the same settings;
    ``force_path.num``/``force_path.den`` are ``law.num``/``law.den``, and
    ``force_path.sos`` is what :class:`synth.export.runtime.Controller` runs.
    """

    sample_time: float
    method: str
    prewarp: float | None
    delay_samples: int
    scheme: str
    kp: float
    kd: float
    filter: DiscreteBlock
    prefilter: DiscreteBlock
    force_path: DiscreteBlock
    law: DiscreteLaw
    velocity: str = VELOCITY
    force_filter: float | None = None
    output_limit: float | None = None
    rate_limit: float | None = None


def check_settings(sample_time: float, method: str, prewarp: float | None) -> None:
    """Raise :class:`DesignError` unless the discretisation settings can be used.

    ``sample_time`` [s] must be positive and finite; ``method`` ``tustin`` or ``zoh``;
    a Tustin ``prewarp`` [rad/s] positive and below the Nyquist frequency ``pi/sample_time``.
    """
    if not (isinstance(sample_time, (int, float)) and math.isfinite(sample_time) and sample_time > 0):
        raise DesignError(f"sample time {sample_time!r} s is not a positive number; give e.g. 0.001")
    if method not in ("tustin", "zoh"):
        raise DesignError(f"discretisation method {method!r} is unknown; use tustin or zoh")
    if method == Method.TUSTIN and prewarp is not None:
        nyquist = math.pi / sample_time
        if not (math.isfinite(prewarp) and 0 < prewarp < nyquist):
            raise DesignError(
                f"prewarp frequency {prewarp:g} rad/s is not between 0 and the Nyquist frequency "
                f"{nyquist:g} rad/s of the sample time {sample_time:g} s; give a lower "
                "prewarp (--prewarp or runtime.prewarp) or a shorter sample time"
            )


def discretise_block(
    num, den, sample_time: float, *, method: str = "tustin", prewarp: float | None = None, sos=None
) -> DiscreteBlock:
    """Discretise one continuous block ``num/den`` (descending powers of s).

    Parameters
    ----------
    sample_time : float
        [s].
    method : {"tustin", "zoh"}
    prewarp : float, optional
        Tustin only [rad/s]; None is plain Tustin.
    sos : array_like, optional
        Sections already computed by :func:`to_sos` for these settings (as
        :func:`synth.model.law.discrete_law` does for the force path); used as given.
    """
    check_settings(sample_time, method, prewarp)
    num = np.asarray(num, dtype=float)
    den = np.asarray(den, dtype=float)
    p = prewarp if method == Method.TUSTIN else None
    nz, dz = discretise(num, den, sample_time, method=method, prewarp=p)
    sos = to_sos(num, den, sample_time, method=method, prewarp=p) if sos is None else np.asarray(sos, dtype=float)
    A, B, C, D = sos_state_space(sos)
    return DiscreteBlock(nz, dz, sos, A, B, C, D, (num, den))


def discretise_design(
    plant: Plant,
    design: Design,
    *,
    sample_time: float,
    method: str = "tustin",
    prewarp: float | None = None,
    delay_samples: int = 1,
    force_filter: float | None = None,
    output_limit: float | None = None,
    rate_limit: float | None = None,
) -> DiscreteController:
    """Discretise every block of ``design`` with the same settings.

    Parameters
    ----------
    plant, design
        The problem's plant and the controller.
    sample_time : float
        [s].
    method : {"tustin", "zoh"}
    prewarp : float, optional
        Tustin prewarp frequency [rad/s]; None means the default of
        :func:`synth.model.law.prewarp_rule` (the first base mode, unless it is not
        below half the Nyquist frequency), as in :func:`synth.model.law.discrete_law`
        and the sampled certificate. Ignored for ZOH.
    delay_samples : int
        Samples of computation delay between measurement and command, recorded for the runtime.
    force_filter, output_limit, rate_limit : float, optional
        The runtime's force filter coefficient, command bound [N] and rate bound [N/s]
        (``problem.runtime``), recorded for the runtime; None: none.

    Raises
    ------
    DesignError
        For unusable settings, e.g. a prewarp at or above the Nyquist frequency.
    """
    check_settings(sample_time, method, prewarp if method == Method.TUSTIN else None)
    prewarp = prewarp_rule(plant, sample_time, method, prewarp)
    law = discrete_law(
        plant, design, sample_time=sample_time, delay_samples=delay_samples, method=method, prewarp=prewarp
    )
    hn, hd = force_path(plant, design)
    h = discretise_block(hn, hd, sample_time, sos=law.sos, method=method, prewarp=prewarp)
    if not (np.array_equal(h.num, law.num) and np.array_equal(h.den, law.den)):  # same route, same numbers
        raise DesignError(
            "the discretised force path differs from synth.model.law.discrete_law; the two routes must agree"
        )
    q = discretise_block(*filter_polys(design), sample_time, method=method, prewarp=prewarp)
    pf = discretise_block(*prefilter_polys(plant, design), sample_time, method=method, prewarp=prewarp)
    kp, kd = feedback_gains(plant, design)
    opt = lambda v: None if v is None else float(v)  # noqa: E731
    return DiscreteController(
        float(sample_time),
        method,
        opt(prewarp),
        int(delay_samples),
        design.scheme,
        kp,
        kd,
        q,
        pf,
        h,
        law,
        force_filter=opt(force_filter),
        output_limit=opt(output_limit),
        rate_limit=opt(rate_limit),
    )
