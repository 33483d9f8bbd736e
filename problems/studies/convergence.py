"""The mesh convergence study: objective and replay error against the mesh for each scheme."""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

from ocp import SolveFailed

from ..summary import solution_row
from .spec import StudySpec, solve_spec


def objective_errors(rows: list[dict[str, Any]]) -> list[float]:
    """``e_i = |objective_i − objective_finest|`` of every converged row but the last (the finest mesh, which
    stands in for the exact value); what :func:`observed_orders` and the convergence figure use."""
    if not rows:
        return []
    ref = rows[-1]["objective"]
    return [abs(r["objective"] - ref) for r in rows[:-1]]


def observed_orders(rows: list[dict[str, Any]]) -> list[float | None]:
    """``log(e_i/e_{i+1})/log(N_{i+1}/N_i)`` with ``e_i`` of :func:`objective_errors` over converged rows;
    empty with fewer than three rows."""
    orders: list[float | None] = []
    if len(rows) < 3:
        return orders
    errs = objective_errors(rows)
    for i in range(len(errs) - 1):
        ratio = rows[i + 1]["nodes"] / rows[i]["nodes"]
        if errs[i] > 0 and errs[i + 1] > 0:
            orders.append(math.log(errs[i] / errs[i + 1]) / math.log(ratio))
        else:
            orders.append(None)
    return orders


def convergence(
    spec: StudySpec, model: str, schemes: list[str], nodes: list[int], replay_tol: float = 1e-4, workers: int = 1
) -> dict[str, Any]:
    """Rows per scheme and mesh, each scheme's observed orders and its smallest mesh whose replay misses ``φ(T)``
    by less than ``replay_tol`` rad (each solve's starts in ``workers`` processes)."""
    params = spec.params()
    table: list[dict[str, Any]] = []
    summary: dict[str, Any] = {}
    for scheme in schemes:
        rows = []
        for N in sorted(nodes):
            s = replace(spec, scheme=scheme, nodes=N)
            started = time.perf_counter()
            try:
                sol, _ = solve_spec(s, model, params, workers=workers)
                row = solution_row(model, sol, None, time.perf_counter() - started, s.build(model, params))
            except SolveFailed as exc:
                row = solution_row(model, None, exc, time.perf_counter() - started)
            row.update(scheme=scheme, nodes=N)
            rows.append(row)
        ok = [r for r in rows if r["success"]]
        adequate = [r["nodes"] for r in ok if abs(r["replay_final_angle_error"]) < replay_tol]
        summary[scheme] = {
            "observed_orders": observed_orders(ok),
            "smallest_mesh_meeting_replay_tol": min(adequate, default=None),
        }
        table.extend(rows)
    return {"model": model, "replay_tolerance": replay_tol, "rows": table, "schemes": summary}
