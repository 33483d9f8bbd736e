"""Multi-start: solve one problem from several initial guesses and keep the best optimum.

Every attempt is reported (its guess, IPOPT status, iterations, objective), so the spread of local optima is
visible; failed attempts are kept as failures, never as values.
"""

from __future__ import annotations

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


def solve_multistart(problem: OcpProblem, options: CollocationOptions | None, guesses: list[Any]) -> MultiStartResult:
    """Solve from each guess; keep the best converged optimum (in the objective's sense).

    Raises the last :class:`SolveFailed` if no attempt converges.
    """
    attempts: list[Attempt] = []
    best: Solution | None = None
    last_error: SolveFailed | None = None
    for g in guesses:
        label = g if isinstance(g, str) else repr(g)
        try:
            sol = solve(problem, options, g)
        except SolveFailed as exc:
            attempts.append(Attempt(label, exc.status, exc.iterations, None, None))
            last_error = exc
            continue
        attempts.append(Attempt(sol.guess, sol.status, sol.iterations, sol.objective, sol.wall_time_s))
        better = best is None or problem.objective.better(sol.objective, best.objective)
        if better:
            best = sol
    if best is None:
        assert last_error is not None
        raise last_error
    return MultiStartResult(best, tuple(attempts))
