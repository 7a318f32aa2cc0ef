"""``synth simulate CONTROLLER.json [--out DIR]``: the seed's contact test in the time domain.

The *contact test* (the seed's experiment, the *seed* being the research report this project
implements) starts the manipulator at rest pressed into a *wall*, a spring of stiffness
``experiment.wall_stiffness`` [N/m] that pushes but never pulls, steps the set-point further in, and
may switch the filter ``Q`` on late (``--q-on``) to show what it changes. The run uses the one-DOF
model along the contact normal (:func:`synth.simulate.contact.simulate`), with the continuous law or,
with ``--sampled``, the sampled controller as the runtimes run it (sample time, delay, discretisation);
``--engine mujoco`` runs the arm on its base in MuJoCo instead (:mod:`synth.engine.command`). It writes
``timeseries.csv``, ``contact.png`` and ``summary.json`` (settling, contact losses, forces in N, times
in s) into ``DIR``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from synth.commands.controller_arg import add_controller_argument
from synth.commands.output import add_output_options, emit_json, quiet, result, warn
from synth.errors import ProblemError
from synth.problem import limits

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_controller_argument(p)
    p.add_argument(
        "--out", metavar="DIR", help="output folder (default: a 'simulation' folder beside the controller file)"
    )
    p.add_argument(
        "--problem",
        metavar="PROBLEM.yaml",
        help="use this problem (base, runtime, experiment) instead of the one stored in the controller file",
    )
    q = p.add_mutually_exclusive_group()
    q.add_argument("--no-q", action="store_true", help="run without the filter Q (Q = 1) throughout")
    q.add_argument(
        "--q-on",
        type=float,
        metavar="T",
        help="run without Q until T [s], with Q after (default: experiment.q_on_time)",
    )
    p.add_argument(
        "--sampled",
        action="store_true",
        help="run the sampled controller of runtime (sample time, delay, discretisation)",
    )
    p.add_argument(
        "--wall-stiffness", type=float, metavar="K", help="wall stiffness [N/m] (default: experiment.wall_stiffness)"
    )
    p.add_argument("--duration", type=float, metavar="T", help="length of the run [s] (default: experiment.duration)")
    p.add_argument("--scenario", type=int, default=0, metavar="I", help="base scenario to simulate (default 0)")
    p.add_argument(
        "--engine",
        choices=("one-dof", "mujoco"),
        default="one-dof",
        help="one-dof: synth's model along the normal (default); mujoco: the arm on its base in MuJoCo (synth.engine)",
    )
    p.add_argument(
        "--rig",
        metavar="RIG.yaml",
        help="with --engine mujoco: the rig (a rig: block with arm, pose, "
        "normal) when the problem has no manipulator.arm",
    )
    p.add_argument("--pose", metavar="Q1,Q2", help="with --engine mujoco: the contact pose [rad] instead of the rig's")

    add_output_options(p)


_OPTIONS = (("wall_stiffness", "--wall-stiffness"), ("duration", "--duration"), ("q_on", "--q-on"))


def _with_options(problem, args):
    """``problem`` with the experiment options applied, validated like the problem file (a ProblemError names the
    option)."""
    from synth.problem.spec import load_problem

    if args.q_on is not None and args.q_on < 0:
        raise ProblemError("--q-on", f"is negative ({args.q_on:g} s)", "give a time in [0, duration] s")
    updates = {
        ("q_on_time" if k == "q_on" else k): getattr(args, k) for k, _ in _OPTIONS if getattr(args, k) is not None
    }
    if not updates:
        return problem
    raw = problem.model_dump(mode="json")
    raw["experiment"] = {**raw["experiment"], **updates}
    try:
        return load_problem(raw)
    except ProblemError as err:
        names = {("q_on_time" if k == "q_on" else k): flag for k, flag in _OPTIONS if getattr(args, k) is not None}
        flag = next((f for key, f in names.items() if key in err.path), None)
        raise ProblemError(flag or err.path, err.what, err.fix) from None


def _check_samples(problem, args) -> None:
    """Refuse a run of more than :data:`synth.problem.limits.MAX_SIM_SAMPLES` controller samples before anything is
    allocated."""

    if args.sampled:
        samples = problem.experiment.duration / problem.runtime.sample_time
        if samples > limits.MAX_SIM_SAMPLES:
            raise ProblemError(
                "--duration" if args.duration is not None else "experiment.duration",
                f"{problem.experiment.duration:g} s at runtime.sample_time {problem.runtime.sample_time:g} s "
                f"is {samples:.3g} controller samples, more than {limits.MAX_SIM_SAMPLES}",
                "shorten the run",
            )


def _intervals(value) -> list[tuple[float, float]]:
    """``[{min, max}, ...]`` of a controller file as pairs [N/m]; what is not such a list gives none."""
    pairs = []
    for item in value if isinstance(value, list) else []:
        numbers = isinstance(item, dict) and all(isinstance(item.get(k), (int, float)) for k in ("min", "max"))
        if numbers and not any(isinstance(item.get(k), bool) for k in ("min", "max")):
            pairs.append((float(item["min"]), float(item["max"])))
    return pairs


def _text(pairs: list[tuple[float, float]]) -> str:
    return ", ".join(f"[{lo:.4g}, {hi:.4g}]" for lo, hi in pairs) + " N/m"


def wall_warning(data: dict, wall: float, *, sampled: bool) -> str | None:
    """A warning when ``wall`` [N/m] lies outside the walls the controller file states its loop holds; None inside.

    ``sampled``: the sampled loop's ``sampled.stable_walls``; otherwise the continuous
    loop, unstable on ``contact.unstable_walls``.
    """
    if sampled:
        sec = data.get("sampled") if isinstance(data.get("sampled"), dict) else {}
        stable = _intervals(sec.get("stable_walls"))
        if "stable_walls" not in sec or any(lo <= wall <= hi for lo, hi in stable):
            return None
        held = _text(stable) if stable else "no wall"
        return (
            f"the wall {wall:g} N/m is outside the walls the controller file states its sampled loop holds "
            f"({held}); the run may not settle; give --wall-stiffness inside that range"
        )
    sec = data.get("contact") if isinstance(data.get("contact"), dict) else {}
    unstable = _intervals(sec.get("unstable_walls"))
    if not any(lo <= wall <= hi for lo, hi in unstable):
        return None
    return (
        f"the wall {wall:g} N/m is where the controller file states contact is unstable ({_text(unstable)}); "
        "the run may not settle; give --wall-stiffness outside that range"
    )


def _mujoco(args, data, problem, design, out: Path) -> int:
    """The MuJoCo run; its text goes to standard output as the result, or is replaced by the JSON object of its
    summary.json."""
    import contextlib
    import io
    import json

    from synth.engine.command import run_engine

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        code = run_engine(args, data, problem, design, out)
    lines = text.getvalue().splitlines()
    if code == 0:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        emit_json(
            args,
            {
                "controller": args.controller,
                "engine": args.engine,
                "summary": summary,
                "files": [ln[6:] for ln in lines if ln.startswith("wrote ")],
            },
        )
    result(args, lines)
    return code


def _summary_rows(s: dict, problem) -> list[tuple[str, str]]:
    """The ``(label, text)`` rows of a contact test's summary ``s`` (forces in N, times in s, walls in N/m)."""
    rows = [
        (
            "controller",
            s["controller"]
            + (
                f" (Ts = {s['sample_time']:g} s, {s['delay_samples']} sample delay)"
                if s["controller"] == "sampled"
                else ""
            ),
        ),
        ("Q", s["q"]),
        ("wall", f"{problem.experiment.wall_stiffness:g} N/m, {problem.experiment.wall_damping:g} N s/m"),
        (
            "force step",
            f"{s['initial_force']:.6g} N -> {s['expected_steady_force']:.6g} N at {problem.experiment.step_time:g} s",
        ),
        (
            "settled",
            f"{s['settled']}   (last-second p2p {s['force_p2p_last_s']:.4g} N, "
            f"tolerance {s['settle_tolerance']:.4g} N)",
        ),
        ("steady force", f"{s['steady_force']:.6g} N (mean over the last second)"),
        ("contact losses", f"{s['contact_losses']}   ({s['time_out_of_contact']:.3g} s out of contact)"),
    ]
    return rows


def run(args) -> int:
    from synth.simulate.contact import simulate
    from synth.verify import load_controller, read_controller

    for flag, value in (("--pose", args.pose), ("--rig", args.rig)):
        if value is not None and args.engine != "mujoco":
            raise ProblemError(
                flag,
                "is used only by the MuJoCo engine and would be ignored",
                f"add --engine mujoco, or leave {flag} out",
            )
    data = load_controller(args.controller)
    problem, design, _ = read_controller(data, problem=args.problem)
    problem = _with_options(problem, args)
    from synth.model.plant import plant_of

    n_models = len(plant_of(problem).modes)
    if not 0 <= args.scenario < n_models:
        raise ProblemError(
            "--scenario",
            f"{args.scenario} does not exist (the problem has {n_models} base model(s))",
            f"give 0 to {n_models - 1}",
        )
    _check_samples(problem, args)
    out = (
        Path(args.out)
        if args.out
        else Path(args.controller).resolve().parent
        / ("simulation" if args.engine == "one-dof" else "simulation-mujoco")
    )
    if args.engine == "mujoco":
        return _mujoco(args, data, problem, design, out)
    message = None if args.problem else wall_warning(data, problem.experiment.wall_stiffness, sampled=args.sampled)
    if message is not None:  # the stored claims are about the stored problem: with --problem they say nothing
        warn(message, args)
    from synth.progress import bar

    duration = problem.experiment.duration
    with bar(1000, f"simulate {duration:g} s", quiet=quiet(args)) as prog:

        def advance(t: float) -> None:
            prog.set(int(1000 * min(t, duration) / duration), note=f"t = {t:.2f} s")

        try:
            sim = simulate(
                problem,
                design,
                use_q=not args.no_q,
                q_on_time=args.q_on,
                sampled=args.sampled,
                scenario=args.scenario,
                progress=advance if prog.active else None,
            )
        except ProblemError as err:  # the cost of the run: name the option that was given for the field
            given = [(k, f) for k, f in _OPTIONS if getattr(args, k) is not None]
            flag = next((f for k, f in given if err.path == f"experiment.{k}"), None)
            raise ProblemError(flag or err.path, err.what, err.fix) from None
    try:
        paths = sim.write(out)
    except OSError as exc:
        print(
            f"synth: error: {out}: cannot be written ({exc.strerror or exc}); choose a writable --out folder",
            file=sys.stderr,
        )
        return 2
    s = sim.summary
    rows = _summary_rows(s, problem)
    width = max(len(k) for k, _ in rows)
    emit_json(
        args, {"controller": args.controller, "engine": args.engine, "summary": s, "files": [str(p) for p in paths]}
    )
    result(args, [*(f"{k:<{width}}  {v}" for k, v in rows), *(f"wrote {p}" for p in paths)])
    return 0
