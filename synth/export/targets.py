"""Export targets: one class per runtime, in one registry.

A *target* turns a parsed controller file (:class:`synth.controller.file.ControllerFile`,
read by :func:`synth.controller.file.load_controller`, the one reader) into the files
of one runtime, as bytes. :func:`synth.export.write_exports` writes what the
targets render as one set, and ``synth verify`` renders them again from the design
and compares bytes, so a target must be deterministic: the same file and options
give the same bytes.

Terms:

- *name*: the key of the target in :data:`TARGETS` and in ``synth export --format``;
- *file names*: what the target writes for a problem, ``<ident>_...`` with ``ident``
  the problem name as a C identifier (:func:`synth.export.c_code.c_identifier`);
- *requires*: targets whose files the target's files need beside them (the C++ class
  includes the C header), written with it;
- *options*: keyword arguments of :meth:`Target.render` a user chose (the ROS 2
  contact axis); the manifest records those that differ from the defaults, so the
  files can be rendered again.

Adding a target is a class with these members and one :func:`register_target` call.
"""

from __future__ import annotations

from typing import Any, ClassVar

from synth.controller.file import ControllerFile, load_controller
from synth.errors import DesignError
from synth.export.c_code import c_identifier, c_sources
from synth.export.cpp_code import cpp_sources
from synth.export.ros2 import ros2_parameters
from synth.export.runtime import Controller

__all__ = [
    "Target",
    "CTarget",
    "CppTarget",
    "Ros2Target",
    "TARGETS",
    "register_target",
    "content_of",
    "is_stock",
    "stamp_of",
    "settings_line",
]


def content_of(source) -> dict:
    """The ``controller.json`` content of ``source``.

    A :class:`ControllerFile`'s content, a dict as given, or a path read by :func:`load_controller`.
    """
    if isinstance(source, ControllerFile):
        return source.data
    if isinstance(source, dict):
        return source
    return load_controller(source).data


def is_stock(data: dict) -> bool:
    """Whether ``controller.json`` content is of the stock ``admittance_controller`` law (no ``discrete`` section)."""
    return data.get("law") == "admittance_controller"


def stamp_of(data: dict) -> str:
    """The NOT VERIFIED line of ``controller.json`` content whose status is not ``verified``; empty when it is."""
    if data.get("status") == "verified":
        return ""
    why = "; ".join(data.get("diagnosis") or []) or "the design does not meet its problem's criteria"
    return f"NOT VERIFIED ({data.get('status')}): {why}"


def settings_line(disc: dict) -> str:
    """One line describing the discretisation of a ``discrete`` section (sample time [s], method, prewarp [rad/s])."""
    ts = float(disc["sample_time"])
    how = (
        "zero-order hold"
        if disc["method"] == "zoh"
        else ("Tustin" + (f" prewarped at {disc['prewarp']:.6g} rad/s" if disc.get("prewarp") is not None else ""))
    )
    return (
        f"Ts = {ts:.6g} s ({1.0 / ts:.6g} Hz), {how}, delay {disc['delay_samples']} sample(s), "
        f"velocity {disc['servo']['velocity']}"
    )


def _discrete(data: dict) -> dict:
    disc = data.get("discrete")
    if not isinstance(disc, dict):
        raise DesignError(
            "the controller has no discrete section (no design to export); write it with synth run or synth export "
            "--format json"
        )
    return disc


class Target:
    """One runtime: the files it writes for a controller file, and their bytes.

    Subclasses set :attr:`name`, :attr:`suffixes` (appended to ``<ident>``),
    optionally :attr:`requires` and :attr:`defaults`, and implement :meth:`render`.
    """

    #: key in :data:`TARGETS` and ``--format``
    name: ClassVar[str] = ""
    #: file names are ``<ident>`` + each suffix
    suffixes: ClassVar[tuple[str, ...]] = ()
    #: targets written with this one
    requires: ClassVar[tuple[str, ...]] = ()
    #: the options :meth:`render` takes, with their defaults
    defaults: ClassVar[dict[str, Any]] = {}
    #: bytes in the first 512 of every file the target writes: how a later run recognises the file as its own
    marker: ClassVar[bytes] = b"exported by synth for problem"

    def file_names(self, problem_name: str) -> tuple[str, ...]:
        """The names of the files this target writes for a problem called ``problem_name``."""
        ident = c_identifier(problem_name)
        return tuple(ident + s for s in self.suffixes)

    def render(self, source, **options) -> dict[str, bytes]:
        """The files (name to bytes) for ``source``: a controller file, its content or a path (:func:`content_of`)."""
        raise NotImplementedError

    def check_options(self, options: dict) -> dict:
        """``options`` with the defaults filled in; :class:`DesignError` for an unknown one."""
        unknown = sorted(set(options) - set(self.defaults))
        if unknown:
            raise DesignError(
                f"export target {self.name!r} takes no option {unknown[0]!r}; its options are "
                f"{sorted(self.defaults) or 'none'}"
            )
        return {**self.defaults, **options}


class CTarget(Target):
    """The C99 controller ``<ident>_controller.h`` and ``.c`` (:mod:`synth.export.c_code`)."""

    name = "c"
    suffixes = ("_controller.h", "_controller.c")

    def render(self, source, **options) -> dict[str, bytes]:
        self.check_options(options)
        data = content_of(source)
        name = str(data["problem"]["name"])
        h, c = self.file_names(name)
        if is_stock(data):
            from synth.export.stock_c import stock_c_sources
            from synth.export.stock_runtime import StockController

            _, header, code = stock_c_sources(
                StockController.from_dict(data), problem_name=name, status=str(data.get("status", ""))
            )
            return {h: header.encode("utf-8"), c: code.encode("utf-8")}
        disc = _discrete(data)
        _, header, code = c_sources(
            Controller.from_dict(data),
            problem_name=name,
            status=str(data.get("status", "")),
            settings=settings_line(disc),
            reason=stamp_of(data),
        )
        return {h: header.encode("utf-8"), c: code.encode("utf-8")}


class CppTarget(Target):
    """The C++17 class ``<ident>_controller.hpp``/``.cpp`` around the C controller (:mod:`synth.export.cpp_code`)."""

    name = "cpp"
    suffixes = ("_controller.hpp", "_controller.cpp")
    requires = ("c",)

    def render(self, source, **options) -> dict[str, bytes]:
        self.check_options(options)
        data = content_of(source)
        if is_stock(data):
            raise DesignError(
                "the C++ class wraps the seed law's C controller; a law: admittance_controller design "
                "exports as C (--format c) and ROS 2 (--format ros2)"
            )
        disc = _discrete(data)
        name = str(data["problem"]["name"])
        _, header, code = cpp_sources(
            problem_name=name,
            status=str(data.get("status", "")),
            reason=stamp_of(data),
            mass_input="mass_input" in disc,
        )
        hpp, cpp = self.file_names(name)
        return {hpp: header.encode("utf-8"), cpp: code.encode("utf-8")}


class Ros2Target(Target):
    """The ROS 2 parameter file ``<ident>_ros2.yaml`` (:mod:`synth.export.ros2`).

    Options: ``axis``, the contact normal; ``theirs``, the path of the robot's own parameter
    file the design is merged into (``synth export --ros2-params``).
    """

    name = "ros2"
    suffixes = ("_ros2.yaml",)
    defaults: ClassVar[dict[str, Any]] = {"axis": "z", "theirs": None}

    def rendered(self, source, **options) -> tuple[dict[str, bytes], tuple]:
        """:meth:`render` and what the ROS 2 writer said.

        Returns ``(files, (expressible, reasons, update_rate, rate_exact))``.
        """
        opts = self.check_options(options)
        data = content_of(source)
        if not is_stock(data):
            _discrete(data)
        text, ok, reasons, rate, exact = ros2_parameters(data, stamp=stamp_of(data), **opts)
        (name,) = self.file_names(str(data["problem"]["name"]))
        return {name: text.encode("utf-8")}, (ok, reasons, rate, exact)

    def render(self, source, **options) -> dict[str, bytes]:
        return self.rendered(source, **options)[0]


#: The export targets by name, in the order their files are written.
TARGETS: dict[str, Target] = {}


def register_target(target: Target) -> Target:
    """Add ``target`` to :data:`TARGETS` under its name (replacing one of that name); returns it."""
    if not target.name or not target.suffixes:
        raise DesignError(f"export target {target!r} needs a name and the suffixes of its files")
    TARGETS[target.name] = target
    return target


for _target in (CTarget(), CppTarget(), Ros2Target()):
    register_target(_target)
