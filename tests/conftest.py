"""Shared fixtures of the test suite."""

import shutil
import signal
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from dynamics import KneeParameters


@pytest.fixture
def params() -> KneeParameters:
    """The thesis parameters (spec, Tables 2.1, 3.1, 4.1)."""
    return KneeParameters()


@pytest.fixture(autouse=True)
def _fail_instead_of_hanging() -> Iterator[None]:
    """An integrator can stall without end (LSODA, see docs/decisions.md#lsoda-stalls): fail after 120 s."""
    if not hasattr(signal, "SIGALRM") or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(signum: int, frame: object) -> None:
        raise TimeoutError("test exceeded 120 s: an integrator stalled?")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(120)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture
def sweep_and_resume(tmp_path: Path) -> Callable[..., tuple[list[dict[str, Any]], list[dict[str, Any]]]]:
    """``(spec, model, vary) -> (swept, resumed)``: the sweep run uninterrupted, and again resumed from a journal
    holding only its first point (what a sweep killed after that point leaves: the journal and sweep_config.json),
    both through ``run_sweep`` in one worker."""
    from problems.studies.sweep import CONFIG, JOURNAL, run_sweep

    def run(spec: Any, model: str, vary: list[tuple[str, list[float]]]) -> tuple[list[dict], list[dict]]:
        swept = run_sweep(spec, model, vary, tmp_path / "sweep", workers=1, progress=False)
        resumed_dir = tmp_path / "resumed"
        resumed_dir.mkdir()
        shutil.copy(tmp_path / "sweep" / CONFIG, resumed_dir / CONFIG)
        first = (tmp_path / "sweep" / JOURNAL).read_text().splitlines(keepends=True)[0]
        (resumed_dir / JOURNAL).write_text(first)
        resumed = run_sweep(spec, model, vary, resumed_dir, workers=1, progress=False, resume=True)
        return swept, resumed

    return run
