"""``kneeocp track``: the neural excitation that makes a model follow a measured knee angle (issue 16), and
``kneeocp export``: a saved solution as an OpenSim storage file or CSV."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from ocp import IpoptSettings, Solution, SolveFailed, replay

from ..export import FORMATS, export_solution, solution_columns
from ..files import write_columns
from ..motion_data import read_motion
from ..plots.style import DEGREES_HELP
from ..summary import solution_summary
from ..track import (
    DEFAULT_EFFORT,
    DEFAULT_SMOOTHNESS,
    STARTS,
    fit_errors,
    smoothness_of,
    solve_tracking,
    track_motion,
    tracking_options,
)
from .answer import REPLAY_NOTE, STATUS_NOTES, stage_lines
from .arguments import parse_sets
from .errors import CliError
from .outputs import check_outputs
from .replay import load_solution
from .solution_report import failed, write_solution_files
from .solve_options import ipopt_log, model_option, positive_int, print_level, verbosity_options

DEFAULT_MODEL = "minimal"


def register(subparsers: Any) -> None:
    """Add ``track`` and ``export`` to the ``kneeocp`` parser."""
    tp = subparsers.add_parser(
        "track",
        help="estimate the neural excitation from a measured knee angle",
        description="Find the neural excitation n(t) that makes the model follow a measured knee angle (least "
        "squares at the samples, plus the effort and smoothness terms), replay it on the exact model and report "
        "the fit; --save/--json/--csv/--sto/--plot write the solution, its summary, its nodes and a figure.",
        parents=[model_option(DEFAULT_MODEL), verbosity_options()],
    )
    tp.add_argument(
        "--data", required=True, metavar="FILE", help="the measurement: CSV with a header row, or OpenSim .mot/.sto"
    )
    tp.add_argument("--time-column", metavar="NAME", help="time column (default t; OpenSim: time)")
    tp.add_argument("--angle-column", metavar="NAME", help="knee angle column (default phi; OpenSim: knee_angle_r)")
    tp.add_argument(
        "--degrees", action="store_true", default=None, help="the angles are in degrees (default: as the file says)"
    )
    tp.add_argument("--flexion-negative", action="store_true", help="the file's angle is negative in flexion")
    tp.add_argument(
        "--effort",
        type=float,
        default=DEFAULT_EFFORT,
        metavar="W",
        help=f"weight W of W * integral of n^2 dt, in the objective's unit [rad^2] (the squared angle error's); "
        f"default {DEFAULT_EFFORT:g}",
    )
    tp.add_argument(
        "--smoothness",
        type=float,
        default=DEFAULT_SMOOTHNESS,
        metavar="S",
        help=f"weight S [rad^2 s^2] of S * integral of n_dot^2 dt (against chattering); default {DEFAULT_SMOOTHNESS:g}",
    )
    tp.add_argument(
        "--nodes", type=positive_int, default=None, help="mesh intervals N (default: one per 5 ms of the motion)"
    )
    tp.add_argument(
        "--start",
        choices=STARTS,
        default="rest",
        help="initial state: rest = at rest hanging (phi = pi/2), data = angle and speed fitted to the first 25 ms",
    )
    tp.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change a model parameter, in its SI unit (see kneeocp params); repeatable; default: the thesis values",
    )
    tp.add_argument("--max-iter", type=int, default=3000, help="IPOPT's limit, in iterations")
    tp.add_argument("--save", metavar="FILE", help="save the solution (.npz); default: not saved")
    tp.add_argument("--json", metavar="FILE", help="write the summary as JSON; default: not written")
    tp.add_argument("--csv", metavar="FILE", help="write the solution on its mesh nodes as CSV; default: not written")
    tp.add_argument("--sto", metavar="FILE", help="write the solution as an OpenSim storage file; default: not written")
    tp.add_argument(
        "--plot", metavar="FILE", help="write a PNG of the data, fit, replay, excitation, residual; default: not drawn"
    )
    tp.add_argument("--plot-degrees", action="store_true", help=DEGREES_HELP)
    tp.set_defaults(handler=_track)
    ep = subparsers.add_parser(
        "export",
        help="write a saved solution as an OpenSim storage file or CSV",
        description="Write a saved solution's states, inputs and outputs on its mesh nodes as an OpenSim storage "
        "file (.sto, angles in degrees as OpenSim reads them) or a CSV (SI units, header 'name [unit]').",
    )
    ep.add_argument("file", help="a solution saved with --save (.npz)")
    ep.add_argument(
        "--format", choices=FORMATS, default="sto", help="sto = OpenSim storage file, csv = comma-separated values"
    )
    ep.add_argument("--out", metavar="FILE", help="output file (default: FILE with .sto or .csv)")
    ep.set_defaults(handler=_export)


def _weight(value: float, option: str) -> float:
    if not (math.isfinite(value) and value >= 0):
        raise CliError(f"{option} must be a finite weight >= 0, got {value:g}")
    return value


def tracking_summary(solution: Solution, t_data: np.ndarray, phi_data: np.ndarray, report: Any) -> dict[str, Any]:
    """:func:`~problems.summary.solution_summary` with the fit against the data (``rms_angle_error``,
    ``max_angle_error`` [rad], at the samples), the replay against the data, the weights and ``∫u dt``."""
    out = solution_summary(solution, report)
    fit = fit_errors(solution.output("phi", t_data), phi_data)
    rep = fit_errors(report.trajectory.state_at(t_data)[0], phi_data)
    h = np.diff(solution.t)
    out.update(
        problem="track",
        rms_angle_error=fit.rms,
        max_angle_error=fit.max,
        replay_rms_angle_error_vs_data=rep.rms,
        replay_max_angle_error_vs_data=rep.max,
        smoothness=smoothness_of(solution),
        excitation_integral={name: float(u @ h) for name, u in solution.inputs.items()},
    )
    return out


def _track(args: argparse.Namespace) -> int:
    effort = _weight(args.effort, "--effort")
    smoothness = _weight(args.smoothness, "--smoothness")
    if args.max_iter < 1:
        raise CliError(f"--max-iter must be >= 1, got {args.max_iter}")
    check_outputs(
        {"--save": args.save, "--json": args.json, "--csv": args.csv, "--sto": args.sto},
        figures={"--plot": args.plot},
        inputs={"--data": args.data},
    )
    motion = read_motion(args.data, args.time_column, args.angle_column, args.degrees, args.flexion_negative)
    params = parse_sets(args.set)
    problem = track_motion(
        args.model, motion.t, motion.phi, params, effort, args.start, description=f"track {motion.source}"
    )
    ipopt = IpoptSettings(print_level=print_level(args), max_iter=args.max_iter)
    options = tracking_options(problem, args.nodes, smoothness, ipopt)
    try:
        with ipopt_log(args):
            solution = solve_tracking(problem, options)
    except SolveFailed as exc:
        return failed(exc)
    report = replay(solution)
    summary = tracking_summary(solution, motion.t, motion.phi, report)
    summary["data"] = motion.describe()
    ints = ", ".join(f"{k} {v:.4g} s" for k, v in summary["excitation_integral"].items())
    quiet = args.quiet
    print(
        f"The {solution.model.name} model follows the measured knee angle of {motion.source} to rms "
        f"{summary['rms_angle_error']:.2e} rad (max {summary['max_angle_error']:.2e} rad) with the excitation found "
        f"(integral {ints})."
    )
    if not quiet:
        print(
            f"track {motion.source} ({motion.n_samples} samples, {motion.duration:g} s) on {solution.model.name}: "
            f"{solution.status} after {solution.iterations} iterations in {solution.wall_time_s:.2f} s\n"
            f"  fit vs data: rms {summary['rms_angle_error']:.2e} rad, max {summary['max_angle_error']:.2e} rad; "
            f"replay vs data: rms {summary['replay_rms_angle_error_vs_data']:.2e} rad\n"
            f"  integral of the excitation: {ints}; effort W = {effort:g}, smoothness S = {smoothness:g}, "
            f"N = {solution.n_intervals}"
        )
        if solution.status in STATUS_NOTES:
            print(f"  note: {STATUS_NOTES[solution.status]}")
        print(f"  note: {REPLAY_NOTE.partition(';')[0]}")
        for line in stage_lines(solution):
            print(f"  {line}")
        for note in (*motion.notes, *solution.notes):
            print(f"  note: {note}")
    write_solution_files(args, solution, summary, quiet)
    if args.csv:
        write_columns(args.csv, solution_columns(solution))
        if not quiet:
            print(f"  wrote {args.csv}")
    if args.plot:
        from ..plots.tracking import plot_tracking  # matplotlib only to draw

        plot_tracking(solution, report, motion.t, motion.phi, args.plot, degrees=args.plot_degrees)
        if not quiet:
            print(f"  plot {args.plot}")
    print(
        f"replayed on the exact model, the excitation reproduces the data to rms "
        f"{summary['replay_rms_angle_error_vs_data']:.2e} rad (max {summary['replay_max_angle_error_vs_data']:.2e} rad)"
    )
    return 0


def _export(args: argparse.Namespace) -> int:
    solution = load_solution(args.file)
    out = args.out or str(Path(args.file).with_suffix(f".{args.format}"))
    check_outputs({"--out": out}, inputs={"export FILE": args.file})
    path = export_solution(solution, out, args.format)
    what = "an OpenSim storage file (angles in degrees)" if args.format == "sto" else "CSV (SI units)"
    print(
        f"The {solution.problem.name} solution of the {solution.model.name} model ({solution.t_final:.4g} s on "
        f"{solution.n_intervals} intervals) is in {path}, as {what}."
    )
    return 0
