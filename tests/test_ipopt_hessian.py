"""The IPOPT backend's derivatives summed from the points' equal CasADi's of the whole NLP: the Hessian of the
Lagrangian, and the objective's gradient.

Each case is a real problem's NLP shape and parameters (its context's packed
factors), evaluated at random designs and multipliers: the objective in both
forms (band L2 and band max), one and many base models, both schemes and both
phases, passivity, several law masses (an arm over poses) and the general loop
(a mass range: plant masses other than the law's; a force filter), the sampled wall constraint's rows and the sided
slots' rows.

Terms: a *point* is one place the NLP's functions are evaluated at (one objective frequency, one constraint slot, one
sampled slot); a *slot* is a row taking its frequency (or wall) as a parameter, and a *sided slot* one that also
pushes the loop's ``c`` to one side of the positive real axis (:mod:`synth.synthesis.sides`).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT

from synth import load_problem
from synth.model.plant import plant_of
from synth.synthesis.backends import ipopt
from synth.synthesis.context import context_of


def _problem(name: str, **changes):
    data = load_problem(ROOT / "problems" / f"{name}.yaml").model_dump(mode="python", exclude_none=True)
    for path, value in changes.items():
        *heads, key = path.split("__")
        node = data
        for h in heads:
            node = node.setdefault(h, {})
        node[key] = value
    return load_problem(data)


_CASES = {
    "position, one model": ("seed-fig3-13", {}),
    "force, one model": ("seed-force", {}),
    "nine base models": ("seed-uncertain-base", {}),
    "band max, rational Q": (
        "two-mode-base",
        {"objective__type": "band_max", "filter": {"structure": "rational", "order": 2}},
    ),
    "known phase, passive": ("seed-fig3-13", {"robustness__phase": "known", "robustness__environment": "passive"}),
    "arm over poses": ("rig-arm-workspace-force", {}),
    "mass range, general loop": ("seed-fig3-13", {"manipulator__mass": {"min": 9.5, "max": 10.5}}),
    "force, mass range, general loop": ("seed-force", {"manipulator__mass": {"min": 9.5, "max": 10.5}}),
}


def _random_point(ctx, sh, rng):
    lb, ub = ctx.layout.bounds()
    x = rng.uniform(lb, ub)
    if sh.epigraph:
        x = np.r_[x, rng.uniform(0.1, 1.0)]
    slots = np.geomspace(ctx.problem.grid.w_min, ctx.problem.grid.w_max, ipopt.SLOTS)
    p = np.concatenate(ipopt._parameters(ctx, slots))
    if sh.n_sampled:
        p = np.r_[p, rng.uniform(-1.0, 1.0, sh.n_sampled * sh.n_slot)]
    if sh.n_sided:
        p0, mo0 = ctx.plant.models()[0]
        w = np.geomspace(ctx.problem.grid.w_min, ctx.problem.grid.w_max, sh.n_sided)
        angle = rng.uniform(0.0, 2.0 * np.pi, sh.n_sided)
        p = np.r_[
            p,
            ipopt._pack(p0, mo0, w, ctx.plant.general).ravel(order="F"),
            np.vstack([np.cos(angle), np.sin(angle)]).ravel(order="F"),
        ]
    return x, p


@pytest.mark.parametrize(
    ("sampled", "sided"), [(0, 0), (8, 0), (0, ipopt.SIDED)], ids=["no wall constraint", "sampled rows", "sided rows"]
)
@pytest.mark.parametrize("case", list(_CASES))
def test_summed_hessian_equals_casadis_of_the_whole_nlp(case, sampled, sided):
    import casadi as ca

    name, changes = _CASES[case]
    problem = _problem(name, **changes)
    ctx = context_of(problem, plant_of(problem))
    sh = ipopt._shape_of(ctx, sampled, sided)
    nlp, derivatives, n_epi = ipopt._nlp(ca, sh)
    lin = ctx.layout.filt.linear_constraints()
    hess = ipopt._lagrangian_hessian(
        ca, sh, ipopt._point_functions(ca, sh), lin.shape[0] if lin.size else 0, n_epi, nlp["g"].numel()
    )
    sym = type(nlp["x"]).sym  # one SX graph for the sampled rows of one or two models
    lam_f, lam_g = sym("lam_f"), sym("lam_g", nlp["g"].numel())
    lagrangian = lam_f * nlp["f"] + ca.dot(lam_g, nlp["g"])
    reference = ca.Function("ref", [nlp["x"], nlp["p"], lam_f, lam_g], [ca.triu(ca.hessian(lagrangian, nlp["x"])[0])])
    rng = np.random.default_rng(7)
    for _ in range(4):
        x, p = _random_point(ctx, sh, rng)
        lf, lg = rng.uniform(0.5, 2.0), rng.uniform(0.0, 1.0, nlp["g"].numel())
        ours, theirs = np.array(hess(x, p, lf, lg)), np.array(reference(x, p, lf, lg))
        assert np.all(np.isfinite(theirs)), case
        assert np.abs(ours - theirs).max() <= 1e-9 * np.abs(theirs).max() + 1e-300, (case, ours, theirs)
        assert np.abs(theirs).max() > 0.0
        if sided:
            # the sided rows alone (the last ones of g): their part is not lost beside the objective's
            only = np.where(np.arange(lg.size) >= lg.size - sided, lg, 0.0)
            ours, theirs = np.array(hess(x, p, 0.0, only)), np.array(reference(x, p, 0.0, only))
            assert np.abs(theirs).max() > 0.0
            assert np.abs(ours - theirs).max() <= 1e-9 * np.abs(theirs).max(), (case, ours, theirs)


_EPIGRAPH = ("nine base models", "band max, rational Q", "arm over poses")


@pytest.mark.parametrize("case", [c for c in _CASES if c not in _EPIGRAPH and "mass range" not in c])
def test_summed_objective_gradient_equals_casadis(case):
    import casadi as ca

    name, changes = _CASES[case]
    problem = _problem(name, **changes)
    ctx = context_of(problem, plant_of(problem))
    sh = ipopt._shape_of(ctx, 0)
    assert not sh.epigraph
    nlp, derivatives, _ = ipopt._nlp(ca, sh)
    grad = derivatives["grad_f"]
    reference = ca.Function("ref", [nlp["x"], nlp["p"]], [nlp["f"], ca.gradient(nlp["f"], nlp["x"])])
    rng = np.random.default_rng(11)
    for _ in range(4):
        x, p = _random_point(ctx, sh, rng)
        (f1, g1), (f2, g2) = (tuple(np.array(v).ravel() for v in fn(x, p)) for fn in (grad, reference))
        assert np.all(np.isfinite(g2)) and np.abs(g2).max() > 0.0
        assert abs(f1[0] - f2[0]) <= 1e-12 * abs(f2[0])
        assert np.abs(g1 - g2).max() <= 1e-9 * np.abs(g2).max(), (case, g1, g2)
