"""A mesh solved from an exact shot's answer: the collocation problem started from the bang-bang input that an
exact-model shooting found (:class:`~ocp.switching.ExactSwitching`).

A mesh optimum may owe part of its objective to the mesh: the complete model's max-force peak reaches 2546 N on
100 intervals, above the exact model's maximum (2524 N), with a trajectory the exact model does not follow (its
replay is 562 tolerances off). Refinement from there splits intervals while each re-solve finds a new such optimum.
Started from the exact answer, IPOPT converges to the mesh's local optimum next to it, which the exact model
follows, and refinement then certifies it (docs/decisions.md#refine-from-shot).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from .collocation import Transcription
from .guess import Guess, GuessRun, GuessSpec, on_points, simulated_run
from .options import CollocationOptions
from .problem import OcpProblem
from .solution import Solution, SolveFailed
from .solve import solve
from .switching import ExactSwitching

SHOT_START_MAX_ITER = 500
"""IPOPT's iteration limit for the solve from an exact shot: it starts next to an optimum (measured: 74 to 160
iterations on the max-force peaks); one that does not converge within this leaves the mesh's own answer to be
refined."""

FROM_SHOT_NOTE = "refined from the exact shot: "
"""The start of the note a solution solved from an exact shot carries (a note, not a warning, on the command line)."""


@dataclass(frozen=True, eq=False)
class ExactStart(GuessSpec):
    """The exact shot's bang-bang input simulated on the problem's smoothed model up to the shot's final time (an
    adapted mesh follows that simulation)."""

    shot: ExactSwitching
    continues = True

    def run(self, problem: OcpProblem) -> GuessRun | None:
        control = self.shot.control(problem.model)
        return simulated_run(problem, control, self.shot.t_final, "the exact shot's bang-bang input")

    def make(self, trans: Transcription, run: GuessRun | None) -> Guess:
        run = run or self.run(trans.problem)
        if run is None:
            message = f"{trans.problem.name}: the exact shot's input could not be simulated on the smoothed model"
            raise SolveFailed(message, "Simulation_Failed", 0)
        return on_points(trans, run)


def solve_from_shot(problem: OcpProblem, options: CollocationOptions, shot: ExactSwitching) -> Solution:
    """``problem`` (the one ``shot`` solved) on ``options``' mesh, started from ``shot``'s answer, within
    :data:`SHOT_START_MAX_ITER` iterations; raises :class:`SolveFailed` like :func:`ocp.solve.solve`."""
    ipopt = replace(options.ipopt, max_iter=min(options.ipopt.max_iter, SHOT_START_MAX_ITER))
    return solve(problem, replace(options, ipopt=ipopt), ExactStart(shot))
