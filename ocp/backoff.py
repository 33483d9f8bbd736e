"""The hyperextension guard: back ``φ ≥ 0`` off until the control keeps it on the exact model.

The optimiser works on the smoothed model and a finite transcription; its control can therefore carry the exact
(unsmoothed) model a little past full extension even though ``φ ≥ 0`` holds at every collocation point (by
micro-radians on fine meshes, milliradians on coarse trapezoidal ones; see docs/decisions.md#guard).

After a solve, :func:`guard_hyperextension` replays the control (:func:`ocp.replay.replay`). If the replay's
smallest angle ``φ_min`` is negative, it re-solves on the same mesh, warm-started from the solution (primal and
dual: ``Solution.multipliers``, ``ocp.solve.WARM_DUAL_IPOPT``), with the constraint backed off by
``δ = 2·|φ_min|``: ``φ ≥ δ`` along the path and, where the problem fixes ``φ(T)`` below ``δ``, ``φ(T) = δ``.
The replay's error is near-linear in such a small shift, so the new replay lands about ``|φ_min|`` short of
extension instead of past it. It tries up to :data:`ATTEMPTS` times, adding ``2·|φ_min|`` each time. The
returned solution is the backed-off problem's (``Solution.problem`` and ``phi_backoff`` say so), with every
stage's iterations and seconds counted.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

from .problem import OcpProblem
from .replay import ReplayReport, replay
from .solution import Solution, SolveFailed, Stage

ATTEMPTS = 3
"""Re-solves the guard tries before it returns a solution whose replay still hyperextends (noted in ``guess``)."""

Resolve = Callable[[OcpProblem, Solution], Solution]
"""A solve of a problem on a solution's mesh, warm-started from it (``ocp.solve``'s, with its warm IPOPT settings)."""


def backed_off(problem: OcpProblem, delta: float) -> OcpProblem:
    """``problem`` with its model's limit state (the knee's ``φ``) held ``≥ δ`` along the path and a fixed final
    value raised to at least ``δ``."""
    if not delta > 0:
        raise ValueError(f"back-off delta must be > 0, got {delta!r}")
    name = problem.model.limit_state
    unit = problem.model.unit(name)
    lo, hi = problem.bounds.get(name, (None, None))
    if hi is not None and hi < delta:
        raise ValueError(f"cannot back {name} off by {delta:g} {unit}: its upper bound is {hi:g} {unit}")
    terminal = dict(problem.terminal)
    if name in terminal:
        terminal[name] = max(terminal[name], delta)
    return replace(
        problem,
        terminal=terminal,
        bounds={**problem.bounds, name: (max(lo if lo is not None else 0.0, delta), hi)},
        description=f"{problem.description} ({name} >= 0 backed off by {delta:.3g} {unit})".strip(),
    )


def guard_hyperextension(solution: Solution, resolve: Resolve) -> Solution:
    """Replay ``solution`` and back ``φ ≥ 0`` off while the replay hyperextends (see the module docstring).

    The result carries its replay (``replay_report``), the seconds the replays took (``guard_time_s``), one
    :class:`~ocp.solution.Stage` per re-solve and, in ``notes``, what the guard could not mend; its ``options``
    stay ``solution``'s. A model without a limit state is only replayed.
    """
    spent = [0.0]

    def timed_replay(sol: Solution) -> ReplayReport:
        t0 = time.perf_counter()
        try:
            return replay(sol)
        finally:
            spent[0] += time.perf_counter() - t0

    original = current = solution
    report = timed_replay(solution)
    iterations, wall, build = solution.iterations, solution.wall_time_s, solution.build_time_s
    stages, notes = list(solution.stages), list(solution.notes)
    delta = solution.phi_backoff
    name = solution.model.limit_state
    unit = solution.model.unit(name) if name is not None else ""
    for _ in range(ATTEMPTS if name is not None else 0):
        if not _hyperextends(report):
            break
        overshoot = -report.min_phi
        delta += 2.0 * overshoot
        try:
            problem = backed_off(original.problem, delta)
        except ValueError as exc:  # an upper bound on φ below δ: nothing to back off into
            notes.append(f"no back-off possible: {exc}")
            break
        why = f"replay went {overshoot:.2e} {unit} past {name} = 0: re-solved with {name} >= {delta:.2e} {unit}"
        try:
            resolved = resolve(problem, current)
        except SolveFailed as exc:
            iterations += exc.iterations
            wall += exc.wall_time_s
            stages.append(Stage.failed("guard", current.n_intervals, exc, note=why))
            notes.append(f"the re-solve with {name} >= {delta:.2e} {unit} failed: {exc.status}")
            break
        iterations += resolved.iterations
        wall += resolved.wall_time_s
        build += resolved.build_time_s
        stages = [replace(st, kept=False) for st in stages]
        stages.extend(replace(st, note=why) for st in resolved.stages)
        current = replace(resolved, options=original.options, phi_backoff=delta)
        report = timed_replay(current)
    if name is not None and _hyperextends(report):
        notes.append(f"the replay still goes {-report.min_phi:.2e} {unit} past {name} = 0")
    return replace(
        current,
        iterations=iterations,
        wall_time_s=wall,
        build_time_s=build,
        guess=original.guess,
        stages=tuple(stages),
        notes=tuple(notes),
        replay_report=report,
        guard_time_s=original.guard_time_s + spent[0],
    )


def _hyperextends(report: ReplayReport) -> bool:
    return report.success and report.min_phi < 0.0
