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
from ..files import write_columns, write_json
from ..motion_data import read_motion
from ..plots.tracking import plot_tracking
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
from .arguments import parse_sets
from .errors import CliError
from .outputs import check_outputs
from .replay import load_solution
from .solution_report import failed
from .solve_options import model_option, positive_int

DEFAULT_MODEL = "minimal"


def register(subparsers: Any) -> None:
    """Add ``track`` and ``export`` to the ``kneeocp`` parser."""
    tp = subparsers.add_parser(
        "track", help="estimate the neural excitation from a measured knee angle", parents=[model_option(DEFAULT_MODEL)]
    )
    tp.add_argument("--data", required=True, metavar="FILE", help="CSV with a header row, or OpenSim .mot/.sto")
    tp.add_argument("--time-column", metavar="NAME", help="time column (default t; OpenSim: time)")
    tp.add_argument("--angle-column", metavar="NAME", help="knee angle column (default phi; OpenSim: knee_angle_r)")
    tp.add_argument(
        "--degrees", action="store_true", default=None, help="the angles are in degrees (default: as the file says)"
    )
    tp.add_argument("--flexion-negative", action="store_true", help="the file's angle is negative in flexion")
    tp.add_argument("--effort", type=float, default=DEFAULT_EFFORT, metavar="W", help=f"default {DEFAULT_EFFORT:g}")
    tp.add_argument(
        "--smoothness", type=float, default=DEFAULT_SMOOTHNESS, metavar="S", help=f"default {DEFAULT_SMOOTHNESS:g}"
    )
    tp.add_argument("--nodes", type=positive_int, default=None, help="mesh intervals N (default: 5 ms intervals)")
    tp.add_argument(
        "--start", choices=STARTS, default="rest", help="initial state: rest hanging, or fitted to the first samples"
    )
    tp.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="parameter change (repeatable)")
    tp.add_argument("--max-iter", type=int, default=3000, help="IPOPT's iteration limit")
    tp.add_argument("--save", metavar="FILE", help="save the solution (.npz)")
    tp.add_argument("--json", metavar="FILE", help="write a JSON summary")
    tp.add_argument("--csv", metavar="FILE", help="write the solution on its mesh nodes as CSV")
    tp.add_argument("--sto", metavar="FILE", help="write the solution as an OpenSim storage file")
    tp.add_argument("--plot", metavar="FILE", help="write a PNG of the data, fit, replay, excitation, residual")
    tp.add_argument("--quiet", action="store_true", help="silence IPOPT's iteration log")
    tp.set_defaults(handler=_track)
    ep = subparsers.add_parser("export", help="write a saved solution as an OpenSim storage file or CSV")
    ep.add_argument("file", help="a solution saved with --save (.npz)")
    ep.add_argument("--format", choices=FORMATS, default="sto")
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
    ipopt = IpoptSettings(print_level=0 if args.quiet else 5, max_iter=args.max_iter)
    options = tracking_options(problem, args.nodes, smoothness, ipopt)
    try:
        solution = solve_tracking(problem, options)
    except SolveFailed as exc:
        return failed(exc)
    report = replay(solution)
    summary = tracking_summary(solution, motion.t, motion.phi, report)
    summary["data"] = motion.describe()
    ints = ", ".join(f"{k} {v:.4g} s" for k, v in summary["excitation_integral"].items())
    print(
        f"track {motion.source} ({motion.n_samples} samples, {motion.duration:g} s) on {solution.model.name}: "
        f"{solution.status} after {solution.iterations} iterations in {solution.wall_time_s:.2f} s\n"
        f"  fit vs data: rms {summary['rms_angle_error']:.2e} rad, max {summary['max_angle_error']:.2e} rad; "
        f"replay vs data: rms {summary['replay_rms_angle_error_vs_data']:.2e} rad\n"
        f"  integral of the excitation: {ints}; effort W = {effort:g}, smoothness S = {smoothness:g}, "
        f"N = {solution.n_intervals}"
    )
    for note in (*motion.notes, *solution.notes):
        print(f"  note: {note}")
    if args.save:
        solution.save(args.save)
        print(f"  saved {args.save}")
    if args.json:
        write_json(args.json, summary)
    if args.csv:
        write_columns(args.csv, solution_columns(solution))
    if args.sto:
        export_solution(solution, args.sto, "sto")
    if args.plot:
        plot_tracking(solution, report, motion.t, motion.phi, args.plot)
        print(f"  plot {args.plot}")
    return 0


def _export(args: argparse.Namespace) -> int:
    solution = load_solution(args.file)
    out = args.out or str(Path(args.file).with_suffix(f".{args.format}"))
    check_outputs({"--out": out}, inputs={"export FILE": args.file})
    print(f"wrote {export_solution(solution, out, args.format)}")
    return 0
