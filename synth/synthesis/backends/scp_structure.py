"""The exact block and the structure rows of the cvxpy backend's steps (:mod:`synth.synthesis.backends.cvxpy_scp`).

A block is one section's denominator as free coefficients; the structure rows
are the filter's order conditions and the block's bounds, in the block's terms,
and their linear inner approximation near the iterate. Units: log coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from synth.errors import ProblemError
from synth.synthesis.backends._common import structure_rows

__all__ = ["Block", "blocks_of", "StructureRows", "section_of", "block_structure_rows", "structure_linear"]


@dataclass(frozen=True)
class Block:
    """One section's denominator as free coefficients ``d`` (descending powers ``powers``).

    The layout entries ``idx`` are ``L @ log d + E @ x + const`` (``E`` couples a
    notch's shared natural frequency).
    """

    section: int
    idx: tuple[int, ...]
    powers: tuple[int, ...]
    L: tuple[tuple[float, ...], ...]
    E: tuple[tuple[tuple[int, float], ...], ...]
    const: tuple[float, ...]

    def coeffs(self, x: np.ndarray) -> np.ndarray:
        lx = (
            np.array([x[j] for j in self.idx])
            - np.array(self.const)
            - np.array([sum(v * x[i] for i, v in e) for e in self.E])
        )
        return np.exp(np.linalg.solve(np.array(self.L), lx))

    def x_of(self, x: np.ndarray, d: np.ndarray) -> np.ndarray:
        out = np.array(x, dtype=float, copy=True)
        ld = np.log(d)
        for r, j in enumerate(self.idx):
            out[j] = float(np.dot(self.L[r], ld)) + self.const[r] + sum(v * x[i] for i, v in self.E[r])
        return out


def blocks_of(layout) -> list[Block]:
    """The exact block of every section, from its kind's :class:`~synth.problem.section_kinds.DenominatorMap`.

    Raises
    ------
    synth.errors.ProblemError
        When a section's kind has no such map (the cvxpy backend cannot step on it).
    """
    out = []
    for sec, (kind, off) in enumerate(layout.filt.offsets()):
        m = kind.denominator
        if m is None:
            what = f"has sections of kind {kind.name}, which the cvxpy backend has no exact block for"
            raise ProblemError("filter.structure", what, "use --backend ipopt (or give the kind a denominator map)")
        off += layout.n_servo
        coupling = tuple(tuple((off + i, v) for i, v in row) for row in m.coupling)
        out.append(Block(sec, tuple(off + i for i in m.idx), m.powers, m.L, coupling, m.const))
    return out


@dataclass(frozen=True)
class StructureRows:
    """Structure rows of a block: ``sum_k gamma_k log(1 + zeta_k) + a_theta . dtheta <= rhs``."""

    gamma: np.ndarray  # (n_rows, n_d), constant for the block
    a_theta: np.ndarray  # (n_rows, n)
    a_full: np.ndarray  # (n_rows, n) the original rows on x
    b: np.ndarray  # (n_rows,) right-hand sides on x


def section_of(layout) -> np.ndarray:
    """Section index of every layout entry (-1 for the servo)."""
    out = [-1] * layout.n_servo
    for sec, wdt in enumerate(layout.filt.widths):
        out += [sec] * wdt
    return np.array(out)


def block_structure_rows(ctx, block: Block | None) -> StructureRows:
    """The structure rows a step must keep, in the block's terms.

    The order conditions within a section (``tau1 <= tau2`` of a lag,
    ``zeta_num <= zeta_den`` of a notch) and the bounds of the block's entries.
    The order between sections only breaks the symmetry of the cascade (Q is the
    same in any order); it is left out, so tied sections can pass each other,
    and :func:`solve` sorts the sections of its result.
    """
    n = ctx.layout.n
    lb, ub = ctx.layout.bounds()
    sec = section_of(ctx.layout)
    rows = [(r, 0.0) for r in structure_rows(ctx) if np.unique(sec[r != 0]).size <= 1]
    if block is not None:
        for j in block.idx:  # the block's own bounds become rows
            e = np.zeros(n)
            e[j] = 1.0
            rows += [(e, ub[j]), (-e, -lb[j])]
    n_d = len(block.powers) if block is not None else 0
    gam, ath, afull, b = [], [], [], []
    for a, rhs in rows:
        a = np.asarray(a, dtype=float)
        g = np.zeros(n_d)
        at = a.copy()
        if block is not None:
            for r, j in enumerate(block.idx):
                g += a[j] * np.array(block.L[r])
                at[j] = 0.0
                for i, v in block.E[r]:
                    at[i] += a[j] * v
        if not np.any(g) and not np.any(at):
            continue
        gam.append(g)
        ath.append(at)
        afull.append(a)
        b.append(rhs)
    shape = (len(gam), n)
    return StructureRows(
        np.array(gam).reshape(len(gam), n_d), np.array(ath).reshape(shape), np.array(afull).reshape(shape), np.array(b)
    )


def structure_linear(rows: StructureRows, x: np.ndarray, n_d: int, reach: np.ndarray):
    """Linear rows ``A z <= b`` (three per structure row) that imply the structure rows near ``x``.

    A row ``sum_k gamma_k log(1 + zeta_k) + a_theta . dtheta <= b - a . x`` gets
    the tangent ``log(1 + zeta) <= zeta`` for ``gamma_k > 0``. A term with
    ``gamma_k < 0`` is written ``1 + zeta_k >= exp(y)`` with ``y`` linear in the
    other variables; ``exp`` is bounded by its chord over ``|y - y0| <= delta``
    (``y0`` the value at ``z = 0``), where ``delta`` is what the trust region
    allows (``reach`` = largest ``|z_i|``) or, if smaller, what keeps ``z = 0``
    feasible, the latter then imposed by two more rows. Further negative terms
    take their chord over the trust interval. With nothing but ``zeta_k`` in the
    row this is exact. Units: log coordinates.
    """
    nz = n_d + rows.a_theta.shape[1]
    out_a, out_b = [], []
    for g, at, a, b in zip(rows.gamma, rows.a_theta, rows.a_full, rows.b):
        room = max(float(b - a @ x), 0.0)
        c = np.zeros(nz)
        c[n_d:] = at
        const = 0.0
        neg = [k for k in range(n_d) if g[k] < 0]
        for k in range(n_d):
            if g[k] > 0:
                c[k] += g[k]
        for k in neg[1:]:  # chord of -|g| log(1 + zeta) over [-r, r]
            r = min(float(reach[k]), 0.9)
            fl, fr = -abs(g[k]) * math.log(1 - r), -abs(g[k]) * math.log(1 + r)
            const += 0.5 * (fl + fr)
            c[k] += (fr - fl) / (2 * r) if r > 0 else -abs(g[k])
        zero = (np.zeros(nz), 1.0)
        if not neg:
            out_a += [c, zero[0], zero[0]]
            out_b += [room - const, 1.0, 1.0]
            continue
        k = neg[0]
        ga = abs(g[k])
        y0 = (const - room) / ga
        lin = c / ga  # y - y0 = lin . z
        d_tr = float(np.abs(lin) @ reach)
        d_ok = math.acosh(math.exp(-y0)) if y0 < 0 else 0.0
        d = min(d_tr, d_ok)
        sinhc = math.sinh(d) / d if d > 0 else 1.0
        main = math.exp(y0) * sinhc * lin
        main[k] -= 1.0
        out_a.append(main)
        out_b.append(1.0 - math.exp(y0) * math.cosh(d))
        if d < d_tr:
            out_a += [lin, -lin]
            out_b += [d, d]
        else:
            out_a += [zero[0], zero[0]]
            out_b += [1.0, 1.0]
    return np.array(out_a).reshape(-1, nz), np.array(out_b)
