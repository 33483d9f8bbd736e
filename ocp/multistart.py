"""Multi-start: solve one problem from several initial guesses and keep the best optimum.

Every attempt is reported (its guess, IPOPT status, iterations, objective), so the spread of local optima is
visible; failed attempts are kept as failures, never as values. The starts are independent, so ``workers`` processes
may solve them side by side; the outcomes are taken in the guesses' order, so the best is the same optimum, to the
last bit, whatever ``workers`` is.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

from .options import CollocationOptions
from .problem import OcpProblem
from .solution import Solution, SolveFailed
from .solve import solve


@dataclass(frozen=True)
class Attempt:
    guess: str
    status: str
    iterations: int
    objective: float | None
    solve_seconds: float | None


@dataclass(frozen=True, eq=False)
class MultiStartResult:
    best: Solution
    attempts: tuple[Attempt, ...]

    @property
    def n_converged(self) -> int:
        return sum(a.objective is not None for a in self.attempts)

    def summary(self) -> dict[str, Any]:
        objs = [a.objective for a in self.attempts if a.objective is not None]
        return {
            "starts": len(self.attempts),
            "converged": self.n_converged,
            "objective_min": min(objs),
            "objective_max": max(objs),
            "attempts": [vars(a) for a in self.attempts],
        }


PARENT_POLL_SECONDS = 0.5
"""How often a worker process checks that the process that started it is still there (and ends if not)."""


def solve_multistart(
    problem: OcpProblem, options: CollocationOptions | None, guesses: list[Any], workers: int = 1
) -> MultiStartResult:
    """Solve from each guess, in up to ``workers`` processes; keep the best converged optimum (in the objective's
    sense; on a tie the earlier guess).

    Raises the last :class:`SolveFailed` if no attempt converges.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    attempts: list[Attempt] = []
    best: Solution | None = None
    last_error: SolveFailed | None = None
    for g, outcome in zip(guesses, _outcomes(problem, options, guesses, workers), strict=True):
        label = g if isinstance(g, str) else repr(g)
        if isinstance(outcome, SolveFailed):
            attempts.append(Attempt(label, outcome.status, outcome.iterations, None, None))
            last_error = outcome
            continue
        sol = outcome
        attempts.append(Attempt(sol.guess, sol.status, sol.iterations, sol.objective, sol.wall_time_s))
        better = best is None or problem.objective.better(sol.objective, best.objective)
        if better:
            best = sol
    if best is None:
        assert last_error is not None
        raise last_error
    return MultiStartResult(best, tuple(attempts))


def _attempt(problem: OcpProblem, options: CollocationOptions | None, guess: Any) -> Solution | SolveFailed:
    """One start's optimum, or its failure as a value (what a worker process sends back)."""
    try:
        return solve(problem, options, guess)
    except SolveFailed as exc:
        return exc


def _attempt_in_worker(problem: OcpProblem, options: CollocationOptions | None, guess: Any) -> Solution | SolveFailed:
    """:func:`_attempt` with anything the solver prints (IPOPT's log at a verbose print level) on stderr: a worker's
    stdout is the caller's, whose report must stay clean (docs/decisions.md#cli-output)."""
    with contextlib.redirect_stdout(sys.stderr):
        return _attempt(problem, options, guess)


def _outcomes(
    problem: OcpProblem, options: CollocationOptions | None, guesses: list[Any], workers: int
) -> list[Solution | SolveFailed]:
    """Every start's :func:`_attempt`, in the guesses' order: in this process, or in ``workers`` spawned ones (not
    forked: a forked child of a process with running threads can deadlock)."""
    if workers == 1 or len(guesses) < 2:
        return [_attempt(problem, options, g) for g in guesses]
    with cf.ProcessPoolExecutor(
        max_workers=min(workers, len(guesses)),
        mp_context=multiprocessing.get_context("spawn"),
        initializer=exit_with_parent,
        initargs=(os.getpid(), PARENT_POLL_SECONDS),
    ) as pool:
        futures = [pool.submit(_attempt_in_worker, problem, options, g) for g in guesses]
        return [f.result() for f in futures]


def exit_with_parent(parent: int, interval: float) -> None:
    """A worker process's initializer: poll the parent pid every ``interval`` seconds in a daemon thread and end
    this worker when the process that started it is gone (killed, reparented), so that no orphan keeps solving (the
    multi-start's workers and a sweep's)."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="kneeocp-parent-watch", daemon=True).start()
