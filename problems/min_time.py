"""Minimum-time knee extension: from rest hanging to full extension, arriving at rest, never hyperextending."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dynamics import Burst, KneeParameters, get_model, simulate
from dynamics.components import Smoothing
from ocp import FreeTime, Guess, GuessSpec, MinimizeFinalTime, OcpProblem, SimulatedGuess
from ocp.guess import GuessRun

from .settings import antagonist_free
from .smoothing import reactivation_smoothing

MIN_TIME_SMOOTHING = {"complete": Smoothing(force=0.1)}
"""The optimiser's smoothing for minimum-time extension where it is not :class:`Smoothing`'s default.

The complete model gets 0.1 N (not 0.5 N) on force switches: its tendon starts slack at ``Ft = 0``, on the jump of
``Kt``, and the wider switch let the exact model's replay of the optimum hyperextend. The other models and the
maximum-force problems keep the default (measurements: docs/decisions.md#min-time-smoothing)."""


ANTAGONIST_VELOCITY_SMOOTHING = 1e-4
"""``Smoothing.velocity`` of minimum-time extension with the antagonist: near extension the leg creeps (a few
hundredths of a rad/s) where the quadriceps barely beat the passive hamstrings, inside the default window (1e-2 of
``Vmax``) of the force–velocity cube root, and the optimiser exploited the smoothed curve there: the minimal model's
"optimum" was 0.3458 s with a replay 1.25 mrad short, against 0.3812 s and 5e-8 rad at 1e-4
(docs/decisions.md#antagonist-smoothing)."""


def min_time_smoothing(model: str, silent_antagonist: bool = False) -> Smoothing:
    """The smoothing :func:`min_time_extension` uses for ``model`` (see :data:`MIN_TIME_SMOOTHING` and
    :data:`ANTAGONIST_VELOCITY_SMOOTHING`); with a free antagonist, whose brake switches the silent hamstrings on,
    also :func:`problems.smoothing.reactivation_smoothing` (not for a ``silent_antagonist``, ``n_h`` bounded to 0:
    nothing switches on, and the wider window made its N = 60 solve fail)."""
    m = get_model(model)
    base = MIN_TIME_SMOOTHING.get(m.base_name, Smoothing())
    if not m.antagonist:
        return base
    base = replace(base, velocity=ANTAGONIST_VELOCITY_SMOOTHING)
    return base if silent_antagonist else reactivation_smoothing(m, base)


def min_time_extension(
    model: str = "minimal",
    params: KneeParameters | None = None,
    target_phi: float = 0.0,
    final_time: FreeTime | None = None,
    smoothing: Smoothing | None = None,
) -> OcpProblem:
    """Minimise ``T`` subject to ``φ(0) = π/2`` at rest, ``φ(T) = target_phi``, ``φ̇(T) = 0``, ``φ ≥ 0``.

    The thesis' first open question (Chapter VIII): the neural input that extends the leg in the shortest
    time without hyperextension. ``φ̇(T) = 0`` makes the leg arrive and stop, so braking is part of the task.
    """
    m = get_model(model)
    p = params or KneeParameters()
    return OcpProblem(
        name="min-time",
        model=m,
        params=p,
        objective=MinimizeFinalTime(),
        final_time=final_time or FreeTime(0.05, 1.0, 0.3),
        terminal={"phi": target_phi, "phi_dot": 0.0},
        smoothing=smoothing or min_time_smoothing(model),
        description="minimum-time knee extension from rest hanging to phi(T) = target, phi_dot(T) = 0",
    )


BRAKE_GAP = 0.003
"""[s] The pause between the quadriceps' input going off and the hamstrings' coming on in :class:`BrakeGuess`: the
free-antagonist optima of the complete, simplified complete and minimal models pause 2–3 ms (the quadriceps'
activation decays with ``τdeact`` = 12 ms; docs/antagonist.md)."""

BRAKE_TOLERANCE = 1e-3
"""[rad] :class:`BrakeGuess` falls back to the default guess when no switch time stops the leg this close to the
target (the default guess' own tolerance)."""


def _brakes(problem: OcpProblem) -> bool:
    """Whether :class:`BrakeGuess` applies: two inputs (quadriceps and hamstrings) that may both act, and a target
    angle. A silent antagonist (``--bound n_h=0:0``) gets the plain guess: the brake's ``n_h = 1`` would be clipped
    to 0 while its states still came from the braked simulation (measured: complete 642 -> 1038 iterations,
    reduced 171 -> 1622 at 0.05 rad, docs/decisions.md#antagonist-brake-guess)."""
    return antagonist_free(problem) and "phi" in problem.terminal


@dataclass(frozen=True, eq=False)
class BrakeGuess(GuessSpec):
    """A guess of two-input minimum-time extension with the free optima's structure: ``n = 1`` on ``[0, t1]``,
    ``n_h = 1`` from ``t1 + gap`` on, ``t1`` found by secant so that the braked leg stops at the target, ``T`` the
    stop (so ``φ(T) = target`` and ``φ̇(T) = 0`` hold in the guess).

    The default guess (the quadriceps' burst, hamstrings silent) starts IPOPT on the silent antagonist's
    structure, from which it has to discover the brake: 440 and 889 iterations on the complete and simplified
    complete models at N = 100, against 271 and 313 from this guess, at the same optima to 1e-5 s
    (docs/decisions.md#antagonist-brake-guess). A one-input problem, or a braked leg that no switch time stops
    within :data:`BRAKE_TOLERANCE` of the target, gets the default guess.
    """

    gap: float = BRAKE_GAP
    continues = True

    def __repr__(self) -> str:  # how a multi-start names a failed attempt from it
        return f"brake guess: n burst, then n_h after {self.gap * 1e3:g} ms (one input: simulation)"

    def run(self, problem: OcpProblem) -> GuessRun:
        model = problem.model
        if not _brakes(problem):
            return SimulatedGuess().run(problem)
        target = problem.terminal["phi"]
        x0 = problem.initial_state()

        def stop(t1: float) -> tuple[float, float, Any]:
            """The braked leg's smallest angle minus the target, its time and the trajectory, for switch ``t1``."""
            controls = {"n": Burst(0.0, t1), "n_h": Burst(t1 + self.gap, t1 + 1.0)}
            traj = simulate(model, problem.params, controls, t1 + 0.15, x0, smoothing=problem.smoothing, rtol=1e-6)
            phi_min, t_min = traj.extremum("phi", "min")
            return phi_min - target, t_min, traj

        ta, tb = 0.2, 0.26
        fa, best = stop(ta)[0], stop(tb)
        for _ in range(20):
            if abs(best[0]) < 1e-5 or best[0] == fa:
                break
            tc = min(max(tb - best[0] * (tb - ta) / (best[0] - fa), 0.02), 0.6)
            ta, fa, tb = tb, best[0], tc
            best = stop(tb)
        if abs(best[0]) > BRAKE_TOLERANCE:
            return SimulatedGuess().run(problem)
        miss, t_stop, traj = best
        ft = problem.final_time
        T = float(np.clip(t_stop, ft.lower, ft.upper)) if isinstance(ft, FreeTime) else float(ft)
        return GuessRun(traj, traj.control, T, f"simulation: n burst 0-{tb:.4f} s, n_h from {tb + self.gap:.4f} s")

    def make(self, trans: Any, run: GuessRun | None) -> Guess:
        if not _brakes(trans.problem):
            return SimulatedGuess().make(trans, run)
        run = run or self.run(trans.problem)
        times = trans.point_times(run.T)
        X = run.trajectory.state_at(np.clip(times, run.trajectory.t[0], run.trajectory.t[-1]))
        mesh = times[:: trans.scheme.m]
        U = np.array([run.control(0.5 * (a + b)) for a, b in zip(mesh[:-1], mesh[1:], strict=True)]).T
        return Guess(X, U, run.T, run.source)
