"""C99 source of the sampled controller: ``<name>_controller.h`` and ``<name>_controller.c``.

The generated code keeps the coefficients and the state in one struct, has
``<name>_controller_init``, ``_reset`` and ``_step``, uses ``double`` throughout and
allocates nothing. ``_step`` computes, per sample,

    F[k] = H(z) f_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]        [N]

or, for a law whose mass is a runtime input, ``_step`` takes the mass ``m`` [kg] of the
current pose as a last argument and computes ``m (H_a(z) f[k] + kp_a (x_set[k] - x_rel[k])
- kd_a v_rel[k]) - f[k]`` from the law per unit mass, refusing a mass it cannot use
as :meth:`synth.export.runtime.Controller.step` does;
with ``H(z)`` (or ``H_a(z)``) as second-order sections in direct form II transposed, in the same
order of operations as :meth:`synth.export.runtime.Controller.step`. (Build without
``-ffast-math`` or FMA contraction to keep that order.) Coefficients are printed
with :func:`repr`, which round-trips every double.

The problem name is free text: it becomes a C identifier through
:func:`c_identifier`, and any text written into a comment passes
:func:`comment_text`, which keeps only characters that cannot end a comment, start
a trigraph or continue a line. The generated code holds no string literals; the one
quoted name, the ``#include`` of its own header, is built from the identifier.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from synth.atomic import write_text_atomic
from synth.errors import DesignError

__all__ = [
    "c_identifier",
    "comment_text",
    "c_double",
    "c_sources",
    "write_c",
    "ctrl_macro",
    "not_verified_text",
    "SIGN_TEXT",
    "SIGN_CHECK",
]

_C_KEYWORDS = frozenset(
    "auto break case char const continue default do double else enum extern float for goto if inline int long "
    "register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while "
    "_Bool _Complex _Imaginary".split()
)


def c_identifier(name: str, *, max_length: int = 40) -> str:
    """``name`` as a lower-case C identifier ``[a-z][a-z0-9_]*``, never empty, never a keyword.

    Runs of other characters become one ``_``; a leading digit gets the prefix ``c_``;
    no leading, trailing or doubled underscores (reserved or ugly in C).
    """
    ident = re.sub(r"[^a-z0-9]+", "_", str(name).lower()).strip("_")[:max_length].strip("_")
    if not ident:
        ident = "controller"
    if ident[0].isdigit():
        ident = "c_" + ident
    if ident in _C_KEYWORDS:
        ident += "_"
    return ident


def comment_text(text: str, *, max_length: int = 120) -> str:
    """``text`` reduced to characters safe inside a C block comment.

    Letters, digits, space and ``_ . , : ; = + - / ( ) [ ] # % @ ^`` are kept, anything
    else (``*``, ``\\``, ``?``, quotes, control characters, non-ASCII) becomes ``_``:
    without ``*`` no ``/`` can open or close a comment, without ``?`` there is no
    trigraph, without a backslash no line continues (``^`` is none of these: ``m s^2 X`` stays).
    """
    out = re.sub(r"[^A-Za-z0-9 _.,:;=+/()\[\]#%@^-]", "_", str(text))
    return out[:max_length]


def c_double(x: float) -> str:
    """A C double literal that reads back as exactly ``x`` (Python's shortest round-trip repr)."""
    x = float(x)
    if not math.isfinite(x):
        raise DesignError(f"coefficient {x!r} is not finite; it cannot be written as C")
    text = repr(x)
    if not any(c in text for c in ".eE"):
        text += ".0"
    return text


SIGN_TEXT = (
    "f_e is the force the environment exerts on the arm along the contact normal X, X pointing from the robot into the "
    "environment (m s^2 X = F + f_e): a wall the tool presses into pushes back, so f_e is negative."
)
#: The one-line check a user runs on the robot before closing the loop.
SIGN_CHECK = (
    "Check on the robot: push the tool back toward the robot by hand; f_e on "
    "the contact axis must read negative (if positive, negate it)."
)


def _wrap(text: str, width: int = 88) -> list[str]:
    words, lines, line = comment_text(text, max_length=2000).split(), [], ""
    for w in words:
        if line and len(line) + 1 + len(w) > width:
            lines.append(line)
            line = w
        else:
            line = f"{line} {w}" if line else w
    return lines + ([line] if line else [])


def _mass_about(ctrl) -> list[str]:
    """The comment lines on the law's mass for a runtime that takes it (none for a fixed-mass law)."""
    if ctrl.mass_range is None:
        return []
    lo, hi = ctrl.mass_range
    return [
        "  F[k] = m (H_a(z) f[k] + kp_a (x_set[k] - x_rel[k]) - kd_a v_rel[k]) - f[k]:",
        "  the law runs per unit mass; m [kg] is the last argument of _step, read every sample:",
        "  the arm's mass along the contact normal n at the current pose q,",
        "  m = 1/(n^T J(q) M(q)^-1 J(q)^T n) with the tangential directions free",
        "  (n^T (J(q) M(q)^-1 J(q)^T)^-1 n when a stiff tangential impedance holds them),",
        "  M(q) the joint-space inertia, J(q) the translational tip Jacobian.",
        f"  The design was verified for {lo!r} kg <= m <= {hi!r} kg (MASS_MIN, MASS_MAX); a mass",
        "  that is NaN, infinite, not positive or outside that range is not used: _step runs",
        f"  with the last good mass (NOMINAL_MASS = {ctrl.nominal_mass!r} kg after _reset) and sets",
        "  c.mass_flag (MASS_INVALID, MASS_OUT_OF_RANGE bits) until _reset; c.mass is the mass in use.",
    ]


def _about(ctrl, problem_name: str, status: str, reason: str, settings: str) -> list[str]:
    verified = status == "verified"
    head = [f"Sampled impedance controller exported by synth for problem: {comment_text(problem_name)}"]
    if status:
        head += [f"Certificate status: {comment_text(status)}" if verified else "Certificate status: NOT VERIFIED"]
    if status and not verified:
        head += _wrap(
            not_verified_text(reason)
            + ". Building this file needs -D"
            + ctrl_macro(problem_name)
            + "_ALLOW_UNVERIFIED."
        )
    elif reason:
        head += _wrap(reason)
    limit = "none (runtime.output_limit not set)" if ctrl.output_limit is None else f"{ctrl.output_limit!r} N"
    rate = "none (runtime.rate_limit not set)" if ctrl.rate_limit is None else f"{ctrl.rate_limit!r} N/s"
    filt = (
        "none (f = f_e)"
        if ctrl.force_filter is None
        else f"f[k] = f[k-1] + c (f_e[k] - f[k-1]), c = {ctrl.force_filter!r}"
    )
    return (
        head
        + ([comment_text(settings)] if settings else [])
        + [
            "Law, per sample k (SI units: N, m, m/s" + (", kg):" if ctrl.mass_range else "):"),
            "  f[k] = force filter of f_e[k]: " + comment_text(filt),
            "  F[k] = H(z) f[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]"
            + (", with H = m H_a - 1, kp = m kp_a, kd = m kd_a, that is" if ctrl.mass_range else ""),
            *_mass_about(ctrl),
            "  then |F[k]| <= output limit " + comment_text(limit) + ",",
            "  |F[k] - F[k-1]| <= rate limit " + comment_text(rate) + " times the sample time.",
            *_wrap(SIGN_TEXT),
            *_wrap(SIGN_CHECK),
            "x_rel = x - x_b measured relative position, v_rel measured relative velocity,",
            "x_set set-point. "
            + ("H_a(z)" if ctrl.mass_range else "H(z)")
            + " runs as second-order sections [b0 b1 b2 a0 a1 a2] (a0 = 1)",
            "in direct form II transposed.",
            "Fail-safe: if an input is NaN or infinite, or a state or the command would not be",
            "finite, _step changes nothing, sets fault (FAULT_INPUT, FAULT_NUMERIC bits) and",
            "returns the last good command; it keeps doing so until _reset. Read c.fault every",
            "sample; c.limited says whether the last command was cut by a limit. _reset keeps the",
            "last command sent, so the rate limit runs on from it.",
            f"Apply F[k] {ctrl.delay_samples} sample(s) later through a zero-order hold, as the design assumes.",
            "Compile without -ffast-math so the arithmetic is that of the reference runtime.",
        ]
    )


def not_verified_text(reason: str) -> str:
    """``NOT VERIFIED: <reason>``, said once: a reason that starts with NOT VERIFIED (the manifest's stamp) is kept."""
    reason = reason or "the design does not meet its problem's criteria"
    return reason if reason.lstrip().upper().startswith("NOT VERIFIED") else "NOT VERIFIED: " + reason


def ctrl_macro(problem_name: str) -> str:
    """The upper-case macro prefix of the generated code, ``<IDENT>_CONTROLLER``."""
    return f"{c_identifier(problem_name)}_controller".upper()


def _mass_defines(ctrl, P: str) -> str:
    if ctrl.mass_range is None:
        return ""
    lo, hi = ctrl.mass_range
    return (
        "/* the law takes the mass m [kg] as the last argument of _step: "
        "the masses the design was verified for [kg] */\n"
        f"#define {P}_MASS_MIN {c_double(lo)}\n#define {P}_MASS_MAX {c_double(hi)}\n"
        "/* the mass [kg] the design was built with, used until _step reads a good one */\n"
        f"#define {P}_NOMINAL_MASS {c_double(ctrl.nominal_mass)}\n"
        "/* mass bits: a mass was NaN, infinite or not positive; outside [MASS_MIN, MASS_MAX] */\n"
        f"#define {P}_MASS_INVALID 1\n"
        f"#define {P}_MASS_OUT_OF_RANGE 2\n"
    )


def _unverified_guard(P: str, verified: bool) -> str:
    """The ``#error`` that stops a build of an unverified design unless ``<P>_ALLOW_UNVERIFIED`` is defined."""
    return (
        ""
        if verified
        else (
            f"#ifndef {P}_ALLOW_UNVERIFIED\n"
            f"#error NOT VERIFIED design: see the comment above. Define {P}_ALLOW_UNVERIFIED to build it anyway.\n"
            "#endif\n"
            "\n"
        )
    )


def _limit_defines(ctrl, P: str) -> str:
    """The ``#define`` lines of the force filter, the output limit [N] and the rate step [N] the runtime applies."""
    return "".join(
        [
            f"/* force filter coefficient c */\n#define {P}_FORCE_FILTER {c_double(ctrl.force_filter)}\n"
            if ctrl.force_filter is not None
            else "",
            f"/* largest |command| [N] */\n#define {P}_OUTPUT_LIMIT {c_double(ctrl.output_limit)}\n"
            if ctrl.output_limit is not None
            else "",
            "/* largest change of the command per sample [N]: rate limit [N/s] times the sample time */\n"
            f"#define {P}_RATE_STEP {c_double(ctrl.rate_limit * ctrl.sample_time)}\n"
            if ctrl.rate_limit is not None
            else "",
        ]
    )


def _header(ctrl, p: str, P: str, about: str, verified: bool) -> str:
    n = len(ctrl.sos)
    free = ctrl.mass_range is not None
    guard = _unverified_guard(P, verified)
    limits = _limit_defines(ctrl, P)
    return (
        about
        + f"#ifndef {P}_H\n#define {P}_H\n\n"
        + guard
        + "/* 1 when the exported design was verified, 0 when it was exported with --force */\n"
        f"#define {P}_VERIFIED {1 if verified else 0}\n"
        + f"/* number of second-order sections of {'H_a' if free else 'H'}(z) */\n#define {P}_SECTIONS {n}\n"
        + f"/* sample time [s] */\n#define {P}_SAMPLE_TIME {c_double(ctrl.sample_time)}\n"
        + f"/* computation delay the design assumes [samples] */\n#define {P}_DELAY_SAMPLES {int(ctrl.delay_samples)}\n"
        + limits
        + _mass_defines(ctrl, P)
        + "/* fault bits: an input was NaN or infinite; a state or the command would not be finite */\n"
        f"#define {P}_FAULT_INPUT 1\n"
        f"#define {P}_FAULT_NUMERIC 2\n"
        + "/* limited bits: the last command was cut to the output limit; to the rate limit */\n"
        f"#define {P}_LIMITED_OUTPUT 1\n"
        f"#define {P}_LIMITED_RATE 2\n"
        "\n"
        + '#ifdef __cplusplus\nextern "C" {\n#endif\n\n'
        + "typedef struct {\n"
        + f"    double sos[{P}_SECTIONS][6];   /* {'H_a' if free else 'H'}(z) sections: b0 b1 b2 a0 a1 a2 */\n"
        + (
            "    double kp;                       /* kp_a [N/m per kg] */\n"
            if free
            else "    double kp;                       /* [N/m] */\n"
        )
        + (
            "    double kd;                       /* kd_a [N s/m per kg] */\n"
            if free
            else "    double kd;                       /* [N s/m] */\n"
        )
        + f"    double state[{P}_SECTIONS][2];  /* direct form II transposed states */\n"
        + "    double filtered_force;           /* force filter state f[k-1] [N] */\n"
        + "    double last_output;              /* last good command [N] */\n"
        + "    int fault;                       /* 0, or fault bits: the command is held until reset */\n"
        + "    int limited;                     /* limited bits of the last command */\n"
        + (
            "    double mass;                     /* the mass in use [kg]: the last good one */\n"
            "    int mass_flag;                   /* 0, or mass bits of the masses refused since reset */\n"
            if free
            else ""
        )
        + f"}} {p};\n\n"
        + f"/* Load the coefficients and zero the state. */\nvoid {p}_init({p} *c);\n"
        + "/* Zero the state and the force filter, clear the fault"
        + ("; the mass back to NOMINAL_MASS" if free else "")
        + "; keep the coefficients and\n"
        + "   the last command sent, from which the rate limit runs on. */\n"
        + f"void {p}_reset({p} *c);\n"
        + "/* One sample: returns the force command F[k] [N] (the last good one while c->fault is set)"
        + ("; m [kg] is the arm's mass along the contact normal at the current pose. */\n" if free else ". */\n")
        + f"double {p}_step({p} *c, double f_e, double x_rel, double "
        f"v_rel, double x_set{', double m' if free else ''});\n"
        "\n" + "#ifdef __cplusplus\n}\n#endif\n\n" + f"#endif /* {P}_H */\n"
    )


def _limit_code(ctrl, P: str) -> str:
    out = "    c->limited = 0;\n"
    if ctrl.output_limit is not None:
        out += (
            f"    if (u > {P}_OUTPUT_LIMIT) {{\n"
            f"        u = {P}_OUTPUT_LIMIT;\n"
            f"        c->limited |= {P}_LIMITED_OUTPUT;\n"
            f"    }} else if (u < -{P}_OUTPUT_LIMIT) {{\n"
            f"        u = -{P}_OUTPUT_LIMIT;\n"
            f"        c->limited |= {P}_LIMITED_OUTPUT;\n"
            "    }\n"
        )
    if ctrl.rate_limit is not None:
        out += (
            f"    hi = c->last_output + {P}_RATE_STEP;\n    lo = c->last_output - {P}_RATE_STEP;\n"
            f"    if (u > hi) {{\n        u = hi;\n        c->limited |= {P}_LIMITED_RATE;\n"
            f"    }} else if (u < lo) {{\n        u = lo;\n        c->limited |= {P}_LIMITED_RATE;\n    }}\n"
        )
    return out


def _mass_code(P: str) -> str:
    """The test of the mass argument, in the order of :func:`synth.export.runtime.usable_mass`."""
    return (
        "    if (!(isfinite(m) && m > 0.0)) {\n"
        + f"        c->mass_flag |= {P}_MASS_INVALID;\n        m = c->mass;\n"
        + f"    }} else if (m < {P}_MASS_MIN || m > {P}_MASS_MAX) {{\n"
        + f"        c->mass_flag |= {P}_MASS_OUT_OF_RANGE;\n        m = c->mass;\n    }}\n"
    )


def _step_code(ctrl, p: str, P: str) -> str:
    filt = "f_e" if ctrl.force_filter is None else f"c->filtered_force + {P}_FORCE_FILTER * (f_e - c->filtered_force)"
    free = ctrl.mass_range is not None
    law = (
        "    u = m * (x + c->kp * (x_set - x_rel) - c->kd * v_rel) - filtered;\n"
        if free
        else "    u = x + c->kp * (x_set - x_rel) - c->kd * v_rel;\n"
    )
    return (
        f"double {p}_step({p} *c, double f_e, double x_rel, double "
        f"v_rel, double x_set{', double m' if free else ''})\n"
        "{\n"
        + f"    double nw[{P}_SECTIONS][2];\n    double x, y, u, filtered;\n"
        + ("    double hi, lo;\n" if ctrl.rate_limit is not None else "")
        + "    int i;\n"
        + "    if (c->fault) {\n        return c->last_output;\n    }\n"
        + "    if (!(isfinite(f_e) && isfinite(x_rel) && isfinite(v_rel) && isfinite(x_set))) {\n"
        + f"        c->fault |= {P}_FAULT_INPUT;\n        return c->last_output;\n    }}\n"
        + (_mass_code(P) if free else "")
        + f"    x = {filt};\n    filtered = x;\n"
        + f"    for (i = 0; i < {P}_SECTIONS; ++i) {{\n"
        + "        const double *s = c->sos[i];\n"
        + "        const double *w = c->state[i];\n"
        + "        y = s[0] * x + w[0];\n"
        + "        nw[i][0] = s[1] * x - s[4] * y + w[1];\n"
        + "        nw[i][1] = s[2] * x - s[5] * y;\n"
        + "        x = y;\n    }\n"
        + law
        + "    if (!(isfinite(u) && isfinite(filtered))) {\n"
        + f"        c->fault |= {P}_FAULT_NUMERIC;\n        return c->last_output;\n    }}\n"
        + f"    for (i = 0; i < {P}_SECTIONS; ++i) {{\n"
        + "        if (!(isfinite(nw[i][0]) && isfinite(nw[i][1]))) {\n"
        + f"            c->fault |= {P}_FAULT_NUMERIC;\n            return c->last_output;\n        }}\n    }}\n"
        + f"    for (i = 0; i < {P}_SECTIONS; ++i) {{\n"
        + "        c->state[i][0] = nw[i][0];\n        c->state[i][1] = nw[i][1];\n    }\n"
        + "    c->filtered_force = filtered;\n"
        + ("    c->mass = m;\n" if free else "")
        + _limit_code(ctrl, P)
        + "    c->last_output = u;\n    return u;\n}\n"
    )


def c_sources(
    ctrl, *, problem_name: str, status: str = "", settings: str = "", reason: str = ""
) -> tuple[str, str, str]:
    """The header and source text of ``ctrl``.

    Parameters
    ----------
    ctrl : synth.export.runtime.Controller
        The runtime whose numbers are written (sections, force filter and limits as it runs them).
    problem_name : str
        Free text; sanitised.
    status : str
        The status :func:`synth.verdict.assess` gave the design. Anything but
        ``verified`` stamps both files NOT VERIFIED with ``reason``, and the header
        then stops the build unless ``<IDENT>_CONTROLLER_ALLOW_UNVERIFIED`` is defined.
    settings : str
        One line on the discretisation, for the header comment.
    reason : str
        Why the design is not verified, or what ``verified`` covers.

    Returns
    -------
    (ident, header, source) : tuple of str
        ``ident`` is the C prefix: files ``<ident>_controller.h``/``.c``.
    """
    ident = c_identifier(problem_name)
    p = f"{ident}_controller"
    P = p.upper()
    verified = status == "verified" or not status
    about = "/*\n" + "".join(f" * {line}\n" for line in _about(ctrl, problem_name, status, reason, settings)) + " */\n"
    header = _header(ctrl, p, P, about, verified)
    rows = ",\n".join("    {" + ", ".join(c_double(v) for v in row) + "}" for row in ctrl.sos)
    source = (
        about
        + "#include <math.h>\n"
        + f'#include "{p}.h"\n\n'
        + f"static const double {p}_sos[{P}_SECTIONS][6] = {{\n{rows}\n}};\n"
        + f"static const double {p}_kp = {c_double(ctrl.kp)};\n"
        + f"static const double {p}_kd = {c_double(ctrl.kd)};\n\n"
        + f"void {p}_reset({p} *c)\n{{\n"
        + "    int i;\n"
        + f"    for (i = 0; i < {P}_SECTIONS; ++i) {{\n"
        + "        c->state[i][0] = 0.0;\n        c->state[i][1] = 0.0;\n    }\n"
        + "    c->filtered_force = 0.0;\n    c->fault = 0;\n    c->limited = 0;\n"
        + (f"    c->mass = {P}_NOMINAL_MASS;\n    c->mass_flag = 0;\n" if ctrl.mass_range is not None else "")
        + "}\n\n"
        + f"void {p}_init({p} *c)\n{{\n"
        + "    int i, j;\n"
        + f"    for (i = 0; i < {P}_SECTIONS; ++i) {{\n"
        + "        for (j = 0; j < 6; ++j) {\n"
        + f"            c->sos[i][j] = {p}_sos[i][j];\n"
        + "        }\n    }\n"
        + f"    c->kp = {p}_kp;\n    c->kd = {p}_kd;\n    c->last_output = 0.0;\n"
        + f"    {p}_reset(c);\n}}\n\n"
        + _step_code(ctrl, p, P)
    )
    return ident, header, source


def write_c(
    ctrl, out_dir: str | Path, *, problem_name: str, status: str = "", settings: str = "", reason: str = ""
) -> tuple[Path, Path]:
    """Write ``<ident>_controller.h`` and ``.c`` into ``out_dir`` atomically; returns both paths."""
    ident, header, source = c_sources(ctrl, problem_name=problem_name, status=status, settings=settings, reason=reason)
    out = Path(out_dir)
    h = write_text_atomic(out / f"{ident}_controller.h", header)
    c = write_text_atomic(out / f"{ident}_controller.c", source)
    return h, c
