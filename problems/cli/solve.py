"""``kneeocp solve {min-time,max-force}``: one problem of the registry, solved, replayed and reported."""

from __future__ import annotations

import argparse
from typing import Any

from ocp import OcpProblem, SolveFailed, solve
from ocp.multistart import solve_multistart

from ..registry import PROBLEMS, ProblemEntry, guesses
from ..settings import BoundError
from .arguments import ignored_sets, parse_sets
from .errors import CliError
from .outputs import check_outputs
from .solution_report import failed, finish, report_multistart
from .solve_options import (
    check_starts,
    check_t_final,
    collocation_options,
    model_option,
    nodes_option,
    problem_settings,
    scheme_option,
    settings_options,
    solver_options,
    target_option,
    variant_options,
)

DEFAULT_MODEL = "complete"


def _solve_parents() -> list[argparse.ArgumentParser]:
    return [model_option(DEFAULT_MODEL), nodes_option(), scheme_option(), solver_options(), settings_options()]


def _add_solve_only(p: argparse.ArgumentParser) -> None:
    """The options only ``solve`` takes: LGR degree, mesh, continuation, guard, IPOPT limits and the outputs."""
    p.add_argument("--degree", type=int, default=3, help="LGR degree, 1-9 (collocation points per interval)")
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
    p.add_argument("--max-iter", type=int, default=3000, help="IPOPT's iteration limit")
    p.add_argument("--tol", type=float, default=1e-8, help="IPOPT's convergence tolerance (scaled NLP units)")
    p.add_argument("--save", metavar="FILE", help="save the solution (.npz)")
    p.add_argument("--json", metavar="FILE", help="write a JSON summary")
    p.add_argument("--sto", metavar="FILE", help="write the solution as an OpenSim storage file (kneeocp export)")
    p.add_argument("--plot", metavar="FILE", help="write a figure of the optimum and its replay (.png, .pdf or .svg)")
    p.add_argument("--quiet", action="store_true", help="silence IPOPT's iteration log")


def register(subparsers: Any) -> None:
    """Add ``solve min-time`` and ``solve max-force`` to the ``kneeocp`` parser."""
    sp = subparsers.add_parser("solve", help="solve an optimal control problem")
    problems = sp.add_subparsers(dest="problem", required=True)
    mt = problems.add_parser(
        "min-time", help="minimum-time knee extension", parents=[*_solve_parents(), target_option()]
    )
    _add_solve_only(mt)
    mt.set_defaults(handler=_solve_min_time)
    mf = problems.add_parser("max-force", help="maximum tendon force", parents=[*_solve_parents(), variant_options()])
    _add_solve_only(mf)
    mf.set_defaults(handler=_solve_max_force)


def _solve(args: argparse.Namespace, entry: ProblemEntry, problem: OcpProblem, variant: str) -> int:
    """Solve ``problem`` from ``--starts`` guesses of the registry (default: the problem's own) and report it."""
    check_starts(args)
    check_outputs({"--save": args.save, "--json": args.json, "--sto": args.sto}, figures={"--plot": args.plot})
    starts = entry.default_starts(variant) if args.starts is None else args.starts
    options = collocation_options(args, entry.grading(variant))
    names = getattr(args, "ignored_parameters", [])
    ignored = {"ignored_parameters": names} if names else {}
    try:
        if starts == 1 and not entry.always_multistart:
            return finish(args, solve(problem, options), ignored)
        tries = guesses(entry, variant, starts, args.seed, problem)
        result = solve_multistart(problem, options, tries)
    except SolveFailed as exc:
        return failed(exc)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    return finish(args, result.best, {"multistart": report_multistart(result), **ignored})


def _build(args: argparse.Namespace, name: str, variant: str, t_final: float | None) -> OcpProblem:
    """The registered problem ``name`` with ``--set``, ``--target-angle``, ``--bound`` and ``--effort``."""
    params = parse_sets(args.set)
    settings = problem_settings(args, name, [args.model])
    try:
        problem = PROBLEMS[name].build(args.model, params, variant, t_final, settings)
        args.ignored_parameters = ignored_sets(args.set, [args.model])
        return problem
    except BoundError as exc:
        raise CliError(f"--{exc}") from None
    except (ValueError, KeyError) as exc:
        raise CliError(str(exc.args[0] if exc.args else exc)) from None


def _solve_min_time(args: argparse.Namespace) -> int:
    return _solve(args, PROBLEMS["min-time"], _build(args, "min-time", "", None), "")


def _solve_max_force(args: argparse.Namespace) -> int:
    check_t_final(args)
    return _solve(args, PROBLEMS["max-force"], _build(args, "max-force", args.variant, args.t_final), args.variant)
