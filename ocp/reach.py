"""Reachability: how far any admissible input can take the limit state, when no burst reaches a target.

The guess search of a problem with a target angle tries full-excitation bursts; when none reaches the target
(:class:`~ocp.guess.UnreachableByBurst`) that is not yet a proof that no input can. :func:`reachability_problem`
asks the question itself: minimise ``φ(T)`` over every admissible input and free ``T``, with the problem's own
model, start, bounds and horizon but without its terminal conditions. ``ocp.solve`` solves it; if its optimum
(replayed on the exact model) gets within :data:`~ocp.guess.REACH_TOL` of the target, the original problem is
solved from it. Otherwise the question is asked on the exact model (:func:`exact_approach`): full excitation and
the closest burst simulated there, the reachability problem shot there with the optimum's own bang-bang arcs, and
the best of them tested for first-order optimality over every input (:func:`first_order_check`) and, where the
test fails, a descent along its moves (:func:`descend`). A candidate that reaches the target starts the original
problem; else the target is reported :class:`Unreachable` with that
closest exact approach and its test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import partial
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
    interior: bool = False
    """Whether some input is between its bounds on some window (it was then moved either way)."""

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
        how = "within its bounds" if self.interior else "off its bound"
        return (
            f"first-order optimal on the exact model: moving any input {FIRST_ORDER_STEP:g} {how} on any of "
            f"{self.windows} windows raises phi(T) (by at least {self.smallest_rise:.2g} rad), {end}"
        )


def first_order_check(
    reach: OcpProblem, arcs: tuple[BangBang, ...], T: float, windows: int = FIRST_ORDER_WINDOWS
) -> FirstOrder:
    """:class:`FirstOrder` of the bang-bang input ``arcs`` up to ``T`` [s] for ``reach`` (min ``φ(T)``): the
    windows are ``windows`` equal parts of ``[0, T]`` cut at every switch, and each input is moved into its range on
    each."""
    grid = _Grid(reach, arcs, T, windows)
    return grid.test(grid.base, T)[0]


BOUND_NEAR = 1e-9
"""An input level within this share of its range from a bound is at that bound (:class:`_Grid`'s test moves it
into its range only)."""

DESCENT_STEPS = 30
"""Most moves :func:`descend` makes. A move changes one input's level on one window, or ``T``, and doubles the
change while ``φ(T)`` falls; each round of moves starts with a test (one simulation per input and window)."""

DESCENT_SIMULATIONS = 400
"""After a test, :func:`descend` stops once it has run this many simulations: its measured descents took 155
(the antagonist, 23 s where CVODES retries with Adams under sustained activation) and 206 (1.6 s), and a round
of the two-input test is 41 (docs/decisions.md#reach-descent)."""


class _Grid:
    """Piecewise-constant inputs on the windows of :func:`first_order_check` (``levels``: one row per input, one
    column per window), simulated on the exact model; ``simulations`` counts them."""

    def __init__(self, reach: OcpProblem, arcs: tuple[BangBang, ...], T: float, windows: int):
        self.reach, self.arcs = reach, arcs
        self.upper = reach.final_time.upper if isinstance(reach.final_time, FreeTime) else T
        self.dt = T / windows / 10
        self.lows, self.highs = input_bounds(reach)
        edges = np.linspace(0.0, T, windows + 1)
        self.edges = np.unique(np.concatenate([edges, *[np.array(b.switches) for b in arcs]]))
        mids = 0.5 * (self.edges[:-1] + self.edges[1:])
        self.base = np.array(
            [[b.values[int(np.searchsorted(b.switches, m, side="right"))] for m in mids] for b in arcs]
        )
        self.simulations = 0

    def control(self, levels: np.ndarray, until: float) -> Inputs:
        """The input of ``levels``, its last window ending at ``until``."""
        ends = np.concatenate([self.edges[:-1], [until]])
        names = self.reach.model.input_names
        return Inputs(names, {b.name: PiecewiseConstant(ends, levels[i]) for i, b in enumerate(self.arcs)})

    def run(self, levels: np.ndarray, until: float, x0: np.ndarray | None = None, t0: float = 0.0) -> Any:
        """``levels`` simulated on the exact model to ``until`` (from ``x0`` at ``t0``), counted."""
        self.simulations += 1
        return simulate_exact(self.reach, self.control(levels, until), until, x0, t0)

    def phi(self, levels: np.ndarray, T: float, nominal: Any = None, k: int = 0) -> float:
        """``φ(T)`` under ``levels``; given the ``nominal`` trajectory of inputs equal to ``levels`` before window
        ``k``, simulated from that window's start on (each window's start is a restart of the integrator, so the
        state there is the one a simulation from ``t = 0`` reaches: the same numbers, in less time)."""
        name = self.reach.model.limit_state
        if nominal is None or k == 0:
            return float(self.run(levels, T).value_at(name, T))
        t0 = float(self.edges[k])
        at = int(np.searchsorted(nominal.t, t0))
        x0 = np.array([nominal.states[s][at] for s in self.reach.model.state_names])
        if nominal.t[at] != t0:  # not a sample: the dense output there
            x0 = nominal.state_at(t0)
        return float(self.run(levels, T, x0, t0).value_at(name, T))

    def test(self, levels: np.ndarray, T: float) -> tuple[FirstOrder, list[tuple[float, int, int, float]], float]:
        """The test at ``levels`` and ``T``, its input moves that lowered ``φ(T)`` (change [rad], input, window, new
        level; the largest fall first) and its better move of ``T`` (signed [s]). An input at a bound moves into
        its range; one between its bounds either way (the lower ``φ(T)`` counts)."""
        name = self.reach.model.limit_state
        at_horizon = T >= self.upper * (1 - 1e-9)
        dt = min(self.dt, T - self.edges[-2]) if T > self.edges[-2] else 0.0
        nominal = self.run(levels, T if at_horizon else T + dt)
        phi0 = float(nominal.value_at(name, T))
        times = [(-dt, float(nominal.value_at(name, T - dt)))]
        if not at_horizon:
            times.append((dt, float(nominal.value_at(name, T + dt))))
        time_move, time_phi = min(times, key=lambda m: m[1])
        lowered, moves, changes, interior = [], [], [], False
        for i, b in enumerate(self.arcs):
            lo, hi = self.lows[i], self.highs[i]
            step = FIRST_ORDER_STEP * (hi - lo)
            for k in range(levels.shape[1]):
                v = levels[i, k]
                near_lo, near_hi = v - lo <= BOUND_NEAR * (hi - lo), hi - v <= BOUND_NEAR * (hi - lo)
                ways = [1.0] if near_lo else [-1.0] if near_hi else [1.0, -1.0]
                interior = interior or len(ways) == 2
                tried = []
                for way in ways:
                    moved = levels.copy()
                    moved[i, k] = min(max(v + way * step, lo), hi)
                    tried.append((self.phi(moved, T, nominal, k) - phi0, float(moved[i, k])))
                change, level = min(tried)
                if change < -FIRST_ORDER_NOISE:
                    lowered.append((b.name, float(self.edges[k]), float(self.edges[k + 1]), change))
                    moves.append((change, i, k, level))
                changes.append(change)
        moves.sort()
        best = None
        if moves:
            best = levels.copy()
            best[moves[0][1], moves[0][2]] = moves[0][3]
        first = FirstOrder(
            levels.size,
            tuple(lowered),
            float(min(changes)),
            at_horizon,
            self.dt,
            time_phi - phi0,
            phi0,
            self.control(best, T) if best is not None else None,
            interior,
        )
        return first, moves, time_move

    def descent(self, levels: np.ndarray, T: float, phi: float, made: int, test: FirstOrder, ended: str) -> Descent:
        """The :class:`Descent` that ended at ``levels`` and ``T``."""
        moved = tuple(
            (b.name, float(self.edges[k]), float(self.edges[k + 1]), float(levels[i, k]))
            for i, b in enumerate(self.arcs)
            for k in np.flatnonzero(levels[i] != self.base[i])
        )
        return Descent(phi, self.control(levels, T), T, made, self.simulations, test, ended, moved)

    def along(self, levels: np.ndarray, i: int, k: int, level: float, T: float, phi: float) -> tuple[np.ndarray, float]:
        """``levels`` with input ``i`` on window ``k`` moved to ``level`` and on (:func:`_doubled`, within the
        input's bounds); ``levels`` and ``phi`` unchanged if the first move does not lower ``φ(T)``."""

        def at(value: float) -> float:
            moved = levels.copy()
            moved[i, k] = value
            return self.phi(moved, T)

        start = float(levels[i, k])
        value, phi = _doubled(start, level - start, self.lows[i], self.highs[i], at, phi)
        if value == start:
            return levels, phi
        moved = levels.copy()
        moved[i, k] = value
        return moved, phi


def _doubled(
    start: float, delta: float, lo: float, hi: float, phi_at: Any, phi: float, first: float | None = None
) -> tuple[float, float]:
    """The line search of :func:`descend`: from ``start`` by ``delta``, the move doubled while ``φ(T)``
    (``phi_at(value)``; ``first`` when the first move's is known) falls below ``phi`` by more than
    :data:`FIRST_ORDER_NOISE`, within ``[lo, hi]``; the last value that lowered it (``start`` if none) and its
    ``φ(T)``."""
    best, known = start, first
    while True:
        value = min(max(start + delta, lo), hi)
        if value == best:
            return best, phi
        lower = known if known is not None else phi_at(value)
        known = None
        if not lower < phi - FIRST_ORDER_NOISE:
            return best, phi
        best, phi, delta = value, lower, 2.0 * delta


@dataclass(frozen=True)
class Descent:
    """Where :func:`descend` ended: ``phi`` (``φ(T)`` there [rad]), the input (``control``) and ``T``, the moves it
    made (``steps``), the simulations, and the first-order test there (``test``, the last one run)."""

    phi: float
    control: Inputs
    T: float
    steps: int
    simulations: int
    test: FirstOrder
    ended: str = ""
    """Why it stopped short of a test that holds: ``moves spent``, ``simulations spent`` or ``stalled`` (the test's
    moves, made one by one, lowered ``φ(T)`` no more); empty when the test holds."""
    moved: tuple[tuple[str, float, float, float], ...] = ()
    """The windows whose input it changed: input, window start and end [s], level there."""

    def describe(self) -> str:
        ended = f", stopped: {self.ended}" if self.ended else ""
        where = ", ".join(f"{n} = {v:.3g} on [{a:.3g}, {b:.3g}] s" for n, a, b, v in self.moved)
        return (
            f"a descent along the test's moves ({self.steps} moves, {self.simulations} simulations{ended}: "
            f"{where or 'none'}) gets to phi(T) = {self.phi:.5f} rad at T = {self.T:.4g} s, where it is "
            f"{self.test.describe()}"
        )


def descend(
    reach: OcpProblem,
    arcs: tuple[BangBang, ...],
    T: float,
    windows: int = FIRST_ORDER_WINDOWS,
    steps: int = DESCENT_STEPS,
    simulations: int = DESCENT_SIMULATIONS,
) -> Descent:
    """From the bang-bang input ``arcs`` up to ``T`` [s], lower ``φ(T)`` on the exact model by the test's moves
    (:func:`first_order_check`'s windows): take the move that lowers it most, go on along it (its length doubled
    while ``φ(T)`` falls, within the input's bounds), then each of the test's other moves that still lowers it from
    there, and test again, until the test holds, ``steps`` moves are made or, after a test, ``simulations`` run. A
    coordinate descent over piecewise-constant inputs and ``T``: it ends where no single move lowers ``φ(T)``, the
    test's certificate."""
    grid = _Grid(reach, arcs, T, windows)
    levels = grid.base.copy()
    made = 0
    while True:
        test, moves, time_move = grid.test(levels, T)
        if test.holds or made == steps or grid.simulations >= simulations:
            ended = "" if test.holds else "moves spent" if made == steps else "simulations spent"
            return grid.descent(levels, T, test.phi_final, made, test, ended)
        phi = test.phi_final
        if moves and moves[0][0] <= test.time_change:
            # the test's moves in turn, each from where the last left off, before the next test (which certifies)
            before = made
            for _, i, k, level in moves:
                if made == steps:
                    break
                levels, lower = grid.along(levels, i, k, level, T, phi)
                made, phi = made + int(lower < phi), lower
            if made == before:  # the test's moves lower phi(T) no more when made one by one: its noise
                return grid.descent(levels, T, phi, made, test, "stalled")
        else:  # T: moved the same way, doubling while phi(T) falls, within (the last window, the horizon]
            made += 1
            lowest = min(grid.edges[-2] + grid.dt, T + time_move)
            T, _ = _doubled(T, time_move, lowest, grid.upper, partial(grid.phi, levels), phi, phi + test.time_change)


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
    :func:`first_order_check`; where that fails, :func:`descend` goes on along the test's moves, and its end is the
    closest approach. The smoothed model the mesh solves can reach where the exact one cannot (the complete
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
        if not first.holds:
            # a closer approach exists along the test's moves: descend along them, and report where that ends
            descent = descend(reach, *local)
            if descent.phi < phi:
                phi, control = descent.phi, descent.control
                how = f"{how}; {descent.describe()}; that input is the closest found"
    return ExactApproach(phi, how, control, on_burst)
