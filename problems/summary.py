"""The JSON-ready summary of a solve and its replay (shared by the CLI, comparisons and benchmarks)."""

from __future__ import annotations

from typing import Any

from ocp.replay import ReplayReport
from ocp.solution import Solution


def solution_summary(solution: Solution, report: ReplayReport | None) -> dict[str, Any]:
    """Problem, mesh, IPOPT's record, the optimum's peak tendon force and the replay's deviations."""
    peak, t_peak = solution.peak("Ft")
    out: dict[str, Any] = {
        "problem": solution.problem.name,
        "model": solution.model.name,
        "scheme": solution.options.scheme,
        "degree": solution.options.degree if solution.options.scheme == "lgr" else None,
        "nodes": solution.n_intervals,
        "mesh_grading": solution.options.mesh_grading,
        "mesh": "adapted"
        if solution.options.mesh is not None
        else ("uniform" if solution.options.mesh_grading == 1.0 else "graded"),
        "shortest_interval_s": float(min(solution.options.mesh_fractions()) * solution.t_final),
        "longest_interval_s": float(max(solution.options.mesh_fractions()) * solution.t_final),
        "hessian": solution.options.hessian,
        **solution.record(),  # IPOPT's record: status, iterations, objective, seconds, violation, back-off, ...
        "objective_description": solution.problem.objective.describe(),
        "peak_tendon_force": peak,
        "t_peak_tendon_force": t_peak,
        "params_changed": solution.problem.params.changes(),
        "smoothing": solution.problem.model.smooth_note,
    }
    if report is not None:
        out["replay"] = report.summary()
    return out
