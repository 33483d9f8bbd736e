"""``kneeocp solve {min-time,max-force}``: one problem of the registry, solved, replayed and reported."""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from typing import Any

from ocp import CollocationOptions, OcpProblem, Solution, SolveFailed, solve
from ocp.exact_start import FROM_SHOT_NOTE, solve_from_shot
from ocp.multistart import solve_multistart
from ocp.refine import Accuracy, refine
from ocp.solution import after, after_failure
from ocp.switching import ExactSwitching, shoot_switches

from ..plots.style import DEGREES_HELP
from ..registry import PROBLEMS, ProblemEntry, guesses
from ..settings import BoundError
from .arguments import ignored_sets, parse_sets
from .errors import CliError
from .outputs import check_outputs
from .solution_report import failed, finish, report_multistart
from .solve_options import (
    check_starts,
    check_t_final,
    check_workers,
    collocation_options,
    ipopt_log,
    model_option,
    nodes_option,
    positive_float,
    problem_settings,
    scheme_option,
    settings_options,
    solver_options,
    starts_workers_option,
    target_option,
    variant_options,
    verbosity_options,
)

DEFAULT_MODEL = "complete"


def _solve_parents() -> list[argparse.ArgumentParser]:
    return [
        model_option(DEFAULT_MODEL),
        nodes_option(),
        scheme_option(),
        solver_options(),
        starts_workers_option(),
        settings_options(),
        verbosity_options(),
    ]


def _add_solve_only(p: argparse.ArgumentParser) -> None:
    """The options only ``solve`` takes: LGR degree, mesh, continuation, guard, IPOPT limits and the outputs."""
    p.add_argument(
        "--degree", type=int, default=3, help="LGR degree d, 1-9: collocation points per interval (dimensionless)"
    )

    p.add_argument(
        "--grading",
        type=float,
        default=None,
        metavar="RATIO",
        help="graded mesh: the first/last interval's length over the middle one's (dimensionless); default per "
        "problem (1, an adapted mesh, for min-time and max-force peak and impulse; 10 for max-force extension)",
    )
    p.add_argument(
        "--uniform-mesh", action="store_true", help="equal intervals instead of a mesh adapted to the guess' motion"
    )
    p.add_argument(
        "--no-continuation", action="store_true", help="solve N >= 150 directly, not from a coarse N/4 solve"
    )
    p.add_argument(
        "--no-guard",
        action="store_true",
        help="keep the optimum even if its exact-model replay goes past extension (no phi >= 0 back-off)",
    )
    p.add_argument("--max-iter", type=int, default=3000, help="IPOPT's limit, in iterations per stage")
    p.add_argument(
        "--tol",
        type=float,
        default=1e-8,
        help="IPOPT's convergence tolerance, dimensionless (on the scaled NLP's optimality error)",
    )
    p.add_argument(
        "--save", metavar="FILE", help="save the solution (.npz; kneeocp replay reads it); default: not saved"
    )
    p.add_argument("--json", metavar="FILE", help="write the summary as JSON; default: not written")
    p.add_argument(
        "--sto", metavar="FILE", help="write the solution as an OpenSim storage file (as kneeocp export); default: none"
    )
    p.add_argument(
        "--plot",
        metavar="FILE",
        help="write a figure of the optimum and its replay (.png, .pdf or .svg); default: not drawn",
    )
    p.add_argument("--degrees", "--plot-degrees", dest="plot_degrees", action="store_true", help=DEGREES_HELP)
    p.add_argument(
        "--refine",
        action="store_true",
        help="refine the mesh (and narrow the model's smoothing) until the exact-model replay follows the optimiser "
        "within --accuracy over the whole motion; uncertified, exit 1, if it cannot (docs/decisions.md#refinement)",
    )
    p.add_argument(
        "--accuracy",
        type=positive_float,
        default=Accuracy.limit_state,
        metavar="RAD",
        help="[rad] with --refine: how far the replay's phi may stray from the optimiser's",
    )
    p.add_argument(
        "--state-accuracy",
        type=positive_float,
        default=Accuracy.relative,
        metavar="FRACTION",
        help="[-] with --refine: how far every other state may stray, as a fraction of its scale (Ft: 1000 N, ...)",
    )
    p.add_argument(
        "--no-exact-switching",
        action="store_true",
        help="skip the shootings on the exact model: a bang-bang optimum's exact switch times and, for the timed "
        "max-force peak, the exact maximum",
    )


def register(subparsers: Any) -> None:
    """Add ``solve min-time`` and ``solve max-force`` to the ``kneeocp`` parser."""
    sp = subparsers.add_parser(
        "solve",
        help="solve an optimal control problem",
        description="Solve an optimal control problem by direct collocation and IPOPT, replay the optimal excitation "
        "on the exact model and report: the answer first, the verdict (certified or not) last.",
    )
    problems = sp.add_subparsers(dest="problem", required=True)
    mt = problems.add_parser(
        "min-time",
        help="minimum-time knee extension",
        description="The neural excitation n(t) in [0, 1] that extends the leg from rest hanging (phi = pi/2) to "
        "full extension (phi = 0, or --target-angle) at rest in the shortest time T, never hyperextending.",
        parents=[*_solve_parents(), target_option()],
    )
    _add_solve_only(mt)
    mt.set_defaults(handler=_solve_min_time)
    mf = problems.add_parser(
        "max-force",
        help="maximum tendon force",
        description="The neural excitation n(t) in [0, 1] that produces the largest quadriceps tendon force Ft from "
        "rest hanging, never hyperextending (--variant says which measure); solved from several guesses.",
        parents=[*_solve_parents(), variant_options()],
    )
    _add_solve_only(mf)
    mf.set_defaults(handler=_solve_max_force)


def _solve(args: argparse.Namespace, entry: ProblemEntry, problem: OcpProblem, variant: str) -> int:
    """Solve ``problem`` from ``--starts`` guesses of the registry (default: the problem's own), settle the best
    (the entry's ``settle``: max-force peak's timing), refine it with ``--refine``, shoot a bang-bang optimum's exact
    switch times, and report it."""
    check_starts(args)
    check_workers(args)
    check_outputs({"--save": args.save, "--json": args.json, "--sto": args.sto}, figures={"--plot": args.plot})
    starts = entry.default_starts(variant) if args.starts is None else args.starts
    options = collocation_options(args, entry.grading(variant))
    names = getattr(args, "ignored_parameters", [])
    extra: dict[str, Any] = {"ignored_parameters": names} if names else {}
    multistart = None
    refinement = None
    clock = PhaseClock()
    try:
        with ipopt_log(args):
            if starts == 1 and not entry.always_multistart:
                with clock.phase("solve"):
                    solution = solve(problem, options, entry.first_guesses(variant)[0])
            else:
                with clock.phase("multi-start"):
                    multistart = solve_multistart(
                        problem, options, guesses(entry, variant, starts, args.seed, problem), args.workers
                    )
                solution = multistart.best
                extra = {"multistart": report_multistart(multistart), **extra}
            posed, untimed = problem, solution
            if entry.settle is not None:
                with clock.phase(entry.settle_words):
                    problem, solution = entry.settle(problem, solution, options)
                if problem is posed:  # nothing to settle (a max-force variant other than the peak)
                    clock.forget(entry.settle_words)
            shots = None
            if args.refine and problem is not posed and not args.no_exact_switching:
                # a settled answer is shot before refinement; a mesh optimum above the exact one is refined from
                # the exact answer instead
                with clock.phase("exact shots"):
                    shots = _shots(entry, posed, problem, solution)
                with clock.phase("solve from the exact shot"):
                    before = solution
                    problem, solution = _from_shot(problem, solution, shots, options, posed, untimed)
                if solution is before:  # not triggered
                    clock.forget("solve from the exact shot")
            if args.refine:
                with clock.phase("refinement"):
                    refinement = refine(solution, Accuracy(args.accuracy, args.state_accuracy), problem=problem)
                solution = refinement.solution
    except SolveFailed as exc:
        return failed(exc)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if shots is None and not args.no_exact_switching:
        with clock.phase("exact shots"):
            shots = _shots(entry, posed, problem, solution)
    optimum, switching, _ = shots if shots is not None else (None, None, None)
    exact = (optimum, posed.objective.describe()) if optimum is not None else None
    extra = {**extra, "phases": clock.describe()}
    return finish(
        args, solution, extra, multistart=multistart, refinement=refinement, switching=switching, exact_optimum=exact
    )


class PhaseClock:
    """The wall seconds of each phase of a solve, in the order they ran (what a user waited for, and for what)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        started = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - started

    def forget(self, name: str) -> None:
        self.seconds.pop(name, None)

    def describe(self) -> list[dict[str, Any]]:
        """``[{"phase": words, "seconds": s}, ...]``, as the JSON and the report's time line carry them."""
        return [{"phase": name, "seconds": seconds} for name, seconds in self.seconds.items()]


Shots = tuple[ExactSwitching | None, ExactSwitching | None, OcpProblem]
"""What :func:`_shots` returns: the exact optimum of the problem as posed, the answer's exact shot and the problem
that shot solved."""


def _shots(entry: ProblemEntry, posed: OcpProblem, settled: OcpProblem, solution: Solution) -> Shots:
    """The exact shots of an answer: the optimum of the problem as posed (when settling replaced it: the peak's
    timing), and the answer's own, of the settled problem re-posed from that optimum (the timing at 0.995 of the
    exact maximum, from the mesh's switching, else from the exact optimum's). When that does not converge, the
    settled problem itself is shot, as the mesh posed it (the timing at 0.995 of the mesh's maximum: on the minimal
    model with a free antagonist its earlier local solution reaches the mesh's target, not the exact one's). The
    optimum is shot without each of its interior arcs too (``reduce``), and the answer on the optimum's arcs."""
    optimum = None if settled is posed else shoot_switches(solution, posed, reduce=True)
    exact = entry.exact_settle(posed, optimum) if optimum is not None and entry.exact_settle is not None else None
    if exact is None:
        return optimum, shoot_switches(solution, settled), settled
    arcs = optimum.inputs if optimum.removed else None  # the mesh's own, unless the optimum went without some
    answer = _without_removed(shoot_switches(solution, exact, arcs, fallback=optimum), optimum)
    if answer is None or answer.success:
        return optimum, answer, exact
    mesh = shoot_switches(solution, settled)
    if mesh is None:
        return optimum, answer, exact
    kept, words, shot = (
        (mesh, f"{mesh.message} (the timing at the mesh's maximum; at the exact maximum: {answer.message})", settled)
        if mesh.success
        else (answer, f"{answer.message}; the timing at the mesh's maximum: {mesh.message}", exact)
    )
    note = (
        f"this shot solves {settled.description}, the mesh's timing: the shooting of {exact.description} did not "
        f"converge ({answer.message})"
        if kept is mesh
        else ""
    )
    both = replace(
        kept,
        simulations=answer.simulations + mesh.simulations,
        seconds=answer.seconds + mesh.seconds,
        message=words,
        note=note,
    )
    return optimum, both, shot


def _from_shot(
    settled: OcpProblem,
    solution: Solution,
    shots: Shots,
    options: CollocationOptions,
    posed: OcpProblem,
    untimed: Solution,
) -> tuple[OcpProblem, Solution]:
    """The problem and solution to refine (docs/decisions.md#refine-from-shot). When the mesh's optimum of the
    problem as posed (``untimed``) is better than the exact model's (the shots' first), part of it is the mesh's:
    the problem the answer's exact shot solved is then solved on ``solution``'s mesh size from that shot
    (:func:`ocp.exact_start.solve_from_shot`). Otherwise, when the shot did not converge, or (with a warning) when
    that solve fails: the settled ones."""
    optimum, answer, shot_problem = shots
    if optimum is None or answer is None or not answer.success or not optimum.success:
        return settled, solution
    if not posed.objective.better(untimed.objective, optimum.objective):
        return settled, solution
    try:
        started = solve_from_shot(shot_problem, replace(options, n_intervals=solution.n_intervals), answer)
    except SolveFailed as exc:
        note = (
            f"the solve from the exact shot's bang-bang input failed ({exc.status} after {exc.iterations} "
            "iterations): the mesh's own answer is refined"
        )
        return settled, after_failure(
            solution, exc, "solve", solution.n_intervals, "the solve from the exact shot", note
        )
    note = FROM_SHOT_NOTE + (
        f"the mesh's optimum ({untimed.objective:.1f}) is better than the exact model's ({optimum.objective:.1f}, "
        f"{posed.objective.describe()}), so {shot_problem.description} was solved from the exact bang-bang input, "
        f"in {started.iterations} iterations (the mesh's own answer: t_f = {solution.t_final:.4f} s)"
    )
    return shot_problem, after(solution, started, note)


def _without_removed(answer: ExactSwitching | None, optimum: ExactSwitching) -> ExactSwitching | None:
    """The answer shot on the optimum's arcs, labelled with the mesh's switch times and the arcs the optimum went
    without (the shooting took the optimum's as the mesh's)."""
    if answer is None or not optimum.removed:
        return answer
    return replace(answer, mesh_switches=optimum.mesh_switches, removed=optimum.removed)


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
