"""Studies over solves: the same problem on every model, mesh convergence, and one solve as a table row.

Every row carries IPOPT's status; a failed solve is a row with ``success = False`` and no values, never a
number.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from dynamics import MODELS, Burst, KneeParameters, PiecewiseConstant, get_model
from ocp import CollocationOptions, OcpProblem, Solution, SolveFailed, replay
from ocp.multistart import solve_multistart

from .max_force import guess_controls, max_tendon_force
from .min_time import min_time_extension

PROBLEMS = ("min-time", "max-force")


@dataclass(frozen=True)
class StudySpec:
    """Which problem, and how to solve it: enough to rebuild the problem in another process."""

    problem: str = "min-time"
    variant: str = "peak"
    t_final: float | None = None
    nodes: int = 100
    scheme: str = "lgr"
    degree: int = 3
    hessian: str = "limited-memory"
    starts: int = 1
    seed: int = 0
    changes: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.problem not in PROBLEMS:
            raise ValueError(f"problem must be one of {', '.join(PROBLEMS)}, got {self.problem!r}")
        if self.starts < 1:
            raise ValueError(f"starts must be >= 1, got {self.starts}")

    def build(self, model: str, params: KneeParameters) -> OcpProblem:
        if self.problem == "min-time":
            return min_time_extension(model, params)
        return max_tendon_force(model, params, variant=self.variant, t_final=self.t_final)

    def options(self) -> CollocationOptions:
        grading = 10.0 if self.problem == "max-force" and self.variant != "impulse" else 1.0
        return CollocationOptions(
            n_intervals=self.nodes,
            scheme=self.scheme,
            degree=self.degree,
            hessian=self.hessian,
            print_level=0,
            mesh_grading=grading,
        )

    def guesses(self, problem: OcpProblem) -> list[Any]:
        """The default guess first, then (for ``starts > 1``) alternatives: bursts, linear, random."""
        first: list[Any]
        if self.problem == "max-force":
            first = list(guess_controls(self.variant))
        else:
            first = ["simulation"]
        if self.starts <= len(first):
            return first[: max(self.starts, 1 if self.problem == "min-time" else len(first))]
        rng = np.random.default_rng(self.seed)
        extra: list[Any] = []
        lengths = [0.15, 0.3, 0.1, 0.25, 0.2]
        while len(first) + len(extra) < self.starts:
            i = len(extra)
            if i < len(lengths):
                extra.append(Burst(0.0, lengths[i]))
            elif i == len(lengths):
                extra.append("linear")
            else:
                t = np.linspace(0.0, problem.time_guess(), 11)
                extra.append(PiecewiseConstant(t, rng.uniform(0.0, 1.0, 10)))
        return first + extra


def solve_spec(
    spec: StudySpec, model: str, params: KneeParameters, warm: Solution | None = None
) -> tuple[Solution, dict[str, Any]]:
    """Solve one problem from the spec's guesses and, if given, the warm start ``warm`` (tried first).

    The warm start alone is not enough: on the complete model a neighbour's optimum can lead IPOPT into a
    worse local optimum (measured in a muscle-mass sweep: T = 0.27358 s warm against 0.27085 s cold at
    Mm = 0.95 kg), so the cold guesses are always tried too and the best optimum is kept. Returns the best
    solution and a multi-start record. Raises :class:`SolveFailed` if no start converges.
    """
    problem = spec.build(model, params)
    options = spec.options()
    guesses = ([warm] if warm is not None else []) + spec.guesses(problem)
    result = solve_multistart(problem, options, guesses, maximize=spec.problem == "max-force")
    return result.best, result.summary()


def solution_row(model: str, sol: Solution | None, error: SolveFailed | None, seconds: float) -> dict[str, Any]:
    """One table row: model, states, status, T, peak Ft, objective, iterations, times, the guard's back-off of
    ``φ ≥ 0`` and the replay figures (``replay_final_angle`` is ``φ_replay(T)``, ``..._error`` its difference from
    the optimiser's ``φ(T)``)."""
    m = get_model(model)
    row: dict[str, Any] = {"model": m.name, "states": m.n_states}
    if sol is None:
        assert error is not None
        row.update(
            success=False,
            status=error.status,
            message=str(error),
            iterations=error.iterations,
            final_time=None,
            peak_tendon_force=None,
            objective=None,
            solve_seconds=None,
            wall_seconds=seconds,
            phi_backoff=None,
            replay_final_angle=None,
            replay_final_angle_error=None,
            replay_min_angle=None,
        )
        return row
    rep = replay(sol)
    row.update(
        success=True,
        status=sol.status,
        message="",
        iterations=sol.iterations,
        final_time=sol.t_final,
        peak_tendon_force=sol.peak("Ft")[0],
        objective=sol.objective,
        solve_seconds=sol.wall_time_s,
        wall_seconds=seconds,
        phi_backoff=sol.phi_backoff,
        replay_final_angle=rep.final_angle,
        replay_final_angle_error=rep.final_angle_error,
        replay_min_angle=rep.min_phi,
    )
    return row


def compare(spec: StudySpec, models: list[str] | None = None) -> tuple[list[dict[str, Any]], dict[str, Solution]]:
    """Solve ``spec`` on every model (default: all four); rows in model order and the solutions by model."""
    names = models or list(MODELS)
    params = KneeParameters().replace(**spec.changes) if spec.changes else KneeParameters()
    rows, sols = [], {}
    for name in names:
        started = time.perf_counter()
        try:
            sol, _ = solve_spec(spec, name, params)
            rows.append(solution_row(name, sol, None, time.perf_counter() - started))
            sols[name] = sol
        except SolveFailed as exc:
            rows.append(solution_row(name, None, exc, time.perf_counter() - started))
    return rows, sols


def convergence(
    spec: StudySpec, model: str, schemes: list[str], nodes: list[int], replay_tol: float = 1e-4
) -> dict[str, Any]:
    """Objective and replay error against the mesh for each scheme; observed order; smallest adequate mesh.

    The observed order between meshes ``N_i`` and ``N_{i+1}`` is ``log(e_i/e_{i+1})/log(N_{i+1}/N_i)`` with
    ``e_i = |objective_i − objective_finest|`` (the finest mesh stands in for the exact value).
    """
    params = KneeParameters().replace(**spec.changes) if spec.changes else KneeParameters()
    table: list[dict[str, Any]] = []
    summary: dict[str, Any] = {}
    for scheme in schemes:
        rows = []
        for N in sorted(nodes):
            s = replace(spec, scheme=scheme, nodes=N)
            started = time.perf_counter()
            try:
                sol, _ = solve_spec(s, model, params)
                row = solution_row(model, sol, None, time.perf_counter() - started)
            except SolveFailed as exc:
                row = solution_row(model, None, exc, time.perf_counter() - started)
            row.update(scheme=scheme, nodes=N)
            rows.append(row)
        ok = [r for r in rows if r["success"]]
        orders: list[float | None] = []
        if len(ok) >= 3:
            ref = ok[-1]["objective"]
            errs = [abs(r["objective"] - ref) for r in ok[:-1]]
            for i in range(len(errs) - 1):
                ratio = ok[i + 1]["nodes"] / ok[i]["nodes"]
                if errs[i] > 0 and errs[i + 1] > 0:
                    orders.append(math.log(errs[i] / errs[i + 1]) / math.log(ratio))
                else:
                    orders.append(None)
        adequate = [r["nodes"] for r in ok if abs(r["replay_final_angle_error"]) < replay_tol]
        summary[scheme] = {"observed_orders": orders, "smallest_mesh_meeting_replay_tol": min(adequate, default=None)}
        for r in rows:
            table.append(r)
    return {"model": model, "replay_tolerance": replay_tol, "rows": table, "schemes": summary}
