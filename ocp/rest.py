"""An optimum's initial rest, and a warm start with it cut off.

From the hanging rest, waiting does not change what the leg can do next: the rest is nearly an equilibrium of every
model under a silent input (each drifts from it by about 1e-4 rad over 0.2 s, ``φ̇`` up to 7e-4 rad/s, smoothed or
exact; docs/decisions.md#shot-certificate). A free-final-time optimum may therefore begin with a stretch at rest of
any length, and the transcription, whose mesh is a fixed set of fractions of ``T``, uses that stretch to move the
motion's transients to where its intervals suit them (docs/decisions.md#max-force-timing). :func:`initial_rest`
measures the stretch; :class:`WithoutRest` starts a solve from the optimum with it cut off, so that the motion
begins at ``t = 0`` and an adapted mesh follows it from there.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from dynamics import Inputs, PiecewiseConstant

from .collocation import Transcription, input_bounds
from .guess import Guess, GuessRun, GuessSpec, simulated_run, warm_start_guess
from .problem import OcpProblem
from .solution import Solution

INPUT_TOLERANCE = 1e-2
"""An input within this of its lower bound counts as off. What certifies a wait is the states at rest at its last
node; this only finds where the input may come on. IPOPT leaves an off input at 1e-4 to 2e-3 on the reduced model,
whose activation below ``a = c`` does nothing, and at 1e-3 such a blip in the first interval hid a 42 ms wait
(docs/decisions.md#rest-blip)."""


def initial_rest(solution: Solution, tolerances: np.ndarray, input_tolerance: float = INPUT_TOLERANCE) -> float:
    """How long [s] ``solution`` waits at rest: the last mesh node before the first interval with an input above its
    lower bound (by more than ``input_tolerance``) at which every state is within its tolerance of ``x0``
    (``tolerances`` in the model's state order and units, e.g. :meth:`ocp.refine.Accuracy.tolerances`); 0 when it
    starts at once. The states are compared at the node only: a model whose muscle mass rings briefly from ``x0``
    (the simplified complete model, ``lm_dot`` a few tolerances for 20 ms) still waits at rest."""
    lower = input_bounds(solution.problem)[0][:, None]
    off = np.all(solution.u <= lower + input_tolerance, axis=0)
    leading = solution.n_intervals if off.all() else int(np.argmin(off))
    x0 = solution.problem.initial_state()[:, None]
    nodes = solution.x_points[:, :: solution.m][:, : leading + 1]
    near = np.all(np.abs(nodes - x0) <= np.asarray(tolerances, dtype=float)[:, None], axis=0)
    return float(solution.t[int(np.flatnonzero(near)[-1])])


def _node_at(solution: Solution, time: float) -> int:
    """The index of the mesh node at ``time`` (a node time of ``solution``)."""
    k = int(np.argmin(np.abs(solution.t - time)))
    if not np.isclose(solution.t[k], time, rtol=0.0, atol=1e-12 * max(1.0, solution.t_final)):
        raise ValueError(f"{time!r} s is not a mesh node of the solution")
    return k


@dataclass(frozen=True, eq=False)
class WithoutRest(GuessSpec):
    """``solution`` with its first ``rest`` seconds (a mesh node, at rest: :func:`initial_rest`) cut off: the same
    motion from ``t = 0``, ``T`` shortened by ``rest``; an adapted mesh follows its inputs simulated from ``x0`` on
    the problem's smoothed model."""

    solution: Solution
    rest: float

    def __post_init__(self) -> None:
        if not 0.0 <= self.rest < self.solution.t_final:
            raise ValueError(f"rest must lie in [0, T = {self.solution.t_final:g}) s, got {self.rest!r}")
        _node_at(self.solution, self.rest)

    def inputs(self) -> Inputs:
        """The solution's piecewise-constant inputs from the end of its rest on, moved to start at ``t = 0``."""
        sol = self.solution
        k = _node_at(sol, self.rest)
        t = sol.t[k:] - sol.t[k]
        return Inputs(sol.model.input_names, {n: PiecewiseConstant(t, v[k:]) for n, v in sol.inputs.items()})

    def run(self, problem: OcpProblem) -> GuessRun | None:
        T = self.solution.t_final - self.rest
        return simulated_run(problem, self.inputs(), T, f"warm start without its first {self.rest:.4g} s at rest")

    def make(self, trans: Transcription, run: GuessRun | None) -> Guess:
        guess = warm_start_guess(trans, self.solution, self.rest)
        n = self.solution.n_intervals
        return replace(guess, source=f"warm start without its first {self.rest:.4g} s at rest (N={n})")
