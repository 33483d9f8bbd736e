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

import concurrent.futures as cf
import csv
import io
import itertools
import json
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from dynamics import KneeParameters
from ocp import Solution, SolveFailed
from ocp.atomic import write_text_atomic

from .studies import StudySpec, solution_row, solve_spec

VALUE_COLUMNS = (
    "success",
    "status",
    "final_time",
    "objective",
    "peak_tendon_force",
    "iterations",
    "solve_seconds",
    "phi_backoff",
    "replay_final_angle",
    "replay_final_angle_error",
    "replay_min_angle",
    "warm_started",
)


def parse_vary(text: str) -> tuple[str, list[float]]:
    """``NAME=START:STOP:COUNT`` (linear) or ``NAME=v1,v2,...``; ``inf`` is allowed (e.g. ``rho``)."""
    if "=" not in text:
        raise ValueError(f"--vary takes NAME=START:STOP:COUNT or NAME=v1,v2,..., got {text!r}")
    name, spec = text.split("=", 1)
    name = name.strip()
    if name not in KneeParameters.names():
        raise ValueError(f"--vary: unknown parameter {name!r}; known: {', '.join(KneeParameters.names())}")
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1:
                raise ValueError
            values = list(np.linspace(start, stop, count))
        else:
            values = [float(v) for v in spec.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--vary {name}: expected START:STOP:COUNT (COUNT >= 1) or v1,v2,..., got {spec!r}") from None
    if not values:
        raise ValueError(f"--vary {name}: no values")
    for v in values:
        KneeParameters().replace(**{name: v})  # validates the range, naming the field
    return name, [float(v) for v in values]


def grid(varies: list[tuple[str, list[float]]]) -> list[dict[str, float]]:
    names = [n for n, _ in varies]
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*[v for _, v in varies])]


def point_key(point: dict[str, float]) -> str:
    return json.dumps({k: (repr(v) if math.isinf(v) else v) for k, v in sorted(point.items())})


def chains(points: list[dict[str, float]], workers: int) -> list[list[dict[str, float]]]:
    """Cut the grid (in its product order, neighbours adjacent) into ``workers`` contiguous chains."""
    k = max(1, min(workers, len(points)))
    bounds = np.linspace(0, len(points), k + 1).round().astype(int)
    return [points[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]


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


def _read_done(path: Path) -> dict[str, dict[str, Any]]:
    done: dict[str, dict[str, Any]] = {}
    if not path.exists():
        return done
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut by a kill mid-write: that point is solved again
        done[rec["_key"]] = rec
    return done


def _append(path: Path, record: dict[str, Any]) -> None:
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(record) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


class _Progress:
    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.total, self.done, self.enabled, self.t0 = total, done, enabled, time.perf_counter()

    def step(self, label: str) -> None:
        self.done += 1
        if self.enabled:
            width = 30
            filled = int(width * self.done / max(self.total, 1))
            elapsed = time.perf_counter() - self.t0
            bar = "#" * filled + "-" * (width - filled)
            print(f"\r[{bar}] {self.done}/{self.total} {elapsed:6.1f} s  {label[:50]:<50}", end="", file=sys.stderr)
            if self.done == self.total:
                print(file=sys.stderr)


def _executor(workers: int, scheduler: Any) -> tuple[Any, Callable[..., Any], Callable[[Any], None]]:
    """(submit, wait_first, close) for local processes or a Dask cluster."""
    if scheduler is None:
        # spawn, not fork: a forked child of a process with running threads (BLAS, Dask, IPOPT) can deadlock
        pool = cf.ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))

        def wait_first(futs: set[Any]) -> set[Any]:
            done, _ = cf.wait(futs, return_when=cf.FIRST_COMPLETED)
            return done

        return pool.submit, wait_first, lambda: pool.shutdown(wait=True, cancel_futures=True)
    try:
        import distributed
    except ImportError:
        raise RuntimeError("a Dask scheduler needs the optional extra: pip install '.[cluster]'") from None
    client = scheduler if isinstance(scheduler, distributed.Client) else distributed.Client(scheduler)
    own = client is not scheduler

    def dask_wait(futs: set[Any]) -> set[Any]:
        return set(distributed.wait(list(futs), return_when="FIRST_COMPLETED").done)

    def submit(fn: Callable[..., Any], *args: Any) -> Any:
        return client.submit(fn, *args, pure=False)

    return submit, dask_wait, (lambda: client.close()) if own else (lambda: None)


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
    done = _read_done(journal) if resume else {}
    todo_chains = [[p for p in chain if point_key(p) not in done] for chain in chains(pts, workers)]
    todo_chains = [c for c in todo_chains if c]
    bar = _Progress(len(pts), len(pts) - sum(len(c) for c in todo_chains), progress)
    submit, wait_first, close = _executor(workers, scheduler)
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
                _append(journal, record)
                done[key] = record
                bar.step(", ".join(f"{k}={v:g}" for k, v in todo_chains[ci][i].items()) + f" {row['status']}")
                if i + 1 < len(todo_chains[ci]):
                    warm = sol if row.get("success") else None
                    running[submit(solve_point, spec, model, todo_chains[ci][i + 1], warm)] = (ci, i + 1)
    finally:
        close()
    rows = [done[point_key(p)] for p in pts]
    table = [{k: v for k, v in r.items() if k != "_key"} for r in rows]
    write_table(out, [n for n, _ in varies], table, config)
    return table


def write_table(out: Path, names: list[str], rows: list[dict[str, Any]], config: dict[str, Any]) -> None:
    """``sweep.csv`` (one row per grid point, status included) and ``sweep.json``, atomically."""
    cols = [*names, *VALUE_COLUMNS]
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(cols)
    for r in rows:
        writer.writerow(["" if r.get(c) is None else r.get(c) for c in cols])
    write_text_atomic(out / "sweep.csv", buf.getvalue())
    write_text_atomic(out / "sweep.json", json.dumps({"config": config, "rows": rows}, indent=1, default=repr))
