"""``kneeocp simulate``: one forward simulation of a model, or of a thesis run, printed and written to files."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np

from dynamics import Burst, Control, KneeModel, KneeParameters, Passive, Trajectory, get_model, simulate
from dynamics.simulate import MAX_EVALUATIONS, MAX_T_FINAL

from ..files import write_columns, write_json
from ..plots.style import DEGREES_HELP
from ..thesis import ThesisRun, compare, get_run
from .arguments import (
    MODEL_METAVAR,
    apply_initial,
    ignored_sets,
    initial_warning,
    parse_initial,
    parse_model,
    parse_sets,
)
from .errors import CliError
from .formatting import DefaultsFormatter
from .outputs import check_outputs
from .solve_options import ANTAGONIST_HELP

METHODS = ("cvodes", "LSODA", "BDF", "Radau")
DEFAULT_METHOD = "cvodes"
"""Integrator without ``--run``: ``dynamics.simulate``'s default. LSODA stays selectable with ``--method``; it can
stall without end when ``Ft`` crosses 0 into compression (docs/decisions.md)."""
DEFAULT_BURST = (0.0, 0.2)
DEFAULT_T_FINAL = 3.0


def register(subparsers: Any) -> None:
    """Add ``simulate`` to the ``kneeocp`` parser."""
    sp = subparsers.add_parser(
        "simulate",
        help="simulate one model under a neural burst or passively",
        formatter_class=DefaultsFormatter,
        description=(
            "Simulate a knee model. Without --run: a burst n = 1 on [0, 0.2] s from rest hanging. --burst starts "
            "from rest hanging (phi = pi/2), --passive from full extension (phi = 0, lm = l0 - lts); --initial "
            "then overrides single states."
        ),
    )
    sp.add_argument(
        "--model",
        metavar=MODEL_METAVAR,
        help="knee model: complete, simplified-complete, reduced or minimal (docs/model.md); default: the run's "
        "with --run",
    )
    sp.add_argument(
        "--antagonist", action="store_true", help=ANTAGONIST_HELP + "; silent (n_h = 0) unless --antagonist-burst"
    )
    sp.add_argument(
        "--antagonist-burst",
        nargs=2,
        type=float,
        metavar=("T1", "T2"),
        help="n_h = 1 on [T1, T2] s (needs --antagonist); default none",
    )
    sp.add_argument(
        "--run",
        type=int,
        metavar="N",
        help="set up thesis Chapter VII run N (1-24, 25, 26, 28-31: model, parameters, input, start) and compare "
        "with its table; default: no run",
    )
    how = sp.add_mutually_exclusive_group()
    how.add_argument(
        "--burst",
        nargs=2,
        type=float,
        metavar=("T1", "T2"),
        help="n = 1 on [T1, T2] s, from rest hanging; default 0 0.2 without --run",
    )
    how.add_argument("--passive", action="store_true", help="no neural input, from full extension")
    sp.add_argument(
        "--t-final",
        type=float,
        metavar="S",
        help=f"duration [s], at most {MAX_T_FINAL:g} (default {DEFAULT_T_FINAL:g})",
    )
    sp.add_argument(
        "--max-evaluations",
        type=int,
        default=MAX_EVALUATIONS,
        metavar="N",
        help="work budget: right-hand-side evaluations of the scipy integrators (also cvodes' fallback) before the "
        f"simulation gives up with exit status 1 (default {MAX_EVALUATIONS})",
    )
    sp.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change a model parameter, in its SI unit (see kneeocp params); repeatable; default: the thesis values "
        "(or the run's)",
    )
    sp.add_argument(
        "--initial",
        action="append",
        default=[],
        metavar="STATE=VALUE",
        help="override one initial state, in its SI unit (phi [rad], phi_dot [rad/s], lm [m], ...); repeatable; "
        "default: the start's own values",
    )
    sp.add_argument(
        "--method",
        choices=METHODS,
        help="integrator: cvodes (SUNDIALS BDF through CasADi, the fastest), LSODA, BDF or Radau (scipy); "
        f"default: the run's with --run, else {DEFAULT_METHOD}",
    )
    sp.add_argument(
        "--json", metavar="FILE", help="write the summary (peaks, extrema, final angle) as JSON; default: not written"
    )
    sp.add_argument(
        "--csv", metavar="FILE", help="write the whole trajectory as CSV (header 'name [unit]'); default: not written"
    )
    sp.add_argument("--plot", metavar="FILE", help="write a PNG of the states over time; default: not drawn")
    sp.add_argument("--degrees", "--plot-degrees", dest="plot_degrees", action="store_true", help=DEGREES_HELP)
    sp.set_defaults(handler=run_simulate)


def _model_and_run(args: argparse.Namespace) -> tuple[KneeModel, ThesisRun | None]:
    run = None
    if args.run is not None:
        try:
            run = get_run(args.run)
        except KeyError as exc:
            raise CliError(f"--run: {exc.args[0]}") from None
    if args.model is None:
        if run is None:
            raise CliError("simulate: give --model or --run")
        return get_model(run.model_name, antagonist=args.antagonist), run
    model = parse_model(args.model)
    if run is not None and get_model(model.base_name) != run.model:
        raise CliError(
            f"--model {args.model} differs from run {run.number}'s model {run.model_name.replace('_', '-')}; "
            "leave --model out"
        )
    return model, run


def _input_and_state(
    args: argparse.Namespace, model: KneeModel, run: ThesisRun | None, p: KneeParameters
) -> tuple[Control, np.ndarray, str]:
    """Neural input, initial state and a description, from --burst/--passive or the run (default: burst)."""
    if args.burst is not None or (run is None and not args.passive):
        t1, t2 = DEFAULT_BURST if args.burst is None else args.burst
        if not (math.isfinite(t1) and math.isfinite(t2)):
            raise CliError(f"--burst: T1 and T2 must be finite, got {t1:g} {t2:g}")
        if t1 < 0.0:
            raise CliError(f"--burst: T1 must be >= 0 s, got {t1:g}")
        if t2 < t1:
            raise CliError(f"--burst: T2 = {t2:g} s is before T1 = {t1:g} s")
        return _with_antagonist(args, Burst(t1, t2)), model.rest_state(p), f"burst {t1:g}-{t2:g} s from rest hanging"
    if args.passive:
        return _with_antagonist(args, Passive()), model.passive_state(p), "passive from full extension, lm0 = l0 - lts"
    assert run is not None
    x0 = run.x0(p)
    if args.antagonist:  # the run's quadriceps state, the hamstrings at rest as in the model's own initial state
        base = run.model.state_names
        full = model.rest_state(p) if run.initial == "rest" else model.passive_state(p)
        full[: len(base)] = x0
        x0 = full
    return _with_antagonist(args, run.control), x0, f"{run.input_label} {run.initial_label}"


def _with_antagonist(args: argparse.Namespace, control: Control) -> Any:
    """The quadriceps' ``control`` and, with ``--antagonist``, the hamstrings' (silent unless --antagonist-burst)."""
    if args.antagonist_burst is not None and not args.antagonist:
        raise CliError("--antagonist-burst needs --antagonist (the model has no hamstrings without it)")
    if not args.antagonist:
        return control
    if args.antagonist_burst is None:
        return {"n": control}
    t1, t2 = args.antagonist_burst
    if not (math.isfinite(t1) and math.isfinite(t2) and 0.0 <= t1 <= t2):
        raise CliError(f"--antagonist-burst: need finite 0 <= T1 <= T2 s, got {t1:g} {t2:g}")
    return {"n": control, "n_h": Burst(t1, t2)}


def _t_final(args: argparse.Namespace, run: ThesisRun | None) -> float:
    if args.t_final is None:
        return run.duration if run is not None else DEFAULT_T_FINAL
    if not (math.isfinite(args.t_final) and 0.0 < args.t_final <= MAX_T_FINAL):
        raise CliError(f"--t-final must be a finite duration in (0, {MAX_T_FINAL:g}] s, got {args.t_final:g}")
    return float(args.t_final)


def _check_bursts(args: argparse.Namespace, t_final: float) -> None:
    """A burst that starts at or after the end of the simulation would never act: refused, naming the option."""
    for option, burst in (("--burst", args.burst), ("--antagonist-burst", args.antagonist_burst)):
        if burst is not None and burst[0] >= t_final:
            raise CliError(
                f"{option}: T1 = {burst[0]:g} s is not before the end of the simulation ({t_final:g} s, --t-final); "
                "the burst would never act"
            )


def answer_line(traj: Trajectory, summary: dict[str, Any], how: str) -> str:
    """The first line of ``simulate``: what the leg did, in words and units (its extreme angle: the smallest when
    it extends, the largest when it only falls from where it started)."""
    if summary["t_min_angle"] > traj.t[0]:
        phi, t, what = summary["min_angle"], summary["t_min_angle"], "extends to its smallest angle"
    else:
        phi, t, what = summary["max_angle"], summary["t_max_angle"], "falls to its largest angle"
    return (
        f"{how[:1].upper()}{how[1:]}: the {traj.model.name} model's leg {what} phi = {phi:.4f} rad "
        f"({math.degrees(phi):.1f} deg; 0 is full extension) at {t:.4f} s and ends at phi = "
        f"{summary['final_angle']:.4f} rad after {traj.t[-1]:g} s; the tendon force peaks at "
        f"{summary['peak_tendon_force']:.1f} N at {summary['t_peak_tendon_force']:.4f} s."
    )


def _verdict(run: ThesisRun | None, traj: Trajectory, compared: bool, method: str) -> str:
    """The last line: the thesis comparison's outcome, or that the integration reached its end."""
    rows = compare(run, traj) if run is not None and compared else []
    judged = [r for r in rows if r.passes is not None]
    if judged:
        outside = [r.quantity for r in judged if not r.passes]
        where = f"thesis Table {run.table}, run {run.number}" if run is not None else "the thesis"
        if not outside:
            return f"matches {where}: all {len(judged)} quantities within the bar"
        return f"differs from {where}: {', '.join(outside)} OUTSIDE THE BAR"
    return f"simulated {traj.t[-1]:g} s with {method} ({traj.n_steps} steps)"


def _print_summary(traj: Trajectory, summary: dict[str, Any], how: str, method: str) -> None:
    changes = ", ".join(f"{k}={v:g}" for k, v in traj.params.changes().items()) or "thesis defaults"
    print(
        f"{traj.model.label}, {how}, {traj.t[-1]:g} s ({changes})\n"
        f"  {method}: {traj.n_steps} steps, {traj.nfev} evaluations, {traj.wall_time_s:.2f} s, {traj.message}\n"
        f"  peak angular speed {summary['peak_angular_speed']:.4f} rad/s at {summary['t_peak_angular_speed']:.4f} s\n"
        f"  peak tendon force  {summary['peak_tendon_force']:.2f} N at {summary['t_peak_tendon_force']:.4f} s\n"
        f"  angle: min {summary['min_angle']:.4f} rad at {summary['t_min_angle']:.4f} s, "
        f"max {summary['max_angle']:.4f} rad at {summary['t_max_angle']:.4f} s, final {summary['final_angle']:.4f} rad"
    )


def _print_comparison(run: ThesisRun, traj: Trajectory) -> None:
    rows = compare(run, traj)
    if not rows:
        return
    print(f"  thesis Table {run.table}, run {run.number}{'' if run.target else ' (' + run.note + ')'}:")
    for r in rows:
        diff = (
            f"{100 * r.diff:+.2f} %"
            if r.kind == "rel"
            else f"{1000 * r.diff:+.2f} m{'rad' if r.quantity == 'extension' else 's'}"
        )
        verdict = "" if r.passes is None else ("  within the bar" if r.passes else "  OUTSIDE THE BAR")
        print(f"    {r.quantity:<12} thesis {r.thesis:<8g} ours {r.ours:<10.5g} {diff}{verdict}")


def run_simulate(args: argparse.Namespace) -> int:
    """Handler of ``kneeocp simulate``."""
    check_outputs({"--json": args.json, "--csv": args.csv}, figures={"--plot": args.plot})
    model, run = _model_and_run(args)
    p = parse_sets(args.set, run.params if run is not None else None)
    try:
        model.check_parameters(p)
    except ValueError as exc:
        raise CliError(f"--set: {exc}") from None
    ignored = ignored_sets(args.set, [model.name])
    control, x0, how = _input_and_state(args, model, run, p)
    t_final = _t_final(args, run)
    _check_bursts(args, t_final)
    if args.max_evaluations < 1:
        raise CliError(f"--max-evaluations must be >= 1, got {args.max_evaluations}")
    initial = parse_initial(model, args.initial)
    warning = initial_warning(model, initial, how.partition(" from ")[2] or how)
    if warning:
        print(f"kneeocp: warning: {warning}", file=sys.stderr)
    x0 = apply_initial(model, x0, initial)
    if args.method is not None:
        method = args.method
    elif run is not None:
        method = run.integrator
    else:
        method = DEFAULT_METHOD
    traj = simulate(model, p, control, t_final, x0, method=method, max_evaluations=args.max_evaluations)
    summary = {**traj.summary(), **({"ignored_parameters": ignored} if ignored else {})}
    print(answer_line(traj, summary, how))
    if run is not None:
        print(run.describe())
    _print_summary(traj, summary, how, method)
    overridden = args.set or args.initial or args.burst or args.passive
    compared = run is not None and not overridden and not args.antagonist and t_final == run.duration
    if compared:
        assert run is not None
        _print_comparison(run, traj)
    if args.json:
        print(f"  wrote {write_json(args.json, summary)}")
    if args.csv:
        print(f"  wrote {write_columns(args.csv, traj.columns())}")
    if args.plot:
        from ..plots.trajectories import plot_trajectory, simulation_title  # matplotlib only to draw

        title = simulation_title(traj, how, run.number if run is not None else None)
        print(f"  wrote {plot_trajectory(traj, args.plot, title=title, degrees=args.plot_degrees)}")
    print(_verdict(run, traj, compared, method))
    return 0
