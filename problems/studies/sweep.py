"""Parameter sweeps that scale out: a grid of solves, warm-started along chains, run in parallel.

The grid is the Cartesian product of the varied parameters. It is cut into ``workers`` chains of neighbouring
points (along the first varied parameter); each chain is solved in order, every point warm-started from the
previous point's solution, and the chains run in parallel — in local processes by default
(``concurrent.futures``), or on a Dask cluster when a scheduler address (or a ``distributed.Client``) is given.

Each finished point is appended at once as one JSON line to ``points.jsonl`` in the output folder (flushed and
fsynced), so an interrupted sweep keeps what it finished and ``resume=True`` skips those points. When the grid is
done the full table is written atomically as ``sweep.csv`` and ``sweep.json``. A failed point is recorded with
its status and no values; it never stops the sweep.

The output folder is locked for the run (``sweep.lock``): a second sweep into it is refused. A journal holding
points is never deleted unless asked (``overwrite=True``), ``resume=True`` needs the ``sweep_config.json`` of the
same sweep, a write cut by a kill is dropped before the next record is appended, and nothing is written before
the options, the journal and the scheduler have been checked (issue 17).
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
from .sweep_workers import (
    SCHEDULER_TIMEOUT,
    FolderLock,
    Progress,
    SweepError,
    append,
    drop_cut_line,
    executor,
    read_done,
)

VALUE_COLUMNS = (
    "success",
    "status",
    "final_time",
    "exact_final_time",
    "objective",
    "peak_tendon_force",
    "exact_peak_tendon_force",
    "iterations",
    "solve_seconds",
    *REPLAY_COLUMNS,
    "warm_started",
    "message",
)
"""Columns of ``sweep.csv`` after the varied parameters: ``status`` is machine-readable (IPOPT's status, or
:data:`ERROR_STATUS`), ``message`` says in words why a point failed (empty for a converged point)."""

ERROR_STATUS = "error"
"""``status`` of a point that failed outside the solver (a crash, an unreachable target of the guess search);
its ``error_type`` (JSON) names the exception, its ``message`` says what happened."""

JOURNAL = "points.jsonl"
"""The journal in the output folder: one JSON line per finished point."""

CONFIG = "sweep_config.json"
"""The sweep a journal belongs to (spec, model, grid); ``--resume`` needs it and must match it."""

POINT_ERROR = "point_error"
"""Key set (``True``) on a row that failed for a reason that is not the solver (the sweep then exits 1)."""


def solve_point(
    spec: StudySpec, model: str, point: dict[str, float], warm: Solution | None
) -> tuple[dict[str, Any], Solution | None]:
    """Solve one grid point (in a worker). Never raises for a solver failure: the row says so."""
    started = time.perf_counter()
    empty: dict[str, Any] = dict.fromkeys(VALUE_COLUMNS)
    try:
        params = KneeParameters().replace(**{**spec.changes, **point})
    except (ValueError, KeyError) as exc:
        row: dict[str, Any] = {
            **empty,
            "success": False,
            "status": "invalid_parameters",
            "message": str(exc),
            POINT_ERROR: True,
        }
        return {**point, **row, "warm_started": False}, None
    sol: Solution | None = None
    try:
        sol, _ = solve_spec(spec, model, params, warm)
        row = solution_row(model, sol, None, time.perf_counter() - started, spec.build(model, params))
    except SolveFailed as exc:
        if warm is not None:  # a warm start that fails gets one cold try before the point counts as failed
            return solve_point(spec, model, point, None)
        row = solution_row(model, None, exc, time.perf_counter() - started)
    except Exception as exc:  # a crash or an unreachable target in one point must not stop the sweep
        row = {
            **empty,
            "success": False,
            "status": ERROR_STATUS,
            "error_type": type(exc).__name__,
            "message": " ".join(str(exc).split()) or type(exc).__name__,
            POINT_ERROR: True,
        }
    row["warm_started"] = warm is not None
    return {**point, **row}, sol


def _journal_state(out: Path, config_text: str, resume: bool, overwrite: bool) -> dict[str, dict[str, Any]]:
    """The points to keep from ``OUT/points.jsonl``, after refusing what would lose or mislabel data.

    Without ``resume``, a journal holding points is never deleted unless ``overwrite``; with ``resume``, the
    journal must come with the ``sweep_config.json`` of this very sweep (else its values would be relabelled)."""
    journal, config_path = out / JOURNAL, out / CONFIG
    done = read_done(journal)
    if resume:
        if done and not config_path.exists():
            raise SweepError(
                f"{journal}: --resume without {CONFIG}: which sweep these {len(done)} points belong to is unknown; "
                "use another --out (or --overwrite to start again)"
            )
        if config_path.exists() and config_path.read_text() != config_text:
            raise SweepError(f"{out}: --resume with a different sweep than the one recorded there; use another --out")
        return done
    if done and not overwrite:
        raise SweepError(
            f"{journal} holds {len(done)} finished points: --resume to continue that sweep, or --overwrite to "
            "discard them"
        )
    return {}


def run_sweep(
    spec: StudySpec,
    model: str,
    varies: list[tuple[str, list[float]]],
    out: str | Path,
    workers: int = 2,
    resume: bool = False,
    scheduler: Any = None,
    progress: bool = True,
    overwrite: bool = False,
    scheduler_timeout: float = SCHEDULER_TIMEOUT,
) -> list[dict[str, Any]]:
    """Solve the grid; returns the rows in grid order (see the module docstring).

    Nothing is written before everything that can fail early has been checked: the journal is read (and refused,
    see :func:`_journal_state`), the scheduler connected; then ``OUT`` is locked for the run (:class:`FolderLock`)
    and the checks are repeated under the lock. Raises :class:`SweepError` for what it refuses."""
    if resume and overwrite:
        raise ValueError("--resume and --overwrite exclude each other")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepError(f"--out {out}: is a file, not a folder")
    journal = out / JOURNAL
    pts = grid(varies)
    config = {"spec": asdict(spec), "model": model, "vary": [[n, v] for n, v in varies]}
    config_text = json.dumps(config, sort_keys=True, default=repr)
    _journal_state(out, config_text, resume, overwrite)  # refuse before connecting or touching a file
    submit, wait_first, close = executor(workers, scheduler, scheduler_timeout)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with FolderLock(out):
            done = _journal_state(out, config_text, resume, overwrite)
            if not resume and journal.exists():
                journal.unlink()  # empty, or --overwrite
            drop_cut_line(journal)
            write_text_atomic(out / CONFIG, config_text)
            _run_chains(spec, model, pts, workers, journal, done, progress, submit, wait_first)
            rows = [done[point_key(p)] for p in pts]
            table = [{k: v for k, v in r.items() if k != "_key"} for r in rows]
            write_sweep_table(out, [n for n, _ in varies], table, config)
    finally:
        close()
    return table


def _run_chains(
    spec: StudySpec,
    model: str,
    pts: list[dict[str, float]],
    workers: int,
    journal: Path,
    done: dict[str, dict[str, Any]],
    progress: bool,
    submit: Any,
    wait_first: Any,
) -> None:
    """Solve the points not in ``done``, chain by chain, each finished point appended to the journal at once."""
    todo_chains = [[p for p in chain if point_key(p) not in done] for chain in chains(pts, workers)]
    todo_chains = [c for c in todo_chains if c]
    bar = Progress(len(pts), len(pts) - sum(len(c) for c in todo_chains), progress)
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
            bar.step(", ".join(f"{k}={v:g}" for k, v in todo_chains[ci][i].items()) + f" {status_words(row)}")
            if i + 1 < len(todo_chains[ci]):
                warm = sol if row.get("success") else None
                running[submit(solve_point, spec, model, todo_chains[ci][i + 1], warm)] = (ci, i + 1)


def status_words(row: dict[str, Any]) -> str:
    """A row's status for people: IPOPT's status for a converged point, ``failed: <why>`` otherwise."""
    if row.get("success"):
        return str(row.get("status"))
    why = " ".join(str(row.get("message") or row.get("status") or "").split())
    return f"failed: {why}" if why else "failed"


def point_errors(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows that failed for a reason that is not the solver's answer (a crash, parameters out of range)."""
    return [r for r in rows if r.get(POINT_ERROR)]


def write_sweep_table(out: Path, names: list[str], rows: list[dict[str, Any]], config: dict[str, Any]) -> None:
    """``sweep.csv`` (one row per grid point, status included) and ``sweep.json``, atomically."""
    write_table(out / "sweep.csv", [*names, *VALUE_COLUMNS], rows)
    write_study_json(out / "sweep.json", {"config": config, "rows": rows})
