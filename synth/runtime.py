"""The Python reference runtime: the sampled controller exactly as exported.

Each sample ``k`` it reads the measured contact force ``f_e`` [N], the measured
relative position ``x_rel = x - x_b`` [m] and relative velocity ``v_rel`` [m/s]
(measured, no derivative filter) and the set-point ``x_set`` [m], and returns

    F[k] = H(z) f_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]       [N]

(``controller.json`` ``discrete.law``). The hardware applies ``F[k]``
``delay_samples`` samples later through a zero-order hold; :meth:`Controller.step`
adds no delay itself.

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
from pathlib import Path

from synth.errors import DesignError

__all__ = ["Controller"]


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
    """

    def __init__(self, sos, kp: float, kd: float, *, sample_time: float, delay_samples: int = 1, name: str = ""):
        rows = []
        for i, row in enumerate(sos):
            vals = [float(v) for v in row]
            if len(vals) != 6:
                raise DesignError(f"section {i} of H(z) has {len(vals)} coefficients; give [b0, b1, b2, a0, a1, a2]")
            if not all(math.isfinite(v) for v in vals) or vals[3] == 0.0:
                raise DesignError(f"section {i} of H(z) has a non-finite coefficient or a0 = 0; export the controller again")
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
        self._w = [[0.0, 0.0] for _ in rows]
        # states per section: 2, 1 for a first-order section (w1 stays 0), 0 for a gain (both stay 0)
        self._orders = tuple(2 if (r[2] != 0.0 or r[5] != 0.0) else (1 if (r[1] != 0.0 or r[4] != 0.0) else 0) for r in rows)

    @classmethod
    def from_dict(cls, data: dict) -> "Controller":
        """Build from ``controller.json`` content; needs its ``discrete`` section."""
        disc = data.get("discrete") if isinstance(data, dict) else None
        name = (data.get("problem") or {}).get("name", "") if isinstance(data, dict) else ""
        if not disc:
            status = data.get("status") if isinstance(data, dict) else None
            raise DesignError(
                f"controller {name!r} (status {status}) has no discrete section; "
                "write it with synth run or synth export CONTROLLER.json --format json"
            )
        try:
            return cls(
                disc["force_path"]["sos"],
                disc["servo"]["kp"],
                disc["servo"]["kd"],
                sample_time=disc["sample_time"],
                delay_samples=disc.get("delay_samples", 1),
                name=name,
            )
        except (KeyError, TypeError) as exc:
            raise DesignError(f"controller {name!r}: discrete section is malformed ({exc.__class__.__name__}: {exc}); export it again") from None

    @classmethod
    def from_json(cls, path: str | Path) -> "Controller":
        """Build from a ``controller.json`` file (see :meth:`from_dict`)."""
        from synth.export.json_out import load_controller

        return cls.from_dict(load_controller(path).data)

    @classmethod
    def from_design(cls, plant, design, *, sample_time: float, method: str = "tustin", prewarp: float | None = None, delay_samples: int = 1) -> "Controller":
        """Discretise ``design`` (see :func:`synth.export.discrete.discretise_design`) and build its runtime."""
        from synth.export.discrete import discretise_design

        d = discretise_design(plant, design, sample_time=sample_time, method=method, prewarp=prewarp, delay_samples=delay_samples)
        return cls(d.force_path.sos, d.kp, d.kd, sample_time=d.sample_time, delay_samples=d.delay_samples)

    @property
    def sos(self) -> tuple[tuple[float, ...], ...]:
        """The sections of ``H(z)`` as run (``a0 = 1``)."""
        return self._sos

    @property
    def state(self) -> tuple[float, ...]:
        """The filter states in the order of :func:`synth.export.discrete.sos_state_space`.

        Section by section ``w0, w1``; a first-order section has only ``w0``, a gain none.
        """
        out = []
        for order, w in zip(self._orders, self._w):
            out += w[:order]
        return tuple(out)

    def set_state(self, values) -> None:
        """Set the filter states (the order of :attr:`state`), e.g. to an equilibrium.

        Raises
        ------
        DesignError
            When ``values`` has not one entry per state or holds a non-finite number.
        """
        vals = [float(v) for v in values]
        if len(vals) != sum(self._orders) or not all(math.isfinite(v) for v in vals):
            raise DesignError(f"give {sum(self._orders)} finite state values (got {len(vals)}); see Controller.state for their order")
        i = 0
        for order, w in zip(self._orders, self._w):
            w[0] = vals[i] if order >= 1 else 0.0
            w[1] = vals[i + 1] if order == 2 else 0.0
            i += order

    def reset(self) -> None:
        """Zero every filter state."""
        for w in self._w:
            w[0] = 0.0
            w[1] = 0.0

    def step(self, f_e: float, x_rel: float, v_rel: float, x_set: float = 0.0) -> float:
        """One sample: the force command ``F[k]`` [N].

        Parameters
        ----------
        f_e : float
            Measured contact force [N].
        x_rel : float
            Measured relative position ``x - x_b`` [m].
        v_rel : float
            Measured relative velocity [m/s].
        x_set : float
            Set-point ``X_0`` [m].
        """
        x = float(f_e)
        for (b0, b1, b2, _a0, a1, a2), w in zip(self._sos, self._w):
            y = b0 * x + w[0]
            w[0] = b1 * x - a1 * y + w[1]
            w[1] = b2 * x - a2 * y
            x = y
        return x + self.kp * (float(x_set) - float(x_rel)) - self.kd * float(v_rel)

    def run(self, f_e, x_rel, v_rel, x_set=None) -> list[float]:
        """:meth:`step` over sequences of equal length (``x_set`` default 0); returns the commands [N]."""
        n = len(f_e)
        xs = [0.0] * n if x_set is None else x_set
        if not (len(x_rel) == len(v_rel) == len(xs) == n):
            raise DesignError(f"input sequences differ in length ({n}, {len(x_rel)}, {len(v_rel)}, {len(xs)}); give one value per sample in each")
        return [self.step(f_e[k], x_rel[k], v_rel[k], xs[k]) for k in range(n)]
