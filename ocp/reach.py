"""Reachability: how far any admissible input can take the limit state, when no burst reaches a target.

The guess search of a problem with a target angle tries full-excitation bursts; when none reaches the target
(:class:`~ocp.guess.UnreachableByBurst`) that is not yet a proof that no input can. :func:`reachability_problem`
asks the question itself: minimise ``φ(T)`` over every admissible input and free ``T``, with the problem's own
model, start, bounds and horizon but without its terminal conditions. ``ocp.solve`` solves it; if its optimum
(replayed on the exact model) gets within :data:`~ocp.guess.REACH_TOL` of the target, the original problem is
solved from it. Otherwise the question is asked on the exact model (:func:`exact_approach`): full excitation and
the closest burst simulated there, the reachability problem shot there with the optimum's own bang-bang arcs, and
the best of them tested for first-order optimality over every input (:func:`first_order_check`). A candidate that
reaches the target starts the original problem; else the target is reported :class:`Unreachable` with that
closest exact approach and its test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dynamics import Inputs, PiecewiseConstant, SimulationFailed

from .collocation import input_bounds
from .objectives import MinimizeFinalOutput
from .problem import FreeTime, OcpProblem
from .solution import Solution, SolveFailed
from .switching import (
    HYPEREXTENSION,
    BangBang,
    ExactSwitching,
    arcs_control,
    bang_bang_structure,
    shoot_switches,
    simulate_exact,
)

UNREACHABLE = "Unreachable_Target"
"""The status of :class:`Unreachable` (next to IPOPT's own statuses in records and sweep tables)."""


class Unreachable(SolveFailed):
    """No input the solver found reaches the target: ``best`` is the smallest limit state any of them reached on
    the exact model (:func:`exact_approach`). Every candidate is a local optimum at best, so this is the solver's
    best evidence, not a proof."""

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


FIRST_ORDER_WINDOWS = 20
"""Windows of ``[0, T]`` on which :func:`first_order_check` moves each input off its bound (plus one at each
switch)."""

FIRST_ORDER_STEP = 0.05
"""How far [input units, of 1] :func:`first_order_check` moves an input off its bound on one window."""

FIRST_ORDER_NOISE = 1e-9
"""[rad] A perturbed ``φ(T)`` lower than the shot's by more than this breaks the first-order condition; the exact
simulations (rtol 1e-10) agree to about 1e-10 rad."""


@dataclass(frozen=True)
class FirstOrder:
    """The first-order test of a bang-bang reachability shot on the exact model over every input, not only its
    arcs: each input moved :data:`FIRST_ORDER_STEP` off its bound on each of ``windows`` windows, one at a time,
    and ``T`` moved by one window's tenth ``dt`` [s] either way (only earlier at the horizon's end). ``lowered``
    lists the input moves that lowered ``φ(T)`` (input, window start and end [s], change [rad]) and
    ``smallest_rise`` is the least change any input move gave [rad]; ``time_change`` the least change a move of
    ``T`` gave. The test ``holds`` when no move lowers ``φ(T)`` by more than :data:`FIRST_ORDER_NOISE`: the
    discretised necessary condition of a minimum (Pontryagin's: each input at the bound its switching function
    asks for, ``T`` stationary or at its bound)."""

    windows: int
    lowered: tuple[tuple[str, float, float, float], ...]
    smallest_rise: float
    at_horizon: bool
    dt: float
    time_change: float
    phi_final: float = math.nan
    """``φ(T)`` [rad] under the tested input."""
    best_move: Inputs | None = None
    """The input with the move that lowered ``φ(T)`` most (``None`` when none did): a closer approach, simulated."""

    @property
    def holds(self) -> bool:
        return not self.lowered and self.time_change >= -FIRST_ORDER_NOISE

    def describe(self) -> str:
        if self.lowered:
            name, a, b, d = min(self.lowered, key=lambda x: x[3])
            return (
                f"not first-order optimal: {name} moved {FIRST_ORDER_STEP:g} off its bound on [{a:.3g}, {b:.3g}] s "
                f"lowers phi(T) by {-d:.2g}"
            )
        if not self.holds:
            return f"not first-order optimal: moving T by {self.dt:.2g} s lowers phi(T) by {-self.time_change:.2g}"
        end = (
            "phi still falling at the horizon's end: a longer horizon gets closer"
            if self.at_horizon
            else f"and moving T by {self.dt:.2g} s either way raises it"
        )
        return (
            f"first-order optimal on the exact model: moving any input {FIRST_ORDER_STEP:g} off its bound on any of "
            f"{self.windows} windows raises phi(T) (by at least {self.smallest_rise:.2g} rad), {end}"
        )


def first_order_check(
    reach: OcpProblem, arcs: tuple[BangBang, ...], T: float, windows: int = FIRST_ORDER_WINDOWS
) -> FirstOrder:
    """:class:`FirstOrder` of the bang-bang input ``arcs`` up to ``T`` [s] for ``reach`` (min ``φ(T)``): the
    windows are ``windows`` equal parts of ``[0, T]`` cut at every switch, and each input is moved into its range on
    each."""
    model, name = reach.model, reach.model.limit_state
    upper = reach.final_time.upper if isinstance(reach.final_time, FreeTime) else T
    at_horizon = T >= upper * (1 - 1e-9)
    dt = T / windows / 10
    lows, highs = input_bounds(reach)
    edges = np.unique(np.concatenate([np.linspace(0.0, T, windows + 1), *[np.array(b.switches) for b in arcs]]))
    mids = 0.5 * (edges[:-1] + edges[1:])
    base = np.array([[b.values[int(np.searchsorted(b.switches, m, side="right"))] for m in mids] for b in arcs])

    def run(levels: np.ndarray, until: float) -> Any:
        ends = np.concatenate([edges[:-1], [until]])
        control = Inputs(model.input_names, {b.name: PiecewiseConstant(ends, levels[i]) for i, b in enumerate(arcs)})
        return simulate_exact(reach, control, until)

    nominal = run(base, T if at_horizon else T + dt)
    phi0 = float(nominal.value_at(name, T))
    later = [] if at_horizon else [float(nominal.value_at(name, T + dt))]
    time_change = min([float(nominal.value_at(name, T - dt)), *later]) - phi0
    lowered, changes, best = [], [], (0.0, None)
    for i, b in enumerate(arcs):
        for k in range(mids.size):
            levels = base.copy()
            at_low = abs(levels[i, k] - lows[i]) <= abs(levels[i, k] - highs[i])
            levels[i, k] += FIRST_ORDER_STEP * (highs[i] - lows[i]) * (1.0 if at_low else -1.0)
            change = float(run(levels, T).value_at(name, T)) - phi0
            if change < -FIRST_ORDER_NOISE:
                lowered.append((b.name, float(edges[k]), float(edges[k + 1]), change))
                if change < best[0]:
                    best = (change, levels)
            changes.append(change)
    moved = None
    if best[1] is not None:
        levels = best[1]
        moved = Inputs(model.input_names, {b.name: PiecewiseConstant(edges, levels[i]) for i, b in enumerate(arcs)})
    return FirstOrder(
        mids.size * len(arcs), tuple(lowered), float(min(changes)), at_horizon, dt, time_change, phi0, moved
    )


@dataclass(frozen=True)
class ExactApproach:
    """The closest approach to the target found on the exact (unsmoothed) model: the smallest limit state ``phi``
    [its unit] any candidate input reached there, the input in words with its first-order test (``how``) and as a
    control (``control``, to start the problem from when it reaches the target), and what the burst search's
    closest burst reaches on the exact model (``burst``)."""

    phi: float
    how: str
    control: Inputs | None
    burst: float


def full_excitation(problem: OcpProblem) -> tuple[BangBang, ...]:
    """The burst search's input never switched off: the model's first input at its upper bound throughout, every
    other input at its lower bound."""
    lows, highs = input_bounds(problem)
    names = problem.model.input_names
    return tuple(BangBang(name, (float(highs[0] if i == 0 else lows[i]),), ()) for i, name in enumerate(names))


def exact_approach(reach: OcpProblem, optimum: Solution | None, burst: Inputs, replayed: float) -> ExactApproach:
    """The closest approach on the exact model among: the reachability optimum's replay (``replayed``, its smallest
    limit state; no ``optimum`` when its solve failed), the closest burst and :func:`full_excitation` simulated
    there over the horizon (the latter's best ``T`` is where its ``φ`` is smallest: ``min φ(T)`` over ``T`` alone),
    and the reachability problem shot there (:func:`~ocp.switching.shoot_switches`) with the optimum's own bang-bang
    arcs when it has them. The best, when it is full excitation or a converged shot, gets
    :func:`first_order_check`. The smoothed model the mesh solves can reach where the exact one cannot (the complete
    model at ``Bm`` = 500: ``φ`` = 0.0029 against 0.0099 rad under full excitation for 1 s), so only exact-model
    numbers are evidence of how close the leg gets."""
    name = reach.model.limit_state
    horizon = reach.final_time.upper if isinstance(reach.final_time, FreeTime) else float(reach.final_time)
    full = full_excitation(reach)

    def lowest(control: Inputs) -> tuple[float, float]:
        """The smallest limit state under ``control`` on the exact model over the horizon, and when [s]."""
        try:
            traj = simulate_exact(reach, control, horizon)
        except SimulationFailed:
            return math.nan, math.nan
        phi, t = traj.extremum(name, "min")
        return float(phi), float(t)

    def until(T: float) -> str:
        return f"T = {T:.4g} s" + (" (the horizon's end)" if T >= horizon * (1 - 1e-9) else "")

    # each candidate: the smallest limit state, the input in words, as a control, its bang-bang arcs and T when it
    # is a local optimum of the exact model's reachability among inputs with those arcs
    candidates: list[tuple[float, str, Inputs | None, tuple[tuple[BangBang, ...], float] | None]] = []
    if optimum is not None:
        candidates.append((replayed, f"the reachability optimum's replay, T = {optimum.t_final:.4g} s", None, None))
    on_burst, _ = lowest(burst)
    if math.isfinite(on_burst):
        candidates.append((on_burst, "the closest full-excitation burst", burst, None))
    constant = arcs_control(reach.model, full, [np.array([]) for _ in full], horizon)
    phi, t_best = lowest(constant)
    if math.isfinite(phi):
        words = f"{ExactSwitching.phrase(full)}, {until(t_best)}, simulated on the exact model"
        candidates.append((phi, words, constant, (full, t_best)))
    own = bang_bang_structure(optimum) if optimum is not None else None
    if own is not None and own != full:
        shot = shoot_switches(optimum, reach, structure=own)
        if shot is not None and math.isfinite(shot.min_limit_state):
            converged = shot.success and shot.min_limit_state >= -HYPEREXTENSION
            words = f"{shot.arcs_phrase()}, {until(shot.t_final)}, shot on the exact model: "
            words += "converged" if converged else shot.message
            local = (shot.inputs, shot.t_final) if converged else None
            candidates.append((shot.min_limit_state, words, shot.control(reach.model), local))
    if not candidates:
        return ExactApproach(math.nan, "no simulation on the exact model finished", None, on_burst)
    # the smallest, preferring among those within the simulations' noise of it one the first-order test can check
    least = min(c[0] for c in candidates)
    near = [c for c in candidates if c[0] <= least + FIRST_ORDER_NOISE]
    phi, how, control, local = next((c for c in near if c[3] is not None), near[0])
    first = first_order_check(reach, *local) if local is not None else None
    if first is not None:
        how = f"{how}; {first.describe()}"
        if first.best_move is not None:
            # the test's best move is a closer approach, simulated on the exact model: it is reported as the closest
            phi = first.phi_final + min(m[3] for m in first.lowered)
            how = f"{how}, to {name}(T) = {phi:.5f}: that input is the closest found"
            control = first.best_move
    return ExactApproach(phi, how, control, on_burst)
