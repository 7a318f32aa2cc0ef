"""C99 code of the stock admittance_controller's update along the contact axis (:mod:`synth.export.stock_runtime`).

The header declares ``<p>_state``, ``<p>_reset`` and ``<p>_step(state, f_e [N], x [m], &p [m], &v [m/s])``;
the source runs the update operation for operation as the Python runtime does, with the
parameters as double literals that read back to the bit (``M_inv = 1/M`` and
``D = zeta 2 sqrt(M K)`` computed once, in Python, and written). Build with
``-ffp-contract=off`` (or on a target without fused multiply-add) for results equal to the
Python runtime's bit for bit; with contraction they agree to rounding. A design that is not
verified gets a header that refuses to compile unless ``<P>_ALLOW_UNVERIFIED`` is defined.

Terms: *seed*, *stock*: defined once in :mod:`synth`.
"""

from __future__ import annotations

from pathlib import Path

from synth.atomic import write_text_atomic
from synth.export.c_code import c_double, c_identifier, comment_text
from synth.model.stock_law import SOURCE_COMMIT

__all__ = ["stock_c_sources", "write_stock_c"]


def stock_c_sources(ctrl, *, problem_name: str, status: str) -> tuple[str, str, str]:
    """``(file stem, header text, source text)`` of the :class:`synth.export.stock_runtime.StockController` ``ctrl``."""
    p = c_identifier(problem_name) + "_stock"
    P = p.upper()
    guard = (
        ""
        if status == "verified"
        else (
            f'#ifndef {P}_ALLOW_UNVERIFIED\n#error "{comment_text(problem_name)}: this stock design is NOT VERIFIED '
            f'(status {comment_text(status)}); define {P}_ALLOW_UNVERIFIED to build it anyway"\n#endif\n'
        )
    )
    header = (
        f"/* {comment_text(problem_name)}: the stock ros2_control admittance_controller update along the "
        "contact axis.\n"
        f" * Status: {comment_text(status)}. Written by synth; the law as ros2_controllers "
        f"{SOURCE_COMMIT[:12]} runs it:\n"
        f""" * f = c f_e + (1 - c) f;  a = M_inv (f - D v - K x);  v = v + a Ts;  p = p + v Ts.
 * f_e [N]: the environment's force on the tool along X; x [m]: the measured displacement from the reference.
 * Returns p [m] and v [m/s] to add to the reference of the robot's position loop. */
#ifndef {P}_H
#define {P}_H
{guard}
#define {P}_SAMPLE_TIME {c_double(ctrl.sample_time)}
#define {P}_MASS {c_double(ctrl.mass)}
#define {P}_DAMPING_RATIO {c_double(ctrl.damping_ratio)}
#define {P}_STIFFNESS {c_double(ctrl.stiffness)}
#define {P}_DAMPING {c_double(ctrl.damping)}
#define {P}_FILTER_COEFFICIENT {c_double(ctrl.coefficient)}

typedef struct {{
    double f, v, p;
    int fault; /* 1: a non-finite input, 2: a non-finite state; the last good output is held until reset */
}} {p}_state;

void {p}_reset({p}_state *s);
void {p}_step({p}_state *s, double f_e, double x, double *p_out, double *v_out);

#endif
"""
    )
    return p, header, _source(ctrl, p, P, problem_name)


def _source(ctrl, p: str, P: str, problem_name: str) -> str:
    """The C source of the stock update ``p`` (its header ``p.h`` holds the constants named ``P_...``)."""
    return f"""/* {comment_text(problem_name)}: the stock admittance_controller update (see {p}.h). */
#include <math.h>
#include "{p}.h"

static const double MASS_INV = {c_double(ctrl.mass_inv)};

void {p}_reset({p}_state *s)
{{
    s->f = 0.0;
    s->v = 0.0;
    s->p = 0.0;
    s->fault = 0;
}}

void {p}_step({p}_state *s, double f_e, double x, double *p_out, double *v_out)
{{
    const double c = {P}_FILTER_COEFFICIENT;
    const double ts = {P}_SAMPLE_TIME;
    double f, acc, v, p;
    if (!s->fault && !(isfinite(f_e) && isfinite(x))) {{
        s->fault |= 1;
    }}
    if (!s->fault) {{
        f = c * f_e + (1.0 - c) * s->f;
        acc = MASS_INV * (f - {P}_DAMPING * s->v - {P}_STIFFNESS * x);
        v = s->v + acc * ts;
        p = s->p + v * ts;
        if (isfinite(f) && isfinite(v) && isfinite(p)) {{
            s->f = f;
            s->v = v;
            s->p = p;
        }} else {{
            s->fault |= 2;
        }}
    }}
    *p_out = s->p;
    *v_out = s->v;
}}
"""


def write_stock_c(ctrl, out_dir: str | Path, *, problem_name: str, status: str) -> tuple[Path, Path]:
    """Write ``<p>.h`` and ``<p>.c`` into ``out_dir`` atomically; returns their paths."""
    stem, header, source = stock_c_sources(ctrl, problem_name=problem_name, status=status)
    out = Path(out_dir)
    return write_text_atomic(out / f"{stem}.h", header), write_text_atomic(out / f"{stem}.c", source)
