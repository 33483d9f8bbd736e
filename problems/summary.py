"""The one summary of a solution and its replay, and the study table row that is a flat view of it."""

from __future__ import annotations

from typing import Any

from dynamics import get_model
from ocp import OcpProblem, SolveFailed, replay
from ocp.replay import ReplayReport
from ocp.solution import Solution
from ocp.switching import shoot_switches

from .settings import effort_integral, effort_weight

COLUMN_UNITS = {
    "final_time": "s",
    "exact_final_time": "s",
    "peak_tendon_force": "N",
    "exact_peak_tendon_force": "N",
    "solve_seconds": "s",
    "wall_seconds": "s",
    "phi_backoff": "rad",
    "replay_final_angle": "rad",
    "replay_final_angle_error": "rad",
    "replay_min_angle": "rad",
    "nodes": "intervals",
}
"""The unit of each study-table column that has one (the printed tables show it in the header: ``final_time [s]``;
``objective``'s depends on the problem, :func:`objective_unit`)."""


def objective_unit(problem: str, variant: str = "") -> str:
    """The objective's unit: ``T`` [s] for min-time, ``Ft`` [N] for max-force peak/extension, [N*s] for impulse."""
    if problem == "min-time":
        return "s"
    return "N*s" if variant == "impulse" else "N"


def column_header(name: str, units: dict[str, str]) -> str:
    """A printed table's header cell: the column name and its unit, ``final_time [s]`` (unitless: the name)."""
    unit = units.get(name)
    return f"{name} [{unit}]" if unit and unit != "-" else name


REPLAY_COLUMNS = ("phi_backoff", "replay_final_angle", "replay_final_angle_error", "replay_min_angle")
"""The guard's back-off and the replay's figures, the last columns of every study table (see :func:`study_row`)."""


def solution_summary(solution: Solution, report: ReplayReport | None) -> dict[str, Any]:
    """Problem, mesh, IPOPT's record, the optimum's peak tendon force, the path bounds and terminal conditions
    imposed, the effort weight ``W`` and ``∫Σu² dt``, and the replay's deviations."""
    peak, t_peak = solution.peak("Ft")
    problem = solution.problem
    out: dict[str, Any] = {
        "problem": solution.problem.name,
        "model": solution.model.name,
        "scheme": solution.options.scheme.name,
        "degree": solution.options.scheme.describe().get("degree"),
        "nodes": solution.n_intervals,
        "mesh_grading": solution.options.mesh.describe().get("ratio", 1.0),
        "mesh": solution.options.mesh.kind,
        "shortest_interval_s": float(min(solution.mesh.fractions) * solution.t_final),
        "longest_interval_s": float(max(solution.mesh.fractions) * solution.t_final),
        "hessian": solution.options.ipopt.hessian,
        **solution.record(),  # IPOPT's record: status, iterations, objective, seconds, violation, back-off, ...
        "objective_description": solution.problem.objective.describe(),
        "peak_tendon_force": peak,
        "t_peak_tendon_force": t_peak,
        "params_changed": solution.problem.params.changes(),
        "smoothing": solution.problem.model.smooth_note,
        "terminal": dict(problem.terminal),
        "bounds": {name: list(bound) for name, bound in problem.bounds.items()},
        "effort": effort_weight(problem.objective, problem.model.input_names),
        "effort_integral": effort_integral(solution),
    }
    if report is not None:
        out["replay"] = report.summary()
    return out


def study_row(model: str, summary: dict[str, Any] | None, error: SolveFailed | None, seconds: float) -> dict[str, Any]:
    """One study table row: a flat view of a :func:`solution_summary` with its replay, or the failure ``error``.

    Model, states, status, T and peak Ft (each also on the exact model), objective, iterations, times, the guard's
    back-off of ``φ ≥ 0`` and the replay figures (``replay_final_angle`` is ``φ_replay(T)``, ``..._error`` its
    difference from the optimiser's ``φ(T)``); a failed solve has ``success = False`` and no values, never a number.
    """
    m = get_model(model)
    row: dict[str, Any] = {"model": m.name, "states": m.n_states}
    if summary is None:
        assert error is not None
        row.update(
            success=False,
            status=error.status,
            message=str(error),
            iterations=error.iterations,
            final_time=None,
            exact_final_time=None,
            peak_tendon_force=None,
            exact_peak_tendon_force=None,
            objective=None,
            solve_seconds=None,
            wall_seconds=seconds,
            phi_backoff=None,
            replay_final_angle=None,
            replay_final_angle_error=None,
            replay_min_angle=None,
        )
        return row
    rep = summary["replay"]
    row.update(
        success=True,
        status=summary["status"],
        message="",
        iterations=summary["iterations"],
        final_time=summary["final_time"],
        exact_final_time=_exact_final_time(summary),
        peak_tendon_force=summary["peak_tendon_force"],
        exact_peak_tendon_force=_exact_peak(summary),
        objective=summary["objective"],
        solve_seconds=summary["solve_seconds"],
        wall_seconds=seconds,
        phi_backoff=summary["phi_backoff"],
        replay_final_angle=rep["final_angle"],
        replay_final_angle_error=rep["final_angle_error"],
        replay_min_angle=rep["min_angle"],
    )
    return row


def _exact_final_time(summary: dict[str, Any]) -> float | None:
    """``T`` of the exact-model shooting of a bang-bang optimum (``summary["switching"]``), if it converged."""
    exact = summary.get("switching")
    return float(exact["t_final"]) if exact and exact["success"] else None


def _exact_peak(summary: dict[str, Any]) -> float | None:
    """The peak ``Ft`` [N] of the exact-model shooting's trajectory, if it converged and its objective reads ``Ft``
    (max-force): the study's peak force that does not depend on the mesh or the start (docs/decisions.md#study-peak)."""
    exact = summary.get("switching")
    peak = (exact.get("peaks") or {}).get("Ft") if exact and exact["success"] else None
    return float(peak) if peak is not None else None


def solution_row(
    model: str,
    solution: Solution | None,
    error: SolveFailed | None,
    seconds: float,
    problem: OcpProblem | None = None,
) -> dict[str, Any]:
    """:func:`study_row` of ``solution`` replayed on the exact model (or of the failure ``error``). Given the
    ``problem`` solved (before any back-off of the guard), a bang-bang optimum's switch times are also shot on
    the exact model (:mod:`ocp.switching`): ``exact_final_time``, the same whatever mesh or start found the
    optimum (docs/decisions.md#refinement). A problem without terminal conditions (the max-force maximum) is also
    shot without each interior arc of the mesh's switching, as ``solve`` shoots it (docs/decisions.md#arc-reduction).
    """
    if solution is None:
        return study_row(model, None, error, seconds)
    summary = solution_summary(solution, replay(solution))
    if problem is not None:
        exact = shoot_switches(solution, problem, reduce=not problem.terminal)
        if exact is not None:
            summary["switching"] = exact.describe()
    return study_row(model, summary, None, seconds)
