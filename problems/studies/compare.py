"""The comparison study: one problem on every model, one table row per model."""

from __future__ import annotations

import time
from typing import Any

from dynamics import MODELS
from ocp import Solution, SolveFailed

from ..summary import solution_row
from .spec import StudySpec, solve_spec


def compare(
    spec: StudySpec, models: list[str] | None = None, workers: int = 1
) -> tuple[list[dict[str, Any]], dict[str, Solution]]:
    """Solve ``spec`` on every model (default: all four; each model's starts in ``workers`` processes); rows in model
    order and the solutions by model."""
    names = models or list(MODELS)
    params = spec.params()
    rows, sols = [], {}
    for name in names:
        started = time.perf_counter()
        try:
            sol, _ = solve_spec(spec, name, params, workers=workers)
            rows.append(solution_row(name, sol, None, time.perf_counter() - started, spec.build(name, params)))
            sols[name] = sol
        except SolveFailed as exc:
            rows.append(solution_row(name, None, exc, time.perf_counter() - started))
    return rows, sols
