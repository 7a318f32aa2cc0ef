"""The ``controller`` argument of ``verify``, ``export``, ``simulate`` and ``report``.

It names a ``controller.json`` written by ``synth run``, or the folder ``synth run --out``
wrote it into: a folder holding a ``controller.json`` stands for that file. Anything else is
passed on as given, for the one reader (:func:`synth.controller.file.load_controller`) to
accept or refuse with its own one-line error.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

__all__ = ["add_controller_argument", "controller_path"]

HELP = "controller.json written by synth run, or the folder holding it"


def controller_path(value: str) -> str:
    """``value``, or ``value/controller.json`` when ``value`` is a folder that holds one."""
    inside = Path(value) / "controller.json"
    if os.path.isdir(value) and os.path.lexists(inside):
        return str(inside)
    return value


def add_controller_argument(p: argparse.ArgumentParser) -> None:
    """Add the positional ``controller`` argument (see the module docstring)."""
    p.add_argument("controller", type=controller_path, help=HELP)
