"""Optional dependencies: which extra of the distribution installs which module.

The default install (``pip install synth-impedance``) designs, certifies, verifies
and exports with IPOPT. The extras add:

- ``cvxpy``: the ``cvxpy`` backend (``synth run --backend cvxpy``);
- ``plots``: matplotlib, for figures (``simulate``, ``report``, ``tradeoff``,
  ``reproduce``); python-control, a core dependency, already requires it;
- ``mujoco``: the MuJoCo contact simulation;
- ``dask``: sweeps on dask.distributed;
- ``arm``: Pinocchio (``pin``), the arm's mass along the contact normal;
- ``identify``: pyuff, sdypy-FRF and sdypy-EMA, the measured base (``synth identify``);
- ``all``: every extra; ``test``: ``all`` and the test tools.
"""

from __future__ import annotations

import importlib

__all__ = ["DISTRIBUTION", "EXTRAS", "MissingExtra", "missing_extra", "require"]

#: the name ``pip`` installs ``synth`` by
DISTRIBUTION = "synth-impedance"

#: top-level module -> the extra that installs it
EXTRAS = {
    "cvxpy": "cvxpy",
    "matplotlib": "plots",
    "mujoco": "mujoco",
    "dask": "dask",
    "distributed": "dask",
    "pinocchio": "arm",
    "pyuff": "identify",
    "sdypy": "identify",
    "pyFRF": "identify",
}


def missing_extra(exc: ImportError) -> str | None:
    """The one-line message for an optional module that is not installed; None for any other import error.

    Examples
    --------
    >>> missing_extra(ModuleNotFoundError("No module named 'cvxpy'", name="cvxpy"))
    "cvxpy is not installed; install the extra that provides it: pip install 'synth-impedance[cvxpy]'"
    """
    top = (getattr(exc, "name", None) or "").split(".")[0]
    extra = EXTRAS.get(top)
    if extra is None:
        return None
    return f"{top} is not installed; install the extra that provides it: pip install '{DISTRIBUTION}[{extra}]'"


class MissingExtra(ModuleNotFoundError):
    """An optional module that is not installed; the message names the extra that installs it (one line)."""


def require(module: str):
    """Import ``module`` (e.g. ``"pinocchio"``, ``"matplotlib.pyplot"``) or raise :class:`MissingExtra`.

    Raises
    ------
    MissingExtra
        When the optional library (or one it needs) is not installed: "pinocchio is not
        installed; install the extra that provides it: pip install 'synth-impedance[arm]'".
        Any other import error propagates as it is.
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        message = missing_extra(exc)
        if message is None:
            raise
        raise MissingExtra(message, name=exc.name) from None
