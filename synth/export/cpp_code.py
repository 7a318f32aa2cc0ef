"""C++17 class around the exported C99 controller: ``<ident>_controller.hpp`` and ``.cpp``.

The class ``synth::<Ident>Controller`` holds the C controller struct of
:mod:`synth.export.c_code` by value and forwards to its ``_init``, ``_reset`` and
``_step``: every number it returns is computed by the C code, so it equals the
Python runtime :class:`synth.export.runtime.Controller` bit for bit. Its
``update`` takes the C ``_step``'s inputs in the same order and units
(``f_e`` [N], ``x_rel`` [m], ``v_rel`` [m/s], ``x_set`` [m], and the mass ``m`` [kg] of
the current pose for a law that takes it); ``update``,
``reset`` and the accessors are ``noexcept``, allocate nothing and take no lock,
so a ros2_control controller can call them from its ``update()``.

The ``.c`` file is compiled as C (as CMake does for a ``.c`` source); the C header
declares its functions ``extern "C"`` under C++, so the C++ class (and any C++ code that
includes the C header) links with the C object. The C header's NOT VERIFIED
guard stops the build of the C++ class too. Text from the problem name passes
:func:`synth.export.c_code.comment_text`; the class name is built from
:func:`synth.export.c_code.c_identifier`.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

from synth.atomic import write_text_atomic
from synth.export.c_code import c_identifier, comment_text, ctrl_macro, not_verified_text

__all__ = ["cpp_class_name", "cpp_sources", "write_cpp"]


def cpp_class_name(problem_name: str) -> str:
    """The C++ class name of a problem: ``seed-fig3-13`` gives ``SeedFig313Controller`` (in namespace ``synth``)."""
    return "".join(part[:1].upper() + part[1:] for part in c_identifier(problem_name).split("_")) + "Controller"


def _about(problem_name: str, status: str, reason: str, p: str) -> str:
    lines = [
        "C++17 class around the sampled impedance controller exported by "
        f"synth for problem: {comment_text(problem_name)}"
    ]
    if status:
        lines.append(
            f"Certificate status: {comment_text(status)}"
            if status == "verified"
            else "Certificate status: NOT VERIFIED"
        )
    if status and status != "verified":
        why = comment_text(not_verified_text(reason), max_length=2000)
        lines += textwrap.wrap(why, 88) + [
            f"Building it needs -D{ctrl_macro(problem_name)}_ALLOW_UNVERIFIED (see {p}.h)."
        ]
    lines += [
        f"The law, its units, the sign of f_e, the limits and the fail-safe are described in {p}.h;",
        "every command is computed by the C code there, unchanged.",
        f"Build: {p}.c as C (CMake does for a .c source), {p}.cpp as C++17, without -ffast-math.",
        "Real time: construct it once (e.g. in on_configure), call update() once per sample;",
        "update(), reset() and the accessors are noexcept and allocate nothing.",
    ]
    return "/*\n" + "".join(f" * {line}\n" for line in lines) + " */\n"


def _mass_members(P: str) -> tuple[str, str, str]:
    """The constants, the ``update`` parameter and the accessors a law that takes the mass adds (declarations)."""
    constants = (
        "    /* the masses [kg] the design was verified for, and the one it uses until update() "
        "reads a good one */\n"
        f"""    static constexpr double mass_min = {P}_MASS_MIN;
    static constexpr double mass_max = {P}_MASS_MAX;
    static constexpr double nominal_mass = {P}_NOMINAL_MASS;
    static constexpr int mass_invalid = {P}_MASS_INVALID;
    static constexpr int mass_out_of_range = {P}_MASS_OUT_OF_RANGE;
"""
    )
    accessors = """    /* the mass [kg] in use: the last good one */
    double mass() const noexcept;
    /* 0, or the mass bits (mass_invalid, mass_out_of_range) of the masses refused since reset() */
    int mass_flag() const noexcept;
"""
    return constants, ", double m", accessors


def _header(cls: str, p: str, P: str, about: str, mass_input: bool = False) -> str:
    constants, arg, accessors = _mass_members(P) if mass_input else ("", "", "")
    mass_doc = (
        "\n       m [kg]: the arm's mass along the contact normal at the current pose (see the C header);"
        if mass_input
        else ""
    )
    return (
        about
        + f"""#ifndef {P}_HPP
#define {P}_HPP

#include "{p}.h"

namespace synth {{

class {cls} {{
public:
    /* sample time [s] the design assumes; run update() at this period */
    static constexpr double sample_time = {P}_SAMPLE_TIME;
    /* samples after which the command is applied, through a zero-order hold */
    static constexpr int delay_samples = {P}_DELAY_SAMPLES;
    /* false when the design was exported with --force (NOT VERIFIED) */
    static constexpr bool verified = {P}_VERIFIED != 0;
    static constexpr int fault_input = {P}_FAULT_INPUT;
    static constexpr int fault_numeric = {P}_FAULT_NUMERIC;
    static constexpr int limited_output = {P}_LIMITED_OUTPUT;
    static constexpr int limited_rate = {P}_LIMITED_RATE;
{constants}
    /* Coefficients loaded, state zero. */
    {cls}() noexcept;
    /* State and force filter back to zero, fault cleared; coefficients and the last command sent kept. */
    void reset() noexcept;
    /* One sample: the force command F[k] [N] from f_e [N], x_rel [m], v_rel [m/s], x_set [m];{mass_doc}
       the last good command while fault() is set (until reset()). */
    double update(double f_e, double x_rel, double v_rel, double x_set{arg}) noexcept;
    /* 0, or the fault bits (fault_input, fault_numeric) that hold the command until reset() */
    int fault() const noexcept;
    /* limited bits (limited_output, limited_rate) of the last command */
    int limited() const noexcept;
    /* the last good command [N] */
    double last_command() const noexcept;
{accessors}
private:
    {p} c_;
}};

}}  // namespace synth

#endif /* {P}_HPP */
"""
    )


def _mass_source(cls: str) -> str:
    return f"""
double {cls}::mass() const noexcept
{{
    return c_.mass;
}}

int {cls}::mass_flag() const noexcept
{{
    return c_.mass_flag;
}}
"""


def _source(cls: str, p: str, about: str, mass_input: bool = False) -> str:
    arg, call = (", double m", ", m") if mass_input else ("", "")
    return (
        about
        + f"""#include "{p}.hpp"

namespace synth {{

{cls}::{cls}() noexcept : c_()
{{
    {p}_init(&c_);
}}

void {cls}::reset() noexcept
{{
    {p}_reset(&c_);
}}

double {cls}::update(double f_e, double x_rel, double v_rel, double x_set{arg}) noexcept
{{
    return {p}_step(&c_, f_e, x_rel, v_rel, x_set{call});
}}

int {cls}::fault() const noexcept
{{
    return c_.fault;
}}

int {cls}::limited() const noexcept
{{
    return c_.limited;
}}

double {cls}::last_command() const noexcept
{{
    return c_.last_output;
}}
{_mass_source(cls) if mass_input else ""}
}}  // namespace synth
"""
    )


def cpp_sources(
    *, problem_name: str, status: str = "", reason: str = "", mass_input: bool = False
) -> tuple[str, str, str]:
    """The C++ header and source around the C controller of ``problem_name``.

    Parameters
    ----------
    problem_name : str
        Free text; the same name the C code was written for (:func:`synth.export.c_code.c_sources`).
    status : str
        The design's status; anything but ``verified`` stamps both files NOT VERIFIED with ``reason``.
    reason : str
        Why the design is not verified.
    mass_input : bool
        Whether the C controller's law takes the mass as an input (``update`` then takes ``m`` [kg]).

    Returns
    -------
    (ident, header, source) : tuple of str
        Files ``<ident>_controller.hpp`` and ``.cpp``, next to ``<ident>_controller.h``/``.c``.
    """
    ident = c_identifier(problem_name)
    p = f"{ident}_controller"
    about = _about(problem_name, status, reason, p)
    cls = cpp_class_name(problem_name)
    return ident, _header(cls, p, ctrl_macro(problem_name), about, mass_input), _source(cls, p, about, mass_input)


def write_cpp(
    out_dir: str | Path, *, problem_name: str, status: str = "", reason: str = "", mass_input: bool = False
) -> tuple[Path, Path]:
    """Write ``<ident>_controller.hpp`` and ``.cpp`` into ``out_dir`` atomically; returns both paths."""
    ident, header, source = cpp_sources(problem_name=problem_name, status=status, reason=reason, mass_input=mass_input)
    out = Path(out_dir)
    return write_text_atomic(out / f"{ident}_controller.hpp", header), write_text_atomic(
        out / f"{ident}_controller.cpp", source
    )
