"""Reachability: how far any admissible input can take the limit state, when no burst reaches a target.

The guess search of a problem with a target angle tries full-excitation bursts; when none reaches the target
(:class:`~ocp.guess.UnreachableByBurst`) that is not yet a proof that no input can. :func:`reachability_problem`
asks the question itself: minimise ``φ(T)`` over every admissible input and free ``T``, with the problem's own
model, start, bounds and horizon but without its terminal conditions. ``ocp.solve`` solves it; if its optimum
(replayed on the exact model) gets within :data:`~ocp.guess.REACH_TOL` of the target, the original problem is
solved from it, otherwise the target is reported :class:`Unreachable` with the closest approach found (the burst's
or the reachability optimum's, whichever replays closer) and what the reachability solve ended at.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from .objectives import MinimizeFinalOutput
from .problem import FreeTime, OcpProblem
from .solution import SolveFailed

UNREACHABLE = "Unreachable_Target"
"""The status of :class:`Unreachable` (next to IPOPT's own statuses in records and sweep tables)."""


class Unreachable(SolveFailed):
    """No input the solver found reaches the target: ``best`` is the smallest limit state any of them reached on
    the exact model (the closest burst's or the reachability optimum's replay). The reachability optimum is a local
    one, so this is the solver's best evidence, not a proof."""

    def __init__(self, message: str, iterations: int, iterate: dict[str, Any], wall_time_s: float, best: float):
        super().__init__(message, UNREACHABLE, iterations, iterate, wall_time_s)
        self.best = best

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return self.__class__, (str(self), self.iterations, self.iterate, self.wall_time_s, self.best)


def reachability_problem(problem: OcpProblem) -> OcpProblem:
    """``problem`` with its objective replaced by ``min φ(T)`` (its model's limit state) over a free ``T`` in the
    problem's own horizon, and no terminal conditions."""
    name = problem.model.limit_state
    if name is None:
        raise ValueError(f"the {problem.model.name} model has no limit state to ask reachability of")
    ft = problem.final_time
    final_time = ft if isinstance(ft, FreeTime) else FreeTime(min(0.001, float(ft) / 2), float(ft), float(ft) / 2)
    return replace(
        problem,
        name="reachability",
        objective=MinimizeFinalOutput(name),
        final_time=final_time,
        terminal={},
        description=f"the smallest {name}(T) any admissible input reaches ({problem.name}'s reachability)",
    )
