"""``kneeocp solve {min-time,max-force}`` and ``kneeocp replay FILE``."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from ocp import CollocationOptions, Solution, SolutionFileError, SolveFailed, replay, solve
from ocp.multistart import MultiStartResult, solve_multistart
from ocp.options import SCHEMES

from .cli_common import CliError, parse_sets, write_json
from .max_force import VARIANTS, max_tendon_force, solve_max_force
from .min_time import min_time_extension
from .plots_ocp import plot_solution
from .studies import StudySpec
from .summary import solution_summary

MODEL_CHOICES = ("complete", "simplified-complete", "reduced", "minimal")
DEFAULT_MODEL = "complete"
DEFAULT_NODES = 100


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"must be >= 2, got {value}")
    return value


def _add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=DEFAULT_MODEL, choices=MODEL_CHOICES, help=f"default {DEFAULT_MODEL}")
    p.add_argument("--nodes", type=_positive_int, default=DEFAULT_NODES, help="mesh intervals N")
    p.add_argument("--scheme", default="lgr", choices=SCHEMES)
    p.add_argument("--degree", type=int, default=3, help="LGR degree (1-9)")
    p.add_argument("--hessian", default="limited-memory", choices=("exact", "limited-memory"))
    p.add_argument("--grading", type=float, default=None, help="first/last interval length ratio (default per problem)")
    p.add_argument("--uniform-mesh", action="store_true", help="equal intervals instead of a mesh adapted to the guess")
    p.add_argument(
        "--no-continuation", action="store_true", help="solve N >= 150 directly, not from a coarse N/4 solve"
    )
    p.add_argument(
        "--no-guard",
        action="store_true",
        help="keep the optimum even if its exact-model replay goes past extension (no phi >= 0 back-off)",
    )
    p.add_argument("--max-iter", type=int, default=3000)
    p.add_argument("--tol", type=float, default=1e-8)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="parameter change (repeatable)")
    p.add_argument("--save", metavar="FILE", help="save the solution (.npz)")
    p.add_argument("--json", metavar="FILE", help="write a JSON summary")
    p.add_argument("--plot", metavar="FILE", help="write a PNG of the optimum and its replay")
    p.add_argument("--quiet", action="store_true", help="silence IPOPT's iteration log")
    p.add_argument("--starts", type=int, default=1, help="initial guesses to try (multi-start); keeps the best")
    p.add_argument("--seed", type=int, default=0, help="seed of the random guesses (multi-start)")


def register(subparsers: Any) -> None:
    sp = subparsers.add_parser("solve", help="solve an optimal control problem")
    problems = sp.add_subparsers(dest="problem", required=True)
    mt = problems.add_parser("min-time", help="minimum-time knee extension")
    _add_common(mt)
    mt.add_argument("--target", type=float, default=0.0, help="final angle [rad] (default 0, full extension)")
    mt.set_defaults(handler=_solve_min_time)
    mf = problems.add_parser("max-force", help="maximum tendon force")
    _add_common(mf)
    mf.add_argument("--variant", default="peak", choices=VARIANTS)
    mf.add_argument("--t-final", type=float, default=None, help="upper bound of t_f (peak/extension) or horizon")
    mf.set_defaults(handler=_solve_max_force)
    rp = subparsers.add_parser("replay", help="replay a saved solution on the exact model")
    rp.add_argument("file")
    rp.add_argument("--json", metavar="FILE")
    rp.add_argument("--plot", metavar="FILE")
    rp.set_defaults(handler=_replay)


def _options(args: argparse.Namespace, grading: float) -> CollocationOptions:
    try:
        return CollocationOptions(
            n_intervals=args.nodes,
            scheme=args.scheme,
            degree=args.degree,
            hessian=args.hessian,
            tol=args.tol,
            max_iter=args.max_iter,
            print_level=0 if args.quiet else 5,
            mesh_grading=grading if args.grading is None else args.grading,
            adapt_mesh=not args.uniform_mesh,
            continuation=not args.no_continuation,
            guard_hyperextension=not args.no_guard,
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _finish(args: argparse.Namespace, solution: Solution, extra: dict[str, Any] | None = None) -> int:
    report = replay(solution)
    summary = solution_summary(solution, report)
    if extra:
        summary.update(extra)
    rs = summary["replay"]
    print(
        f"{summary['problem']} on {summary['model']}: {summary['status']} after {summary['iterations']} iterations "
        f"in {summary['solve_seconds']:.2f} s (build {summary['build_seconds']:.2f} s)\n"
        f"  objective {summary['objective']:.6g} ({summary['objective_description']}), "
        f"T = {summary['final_time']:.6f} s, "
        f"peak Ft {summary['peak_tendon_force']:.1f} N at {summary['t_peak_tendon_force']:.4f} s\n"
        f"  constraint violation {summary['max_constraint_violation']:.1e}, min phi {summary['min_angle']:.2e} rad\n"
        f"  replay (exact model): phi(T) {rs['final_angle']:.2e} rad (error {rs['final_angle_error']:.2e}), "
        f"max |dphi| {rs['max_angle_error']:.2e} rad, rms {rs['rms_angle_error']:.2e} rad, "
        f"min phi {rs['min_angle']:.2e} rad"
    )
    if solution.phi_backoff > 0:
        print(f"  phi >= 0 backed off by {solution.phi_backoff:.2e} rad so the replay does not hyperextend")
    if args.save:
        solution.save(args.save)
        print(f"  saved {args.save}")
    if args.json:
        write_json(args.json, summary)
    if args.plot:
        plot_solution(solution, report, args.plot)
        print(f"  plot {args.plot}")
    return 0


def _failed(exc: SolveFailed) -> int:
    print(f"kneeocp: solve failed: {exc.status}: {exc}", file=sys.stderr)
    return 1


def _solve_min_time(args: argparse.Namespace) -> int:
    params = parse_sets(args.set)
    try:
        problem = min_time_extension(args.model, params, target_phi=args.target)
    except (ValueError, KeyError) as exc:
        raise CliError(str(exc)) from None
    if args.starts < 1:
        raise CliError(f"--starts must be >= 1, got {args.starts}")
    try:
        if args.starts == 1:
            return _finish(args, solve(problem, _options(args, 1.0)))
        spec = StudySpec("min-time", starts=args.starts, seed=args.seed)
        result = solve_multistart(problem, _options(args, 1.0), spec.guesses(problem), maximize=False)
    except SolveFailed as exc:
        return _failed(exc)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    return _finish(args, result.best, {"multistart": _report_multistart(result)})


def _solve_max_force(args: argparse.Namespace) -> int:
    params = parse_sets(args.set)
    if args.t_final is not None and not (math.isfinite(args.t_final) and args.t_final > 0.001):
        raise CliError(f"--t-final must be a duration > 0.001 s, got {args.t_final:g}")
    try:
        problem = max_tendon_force(args.model, params, variant=args.variant, t_final=args.t_final)
    except (ValueError, KeyError) as exc:
        raise CliError(str(exc)) from None
    grading = 1.0 if args.variant == "impulse" else 10.0
    if args.starts < 1:
        raise CliError(f"--starts must be >= 1, got {args.starts}")
    try:
        if args.starts > 1:
            spec = StudySpec("max-force", variant=args.variant, starts=args.starts, seed=args.seed)
            result = solve_multistart(problem, _options(args, grading), spec.guesses(problem), maximize=True)
        else:
            result = solve_max_force(problem, _options(args, grading))
    except SolveFailed as exc:
        return _failed(exc)
    return _finish(args, result.best, {"multistart": _report_multistart(result)})


def _report_multistart(result: MultiStartResult) -> dict[str, Any]:
    ms = result.summary()
    print(
        f"multi-start: {ms['converged']}/{ms['starts']} converged, objective {ms['objective_min']:.6g} to "
        f"{ms['objective_max']:.6g}; best from {result.best.guess}"
    )
    return ms


def _replay(args: argparse.Namespace) -> int:
    try:
        solution = Solution.load(args.file)
    except FileNotFoundError:
        raise CliError(f"no such file: {args.file}") from None
    except SolutionFileError as exc:
        raise CliError(str(exc)) from None
    args.save = None
    return _finish(args, solution)
