"""Where a sweep's points run and what it keeps: local processes or a Dask cluster, the journal, the progress bar."""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


def read_done(path: Path) -> dict[str, dict[str, Any]]:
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


def append(path: Path, record: dict[str, Any]) -> None:
    with open(path, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(record) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


class Progress:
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


def executor(workers: int, scheduler: Any) -> tuple[Any, Callable[..., Any], Callable[[Any], None]]:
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
