"""Initial guesses, typed: :class:`SimulatedGuess` (the default), :class:`WarmStart` (a previous solution),
:class:`LinearGuess` and an explicit :class:`Guess`; :func:`as_guess` accepts the shorthands ``solve`` takes.

The default simulates the problem's own smoothed model under a burst ``n = 1`` on
``[0, t_off]``. When the problem fixes a final angle (minimum-time extension), ``t_off`` is found by bisection so
that the leg's smallest angle just reaches the target; the arrival time becomes the guess of ``T``. At that
instant ``φ̇ = 0``, so the guess already satisfies ``φ(T) = target``, ``φ̇(T) = 0`` and has the bang-bang
switching structure of the optimum. Otherwise the thesis' burst (0.2 s) is used, and for a free final time that
maximises an output, ``T`` starts at the time that output peaks.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dynamics import AnyInputs, Burst, Control, Inputs, SimulationFailed, Trajectory, simulate

from .collocation import Transcription
from .problem import FreeTime, OcpProblem
from .solution import Solution

REACH_TOL = 1e-4
"""[rad] A target angle that no full-activation burst of up to 0.6 s brings the leg within this of is
unreachable (a clear error), tighter than the guess' own 1e-3 rad so that a target just out of reach is not
"solved" with a replay that stops short (see docs/decisions.md#reach-tolerance)."""


class UnreachableByBurst(ValueError):
    """No full-excitation burst of up to 0.6 s brings the leg within :data:`REACH_TOL` of the target angle; the
    closest burst (``control``) reached ``closest`` [rad]. Not yet a proof that no input can: ``ocp.solve`` then
    solves the reachability problem (:mod:`ocp.reach`)."""

    def __init__(self, message: str, closest: float, control: Inputs) -> None:
        super().__init__(message)
        self.closest = closest
        self.control = control


@dataclass(frozen=True)
class GuessRun:
    """The forward simulation behind a guess: trajectory, the inputs simulated, ``T`` and a description."""

    trajectory: Trajectory
    control: Inputs
    T: float
    source: str


class GuessSpec(abc.ABC):
    """How to start a solve. ``continues``: whether a fine mesh may be reached by continuation from it."""

    continues: bool = False

    def run(self, problem: OcpProblem) -> GuessRun | None:
        """The trajectory an adapted mesh follows, or ``None`` (then the mesh kind's own fractions are used)."""
        return None

    @abc.abstractmethod
    def make(self, trans: Transcription, run: GuessRun | None) -> Guess:
        """The guess on ``trans``' points (``run``: this spec's :meth:`run` for the same problem, if made)."""


@dataclass(frozen=True, eq=False)
class Guess(GuessSpec):
    """A guess in physical units on a transcription's points (``X`` states, ``U`` inputs ``(n_inputs, N)``, ``T``)
    and where it came from."""

    X: np.ndarray
    U: np.ndarray
    T: float
    source: str

    def make(self, trans: Transcription, run: GuessRun | None) -> Guess:
        return self


@dataclass(frozen=True, eq=False)
class SimulatedGuess(GuessSpec):
    """A forward simulation of the problem's smoothed model (module docstring); ``control`` replaces the default
    burst (any of :data:`dynamics.AnyInputs`)."""

    control: AnyInputs = None
    continues = True

    def run(self, problem: OcpProblem) -> GuessRun:
        return guess_run(problem, self.control)

    def make(self, trans: Transcription, run: GuessRun | None) -> Guess:
        return on_points(trans, run or self.run(trans.problem))


@dataclass(frozen=True)
class LinearGuess(GuessSpec):
    """States linear from ``x0`` to the terminal conditions (others held), inputs 0.5, ``T`` its guess."""

    def make(self, trans: Transcription, run: GuessRun | None) -> Guess:
        return linear_guess(trans)


@dataclass(frozen=True, eq=False)
class WarmStart(GuessSpec):
    """A previous solution, re-interpolated (its ``T`` scaled along); an adapted mesh follows its control simulated
    on the problem's smoothed model."""

    solution: Solution

    def run(self, problem: OcpProblem) -> GuessRun | None:
        sol = self.solution
        return simulated_run(problem, sol.control_function(), sol.t_final, "warm start")

    def make(self, trans: Transcription, run: GuessRun | None) -> Guess:
        return warm_start_guess(trans, self.solution)


def as_guess(guess: Any) -> GuessSpec:
    """A :class:`GuessSpec` from what :func:`ocp.solve` accepts: ``None`` or ``"simulation"`` (the default), a
    control or mapping of controls to simulate, ``"linear"``, a previous :class:`~ocp.solution.Solution` (warm
    start) or a spec."""
    if guess is None:
        return SimulatedGuess()
    if isinstance(guess, GuessSpec):
        return guess
    if isinstance(guess, Solution):
        return WarmStart(guess)
    if isinstance(guess, Control | Inputs | Mapping):
        return SimulatedGuess(guess)
    named = {"simulation": SimulatedGuess, "linear": LinearGuess}
    if isinstance(guess, str) and guess in named:
        return named[guess]()
    raise ValueError(f"guess must be 'simulation', 'linear', a control, a Solution or a GuessSpec, got {guess!r}")


def on_points(trans: Transcription, run: GuessRun) -> Guess:
    """``run``'s states and inputs on ``trans``' points, at its ``T`` (within the problem's final-time bounds)."""
    return _on_points(trans, run.trajectory, run.control, _clip_time(trans.problem, run.T), run.source)


def _on_points(trans: Transcription, traj: Trajectory, control: Inputs, T: float, source: str) -> Guess:
    times = trans.point_times(T)
    X = traj.state_at(np.clip(times, traj.t[0], traj.t[-1]))
    mesh = times[:: trans.scheme.m]
    U = np.array([control(0.5 * (a + b)) for a, b in zip(mesh[:-1], mesh[1:], strict=True)]).T
    return Guess(X, U, T, source)


def _clip_time(prob: OcpProblem, T: float) -> float:
    ft = prob.final_time
    if isinstance(ft, FreeTime):
        return float(np.clip(T, ft.lower, ft.upper))
    return float(ft)


def guess_run(prob: OcpProblem, control: AnyInputs = None) -> GuessRun:
    """The forward simulation of :class:`SimulatedGuess` (see the module docstring); the default burst drives the
    model's first input."""
    model, p, s = prob.model, prob.params, prob.smoothing
    first = model.input_names[0]
    x0 = prob.initial_state()
    horizon = prob.final_time.upper if isinstance(prob.final_time, FreeTime) else float(prob.final_time)
    if "phi" in prob.terminal and control is None:
        target = prob.terminal["phi"]

        def reach(t_off: float) -> tuple[float, float, Trajectory]:
            traj = simulate(
                model, p, {first: Burst(0.0, t_off)}, min(horizon, t_off + 0.15), x0, smoothing=s, rtol=1e-6
            )
            phi_min, t_min = traj.extremum("phi", "min")
            return phi_min, t_min, traj

        def secant(ta: float, fa: float, tb: float, best: tuple, tol: float) -> tuple[float, float, tuple]:
            """Secant on t_off ↦ min φ − target (smooth and decreasing near the root), within [0.02, 0.6] s."""
            fb = best[0] - target
            for _ in range(12):
                if abs(fb) < tol or fb == fa:
                    break
                tc = min(max(tb - fb * (tb - ta) / (fb - fa), 0.02), 0.6)
                ta, fa, tb = tb, fb, tc
                best = reach(tb)
                fb = best[0] - target
                if tb == 0.6 and fb > 0:
                    break
            return tb, fb, best

        ra = reach(0.2)
        tb, fb, best = secant(0.2, ra[0] - target, 0.26, reach(0.26), 1e-3)
        if fb > REACH_TOL:
            # stopped short of the target: confirm that a longer burst gets there (the guess itself is kept)
            _, fc, closest = secant(0.2, ra[0] - target, tb, best, REACH_TOL / 10)
            if fc > REACH_TOL:
                raise UnreachableByBurst(
                    f"unreachable target: phi = {target:g} rad is not reached with full activation for up to "
                    f"0.6 s (closest {closest[0]:.5f} rad); check the parameters",
                    closest[0],
                    closest[2].control,
                )
        hi = tb
        _, t_min, traj = best
        return GuessRun(traj, traj.control, _clip_time(prob, t_min), f"simulation: burst 0-{hi:.4f} s")
    source = "simulation: burst 0-0.2 s" if control is None else f"simulation: {control!r}"
    control = {first: Burst(0.0, 0.2)} if control is None else control
    traj = simulate(model, p, control, horizon, x0, smoothing=s, rtol=1e-6)
    T = prob.time_guess()
    ft = prob.final_time
    if isinstance(ft, FreeTime):
        best = prob.objective.guess_final_time(traj.value_at, np.linspace(ft.lower, ft.upper, 400))
        T = T if best is None else best
    return GuessRun(traj, traj.control, _clip_time(prob, T), source)


def simulated_run(problem: OcpProblem, control: Any, T: float, source: str) -> GuessRun | None:
    """``control`` simulated from ``problem``'s initial state on its smoothed model for ``T`` (what an adapted mesh
    follows), or ``None`` if the simulation fails."""
    try:
        traj = simulate(problem.model, problem.params, control, T, problem.initial_state(), smoothing=problem.smoothing)
    except SimulationFailed:
        return None
    return GuessRun(traj, control, T, source)


def warm_start_guess(trans: Transcription, previous: Solution, start: float = 0.0) -> Guess:
    """A previous solution from its time ``start`` on (0: all of it), re-interpolated onto this transcription's
    points (its remaining duration scaled to this ``T``)."""
    moved = previous.t_final - start
    T = _clip_time(trans.problem, moved)
    times = trans.point_times(T) * (moved / T) + start
    X = previous.evaluate(times)
    mesh = times[:: trans.scheme.m]
    U = previous.control(0.5 * (mesh[:-1] + mesh[1:]))
    scheme = previous.options.scheme.name
    return Guess(X, U, T, f"warm start from a {scheme} solution with N={previous.n_intervals}")


def linear_guess(trans: Transcription) -> Guess:
    """States linear from ``x0`` to the terminal conditions (others held), inputs 0.5, ``T`` = its guess."""
    prob = trans.problem
    x0 = prob.initial_state()
    x1 = x0.copy()
    for name, value in prob.terminal.items():
        if name in prob.model.state_names:
            x1[prob.model.index(name)] = value
    T = prob.time_guess()
    s = trans.point_times(T) / T
    X = x0[:, None] + (x1 - x0)[:, None] * s[None, :]
    return Guess(X, np.full((prob.model.n_inputs, trans.n_intervals), 0.5), T, "linear")
