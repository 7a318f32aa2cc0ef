"""The seed's contact test in the time domain: nonlinear wall, flexible base, the controller as it runs.

:func:`simulate` is the entry: the plant, the wall and the summary are
:mod:`synth.simulate.shared`'s; the controller is continuous
(:mod:`synth.simulate.continuous`, ``H(s)`` integrated with the plant) or sampled
(:mod:`synth.simulate.stepped`, ``H(z)`` updated at every sample, its force applied
``delay_samples`` samples later through a zero-order hold, the plant integrated
between samples).

The run starts at rest in the static equilibrium with the set-point
``initial_penetration`` inside the wall; the set-point moves ``step`` further in
at ``step_time``. With ``q_on_time`` the controller without Q and the one with
Q run side by side from the start (both driven by the measured force) and the
force switches from the first to the second at ``q_on_time``. Times in s,
forces in N, positions in m.

Terms: *seed*: defined once in :mod:`synth`.
"""

from __future__ import annotations

from synth.model.design import Design
from synth.model.stock_law import StockDesign
from synth.problem.spec import Experiment, Problem
from synth.simulate.continuous import run_continuous
from synth.simulate.shared import COLUMNS, Simulation, check_cost, equilibrium, run_setup, summarise, without_q
from synth.simulate.stepped import run_sampled

__all__ = ["COLUMNS", "Simulation", "equilibrium", "simulate", "summarise", "without_q"]


def simulate(
    problem: Problem,
    design: Design,
    *,
    use_q: bool = True,
    q_on_time: float | None = None,
    sampled: bool = False,
    runtime: bool = False,
    scenario: int = 0,
    experiment: Experiment | None = None,
    output_step: float = 1e-3,
    progress=None,
) -> Simulation:
    """Run the contact test of ``problem.experiment`` with ``design``.

    Parameters
    ----------
    problem : Problem
    design : Design
    use_q : bool
        False runs without Q (``Q = 1``) throughout.
    q_on_time : float, optional
        [s] Switch Q on at this time (default ``experiment.q_on_time``; ignored when ``use_q`` is False).
    sampled : bool
        Run the sampled controller of ``problem.runtime`` instead of the continuous one,
        with the runtime's ``output_limit`` [N] and ``rate_limit`` [N/s] on its command.
    runtime : bool
        With ``sampled``: compute the force command with :class:`synth.export.runtime.Controller`,
        the exported reference runtime (the arithmetic of the exported C code), from the
        same sections ``H(z)`` and gains.
    scenario : int
        Which base scenario of the problem to use.
    experiment : Experiment, optional
        Overrides ``problem.experiment``.
    output_step : float
        [s] Spacing of the recorded time series.
    progress : callable, optional
        Called as ``progress(t)`` with the simulated time [s] reached, while the run goes on
        (e.g. to draw a :class:`synth.progress.Progress`).

    Returns
    -------
    Simulation
        ``summary`` holds ``settled`` (the peak-to-peak contact force over the
        last second is below 1 % of the force step, and contact held through it),
        ``force_p2p_last_s`` [N], ``contact_losses`` (transitions from contact
        to free), ``steady_force`` (mean contact force over the last second, N),
        ``expected_steady_force`` and ``force_step`` (static equilibria, N),
        ``force_p2p_windows`` (peak-to-peak per second after the step, N),
        ``time_out_of_contact`` [s] and the options of the run.

    Raises
    ------
    ProblemError
        A run that would need more integrator steps than :data:`synth.limits.MAX_SIM_STEPS`
        (:func:`synth.simulate.shared.check_cost`): the field that sets its pace, before it starts.
    """
    if runtime and not sampled:
        raise ValueError("runtime=True computes the sampled controller's commands; pass sampled=True as well")
    sampled = sampled or isinstance(
        design, StockDesign
    )  # the stock law is its sampled update: it has no continuous run
    setup = run_setup(
        problem,
        design,
        use_q=use_q,
        q_on_time=q_on_time,
        scenario=scenario,
        experiment=experiment,
        output_step=output_step,
    )
    check_cost(setup)
    rows, losses = (
        run_sampled(setup, runtime=runtime, progress=progress) if sampled else run_continuous(setup, progress=progress)
    )
    return setup.summarise(rows, losses, sampled=sampled)
