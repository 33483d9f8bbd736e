"""Parameter sweeps that scale out: a grid of solves, warm-started along chains, run in parallel.

The grid is the Cartesian product of the varied parameters. It is cut into ``workers`` chains of neighbouring
points (along the first varied parameter); each chain is solved in order, every point warm-started from the
previous point's solution, and the chains run in parallel — in local processes by default
(``concurrent.futures``), or on a Dask cluster when a scheduler address (or a ``distributed.Client``) is given.

Each finished point is appended at once as one JSON line to ``points.jsonl`` in the output folder (flushed and
fsynced), so an interrupted sweep keeps what it finished and ``resume=True`` skips those points. When the grid is
done the full table is written atomically as ``sweep.csv`` and ``sweep.json``. A failed point is recorded with
its status and no values; it never stops the sweep.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

from dynamics import KneeParameters
from ocp import Solution, SolveFailed
from ocp.atomic import write_text_atomic

from ..files import write_study_json, write_table
from ..summary import REPLAY_COLUMNS, solution_row
from .grid import chains, grid, point_key
from .spec import StudySpec, solve_spec
from .sweep_workers import Progress, append, executor, read_done

VALUE_COLUMNS = (
    "success",
    "status",
    "final_time",
    "objective",
    "peak_tendon_force",
    "iterations",
    "solve_seconds",
    *REPLAY_COLUMNS,
    "warm_started",
)
"""Columns of ``sweep.csv`` after the varied parameters."""


def solve_point(
    spec: StudySpec, model: str, point: dict[str, float], warm: Solution | None
) -> tuple[dict[str, Any], Solution | None]:
    """Solve one grid point (in a worker). Never raises for a solver failure: the row says so."""
    started = time.perf_counter()
    empty: dict[str, Any] = dict.fromkeys(VALUE_COLUMNS)
    try:
        params = KneeParameters().replace(**{**spec.changes, **point})
    except (ValueError, KeyError) as exc:
        row: dict[str, Any] = {**empty, "success": False, "status": "invalid_parameters", "message": str(exc)}
        return {**point, **row, "warm_started": False}, None
    sol: Solution | None = None
    try:
        sol, _ = solve_spec(spec, model, params, warm)
        row = solution_row(model, sol, None, time.perf_counter() - started)
    except SolveFailed as exc:
        if warm is not None:  # a warm start that fails gets one cold try before the point counts as failed
            return solve_point(spec, model, point, None)
        row = solution_row(model, None, exc, time.perf_counter() - started)
    except Exception as exc:  # a crash or an unreachable target in one point must not stop the sweep
        row = {**empty, "success": False, "status": type(exc).__name__, "message": str(exc)}
    row["warm_started"] = warm is not None
    return {**point, **row}, sol


def run_sweep(
    spec: StudySpec,
    model: str,
    varies: list[tuple[str, list[float]]],
    out: str | Path,
    workers: int = 2,
    resume: bool = False,
    scheduler: Any = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Solve the grid; returns the rows in grid order (see the module docstring)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / "points.jsonl"
    pts = grid(varies)
    config = {"spec": asdict(spec), "model": model, "vary": [[n, v] for n, v in varies]}
    config_text = json.dumps(config, sort_keys=True, default=repr)
    config_path = out / "sweep_config.json"
    if resume and config_path.exists() and config_path.read_text() != config_text:
        raise ValueError(f"{out}: --resume with a different sweep than the one recorded there; use another --out")
    if not resume and journal.exists():
        journal.unlink()
    write_text_atomic(config_path, config_text)
    done = read_done(journal) if resume else {}
    todo_chains = [[p for p in chain if point_key(p) not in done] for chain in chains(pts, workers)]
    todo_chains = [c for c in todo_chains if c]
    bar = Progress(len(pts), len(pts) - sum(len(c) for c in todo_chains), progress)
    submit, wait_first, close = executor(workers, scheduler)
    try:
        running: dict[Any, tuple[int, int]] = {}
        for ci, chain in enumerate(todo_chains):
            running[submit(solve_point, spec, model, chain[0], None)] = (ci, 0)
        while running:
            for fut in wait_first(set(running)):
                ci, i = running.pop(fut)
                row, sol = fut.result()
                key = point_key(todo_chains[ci][i])
                record = {"_key": key, **row}
                append(journal, record)
                done[key] = record
                bar.step(", ".join(f"{k}={v:g}" for k, v in todo_chains[ci][i].items()) + f" {row['status']}")
                if i + 1 < len(todo_chains[ci]):
                    warm = sol if row.get("success") else None
                    running[submit(solve_point, spec, model, todo_chains[ci][i + 1], warm)] = (ci, i + 1)
    finally:
        close()
    rows = [done[point_key(p)] for p in pts]
    table = [{k: v for k, v in r.items() if k != "_key"} for r in rows]
    write_sweep_table(out, [n for n, _ in varies], table, config)
    return table


def write_sweep_table(out: Path, names: list[str], rows: list[dict[str, Any]], config: dict[str, Any]) -> None:
    """``sweep.csv`` (one row per grid point, status included) and ``sweep.json``, atomically."""
    write_table(out / "sweep.csv", [*names, *VALUE_COLUMNS], rows)
    write_study_json(out / "sweep.json", {"config": config, "rows": rows})
