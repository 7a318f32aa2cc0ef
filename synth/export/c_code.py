"""C99 source of the sampled controller: ``<name>_controller.h`` and ``<name>_controller.c``.

The generated code keeps the coefficients and the state in one struct, has
``<name>_controller_init``, ``_reset`` and ``_step``, uses ``double`` throughout and
allocates nothing. ``_step`` computes, per sample,

    F[k] = H(z) f_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]        [N]

with ``H(z)`` as second-order sections in direct form II transposed, in the same
order of operations as :meth:`synth.runtime.Controller.step`. (Build without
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

__all__ = ["c_identifier", "comment_text", "c_double", "c_sources", "write_c"]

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

    Letters, digits, space and ``_ . , : ; = + - / ( ) [ ] # % @`` are kept, anything
    else (``*``, ``\\``, ``?``, quotes, control characters, non-ASCII) becomes ``_``:
    without ``*`` no ``/`` can open or close a comment, without ``?`` there is no
    trigraph, without a backslash no line continues.
    """
    out = re.sub(r"[^A-Za-z0-9 _.,:;=+/()\[\]#%@-]", "_", str(text))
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


def c_sources(ctrl, *, problem_name: str, status: str = "", settings: str = "") -> tuple[str, str, str]:
    """The header and source text of ``ctrl``.

    Parameters
    ----------
    ctrl : synth.runtime.Controller
        The runtime whose numbers are written (sections as it runs them).
    problem_name : str
        Free text; sanitised.
    status : str
        Certificate status, for the header comment.
    settings : str
        One line on the discretisation, for the header comment.

    Returns
    -------
    (ident, header, source) : tuple of str
        ``ident`` is the C prefix: files ``<ident>_controller.h``/``.c``.
    """
    ident = c_identifier(problem_name)
    p = f"{ident}_controller"
    P = p.upper()
    n = len(ctrl.sos)
    about = [
        f"Sampled impedance controller exported by synth for problem: {comment_text(problem_name)}",
        f"Certificate status: {comment_text(status)}" if status else "",
        comment_text(settings) if settings else "",
        "Law, per sample k (SI units: N, m, m/s):",
        "  F[k] = H(z) f_e[k] + kp (x_set[k] - x_rel[k]) - kd v_rel[k]",
        "f_e measured contact force, x_rel = x - x_b measured relative position,",
        "v_rel measured relative velocity, x_set set-point. H(z) runs as second-order",
        "sections [b0 b1 b2 a0 a1 a2] (a0 = 1) in direct form II transposed.",
        f"Apply F[k] {ctrl.delay_samples} sample(s) later through a zero-order hold, as the design assumes.",
        "Compile without -ffast-math so the arithmetic is that of the reference runtime.",
    ]
    head_comment = "/*\n" + "".join(f" * {line}\n" if line else "" for line in about) + " */\n"
    header = (
        head_comment
        + f"#ifndef {P}_H\n#define {P}_H\n\n"
        + f"/* number of second-order sections of H(z) */\n#define {P}_SECTIONS {n}\n"
        + f"/* sample time [s] */\n#define {P}_SAMPLE_TIME {c_double(ctrl.sample_time)}\n"
        + f"/* computation delay the design assumes [samples] */\n#define {P}_DELAY_SAMPLES {int(ctrl.delay_samples)}\n\n"
        + "typedef struct {\n"
        + f"    double sos[{P}_SECTIONS][6];   /* H(z) sections: b0 b1 b2 a0 a1 a2 */\n"
        + "    double kp;                       /* [N/m] */\n"
        + "    double kd;                       /* [N s/m] */\n"
        + f"    double state[{P}_SECTIONS][2];  /* direct form II transposed states */\n"
        + f"}} {p};\n\n"
        + f"/* Load the coefficients and zero the state. */\nvoid {p}_init({p} *c);\n"
        + f"/* Zero the state, keep the coefficients. */\nvoid {p}_reset({p} *c);\n"
        + "/* One sample: returns the force command F[k] [N]. */\n"
        + f"double {p}_step({p} *c, double f_e, double x_rel, double v_rel, double x_set);\n\n"
        + f"#endif /* {P}_H */\n"
    )
    rows = ",\n".join("    {" + ", ".join(c_double(v) for v in row) + "}" for row in ctrl.sos)
    source = (
        head_comment
        + f'#include "{p}.h"\n\n'
        + f"static const double {p}_sos[{P}_SECTIONS][6] = {{\n{rows}\n}};\n"
        + f"static const double {p}_kp = {c_double(ctrl.kp)};\n"
        + f"static const double {p}_kd = {c_double(ctrl.kd)};\n\n"
        + f"void {p}_reset({p} *c)\n{{\n"
        + "    int i;\n"
        + f"    for (i = 0; i < {P}_SECTIONS; ++i) {{\n"
        + "        c->state[i][0] = 0.0;\n        c->state[i][1] = 0.0;\n    }\n}\n\n"
        + f"void {p}_init({p} *c)\n{{\n"
        + "    int i, j;\n"
        + f"    for (i = 0; i < {P}_SECTIONS; ++i) {{\n"
        + "        for (j = 0; j < 6; ++j) {\n"
        + f"            c->sos[i][j] = {p}_sos[i][j];\n"
        + "        }\n    }\n"
        + f"    c->kp = {p}_kp;\n    c->kd = {p}_kd;\n"
        + f"    {p}_reset(c);\n}}\n\n"
        + f"double {p}_step({p} *c, double f_e, double x_rel, double v_rel, double x_set)\n{{\n"
        + "    double x = f_e;\n    double y;\n    int i;\n"
        + f"    for (i = 0; i < {P}_SECTIONS; ++i) {{\n"
        + "        const double *s = c->sos[i];\n"
        + "        double *w = c->state[i];\n"
        + "        y = s[0] * x + w[0];\n"
        + "        w[0] = s[1] * x - s[4] * y + w[1];\n"
        + "        w[1] = s[2] * x - s[5] * y;\n"
        + "        x = y;\n    }\n"
        + "    return x + c->kp * (x_set - x_rel) - c->kd * v_rel;\n}\n"
    )
    return ident, header, source


def write_c(ctrl, out_dir: str | Path, *, problem_name: str, status: str = "", settings: str = "") -> tuple[Path, Path]:
    """Write ``<ident>_controller.h`` and ``.c`` into ``out_dir`` atomically; returns both paths."""
    ident, header, source = c_sources(ctrl, problem_name=problem_name, status=status, settings=settings)
    out = Path(out_dir)
    h = write_text_atomic(out / f"{ident}_controller.h", header)
    c = write_text_atomic(out / f"{ident}_controller.c", source)
    return h, c
