"""One entry point: ``solve(problem, options) -> Solution``; a non-optimal IPOPT return raises ``SolveFailed``."""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from dynamics import Control, SimulationFailed, simulate

from .backoff import guard_hyperextension
from .collocation import Transcription, transcribe
from .guess import Guess, GuessRun, guess_run, linear_guess, simulation_guess, warm_start_guess
from .mesh import adapted_mesh, shared_inputs
from .options import CollocationOptions
from .problem import MaximizeFinalOutput, MaximizeIntegral, MinimizeFinalTime, OcpProblem
from .solution import Solution, SolveFailed

SUCCESS = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}

HINTS = {
    "Infeasible_Problem_Detected": (
        "the target may be unreachable: check terminal conditions, bounds and the final-time upper bound"
    ),
    "Maximum_Iterations_Exceeded": "raise max_iter, start from a warm start, or use a coarser mesh first",
    "Restoration_Failed": "the iterate got stuck; try another guess (warm start or a different mesh)",
    "Maximum_CpuTime_Exceeded": "raise the time limit",
    "Error_In_Step_Computation": "the KKT system is singular; try hessian='limited-memory' or another mesh",
    "Invalid_Number_Detected": "the model produced NaN/Inf; check parameters and bounds",
}


def _violation(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    if values.size == 0:
        return 0.0
    over = np.maximum(values - hi, 0.0)
    under = np.maximum(lo - values, 0.0)
    return float(np.max(np.maximum(over, under)))


def _physical_objective(trans: Transcription, f: float) -> float:
    obj = trans.problem.objective
    if isinstance(obj, MinimizeFinalTime):
        return f * trans.objective_scale
    if isinstance(obj, MaximizeFinalOutput | MaximizeIntegral):
        return -f * trans.objective_scale
    raise TypeError(type(obj))


def initial_guess(trans: Transcription, guess: Any, run: GuessRun | None = None) -> Guess:
    if guess is None or guess == "simulation":
        return simulation_guess(trans, run=run)
    if guess == "linear":
        return linear_guess(trans)
    if isinstance(guess, Solution):
        return warm_start_guess(trans, guess)
    if isinstance(guess, Guess):
        return guess
    if isinstance(guess, Control):
        return simulation_guess(trans, guess, run=run)
    raise ValueError(f"guess must be 'simulation', 'linear', a Solution or a Guess, got {guess!r}")


def _simulated(guess: Any) -> bool:
    """Whether ``guess`` is made by forward simulation (the default burst or a given neural input)."""
    return guess is None or isinstance(guess, Control) or (isinstance(guess, str) and guess == "simulation")


def mesh_for(
    problem: OcpProblem, options: CollocationOptions, guess: Any
) -> tuple[CollocationOptions, GuessRun | None]:
    """The options with an adapted mesh (see ``CollocationOptions.adapt_mesh``) and the guess' simulation.

    The trajectory is the guess' forward simulation, or for a warm start the previous solution's control
    simulated on the smoothed model; a ``"linear"`` or explicit :class:`Guess` keeps the mesh as it is.
    """
    if not options.adapt_mesh or options.mesh is not None or options.mesh_grading != 1.0:
        return options, None
    run = None
    if _simulated(guess):
        run = guess_run(problem, None if guess is None or guess == "simulation" else guess)
        traj, control, T = run.trajectory, run.control, run.T
    elif isinstance(guess, Solution):
        control, T = guess.control_function(), guess.t_final
        try:
            x0 = problem.initial_state()
            traj = simulate(problem.model, problem.params, control, T, x0, smoothing=problem.smoothing)
        except SimulationFailed:
            return options, None
    else:
        return options, None
    fr = adapted_mesh(problem, traj, control, T, options.n_intervals)
    shared = None
    if options.min_input_interval > 0:
        shared = shared_inputs(np.asarray(fr), control, T, options.min_input_interval / options.n_intervals)
    return replace(options, mesh=fr, shared_inputs=shared), run


WARM_IPOPT = (("mu_init", 1e-5), ("bound_push", 1e-5), ("bound_frac", 1e-5), ("bound_mult_init_method", "mu-based"))
"""IPOPT settings of a solve warm-started from a converged neighbour's primal point (the continuation's fine stage;
the guard's re-solve of a solution without multipliers, else :data:`WARM_DUAL_IPOPT`): start near its central path,
each bound multiplier at ``mu_init/slack`` (under ``mu_strategy = adaptive``, ``mu_init`` acts only through
``bound_mult_init_method = mu-based``). Cold solves keep IPOPT's defaults (see docs/decisions.md#warm-start-ipopt)."""


WARM_INPUT_SCALING = 1.0
"""``CollocationOptions.input_scaling`` of the continuation's fine stage (kept in its solution's options, so the
guard re-solves it with the same variables): scaled by ``T/(N·h_k)``, the inputs of the shortest intervals move as
far per L-BFGS step as the others instead of creeping. Cold solves keep unscaled inputs (see
docs/decisions.md#fine-stage-input-scaling)."""


def solve(
    problem: OcpProblem,
    options: CollocationOptions | None = None,
    guess: Any = None,
) -> Solution:
    """Transcribe ``problem`` by direct collocation and solve it with IPOPT.

    ``guess``: ``None``/``"simulation"`` (default, a forward simulation), a neural input to simulate
    (a :class:`dynamics.Control`), ``"linear"``, or a previous :class:`Solution` (warm start). Raises
    :class:`SolveFailed` with IPOPT's status and a hint when IPOPT does not return an optimal point; the last
    iterate is attached as ``error.iterate``.

    Unless ``options.guard_hyperextension`` is off, the control is then replayed on the exact model and, if that
    replay goes past full extension, re-solved with ``φ ≥ 0`` backed off (:mod:`ocp.backoff`).

    Fine meshes are solved by continuation (``CollocationOptions.continuation``): a coarse solve, then the
    fine one warm-started from it. If the coarse stage fails, the fine mesh is solved directly from the guess; if
    the fine stage fails or ends more than 0.5 % worse than the coarse one (a warm start that wandered off, seen
    on the complete model), the fine mesh is also solved directly and the better optimum kept. The reported
    iterations and IPOPT seconds are those of every stage run, failed ones included.
    """
    options = options or CollocationOptions()
    solution = _solve_continued(problem, options, guess)
    if options.guard_hyperextension:
        solution = guard_hyperextension(solution, _warm_resolve)
    return solution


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


def _warm_resolve(problem: OcpProblem, previous: Solution) -> Solution:
    """``problem`` on ``previous``' mesh and input variables, warm-started from it (the guard's re-solve): primal-dual
    with :data:`WARM_DUAL_IPOPT` when ``previous`` carries its multipliers, primal only with :data:`WARM_IPOPT`."""
    warm = WARM_IPOPT if previous.multipliers is None else WARM_DUAL_IPOPT
    options = replace(
        previous.options,
        continuation=False,
        adapt_mesh=False,
        acceptable_iter=min(RESOLVE_ACCEPTABLE_ITER, previous.options.acceptable_iter),
        ipopt_extra=warm + tuple(previous.options.ipopt_extra),
    )
    return _solve_once(problem, options, previous, previous.multipliers)


def _solve_continued(problem: OcpProblem, options: CollocationOptions, guess: Any) -> Solution:
    """The solve without the guard: by continuation on fine meshes, directly otherwise."""
    coarse_n = options.coarse_intervals()
    if coarse_n is None or not _simulated(guess):
        return _solve_once(problem, options, guess)
    started = time.perf_counter()
    direct_options = replace(options, continuation=False)
    failed: list[SolveFailed] = []  # stages that did not converge: their iterations and seconds count too

    def finish(best: Solution, stages: list[Solution], note: str) -> Solution:
        total = time.perf_counter() - started
        solve_s = sum(st.wall_time_s for st in stages) + sum(e.wall_time_s for e in failed)
        iterations = sum(st.iterations for st in stages) + sum(e.iterations for e in failed)
        return replace(
            best,
            # the caller's options, on the mesh solved
            options=replace(
                options,
                mesh=best.options.mesh,
                shared_inputs=best.options.shared_inputs,
                input_scaling=best.options.input_scaling,
            ),
            iterations=iterations,
            wall_time_s=solve_s,
            build_time_s=total - solve_s,
            guess=note,
        )

    try:
        coarse = _solve_once(problem, replace(direct_options, n_intervals=coarse_n, mesh=None), guess)
    except SolveFailed as exc:
        failed.append(exc)
        direct = _solve_once(problem, direct_options, guess)
        note = f"{direct.guess} (continuation's coarse stage N={coarse_n} failed: {exc.status}, {exc.iterations} it)"
        return finish(direct, [direct], note)
    fine_options = replace(
        direct_options, input_scaling=WARM_INPUT_SCALING, ipopt_extra=WARM_IPOPT + tuple(options.ipopt_extra)
    )
    try:
        fine = _solve_once(problem, fine_options, coarse)
    except SolveFailed as exc:
        failed.append(exc)
        direct = _solve_once(problem, direct_options, guess)
        note = f"{direct.guess} (continuation's warm-started stage failed: {exc.status}, {exc.iterations} it)"
        return finish(direct, [coarse, direct], note)
    stages = [coarse, fine]
    note = (
        f"continuation: N={coarse_n} from {coarse.guess} ({coarse.iterations} it, {coarse.wall_time_s:.2f} s), "
        f"then N={options.n_intervals} ({fine.iterations} it, {fine.wall_time_s:.2f} s)"
    )
    best = fine
    if _loss(fine, coarse) > CONTINUATION_TOLERANCE:
        # the warm-started stage wandered off into a worse optimum than the coarse mesh's: solve directly too
        try:
            direct = _solve_once(problem, direct_options, guess)
        except SolveFailed as exc:
            failed.append(exc)
            note += f"; {_loss(fine, coarse):.1%} worse than the coarse stage, the direct solve failed ({exc.status})"
        else:
            stages.append(direct)
            note += (
                f"; {_loss(fine, coarse):.1%} worse than the coarse stage, so also solved directly "
                f"({direct.iterations} it, {direct.wall_time_s:.2f} s, objective {direct.objective:.6g}"
            )
            if _loss(direct, fine) < 0:
                best = direct
                note += ", kept)"
            else:
                note += ", not better)"
    return finish(best, stages, note)


CONTINUATION_TOLERANCE = 5e-3
"""Relative loss of the fine stage against the coarse one above which the fine mesh is also solved directly."""


def _loss(solution: Solution, reference: Solution) -> float:
    """How much worse ``solution``'s objective is than ``reference``'s, relative (negative: better)."""
    sign = 1.0 if isinstance(solution.problem.objective, MinimizeFinalTime) else -1.0
    return sign * (solution.objective - reference.objective) / max(abs(reference.objective), 1e-12)


NLPSOL_OPTIONS = {"print_time": False, "error_on_fail": False, "no_nlp_grad": True}
"""CasADi's own options of every solver. ``no_nlp_grad`` skips building the Lagrangian-gradient function CasADi
uses only to recompute multipliers after the solve, a large share of the build; IPOPT's own ``lam_x``/``lam_g`` are
returned unchanged (kept as ``Solution.multipliers`` for the guard's primal-dual re-solve; see
docs/decisions.md#no-nlp-grad)."""


def _solve_once(
    problem: OcpProblem,
    options: CollocationOptions,
    guess: Any,
    multipliers: tuple[np.ndarray, np.ndarray] | None = None,
) -> Solution:
    """One IPOPT solve on one mesh; ``multipliers`` (``lam_x``, ``lam_g`` of an NLP of the same layout) start its
    duals, with ``options`` carrying :data:`WARM_DUAL_IPOPT`."""
    started = time.perf_counter()
    options, run = mesh_for(problem, options, guess)
    trans = transcribe(problem, options)
    g0 = initial_guess(trans, guess, run)
    w0 = trans.pack(g0.X, g0.U, g0.T)
    solver = ca.nlpsol(
        "knee_ocp",
        "ipopt",
        trans.nlp,
        {**NLPSOL_OPTIONS, "ipopt": options.ipopt_options(), "expand": options.expand},
    )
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
    res = solver(x0=w0, lbx=trans.lbx, ubx=trans.ubx, lbg=trans.lbg, ubg=trans.ubg, **duals)
    wall = time.perf_counter() - t0
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    iterations = int(stats.get("iter_count", -1))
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
            {"X": X, "n": U, "T": T, "objective": f, "max_constraint_violation": violation},
            wall,
        )
    sol = Solution(
        problem=problem,
        options=options,
        tau=trans.scheme.tau,
        t_points=trans.point_times(T),
        x_points=X,
        n=np.clip(U, 0.0, 1.0),
        t_final=T,
        status=status,
        success=True,
        iterations=iterations,
        objective=_physical_objective(trans, f),
        wall_time_s=wall,
        build_time_s=build,
        max_constraint_violation=violation,
        guess=g0.source,
        ipopt_objective=f,
        multipliers=(np.asarray(res["lam_x"]).ravel(), np.asarray(res["lam_g"]).ravel()),
    )
    phi = sol.output("phi", sol.dense_times())
    object.__setattr__(sol, "min_phi", float(phi.min()))
    return sol
