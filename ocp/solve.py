"""One entry point: ``solve(problem, options, guess) -> Solution``; a non-optimal IPOPT return raises ``SolveFailed``.

:func:`solve` runs :func:`solve_by_continuation` (fine meshes from a coarse one) over :func:`solve_on_mesh` (one
IPOPT solve on one mesh), then the hyperextension guard (:mod:`ocp.backoff`) with :func:`warm_resolve`. Each
IPOPT solve becomes a :class:`~ocp.solution.Stage` of the returned solution.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from .backoff import guard_hyperextension
from .collocation import input_bounds, transcribe
from .guess import REACH_TOL, GuessSpec, SimulatedGuess, UnreachableByBurst, WarmStart, as_guess
from .hessian import hessian_options
from .jacobian import nlp_functions
from .mesh import MeshLayout, adapted_mesh
from .options import CollocationOptions
from .problem import OcpProblem
from .reach import Unreachable, exact_approach, reachability_problem
from .replay import replay
from .solution import Solution, SolveFailed, Stage, after

SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}

STAGE_ROLES = {
    "solve": "solve",
    "coarse": "coarse mesh of the continuation",
    "fine": "fine mesh, warm-started from the coarse one",
    "direct": "fine mesh solved directly from the guess",
    "guard": "guard re-solve with phi >= 0 backed off",
    "tighten": "re-solve with the bounds the motion starts on tightened",
    "refine": "refinement re-solve, warm-started from the previous mesh",
}
"""Each :class:`~ocp.solution.Stage` role in words (the labels of IPOPT's logs and of the CLI's stage lines)."""


def stage_label(role: str, n_intervals: int) -> str:
    """A stage in words: ``guard re-solve with phi >= 0 backed off, N=100``."""
    return f"{STAGE_ROLES.get(role, role)}, N={n_intervals}"


_NUMBER = r"(?:np\.float64\()?(-?[0-9.eE+-]+)\)?"
_KEY = r"(?:'(\w+)': )?"
"""A control's input name when it is a mapping's value (``{'n': ..., 'n_h': ...}``)."""
_BURST = re.compile(rf"{_KEY}Burst\(t_on={_NUMBER}, t_off={_NUMBER}, level={_NUMBER}\)")
_ARRAY = r"array\(\[([^\]]*)\]\)"
_PIECEWISE = re.compile(rf"{_KEY}PiecewiseConstant\(t={_ARRAY}, values={_ARRAY}\)")


def _g(text: str) -> str:
    return f"{float(text):g}"


def _burst(match: re.Match[str]) -> str:
    name, t_on, t_off, level = match.groups()
    return f"burst {name or 'n'} = {_g(level)} on [{_g(t_on)}, {_g(t_off)}] s"


def _piecewise(match: re.Match[str]) -> str:
    name = match.group(1) or "n"
    t = [float(v) for v in match.group(2).replace(",", " ").split()]
    v = [float(x) for x in match.group(3).replace(",", " ").split()]
    if len(t) != len(v) + 1:
        return " ".join(match.group(0).split())
    parts = [f"{value:.3g} on [{a:g}, {b:g}) s" for a, b, value in zip(t[:-1], t[1:], v, strict=True)]
    return f"{name} = " + ", ".join(parts)


def plain_guess(text: str) -> str:
    """A guess' description (``Stage.started_from``, ``Solution.guess``) without Python reprs, for logs and
    reports: ``simulation: Burst(t_on=0.0, t_off=0.2, level=1.0)`` reads ``simulation: burst n = 1 on [0, 0.2] s``,
    a ``PiecewiseConstant`` lists its levels and intervals."""
    text = " ".join(str(text).split())
    text = re.sub(r", '(\w+)': ", r"; '\1': ", text)  # a mapping's inputs read as a list: n = ...; n_h = ...
    text = _BURST.sub(_burst, text)
    text = _PIECEWISE.sub(_piecewise, text)
    text = re.sub(r"\{(.*)\}", r"\1", text)
    text = re.sub(r"'(\w+)': ", r"\1: ", text)
    return re.sub(r"np\.float64\(([^)]*)\)", r"\1", text)


def stage_header(role: str, n_intervals: int, started_from: str) -> str:
    """The line printed before IPOPT's log of one stage (``print_level > 0``), so each of the several logs of
    one solve says which stage it is: ``--- IPOPT: guard re-solve with phi >= 0 backed off, N=100 ---``."""
    start = f", from {plain_guess(started_from)}" if started_from and role in ("solve", "coarse", "direct") else ""
    return f"--- IPOPT: {stage_label(role, n_intervals)}{start} ---"


HINTS = {
    "Infeasible_Problem_Detected": (
        "the target may be unreachable: check terminal conditions, bounds and the final-time upper bound"
    ),
    "Maximum_Iterations_Exceeded": "raise max_iter, start from a warm start, or use a coarser mesh first",
    "Restoration_Failed": "the iterate got stuck; try another guess (warm start or a different mesh)",
    "Maximum_CpuTime_Exceeded": "raise the time limit",
    "Error_In_Step_Computation": "the KKT system is singular; try hessian='limited-memory' or another mesh",
    "Invalid_Number_Detected": "the model produced NaN/Inf; check parameters and bounds",
    "Invalid_Option": (
        "an IPOPT option is not available in this IPOPT build (IpoptSettings.linear_solver or extra: CasADi's own "
        "IPOPT has mumps, and the HSL solvers only with the HSL library installed)"
    ),
}

BEFORE_ITERATING = frozenset({"Invalid_Option", "Invalid_Problem_Definition", "Not_Enough_Degrees_Of_Freedom"})
"""IPOPT statuses returned before its first iteration. Its iteration counter then holds no count (measured: 89 and
-1660697264 on two solves asking for an HSL linear solver that is not installed), so the solve reports 0."""


def _violation(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    if values.size == 0:
        return 0.0
    over = np.maximum(values - hi, 0.0)
    under = np.maximum(lo - values, 0.0)
    return float(np.max(np.maximum(over, under)))


WARM_IPOPT = (("mu_init", 1e-5), ("bound_push", 1e-5), ("bound_frac", 1e-5), ("bound_mult_init_method", "mu-based"))
"""IPOPT settings of a solve warm-started from a converged neighbour's primal point (the continuation's fine stage;
the guard's re-solve of a solution without multipliers, else :data:`WARM_DUAL_IPOPT`): start near its central path,
each bound multiplier at ``mu_init/slack`` (under ``mu_strategy = adaptive``, ``mu_init`` acts only through
``bound_mult_init_method = mu-based``). Cold solves keep IPOPT's defaults (see docs/decisions.md#warm-start-ipopt)."""


WARM_INPUT_SCALING = 1.0
"""``MeshLayout.input_scaling`` of the continuation's fine stage (kept in its solution's mesh, so the guard
re-solves it with the same variables): scaled by ``T/(N·h_k)``, the inputs of the shortest intervals move as
far per L-BFGS step as the others instead of creeping. Cold solves keep unscaled inputs (see
docs/decisions.md#fine-stage-input-scaling)."""


def solve(problem: OcpProblem, options: CollocationOptions | None = None, guess: Any = None) -> Solution:
    """Transcribe ``problem`` by direct collocation and solve it with IPOPT.

    ``guess``: a :class:`~ocp.guess.GuessSpec` or a shorthand of :func:`~ocp.guess.as_guess` (default: a forward
    simulation). Raises :class:`SolveFailed` with IPOPT's status and a hint when IPOPT does not return an optimal
    point; the last iterate is attached as ``error.iterate``.

    Fine meshes are solved by continuation (:func:`solve_by_continuation`); a problem whose motion starts on one of
    its path bounds, first with that bound loosened (:func:`_solve_loosened_first`). Unless
    ``options.guard_hyperextension`` is off, the control is then replayed on the exact model and, if that replay goes
    past full extension, re-solved with ``φ ≥ 0`` backed off (:mod:`ocp.backoff`). The reported iterations and IPOPT
    seconds are those of every stage run, failed ones included.

    IPOPT's log: by default (``IpoptSettings.print_level = 5``) every stage prints IPOPT's iteration log on
    ``sys.stdout``, each after a header line naming its stage (:func:`stage_header`); to solve silently, pass
    ``CollocationOptions(ipopt=IpoptSettings(print_level=0))``. Nothing else is printed.
    """
    options = options or CollocationOptions()
    try:
        if problem.bounds_at_start():
            solution = _solve_loosened_first(problem, options, as_guess(guess))
        else:
            solution = solve_by_continuation(problem, options, as_guess(guess))
    except UnreachableByBurst as exc:
        solution = _solve_past_the_burst_search(problem, options, exc)
    if options.guard_hyperextension:
        solution = guard_hyperextension(solution, warm_resolve)
    return solution


START_LOOSEN = 1e-2
"""How far, in its state's scale, a solve first loosens a path bound the motion starts on: IPOPT's ``bound_push``
(1e-2 of the scaled variable) moves the starting point that far inside its bounds, at the first points off the
dynamics, from where the solve wandered (docs/decisions.md#start-on-bound)."""

LOOSENED = f"the bounds the motion starts on loosened by {START_LOOSEN:g} of their scale"
"""The note of the loosened solve's stages."""

LOOSE_MAX_ITER = 500
"""Most IPOPT iterations of the loosened solve: from the default starts it took 15-138; from a guess that waits at
rest on the bound it wandered, infeasible, for 3000 (docs/decisions.md#start-on-bound), and the problem is then
solved as posed."""


def _solve_loosened_first(problem: OcpProblem, options: CollocationOptions, guess: GuessSpec) -> Solution:
    """``problem``, whose initial state lies on one of its path bounds (``OcpProblem.bounds_at_start``): solved
    first with those bounds loosened by :data:`START_LOOSEN`, then on that mesh warm from its optimum (primal-dual)
    with them held at :data:`~ocp.problem.BOUND_SLACK`. Should either fail (the first within
    :data:`LOOSE_MAX_ITER` iterations), ``problem`` is solved as posed (the failed stages counted)."""
    loose = replace(
        problem,
        bounds=problem.held_bounds(START_LOOSEN),
        description=f"{problem.description} (the bounds the motion starts on loosened)".strip(),
    )
    spent: list[Stage] = []
    try:
        capped = replace(options, ipopt=replace(options.ipopt, max_iter=min(options.ipopt.max_iter, LOOSE_MAX_ITER)))
        first = solve_by_continuation(loose, capped, guess)
        first = replace(first, options=options, stages=tuple(replace(st, note=LOOSENED) for st in first.stages))
        spent = list(first.stages)
        tight = warm_resolve(problem, first, role="tighten")
    except SolveFailed as exc:
        what = "the tightened re-solve" if spent else f"the solve with {LOOSENED}"
        spent.append(Stage.failed("tighten" if spent else "solve", options.n_intervals, exc, note=what))
        posed = solve_by_continuation(problem, options, guess)
        failed = sum(st.iterations for st in spent), sum(st.solve_seconds for st in spent)
        return replace(
            posed,
            iterations=posed.iterations + failed[0],
            wall_time_s=posed.wall_time_s + failed[1],
            stages=tuple(replace(st, kept=False) for st in spent) + posed.stages,
            notes=(*posed.notes, f"{what} failed ({exc.status}): solved as posed"),
        )
    return replace(after(first, tight), options=first.options, guess=first.guess)


def _solve_past_the_burst_search(problem: OcpProblem, options: CollocationOptions, exc: UnreachableByBurst) -> Solution:
    """No burst reaches the target: solve the reachability problem (:mod:`ocp.reach`) from the closest burst, then
    the problem itself from its optimum if that reaches the target on the exact model, or else from the closest
    exact approach (:func:`~ocp.reach.exact_approach`, also asked when the reachability problem does not converge)
    if that does; otherwise raise :class:`~ocp.reach.Unreachable` with that approach."""
    reach = reachability_problem(problem)
    name = problem.model.limit_state
    unit = problem.model.unit(name)
    target = float(problem.terminal[name])
    horizon = reach.final_time.upper
    asked = f"the reachability problem (min {name}(T) over every excitation in [0, 1] and T up to {horizon:g} s"
    try:
        closest: Solution | None = solve(reach, options, SimulatedGuess(exc.control))
    except SolveFailed as failed:
        closest, record = None, failed
        ended = f"{asked}) did not converge: {failed.status}"
        best = math.nan
    else:
        record = closest
        best = replay(closest).min_phi
        if best <= target + REACH_TOL:
            solution = solve_by_continuation(problem, options, WarmStart(closest))
            found = f"started from the reachability optimum, which does (phi = {best:.2e} rad)"
            return replace(
                solution, notes=(*solution.notes, f"no burst reached the target ({exc.closest:.5f} rad): {found}")
            )
        ended = (
            f"{asked}, a local optimum) ended {closest.status} at {name}(T) = {closest.objective:.2e} {unit} on the "
            f"smoothed model and {best:.5f} {unit} on the exact model's replay"
        )
    approach = exact_approach(reach, closest, exc.control, best)
    if approach.phi > target + REACH_TOL or approach.control is None:
        iterate = (
            record.iterate
            if closest is None
            else {"X": closest.x_points, "U": closest.u, "T": closest.t_final, "objective": closest.objective}
        )
        raise Unreachable(
            f"unreachable as far as the solver can tell: the closest any input found gets on the exact model is "
            f"{name} = {approach.phi:.5f} {unit} ({approach.how}); {ended}; the closest full-excitation burst of up "
            f"to 0.6 s gets to {approach.burst:.5f} {unit} on the exact model ({exc.closest:.5f} {unit} on the "
            f"smoothed one); the target is {name} = {target:g} {unit}",
            record.iterations,
            iterate,
            record.wall_time_s,
            approach.phi,
        )
    solution = solve_by_continuation(problem, options, SimulatedGuess(approach.control))
    found = f"started from {approach.how}, which does on the exact model (phi = {approach.phi:.2e} rad)"
    return replace(solution, notes=(*solution.notes, f"no burst reached the target ({exc.closest:.5f} rad): {found}"))


RESOLVE_ACCEPTABLE_ITER = 3
"""The guard's re-solve stops after 3 acceptable iterations in a row, not ``CollocationOptions.acceptable_iter``'s
10: it starts at a converged neighbour (see docs/decisions.md#resolve-acceptable-iter)."""

WARM_DUAL_IPOPT = (
    ("warm_start_init_point", "yes"),
    ("warm_start_bound_push", 1e-9),
    ("warm_start_bound_frac", 1e-9),
    ("warm_start_slack_bound_push", 1e-9),
    ("warm_start_slack_bound_frac", 1e-9),
    ("warm_start_mult_bound_push", 1e-9),
)
"""IPOPT settings of the guard's re-solve when the solution it guards carries its multipliers: a primal-dual warm
start (IPOPT's ``lam_x``/``lam_g`` carried over, the point pushed at most 1e-9 into its bounds). The re-solved
problem differs by a back-off of ~1e-5 rad, so the old multipliers are nearly the new ones and IPOPT need not
rebuild them; a solution read from a file has none and gets :data:`WARM_IPOPT` (see
docs/decisions.md#guard-primal-dual)."""


def warm_resolve(problem: OcpProblem, previous: Solution, role: str = "guard") -> Solution:
    """``problem`` on ``previous``' mesh and input variables, warm-started from it (the guard's re-solve; a
    ``tighten`` stage's): primal-dual with :data:`WARM_DUAL_IPOPT` when ``previous`` carries its multipliers, primal
    only with :data:`WARM_IPOPT`."""
    warm = WARM_IPOPT if previous.multipliers is None else WARM_DUAL_IPOPT
    ipopt = previous.options.ipopt
    options = replace(
        previous.options,
        continuation=False,
        ipopt=replace(
            ipopt, acceptable_iter=min(RESOLVE_ACCEPTABLE_ITER, ipopt.acceptable_iter), extra=warm + ipopt.extra
        ),
    )
    return solve_on_mesh(problem, options, WarmStart(previous), previous.mesh, previous.multipliers, role=role)


SolveOnMesh = Callable[..., Solution]
"""The signature of :func:`solve_on_mesh` (what :func:`solve_by_continuation` calls for each stage)."""

CONTINUATION_TOLERANCE = 5e-3
"""Relative loss of the fine stage against the coarse one above which the fine mesh is also solved directly."""


def solve_by_continuation(
    problem: OcpProblem, options: CollocationOptions, guess: GuessSpec, solve_once: SolveOnMesh | None = None
) -> Solution:
    """The solve without the guard: by continuation on fine meshes (``CollocationOptions.continuation``), directly
    otherwise. ``solve_once`` solves one stage (default :func:`solve_on_mesh`).

    A coarse solve, then the fine one warm-started from it. If the coarse stage fails, the fine mesh is solved
    directly from the guess; if the fine stage fails or ends more than :data:`CONTINUATION_TOLERANCE` worse than
    the coarse one (a warm start that wandered off, seen on the complete model), the fine mesh is also solved
    directly and the better optimum kept.
    """
    solve_once = solve_once or solve_on_mesh
    coarse_n = options.coarse_intervals()
    direct_options = replace(options, continuation=False)
    if coarse_n is None or not guess.continues:
        return replace(solve_once(problem, direct_options, guess), options=options)
    started = time.perf_counter()
    stages: list[Stage] = []
    wall = [0.0]

    def attempt(role: str, opts: CollocationOptions, start: GuessSpec, **kw: Any) -> Solution | None:
        try:
            sol = solve_once(problem, opts, start, role=role, **kw)
        except SolveFailed as exc:
            stages.append(Stage.failed(role, opts.n_intervals, exc))
            wall[0] += exc.wall_time_s
            if role == "direct":
                raise  # nothing left to fall back on
            return None
        stages.extend(sol.stages)
        wall[0] += sol.wall_time_s
        return sol

    def finish(best: Solution) -> Solution:
        total = time.perf_counter() - started
        kept = best.stages[-1]
        return replace(
            best,
            options=options,
            iterations=sum(st.iterations for st in stages),
            wall_time_s=wall[0],
            build_time_s=total - wall[0],
            guess=stages[0].started_from or best.guess,
            stages=tuple(replace(st, kept=st is kept) for st in stages),
        )

    coarse = attempt("coarse", replace(direct_options, n_intervals=coarse_n), guess)
    if coarse is None:
        return finish(_direct(attempt, direct_options, guess))
    fine_options = replace(direct_options, ipopt=replace(options.ipopt, extra=WARM_IPOPT + options.ipopt.extra))
    fine = attempt("fine", fine_options, WarmStart(coarse), input_scaling=WARM_INPUT_SCALING)
    if fine is None:
        return finish(_direct(attempt, direct_options, guess))
    if _loss(fine, coarse) <= CONTINUATION_TOLERANCE:
        return finish(fine)
    # the warm-started stage wandered off into a worse optimum than the coarse mesh's: solve directly too
    try:
        direct = attempt("direct", direct_options, guess)
    except SolveFailed:
        return finish(fine)
    return finish(direct if direct is not None and _loss(direct, fine) < 0 else fine)


def _direct(attempt: Callable[..., Solution | None], options: CollocationOptions, guess: GuessSpec) -> Solution:
    """The fine mesh solved directly from the guess after a failed stage (raises if that fails too)."""
    sol = attempt("direct", options, guess)
    assert sol is not None  # attempt raises for the direct role
    return sol


def _loss(solution: Solution, reference: Solution) -> float:
    """How much worse ``solution``'s objective is than ``reference``'s, relative (negative: better)."""
    sign = -1.0 if solution.problem.objective.maximize else 1.0
    return sign * (solution.objective - reference.objective) / max(abs(reference.objective), 1e-12)


NLPSOL_OPTIONS = {"print_time": False, "error_on_fail": False, "no_nlp_grad": True}
"""CasADi's own options of every solver. ``no_nlp_grad`` skips building the Lagrangian-gradient function CasADi
uses only to recompute multipliers after the solve, a large share of the build; IPOPT's own ``lam_x``/``lam_g`` are
returned unchanged (kept as ``Solution.multipliers`` for the guard's primal-dual re-solve; see
docs/decisions.md#no-nlp-grad)."""


def mesh_layout(
    problem: OcpProblem, options: CollocationOptions, guess: GuessSpec, input_scaling: float = 0.0
) -> tuple[MeshLayout, Any]:
    """The mesh a solve uses and the guess' simulation behind it: adapted to the guess' trajectory when the mesh
    kind adapts and the guess has one (:mod:`ocp.mesh`), else the kind's own fractions."""
    run = guess.run(problem) if options.mesh.adapts else None
    if run is None:
        fractions = tuple(options.mesh.fractions(options.n_intervals))
    else:
        fractions = adapted_mesh(problem, run.trajectory, run.control, run.T, options.n_intervals)
    return MeshLayout(fractions, input_scaling), run


def solve_on_mesh(
    problem: OcpProblem,
    options: CollocationOptions,
    guess: GuessSpec,
    layout: MeshLayout | None = None,
    multipliers: tuple[np.ndarray, np.ndarray] | None = None,
    *,
    input_scaling: float = 0.0,
    role: str = "solve",
) -> Solution:
    """One IPOPT solve on one mesh (``layout``, or :func:`mesh_layout`'s with ``input_scaling``; a given layout
    carries its own); ``multipliers`` (``lam_x``, ``lam_g`` of an NLP of the same layout) start its duals, with
    ``options`` carrying :data:`WARM_DUAL_IPOPT`."""
    started = time.perf_counter()
    run = None
    if layout is None:
        layout, run = mesh_layout(problem, options, guess, input_scaling)
    elif input_scaling not in (0.0, layout.input_scaling):
        raise ValueError(
            f"input_scaling={input_scaling!r} with a layout of input_scaling {layout.input_scaling!r}: a given "
            "layout carries its own (MeshLayout.input_scaling)"
        )
    trans = transcribe(problem, options, layout)
    g0 = guess.make(trans, run)
    w0 = trans.pack(g0.X, g0.U, g0.T)
    # the oracle comes expanded (when options.expand) and with its Jacobian, shared with any solve of the same NLP
    oracle, jacobian = nlp_functions(trans.nlp, options.expand)
    nlpsol_options = {**NLPSOL_OPTIONS, "ipopt": options.ipopt.options(), "expand": False, "jac_g": jacobian}
    solver = ca.nlpsol("knee_ocp", "ipopt", oracle, {**nlpsol_options, **hessian_options(trans, options.ipopt.hessian)})
    build = time.perf_counter() - started
    t0 = time.perf_counter()
    duals = {}
    if multipliers is not None:
        lam_x, lam_g = multipliers
        if lam_x.shape != (trans.lbx.size,) or lam_g.shape != (trans.lbg.size,):
            raise ValueError(
                f"multipliers of {lam_x.size} variables and {lam_g.size} constraints cannot start an NLP of "
                f"{trans.lbx.size} variables and {trans.lbg.size} constraints"
            )
        duals = {"lam_x0": lam_x, "lam_g0": lam_g}
    if options.ipopt.print_level > 0:  # IPOPT's log follows on stdout: say which stage it belongs to
        print(stage_header(role, options.n_intervals, g0.source), flush=True)
    res = solver(x0=w0, lbx=trans.lbx, ubx=trans.ubx, lbg=trans.lbg, ubg=trans.ubg, **duals)
    wall = time.perf_counter() - t0
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    iterations = 0 if status in BEFORE_ITERATING else int(stats.get("iter_count", -1))
    w = np.asarray(res["x"]).ravel()
    g = np.asarray(res["g"]).ravel()
    violation = max(_violation(g, trans.lbg, trans.ubg), _violation(w, trans.lbx, trans.ubx))
    X, U, T = trans.unpack(w)
    f = float(res["f"])
    if status not in SUCCESS or not bool(stats.get("success", False)):
        hint = HINTS.get(status, "see IPOPT's log")
        raise SolveFailed(
            f"{problem.name} on the {problem.model.name} model did not converge: IPOPT status {status} after "
            f"{iterations} iterations (constraint violation {violation:.2e}); {hint}",
            status,
            iterations,
            {"X": X, "U": U, "T": T, "objective": f, "max_constraint_violation": violation},
            wall,
        )
    objective = float(trans.objective_value(w))
    lo, hi = (v[:, None] for v in input_bounds(problem))
    stage = Stage(role, options.n_intervals, status, iterations, wall, objective, g0.source, kept=True)
    sol = Solution(
        problem=problem,
        options=options,
        mesh=layout,
        t_points=trans.point_times(T),
        x_points=X,
        u=np.clip(U, lo, hi),
        t_final=T,
        status=status,
        success=True,
        iterations=iterations,
        objective=objective,
        wall_time_s=wall,
        build_time_s=build,
        max_constraint_violation=violation,
        guess=g0.source,
        stages=(stage,),
        ipopt_objective=f,
        multipliers=(np.asarray(res["lam_x"]).ravel(), np.asarray(res["lam_g"]).ravel()),
    )
    return replace(sol, min_phi=_min_limit_state(sol))


def _min_limit_state(sol: Solution) -> float:
    """The smallest value of the model's ``limit_state`` (the knee's ``φ``) on the dense grid, NaN without one."""
    name = sol.model.limit_state
    return float("nan") if name is None else float(sol.output(name, sol.dense_times()).min())
