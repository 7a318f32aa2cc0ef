"""The Python reference runtime: the sampled controller exactly as exported.

Each sample ``k`` it reads the measured contact force ``f_e`` [N], the measured
relative position ``x_rel = x - x_b`` [m] and relative velocity ``v_rel`` [m/s]
(measured, no derivative filter) and the set-point ``x_set`` [m], and returns

    f[k] = f[k-1] + c (f_e[k] - f[k-1])                                (force filter, when set)
    F[k] = H(z) f[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]           [N]

(``controller.json`` ``discrete.law``), or, for a law whose mass is a runtime input
(``discrete.mass_input``), with the mass ``m[k]`` [kg] it also reads each sample (the
arm's mass along the contact normal at the current pose),

    F[k] = m[k] (H_a(z) f[k] + kp_a (x_set[k] - x_rel[k]) - kd_a v_rel[k]) - f[k]   [N]

the law per unit mass (:class:`synth.model.law.MassFreeLaw`) scaled, then bounds it: ``|F[k]| <= output_limit``
[N] and ``|F[k] - F[k-1]| <= rate_limit Ts`` [N] when those are set (no bound when
they are not). The hardware applies ``F[k]`` ``delay_samples`` samples later
through a zero-order hold; :meth:`Controller.step` adds no delay itself.

Sign of ``f_e``: the force the environment exerts on the arm along the contact
normal ``X`` (docs/theory.md section 1, ``m s^2 X = F + F_e``), ``X`` pointing from the
robot into the environment. A wall the tool presses into pushes back: ``f_e < 0``.

Fail-safe: a sample with a non-finite input (NaN, inf, a number too large for a
double, anything that is no real number), or whose filter states or command would
not be finite, changes nothing: the runtime returns the last good command, sets
:attr:`Controller.fault` and keeps returning that command until
:meth:`Controller.reset`, which keeps that last command so the rate limit runs on
from it. A mass reading that is not finite, not positive or outside
the range the design was verified for is not used: the sample runs with the last good
mass (the nominal mass after a reset) and :attr:`Controller.mass_flag` is set until
:meth:`Controller.reset`.

``H(z)`` runs as the cascade of second-order sections ``discrete.force_path.sos``,
each in direct form II transposed::

    y  = b0 x + w0
    w0 = b1 x - a1 y + w1
    w1 = b2 x - a2 y

in plain double-precision Python floats, operation for operation as the exported C
code (:mod:`synth.export.c_code`) does it, so the two agree to rounding.
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path

from synth.controller.file import load_controller
from synth.errors import DesignError
from synth.model.discretise import discretise_design
from synth.model.law import mass_free_law

__all__ = [
    "Controller",
    "FAULT_INPUT",
    "FAULT_NUMERIC",
    "LIMITED_OUTPUT",
    "LIMITED_RATE",
    "MASS_INVALID",
    "MASS_OUT_OF_RANGE",
    "limit_command",
    "usable_mass",
]

#: :attr:`Controller.fault` bit: an input was NaN or infinite.
FAULT_INPUT = 1
#: :attr:`Controller.fault` bit: a filter state or the command would not have been finite.
FAULT_NUMERIC = 2
#: :attr:`Controller.limited` bit: the last command was cut to ``output_limit``.
LIMITED_OUTPUT = 1
#: :attr:`Controller.limited` bit: the last command was cut to ``rate_limit``.
LIMITED_RATE = 2
#: :attr:`Controller.mass_flag` bit: a mass reading was NaN, infinite, zero or negative.
MASS_INVALID = 1
#: :attr:`Controller.mass_flag` bit: a mass reading was outside the range the design was verified for.
MASS_OUT_OF_RANGE = 2


def _reading(value) -> float:
    """A measured input as the double the C code would receive: a real number [SI] as float, anything else NaN.

    A real number too large for a double (``10**400``) becomes an infinity of its sign, as it
    does as a C double, so :meth:`Controller.step` raises the fault flag (or refuses the
    mass) instead of raising OverflowError; ``bool``, text, None, complex numbers, sequences
    are no measurement and become NaN.
    """
    if isinstance(value, float):
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return math.nan
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf
    except (TypeError, ValueError):
        return math.nan


def usable_mass(mass: float, last: float, mass_range: tuple[float, float]) -> tuple[float, int]:
    """The mass [kg] a sample runs with: ``mass``, or ``last`` when ``mass`` cannot be used; and the ``MASS_*`` bits.

    The order of the tests is the exported C code's.
    """
    if not (math.isfinite(mass) and mass > 0.0):
        return last, MASS_INVALID
    if mass < mass_range[0] or mass > mass_range[1]:
        return last, MASS_OUT_OF_RANGE
    return mass, 0


def _mass_settings(nominal_mass, mass_range) -> tuple[float | None, tuple[float, float] | None]:
    """``(nominal_mass, mass_range)`` checked: both None, or a positive finite mass [kg] inside a positive finite
    ``(min, max)``."""
    if nominal_mass is None and mass_range is None:
        return None, None
    try:
        m0, lo, hi = float(nominal_mass), float(mass_range[0]), float(mass_range[1])  # type: ignore[arg-type,index]
    except (TypeError, ValueError, IndexError):
        raise DesignError(
            f"nominal_mass = {nominal_mass!r}, mass_range = {mass_range!r}: give both, a "
            "mass [kg] and (min, max) [kg]; export the controller again"
        ) from None
    if not (all(math.isfinite(v) for v in (m0, lo, hi)) and 0.0 < lo <= m0 <= hi):
        raise DesignError(
            f"nominal_mass = {m0!r} kg is not a positive finite mass inside "
            f"mass_range [{lo!r}, {hi!r}] kg; export the controller again"
        )
    return m0, (lo, hi)


def limit_command(u: float, last: float, output_limit: float | None, rate_step: float | None) -> tuple[float, int]:
    """``u`` [N] cut to ``[-output_limit, output_limit]``, then to ``last +- rate_step``; returns it and the
    ``LIMITED_*`` bits.

    ``rate_step`` [N] is ``rate_limit * sample_time``; None means no bound. The
    order of operations is the exported C code's.
    """
    flags = 0
    if output_limit is not None:
        if u > output_limit:
            u = output_limit
            flags |= LIMITED_OUTPUT
        elif u < -output_limit:
            u = -output_limit
            flags |= LIMITED_OUTPUT
    if rate_step is not None:
        hi = last + rate_step
        lo = last - rate_step
        if u > hi:
            u = hi
            flags |= LIMITED_RATE
        elif u < lo:
            u = lo
            flags |= LIMITED_RATE
    return u, flags


class Controller:
    """The sampled impedance controller.

    Parameters
    ----------
    sos : sequence of 6-sequences
        Sections ``[b0 b1 b2 a0 a1 a2]`` of ``H(z)``; each is normalised to ``a0 = 1``.
    kp : float
        Gain on the relative position error [N/m].
    kd : float
        Gain on the measured relative velocity [N s/m].
    sample_time : float
        [s].
    delay_samples : int
        Computation delay the design assumes, for the caller (not applied here).
    name : str
        Problem name, for messages.
    force_filter : float, optional
        Coefficient ``c`` in (0, 1] of the exponential smoothing of ``f_e``; None: none.
    output_limit : float, optional
        Largest ``|F[k]|`` [N]; None: not bounded.
    rate_limit : float, optional
        Largest ``|F[k] - F[k-1]|`` per second [N/s]; None: not bounded.
    nominal_mass : float, optional
        For a law whose mass is a runtime input: the mass [kg] the design was built
        with; ``sos``, ``kp`` and ``kd`` are then ``H_a(z)``, ``kp_a`` [N/(m kg)] and
        ``kd_a`` [N s/(m kg)], the law per unit mass, and :meth:`step` takes ``mass``.
    mass_range : (float, float), optional
        With ``nominal_mass``: ``(min, max)`` [kg], the masses the design was verified for.

    Attributes
    ----------
    fault : int
        0, or the ``FAULT_*`` bits of the sample that stopped the controller; it
        returns its last good command until :meth:`reset`.
    limited : int
        The ``LIMITED_*`` bits of the last command.
    mass : float or None
        The mass [kg] the last sample ran with (``nominal_mass`` after a reset); None for a fixed-mass law.
    mass_flag : int
        0, or the ``MASS_*`` bits of the mass readings refused since :meth:`reset`.
    """

    def __init__(
        self,
        sos,
        kp: float,
        kd: float,
        *,
        sample_time: float,
        delay_samples: int = 1,
        name: str = "",
        force_filter: float | None = None,
        output_limit: float | None = None,
        rate_limit: float | None = None,
        nominal_mass: float | None = None,
        mass_range: tuple[float, float] | None = None,
    ):
        self.nominal_mass, self.mass_range = _mass_settings(nominal_mass, mass_range)
        self.mass = self.nominal_mass
        self.mass_flag = 0
        rows = []
        for i, row in enumerate(sos):
            vals = [float(v) for v in row]
            if len(vals) != 6:
                raise DesignError(f"section {i} of H(z) has {len(vals)} coefficients; give [b0, b1, b2, a0, a1, a2]")
            if not all(math.isfinite(v) for v in vals) or vals[3] == 0.0:
                raise DesignError(
                    f"section {i} of H(z) has a non-finite coefficient or a0 = 0; export the controller again"
                )
            a0 = vals[3]
            rows.append(tuple(v / a0 for v in vals) if a0 != 1.0 else tuple(vals))
        if not rows:
            raise DesignError("H(z) has no sections; export the controller again")
        for label, v in (("kp", kp), ("kd", kd), ("sample_time", sample_time)):
            if not math.isfinite(float(v)):
                raise DesignError(f"{label} = {v!r} is not finite; export the controller again")
        if not float(sample_time) > 0:
            raise DesignError(f"sample_time = {sample_time!r} s is not positive; export the controller again")
        self._sos = tuple(rows)
        self.kp = float(kp)
        self.kd = float(kd)
        self.sample_time = float(sample_time)
        self.delay_samples = int(delay_samples)
        self.name = str(name)
        for label, v, top in (
            ("force_filter", force_filter, 1.0),
            ("output_limit", output_limit, math.inf),
            ("rate_limit", rate_limit, math.inf),
        ):
            if v is not None and not (0.0 < float(v) <= top and math.isfinite(float(v))):
                raise DesignError(
                    f"{label} = {v!r} is not a positive finite number"
                    + (" at most 1" if top == 1.0 else "")
                    + "; export the controller again"
                )
        self.force_filter = None if force_filter is None else float(force_filter)
        self.output_limit = None if output_limit is None else float(output_limit)
        self.rate_limit = None if rate_limit is None else float(rate_limit)
        self._rate_step = None if rate_limit is None else self.rate_limit * self.sample_time
        self._w = [[0.0, 0.0] for _ in rows]
        self._f = 0.0
        self._last = 0.0
        self.fault = 0
        self.limited = 0
        # states per section: 2, 1 for a first-order section (w1 stays 0), 0 for a gain (both stay 0)
        self._orders = tuple(
            2 if (r[2] != 0.0 or r[5] != 0.0) else (1 if (r[1] != 0.0 or r[4] != 0.0) else 0) for r in rows
        )

    @classmethod
    def from_dict(cls, data: dict) -> "Controller":
        """Build from ``controller.json`` content; needs its ``discrete`` section.

        With ``discrete.mass_input`` the runtime runs the law per unit mass and takes the mass.
        """
        disc = data.get("discrete") if isinstance(data, dict) else None
        name = (data.get("problem") or {}).get("name", "") if isinstance(data, dict) else ""
        if not disc:
            status = data.get("status") if isinstance(data, dict) else None
            raise DesignError(
                f"controller {name!r} (status {status}) has no discrete section; "
                "write it with synth run or synth export CONTROLLER.json --format json"
            )
        try:
            free = disc.get("mass_input")
            law = disc if free is None else free
            return cls(
                law["force_path"]["sos"],
                law["servo"]["kp"],
                law["servo"]["kd"],
                sample_time=disc["sample_time"],
                delay_samples=disc.get("delay_samples", 1),
                name=name,
                force_filter=(disc.get("force_filter") or {}).get("coefficient"),
                output_limit=disc.get("output_limit"),
                rate_limit=disc.get("rate_limit"),
                nominal_mass=None if free is None else free["nominal_mass"],
                mass_range=None if free is None else free["mass_range"],
            )
        except (KeyError, TypeError, AttributeError) as exc:
            raise DesignError(
                f"controller {name!r}: discrete section is malformed ({exc.__class__.__name__}: {exc}); export it again"
            ) from None

    @classmethod
    def from_json(cls, path: str | Path) -> "Controller":
        """Build from a ``controller.json`` file (see :meth:`from_dict`)."""
        return cls.from_dict(load_controller(path).data)

    @classmethod
    def from_design(
        cls,
        plant,
        design,
        *,
        sample_time: float,
        method: str = "tustin",
        prewarp: float | None = None,
        delay_samples: int = 1,
        force_filter: float | None = None,
        output_limit: float | None = None,
        rate_limit: float | None = None,
        mass_range: tuple[float, float] | None = None,
    ) -> "Controller":
        """Discretise ``design`` (see :func:`synth.model.discretise.discretise_design`) and build its runtime.

        With ``mass_range`` ``(min, max)`` [kg] the runtime takes the law's mass as an
        input (:func:`synth.model.law.mass_free_law`), ``plant.m`` its nominal mass.
        """
        d = discretise_design(
            plant, design, sample_time=sample_time, method=method, prewarp=prewarp, delay_samples=delay_samples
        )
        limits = {"force_filter": force_filter, "output_limit": output_limit, "rate_limit": rate_limit}
        if mass_range is None:
            return cls(d.force_path.sos, d.kp, d.kd, sample_time=d.sample_time, delay_samples=d.delay_samples, **limits)
        free = mass_free_law(plant, design, d.law, mass_range)
        return cls(
            free.sos,
            free.kp,
            free.kd,
            sample_time=d.sample_time,
            delay_samples=d.delay_samples,
            **limits,
            nominal_mass=free.nominal_mass,
            mass_range=free.mass_range,
        )

    @property
    def sos(self) -> tuple[tuple[float, ...], ...]:
        """The sections of ``H(z)`` as run (``a0 = 1``)."""
        return self._sos

    @property
    def state(self) -> tuple[float, ...]:
        """The filter states in the order of :func:`synth.model.discretise.sos_state_space`.

        Section by section ``w0, w1``; a first-order section has only ``w0``, a gain none.
        """
        out = []
        for order, w in zip(self._orders, self._w):
            out += w[:order]
        return tuple(out)

    def set_state(self, values, *, output: float | None = None, filtered_force: float | None = None) -> None:
        """Set the filter states (the order of :attr:`state`), e.g. to an equilibrium.

        ``output`` [N] is the previous command the rate limit starts from and
        ``filtered_force`` [N] the force filter's state (both 0 after :meth:`reset`).

        Raises
        ------
        DesignError
            When ``values`` has not one entry per state or holds a non-finite number.
        """
        vals = [float(v) for v in values]
        extra = [float(v) for v in (output, filtered_force) if v is not None]
        if len(vals) != sum(self._orders) or not all(math.isfinite(v) for v in vals + extra):
            raise DesignError(
                f"give {sum(self._orders)} finite state values (got {len(vals)}); see Controller.state for their order"
            )
        i = 0
        for order, w in zip(self._orders, self._w):
            w[0] = vals[i] if order >= 1 else 0.0
            w[1] = vals[i + 1] if order == 2 else 0.0
            i += order
        if output is not None:
            self._last = limit_command(float(output), 0.0, self.output_limit, None)[0]
        if filtered_force is not None:
            self._f = float(filtered_force)

    def reset(self) -> None:
        """Zero the filter states and the force filter and clear :attr:`fault`.

        The last command sent [N] is kept: the rate limit runs on from the command the
        actuator holds (the last good one while a fault held it), not from zero.
        """
        for w in self._w:
            w[0] = 0.0
            w[1] = 0.0
        self._f = 0.0
        self.fault = 0
        self.limited = 0
        self.mass = self.nominal_mass
        self.mass_flag = 0

    def _mass_of(self, mass) -> float | None:
        """The mass [kg] this sample runs with (None for a fixed-mass law); sets :attr:`mass_flag` for a refused
        reading."""
        if self.mass_range is None or self.mass is None:
            return None
        m, bits = usable_mass(_reading(mass), self.mass, self.mass_range)
        self.mass_flag |= bits
        return m

    def _check_mass_argument(self, mass) -> None:
        if self.mass_range is not None and mass is None:
            raise DesignError(
                f"controller {self.name!r} takes the law's mass as an input: give step(..., "
                "mass=m) [kg], the mass along the contact normal at the current pose"
            )
        if self.mass_range is None and mass is not None:
            raise DesignError(
                f"controller {self.name!r} is built for a fixed mass; it takes no mass "
                "(export it with the law's mass as a runtime input, or drop mass=)"
            )

    def step(self, f_e: float, x_rel: float, v_rel: float, x_set: float = 0.0, mass: float | None = None) -> float:
        """One sample: the force command ``F[k]`` [N] (the last good one while :attr:`fault` is set).

        Parameters
        ----------
        f_e : float
            Measured contact force [N]: the environment's force on the arm along
            ``X`` (negative when a wall pushes the tool back).
        x_rel : float
            Measured relative position ``x - x_b`` [m].
        v_rel : float
            Measured relative velocity [m/s].
        x_set : float
            Set-point ``X_0`` [m].
        mass : float, optional
            For a law whose mass is a runtime input, and only then: the arm's mass [kg]
            along the contact normal at the current pose, ``m_n = 1/(n^T J M^-1 J^T n)``.
            One that is not finite, not positive or outside :attr:`mass_range` is not
            used (the last good one is, and :attr:`mass_flag` says so).

        Raises
        ------
        DesignError
            When ``mass`` is given to a fixed-mass law, or missing for one that takes it.
        """
        self._check_mass_argument(mass)
        f_e, x_rel, v_rel, x_set = _reading(f_e), _reading(x_rel), _reading(v_rel), _reading(x_set)
        if self.fault:
            return self._last
        if not (math.isfinite(f_e) and math.isfinite(x_rel) and math.isfinite(v_rel) and math.isfinite(x_set)):
            self.fault |= FAULT_INPUT
            return self._last
        m = self._mass_of(mass)
        x = f_e if self.force_filter is None else self._f + self.force_filter * (f_e - self._f)
        filtered = x
        new = []
        for (b0, b1, b2, _a0, a1, a2), w in zip(self._sos, self._w):
            y = b0 * x + w[0]
            new.append((b1 * x - a1 * y + w[1], b2 * x - a2 * y))
            x = y
        u = (
            x + self.kp * (x_set - x_rel) - self.kd * v_rel
            if m is None
            else m * (x + self.kp * (x_set - x_rel) - self.kd * v_rel) - filtered
        )
        if not (
            math.isfinite(u) and math.isfinite(filtered) and all(math.isfinite(a) and math.isfinite(b) for a, b in new)
        ):
            self.fault |= FAULT_NUMERIC
            return self._last
        for w, (w0, w1) in zip(self._w, new):
            w[0] = w0
            w[1] = w1
        self._f = filtered
        if m is not None:
            self.mass = m
        u, self.limited = limit_command(u, self._last, self.output_limit, self._rate_step)
        self._last = u
        return u

    def run(self, f_e, x_rel, v_rel, x_set=None, mass=None) -> list[float]:
        """:meth:`step` over sequences of equal length (``x_set`` default 0, ``mass`` [kg] for a law that takes it);
        returns the commands [N]."""
        n = len(f_e)
        xs = [0.0] * n if x_set is None else x_set
        ms = [None] * n if mass is None else mass
        lengths = [n, len(x_rel), len(v_rel), len(xs)] + ([] if mass is None else [len(ms)])
        if len(set(lengths)) > 1:
            raise DesignError(
                f"input sequences differ in length ({', '.join(map(str, lengths))}); give one value per sample in each"
            )
        return [self.step(f_e[k], x_rel[k], v_rel[k], xs[k], ms[k]) for k in range(n)]
