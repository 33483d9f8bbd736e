"""Exact switching times of bang-bang optima, by shooting on the exact model.

A piecewise-constant transcription can only switch an input at a mesh node; between nodes the optimiser puts an
intermediate value on the one interval that holds the switch (``n ≈ 0.67`` for one ms at ``n = 1`` and half a ms at
0), the mesh's approximation of a switch. :func:`bang_bang_structure` recognises such an optimum — every input at
one of its bounds except in short switch windows between arcs at different bounds, in short windows of noise
near an arc's bound (:data:`NOISE_SHARE`: the optimum a warm start reaches may keep an interval at 0.94 inside its
full arc, or a blip over its last intervals), which join the arc, and in short pulses between arcs at one bound,
read as a short arc at the other — and estimates each switch time so that the window keeps its ``∫u dt``.
:func:`shoot_switches` then takes the switch times (and a free final time) as the only unknowns, integrates the
exact, unsmoothed model under the ideal bang-bang inputs, and solves the small problem left: with as many unknowns
as terminal conditions (one switch and a free final time, the minimum-time case) the terminal conditions are a root
to find (MINPACK's hybrid method), otherwise the objective is optimised with the terminal conditions as equalities,
``φ ≥ 0`` and the problem's path bounds on the replayed path (SLSQP). The result (:class:`ExactSwitching`) gives the
switch times, the final time, the objective and the exact model's terminal miss.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import minimize, root

from dynamics import Inputs, PiecewiseConstant, SimulationFailed, Trajectory, simulate

from .collocation import input_bounds
from .problem import BOUND_SLACK, FreeTime, OcpProblem
from .replay import terminal_tolerance
from .shot_polish import (
    ACTIVE_BOUND_ROUNDING,
    FAILED_COST,
    earliest_form,
    inactive,
    newton_polished,
    path_bounds,
    polished,
)
from .solution import Solution

BOUND_TOLERANCE = 1e-3
"""An input within this of a bound counts as at the bound."""

MIN_ARC = 3
"""A bang arc inside the horizon spans at least this many intervals (the first and last may be shorter); shorter
runs at a bound belong to a switch window."""

HYPEREXTENSION = 1e-7
"""How far [rad] below 0 the exact model's limit state may go on the shooting's path (its integration noise)."""

PULSE_SHARE = 0.5
"""A short window between two arcs at one bound is a pulse (an arc at the other bound) when its mean distance from
their bound is at least this share of the input's range: closer to the other bound than to theirs. Nearer, and
not noise (:data:`NOISE_SHARE`), it is neither: not bang-bang."""

ROOT_TOLERANCE = 1e-9
"""Terminal residuals (in units of each state's scale) below which the root counts as found even when MINPACK
reports no progress: it is then at the simulations' noise (rtol 1e-10)."""

WINDOW_SHARE = 0.02
"""A switch window may span at most this share of the final time, or :data:`WINDOW_INTERVALS` intervals if longer."""

WINDOW_INTERVALS = 3
"""A switch window of this many intervals is always short enough: a switch smoothed by the mesh leaves intermediate
values on the intervals beside it, the last one within a few thousandths of the bound (the minimal model's untimed
max-force optima in a Bm sweep: 0.34, 0.966, 0.998 over three 6.9 ms intervals, 21 ms against 2 % of its 0.58 s)."""

POLISHED_SHOT_SIMULATIONS = 250
"""The simulations SLSQP may spend on a timing shot off its bounds, which :func:`~ocp.shot_polish.earliest` then
finishes from where SLSQP stopped. With the budget of 500 the simplified complete model's timing spent 431 on SLSQP
alone, against 208; on an active bound SLSQP must converge for :func:`~ocp.shot_polish.newton_polished`, and keeps
the full budget."""

MAX_SHOT_SIMULATIONS = 500
"""The simulations an SLSQP shooting may spend before it stops unconverged: converged shootings of the max-force
timing took 112-343 (the reduced model's, which ends on ``φ = 0``, 343 on one CPU and under 250 on another), and an
unconverged one of a 1 -> 0 -> 1 -> 0 input went on for 1009 (120 s) inside its bounds
(docs/decisions.md#exact-maximum-lead, #shot-budget)."""

FEASIBLE_TERMINAL = 1e-6
"""How far (in its scale) a terminal condition may miss for a simulated point to count as feasible, when an
unconverged SLSQP shooting reports the best feasible point it simulated rather than where it stopped."""

SHOT_CACHE = 32
"""Simulations a shooting keeps, the most recent: SLSQP asks for the cost, the constraints and their finite
differences at the same few points in turn, and a dense trajectory at ``rtol`` 1e-10 holds megabytes (an unbounded
cache filled the machine's memory on a maximisation that took hundreds of steps)."""

NOISE_SHARE = 0.25
"""A short window (at most :data:`WINDOW_SHARE` of ``T``) between two arcs at the same bound, or before the first or
after the last arc, whose mean distance from that bound is below this share of the input's range is the mesh's
noise, not a switch: it joins the arc(s). Measured on the complete model's min-time optima that a sweep or a resumed
sweep reaches (docs/certified.md): single intervals at ``n`` = 0.943, 0.992, 0.932 inside the full arc and
re-excitation blips of 0.058–0.281 over the last two intervals, mean distances 0.008–0.19. A short window between
two arcs at one bound that is closer to the other bound (:data:`PULSE_SHARE`) is a short pulse: an arc at the other
bound keeping its ``∫u dt``
(the complete model's untimed max-force optimum: 0.238, 0.969 over two 6.8 ms intervals between off arcs), which
the shooting may then go without (docs/decisions.md#short-pulse)."""


@dataclass(frozen=True)
class BangBang:
    """One input's bang-bang structure: the bound ``values`` of its arcs, in order, and the estimated ``switches``
    between them [s] (one fewer than the arcs)."""

    name: str
    values: tuple[float, ...]
    switches: tuple[float, ...]


def bang_bang_structure(solution: Solution) -> tuple[BangBang, ...] | None:
    """Each input's bang-bang structure, or ``None`` if some input is not bang-bang (see the module docstring):
    an intermediate value outside a short window between two arcs (or near the first or last arc's bound)."""
    structure = []
    lows, highs = input_bounds(solution.problem)
    for i, name in enumerate(solution.model.input_names):
        found = _one_input(solution, solution.u[i], lows[i], highs[i])
        if found is None:
            return None
        values, switches = found
        structure.append(BangBang(name, values, switches))
    return tuple(structure)


def _one_input(
    solution: Solution, u: np.ndarray, lo: float, hi: float
) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
    """The arcs' bound values and the switch times of one input, or ``None`` if it is not bang-bang."""
    if hi - lo < BOUND_TOLERANCE:  # a fixed input: one arc
        return (float(lo),), ()
    label = np.where(np.abs(u - lo) < BOUND_TOLERANCE, 0, np.where(np.abs(u - hi) < BOUND_TOLERANCE, 1, -1))
    # bang arcs: runs of one bound at least MIN_ARC intervals long
    arcs: list[tuple[int, int, int]] = []  # (first, last, label)
    k = 0
    while k < u.size:
        j = k
        while j + 1 < u.size and label[j + 1] == label[k]:
            j += 1
        if label[k] >= 0 and (j - k + 1 >= MIN_ARC or k == 0 or j == u.size - 1):
            arcs.append((k, j, int(label[k])))
        k = j + 1
    nodes = solution.t
    arcs = _absorb_noise(arcs, u, nodes, lo, hi, solution.t_final)
    if not arcs or arcs[0][0] != 0 or arcs[-1][1] != u.size - 1:
        return None
    values, switches = [lo if arcs[0][2] == 0 else hi], []
    for (_, end, a), (start, _, b) in zip(arcs[:-1], arcs[1:], strict=True):
        t0, t1 = nodes[end + 1], nodes[start]
        if t1 - t0 > WINDOW_SHARE * solution.t_final and start - end - 1 > WINDOW_INTERVALS:
            return None
        va, vb = (lo, hi)[a], (lo, hi)[b]
        h = np.diff(nodes)[end + 1 : start]
        if a == b:
            # a short pulse toward the other bound between two arcs at one bound, if closer to it than to theirs
            if float(np.sum(h * np.abs(u[end + 1 : start] - va))) < PULSE_SHARE * (hi - lo) * float(np.sum(h)):
                return None
            switches.extend(_pulse(h, u[end + 1 : start], nodes[end + 1 : start], va, hi + lo - va))
            values.extend([hi + lo - va, va])
            continue
        # the switch that keeps the window's integral: va on [t0, ts), vb on [ts, t1)
        share = float(np.sum(h * (u[end + 1 : start] - vb)) / (va - vb)) if h.size else 0.0
        switches.append(t0 + min(max(share, 0.0), t1 - t0))
        values.append(vb)
    return tuple(float(v) for v in values), tuple(switches)


def _pulse(h: np.ndarray, u: np.ndarray, starts: np.ndarray, base: float, other: float) -> tuple[float, float]:
    """The switch times of a short arc at ``other`` that keeps a window's ``∫u dt`` (intervals of lengths ``h``
    from ``starts``, the arcs on either side at ``base``): as long as the window's excess over ``base``, centred on
    its centroid, inside the window."""
    weight = h * (u - base) / (other - base)
    length = float(np.sum(weight))
    centre = float(np.sum(weight * (starts + 0.5 * h)) / length)
    t0, t1 = float(starts[0]), float(starts[-1] + h[-1])
    first = min(max(centre - 0.5 * length, t0), t1 - length)
    return first, first + length


def _absorb_noise(
    arcs: list[tuple[int, int, int]], u: np.ndarray, nodes: np.ndarray, lo: float, hi: float, T: float
) -> list[tuple[int, int, int]]:
    """``arcs`` (first interval, last interval, bound label) with each :data:`NOISE_SHARE` window joined to its arcs:
    between two arcs at the same bound, before the first arc and after the last."""
    if not arcs:
        return arcs
    h = np.diff(nodes)

    def noise(first: int, last: int, label: int) -> bool:
        """Whether intervals ``first..last`` are a short window near the bound ``label`` (mean distance, by length)."""
        if last < first:
            return True
        span = float(np.sum(h[first : last + 1]))
        bound = (lo, hi)[label]
        distance = float(np.sum(h[first : last + 1] * np.abs(u[first : last + 1] - bound))) / span
        return span <= WINDOW_SHARE * T and distance < NOISE_SHARE * (hi - lo)

    merged = [arcs[0]]
    for start, end, label in arcs[1:]:
        p_start, p_end, p_label = merged[-1]
        if label == p_label and noise(p_end + 1, start - 1, label):
            merged[-1] = (p_start, end, label)
        else:
            merged.append((start, end, label))
    first, last = merged[0], merged[-1]
    if first[0] > 0 and noise(0, first[0] - 1, first[2]):
        merged[0] = (0, first[1], first[2])
    if last[1] < u.size - 1 and noise(last[1] + 1, u.size - 1, last[2]):
        merged[-1] = (merged[-1][0], u.size - 1, last[2])
    return merged


@dataclass(frozen=True)
class ExactSwitching:
    """The bang-bang optimum on the exact model: each input's arc values and switch times [s], the final time
    [s], the objective, the terminal miss (state: exact value − target), the smallest limit state on the path,
    whether SLSQP converged (``success``, ``message``), the simulations it took and the seconds. ``mesh_switches``
    and ``mesh_t_final`` are the collocation solution's estimates it started from; ``finals`` the quantities the
    objective reads and the terminal conditions name, at the final time of the exact trajectory (e.g.
    ``{"Ft": ...}`` for a maximised ``Ft(T)`` or a timed one), and
    ``peaks`` their largest values over it (the peak force of an impulse, whose objective reads ``Ft`` along)."""

    inputs: tuple[BangBang, ...]
    t_final: float
    objective: float
    terminal_miss: dict[str, float]
    min_limit_state: float
    success: bool
    message: str
    simulations: int
    seconds: float
    mesh_switches: tuple[tuple[float, ...], ...]
    mesh_t_final: float
    finals: dict[str, float] = field(default_factory=dict)
    peaks: dict[str, float] = field(default_factory=dict)
    bound_violations: dict[str, float] = field(default_factory=dict)
    removed: tuple[str, ...] = ()
    """The mesh's arcs this shot goes without, in words (:func:`shoot_reduced`): each ``n = 0 on [a, b] s``, or
    ``wait at rest on [0, w] s``."""
    note: str = ""
    """What a reader must know about the problem this shot solved, when it is not the one the answer names (the
    max-force peak timed at the mesh's maximum because its timing at the exact maximum did not converge)."""

    @property
    def switch_times(self) -> dict[str, tuple[float, ...]]:
        return {b.name: b.switches for b in self.inputs}

    def describe(self) -> dict[str, Any]:
        return {
            "switch_times": {b.name: list(b.switches) for b in self.inputs},
            "arc_values": {b.name: list(b.values) for b in self.inputs},
            "t_final": self.t_final,
            "objective": self.objective,
            "terminal_miss": self.terminal_miss,
            "min_limit_state": self.min_limit_state,
            "success": self.success,
            "message": self.message,
            "simulations": self.simulations,
            "seconds": self.seconds,
            "mesh_switch_times": {b.name: list(s) for b, s in zip(self.inputs, self.mesh_switches, strict=True)},
            "finals": self.finals,
            "peaks": self.peaks,
            "bound_violations": self.bound_violations,
            "mesh_t_final": self.mesh_t_final,
            "removed_arcs": list(self.removed),
            "note": self.note,
        }

    def control(self, model: Any) -> Inputs:
        """This shot's bang-bang input (each input's arcs at its exact switch times, up to ``t_final``)."""
        return arcs_control(model, self.inputs, [np.array(b.switches) for b in self.inputs], self.t_final)

    def arcs_phrase(self) -> str:
        """This shot's input in words (:meth:`phrase`)."""
        return self.phrase(self.inputs)

    @staticmethod
    def phrase(arcs: tuple[BangBang, ...]) -> str:
        """Bang-bang inputs in words: ``n = 1 throughout`` or ``n 1 -> 0 -> 1 at 0.141, 0.547 s``, each input's."""
        return "; ".join(_arcs_words(b) for b in arcs)

    def trajectory(self, problem: OcpProblem) -> Trajectory:
        """The exact model's trajectory under this shot's ideal bang-bang inputs, from ``problem``'s initial state
        to the shot's final time (the simulation the shooting ended on, for a figure)."""
        return _simulate_arcs(problem, self.inputs, [np.array(b.switches) for b in self.inputs], self.t_final)

    def misses(self, model: Any) -> list[str]:
        """What keeps this shot from certifying its problem's answer, in words (empty: it certifies it). The shot's
        control is the ideal bang-bang one simulated on the exact model, so its trajectory is the exact model's by
        construction; it certifies the answer when SLSQP (or the root) converged, every terminal condition holds
        within the replay's tolerance (:func:`ocp.replay.terminal_tolerance`), the limit state stays above
        ``−HYPEREXTENSION`` and every path bound of the problem holds within :data:`BOUND_SLACK` of its scale."""
        out = [] if self.success else [f"the exact shooting did not converge ({self.message})"]
        for name, miss in self.terminal_miss.items():
            allowed = terminal_tolerance(model, name)
            if not abs(miss) <= allowed:
                out.append(f"the exact shot misses {name}(T) by {miss:.2g} (tolerance {allowed:g})")
        if model.limit_state is not None and not self.min_limit_state >= -HYPEREXTENSION:
            out.append(f"the exact shot's {model.limit_state} goes to {self.min_limit_state:.3g}")
        for name, excess in self.bound_violations.items():
            if not excess <= BOUND_SLACK * (1.0 + ACTIVE_BOUND_ROUNDING) * model.scale(name):
                out.append(f"the exact shot's {name} passes its bound by {excess:.3g} {model.unit(name)}")
        return out


class _TrajectoryQuantities:
    """What an objective reads (:class:`ocp.objectives.Quantities`), from a simulated trajectory: samples and
    trapezoidal weights."""

    def __init__(self, traj: Trajectory, T: float, time_scale: float) -> None:
        self.traj, self.T, self.time_scale = traj, T, time_scale
        t = traj.t
        w = np.zeros_like(t)
        w[1:] += 0.5 * np.diff(t)
        w[:-1] += 0.5 * np.diff(t)
        self._w = w

    def final(self, name: str) -> float:
        return self.traj.value_at(name, self.T)

    def along(self, name: str) -> np.ndarray:
        return np.asarray(self.traj[name])[None, :]

    def weights(self) -> np.ndarray:
        return self._w[None, :]

    def times(self) -> np.ndarray:
        return np.asarray(self.traj.t)[None, :]

    def scale(self, name: str) -> float:
        return self.traj.model.scale(name)


def shoot_switches(
    solution: Solution,
    problem: OcpProblem | None = None,
    structure: tuple[BangBang, ...] | None = None,
    fallback: ExactSwitching | None = None,
    reduce: bool = False,
) -> ExactSwitching | None:
    """The exact switching times of ``solution``'s bang-bang optimum for ``problem`` (default the solution's own;
    pass the problem before the hyperextension guard backed ``φ ≥ 0`` off: the shooting runs on the exact model and
    needs no back-off), or ``None`` when it is not bang-bang or has nothing to move (no switch and a fixed final time;
    with a free final time and constant inputs, ``T`` alone is shot).

    The shooting starts from the mesh's switch times and final time (from a ``fallback``'s when ``structure`` is its
    arcs and switch times). When that does not converge it starts again, in turn: from a ``fallback``'s (an exact
    shot of the same arcs: the exact maximum a timing problem is re-posed from), then, when every input starts off
    and a free final time allows it, without the initial wait (every switch and ``T`` moved earlier by the first
    switch, the arcs that end there dropped: the hanging rest is not quite an equilibrium of the exact model, so a
    wait there can break a path bound such as the max-force extension's ``φ̇ ≤ 0``). The first converged shot is
    returned, else the first with a trajectory, with the simulations and seconds of all; its ``mesh_switches`` are
    the mesh's. With ``reduce``, the shot is then tried without each of its interior arcs (:func:`shoot_reduced`)."""
    structure = structure if structure is not None else bang_bang_structure(solution)
    problem = problem or solution.problem
    if structure is None or not (any(b.switches for b in structure) or problem.free_time):
        return None
    if fallback is not None and [b.values for b in fallback.inputs] != [b.values for b in structure]:
        raise ValueError("fallback: an exact shot of other arcs than the solution's bang-bang structure")
    # each start: its words, the arcs shot, the switch times and final time it starts from
    starts = [("the mesh's switching", structure, structure, solution.t_final)]
    if fallback is not None and structure == fallback.inputs:
        # the arcs and switch times are the exact optimum's own (it went without some of the mesh's): the mesh's
        # final time would be the only difference, and the farther start (docs/decisions.md#arc-reduction)
        starts = [("the exact optimum's switching", structure, fallback.inputs, fallback.t_final)]
        mesh = bang_bang_structure(solution)
        cut, wait = _cut_rest(problem, mesh) if mesh is not None else (mesh, 0.0)
        if wait > 0.0 and [b.values for b in cut] == [b.values for b in structure]:
            # the optimum went without the mesh's wait at rest only: the mesh's own switching, the wait cut, is
            # the nearer start (the complete peak's timing: 229 against 536 simulations)
            starts.insert(0, ("the mesh's switching without its initial wait", structure, cut, solution.t_final - wait))
    elif fallback is not None:
        starts.append(("the exact optimum's switching", structure, fallback.inputs, fallback.t_final))
    cut, rest = _cut_rest(problem, structure)
    if rest > 0.0:
        starts.append(("the mesh's switching without its initial wait", cut, cut, solution.t_final - rest))
    shots: list[ExactSwitching] = []
    for _, arcs, first, t_start in starts:
        shot = _shoot(solution, problem, arcs, first, t_start)
        shots.append(replace(shot, mesh_switches=tuple(b.switches for b in structure)))
        if shot.success:
            break
    if len(shots) == 1:
        chosen = shots[0]
    else:
        converged = [i for i, shot in enumerate(shots) if shot.success]
        simulated = [i for i, shot in enumerate(shots) if math.isfinite(shot.objective)]
        k = (converged or simulated or [0])[0]
        tried = "; ".join(f"from {starts[i][0]}: {shot.message}" for i, shot in enumerate(shots) if i != k)
        chosen = replace(
            shots[k],
            simulations=sum(shot.simulations for shot in shots),
            seconds=sum(shot.seconds for shot in shots),
            message=f"{shots[k].message} (from {starts[k][0]}; {tried})",
        )
    return shoot_reduced(solution, problem, chosen) if reduce else chosen


def without_arc(b: BangBang, k: int) -> BangBang:
    """``b`` without its interior arc ``k`` (``0 < k < len(b.values) − 1``): the arcs either side, at the same bound,
    join into one, and the two switches that bounded arc ``k`` go."""
    if not 0 < k < len(b.values) - 1:
        raise ValueError(f"arc {k} of {b.name} is not interior (arcs 1 to {len(b.values) - 2})")
    return BangBang(b.name, b.values[:k] + b.values[k + 2 :], b.switches[: k - 1] + b.switches[k + 1 :])


def _arc_words(b: BangBang, k: int, T: float) -> str:
    """Arc ``k`` of ``b`` in words: ``n = 0 on [0.0213, 0.0907] s``."""
    edges = (0.0, *b.switches, T)
    return f"{b.name} = {b.values[k]:g} on [{edges[k]:.4g}, {edges[k + 1]:.4g}] s"


REDUCTION_GAP = 0.1
"""A start without an arc is shot only when its objective is within this share of the shot's: from further below,
SLSQP climbs to another local optimum (the complete peak's 3-arc maximum of 2523.7 N without its off arc started at
581 N, and its shot took 64 simulations and 28 s, CVODES failing under the sustained activation)."""


def shoot_reduced(solution: Solution, problem: OcpProblem, shot: ExactSwitching) -> ExactSwitching:
    """``shot``, or a better converged shot of the same problem without one of its interior arcs (``shot`` converged
    or stopped with a finite objective: SLSQP stops when two switches meet, "Inequality constraints incompatible").

    The mesh's arcs are the smoothed model's: on the exact model one of them may not pay (the complete model's
    max-force peak: the mesh's early ``n = 0`` arc of 70 ms, at which SLSQP stopped although the objective rises as
    the arc shrinks to nothing). Each interior arc is dropped in turn, every later switch and a free final time
    moved earlier by its length (the motion after it starts that much earlier), and the start is simulated once;
    the most promising (best objective there, within :data:`REDUCTION_GAP` of the shot's; path bounds and terminal
    conditions are left to the shot) is shot, and replaces ``shot`` if it converges to a better objective, which is
    then reduced again the same way. With a free final time, a wait at rest (every input at its lower bound from
    ``t = 0``) is dropped the same way: the hanging rest is an equilibrium to 4e-5 N of ``Ft``, so the wait only
    costs the tie-break, and its switch is a direction SLSQP cannot see (docs/decisions.md#newton-polish). Only one
    shot per reduction: the others cost up to 18 s each on the complete model for nothing
    (docs/decisions.md#arc-reduction). The simulations and seconds are those of everything tried."""
    if not math.isfinite(shot.objective):
        return shot
    best, simulations, seconds = shot, shot.simulations, shot.seconds
    while True:
        started = time.perf_counter()
        ranked = []
        for b in best.inputs:
            for k in range(1, len(b.values) - 1):
                arcs, T, value, simulated = _reduced_start(problem, best, b, k)
                simulations += int(simulated)
                if math.isfinite(value):
                    ranked.append((value, _arc_words(b, k, best.t_final), arcs, T))
        arcs, wait = _cut_rest(problem, best.inputs)
        if wait > 0.0:
            value = _start_value(problem, arcs, best.t_final - wait)
            simulations += 1
            if math.isfinite(value):
                ranked.append((value, f"wait at rest on [0, {wait:.4g}] s", arcs, best.t_final - wait))
        seconds += time.perf_counter() - started
        sense = -1.0 if problem.objective.maximize else 1.0
        ranked = [r for r in ranked if sense * (r[0] - best.objective) <= REDUCTION_GAP * abs(best.objective)]
        if not ranked:
            break
        _, words, arcs, T = min(ranked, key=lambda r: sense * r[0])
        trial = _shoot(solution, problem, arcs, arcs, T)
        simulations, seconds = simulations + trial.simulations, seconds + trial.seconds
        if not (trial.success and problem.objective.better(trial.objective, best.objective)):
            break
        best = replace(trial, mesh_switches=shot.mesh_switches, removed=(*best.removed, words))
    if best is shot:
        return replace(shot, simulations=simulations, seconds=seconds)
    words = f"without the mesh's {', '.join(best.removed)}: objective {shot.objective:.7g} -> {best.objective:.7g}"
    return replace(best, simulations=simulations, seconds=seconds, message=f"{best.message} ({words})")


def _reduced_start(
    problem: OcpProblem, shot: ExactSwitching, b: BangBang, k: int
) -> tuple[tuple[BangBang, ...], float, float, bool]:
    """``shot``'s arcs without arc ``k`` of input ``b``, every later switch and a free final time moved earlier by
    that arc's length, with that final time, the objective there on the exact model (``nan`` if it cannot be
    simulated) and whether it was simulated (not when the moved switches leave ``(0, T)`` or their order)."""
    edges = (0.0, *b.switches, shot.t_final)
    begin, length = edges[k], edges[k + 1] - edges[k]
    shift = length if problem.free_time else 0.0

    def moved(c: BangBang) -> BangBang:
        c = without_arc(c, k) if c is b else c
        return BangBang(c.name, c.values, tuple(t - shift if t > begin else t for t in c.switches))

    arcs = tuple(moved(c) for c in shot.inputs)
    T = shot.t_final - shift
    if not _in_order([np.array(c.switches) for c in arcs], T):
        return arcs, T, math.nan, False
    return arcs, T, _start_value(problem, arcs, T), True


def _start_value(problem: OcpProblem, arcs: tuple[BangBang, ...], T: float) -> float:
    """The exact model's objective under ``arcs`` up to ``T`` (``nan`` when it cannot be simulated)."""
    switches = [np.array(c.switches) for c in arcs]
    if not _in_order(switches, T):
        return math.nan
    try:
        traj = _simulate_arcs(problem, arcs, switches, T)
    except (SimulationFailed, ValueError):
        return math.nan
    return exact_objective(problem, traj, T)


def _arcs_words(b: BangBang) -> str:
    if not b.switches:
        return f"{b.name} = {b.values[0]:g} throughout"
    values = " -> ".join(f"{v:g}" for v in b.values)
    return f"{b.name} {values} at {', '.join(f'{t:.4g}' for t in b.switches)} s"


def arcs_control(model: Any, arcs: tuple[BangBang, ...], switches: list[np.ndarray], T: float) -> Inputs:
    """Each input at its ``arcs`` values, switched at ``switches`` [s], up to ``T``: the bang-bang input itself."""
    controls = {
        b.name: PiecewiseConstant(np.concatenate([[0.0], s, [T]]), np.array(b.values))
        for b, s in zip(arcs, switches, strict=True)
    }
    return Inputs(model.input_names, controls)


def exact_objective(problem: OcpProblem, traj: Trajectory, T: float) -> float:
    """``problem``'s objective on an exact-model trajectory ending at ``T`` [s] (its samples, trapezoidal weights)."""
    return float(problem.objective.value(_TrajectoryQuantities(traj, T, problem.time_guess())))


def _in_order(switches: list[np.ndarray], T: float) -> bool:
    """Whether each input's switch times are strictly increasing inside ``(0, T)``: a control that exists."""
    return all(np.all(np.diff(np.concatenate([[0.0], s, [T]])) > 0.0) for s in switches)


def simulate_exact(
    problem: OcpProblem, control: Inputs, T: float, x0: np.ndarray | None = None, t0: float = 0.0
) -> Trajectory:
    """The exact (unsmoothed) model from ``problem``'s initial state (or ``x0`` at ``t0``) to ``T`` [s] under
    ``control`` (rtol 1e-10, atol 1e-11 of the scales: the tolerances of every exact-model check of a shot)."""
    return simulate(
        problem.model,
        problem.params,
        control,
        T,
        problem.initial_state() if x0 is None else x0,
        t0=t0,
        rtol=1e-10,
        atol_scale=1e-11,
        smoothing=None,
    )


def _simulate_arcs(problem: OcpProblem, arcs: tuple[BangBang, ...], switches: list[np.ndarray], T: float) -> Trajectory:
    """:func:`simulate_exact` under each input's ``arcs`` values, switched at ``switches``."""
    return simulate_exact(problem, arcs_control(problem.model, arcs, switches, T), T)


def _without_wait(arcs: BangBang, rest: float) -> BangBang:
    """``arcs`` moved ``rest`` [s] earlier, the first arc dropped when it ends at ``rest`` (the wait's arc)."""
    if arcs.switches and arcs.switches[0] <= rest:
        return BangBang(arcs.name, arcs.values[1:], tuple(t - rest for t in arcs.switches[1:]))
    return BangBang(arcs.name, arcs.values, tuple(t - rest for t in arcs.switches))


def _cut_rest(problem: OcpProblem, structure: tuple[BangBang, ...]) -> tuple[tuple[BangBang, ...], float]:
    """``structure`` without its wait at rest and the wait [s]: with a free final time, the arcs that end where every
    input leaves its lower bound dropped, the others moved that much earlier; ``structure`` and 0 when there is
    no wait or the final time is fixed."""
    wait = _leading_off(structure, input_bounds(problem)[0]) if problem.free_time else 0.0
    if wait <= 0.0:
        return structure, 0.0
    return tuple(_without_wait(b, wait) for b in structure), wait


def _leading_off(structure: tuple[BangBang, ...], lows: np.ndarray) -> float:
    """How long [s] every input stays at its lower bound from ``t = 0``: the earliest first switch of the inputs
    whose first arc is off (0 when some input starts above its lower bound, or none switches)."""
    firsts = []
    for b, lo in zip(structure, lows, strict=True):
        if abs(b.values[0] - lo) > BOUND_TOLERANCE:
            return 0.0
        if b.switches:
            firsts.append(b.switches[0])
    return min(firsts) if firsts else 0.0


def _shoot(
    solution: Solution,
    problem: OcpProblem,
    structure: tuple[BangBang, ...],
    first: tuple[BangBang, ...],
    t_start: float,
) -> ExactSwitching:
    """One shooting of ``problem`` over ``structure``'s arcs from the switch times of ``first`` and ``t_start`` (see
    :func:`shoot_switches`)."""
    model = problem.model
    free = problem.free_time
    counts = [len(b.switches) for b in structure]
    z0 = np.array([s for b in first for s in b.switches] + ([t_start] if free else []))
    scale = solution.t_final
    started = time.perf_counter()
    runs = [0]
    cache: OrderedDict[bytes, tuple[Trajectory | None, float]] = OrderedDict()
    lowest_T, highest_T = _time_range(problem)

    def unpack(z: np.ndarray) -> tuple[list[np.ndarray], float]:
        T = float(z[-1]) if free else float(problem.final_time)
        parts, k = [], 0
        for c in counts:
            parts.append(np.asarray(z[k : k + c]))
            k += c
        return parts, T

    def run(zs: np.ndarray) -> tuple[Trajectory | None, float]:
        key = zs.tobytes()
        if key in cache:
            cache.move_to_end(key)
        else:
            while len(cache) >= SHOT_CACHE:
                cache.popitem(last=False)
            z = zs * scale
            parts, T = unpack(z)
            if not _in_order(parts, T) or not lowest_T <= T <= highest_T:
                # switches out of order or outside (0, T), or T outside the problem's range: no such control (SLSQP's
                # order constraints keep it away; a step of a maximisation once asked for T = 3267 s, a trajectory of
                # 4 million points that filled the memory)
                cache[key] = (None, T)
                return cache[key]
            runs[0] += 1
            try:
                traj = _simulate_arcs(problem, structure, parts, T)
                traj.state_at(traj.t)  # builds every segment's dense output now: a sliver of a segment fails here
            except (SimulationFailed, ValueError):
                cache[key] = (None, T)
            else:
                cache[key] = (traj, T)
        return cache[key]

    objective = problem.objective
    sign = -1.0 if objective.maximize else 1.0

    best: dict[str, Any] = {"z": None, "cost": math.inf}  # the feasible point of lowest cost simulated so far

    def cost(zs: np.ndarray) -> float:
        traj, T = run(zs)
        if traj is None:
            return FAILED_COST
        value = sign * exact_objective(problem, traj, T) / value_scale
        if value < best["cost"] and feasible(zs):
            best.update(z=np.array(zs, dtype=float), cost=value)
        return value

    def feasible(zs: np.ndarray) -> bool:
        """Above the limit state (within HYPEREXTENSION), within the path bounds (BOUND_SLACK) and on the terminal
        conditions (FEASIBLE_TERMINAL)."""
        margins = path(zs)
        lowest = float(margins[0]) * (model.scale(limit) if limit is not None else 1.0)
        inside = bool(np.all(margins[1 : 1 + len(bounded)] >= -BOUND_SLACK * ACTIVE_BOUND_ROUNDING))
        misses = terminal(zs) if problem.terminal else np.zeros(1)
        return lowest >= -HYPEREXTENSION and inside and float(np.max(np.abs(misses))) <= FEASIBLE_TERMINAL

    def terminal(zs: np.ndarray) -> np.ndarray:
        traj, T = run(zs)
        if traj is None:
            return np.full(len(problem.terminal), 1e3)
        return np.array([(traj.value_at(n, T) - v) / model.scale(n) for n, v in problem.terminal.items()], dtype=float)

    limit = model.limit_state
    bounded = path_bounds(problem)

    def path(zs: np.ndarray) -> np.ndarray:
        traj, _ = run(zs)
        if limit is None:
            return np.array([-1.0 if traj is None else 0.0])
        # φ ≥ 0 on the path, the problem's path bounds (with BOUND_SLACK) and each input's switches in order within
        # [0, T]; the same length whether or not the simulation failed (SLSQP's finite differences need it: a
        # failed trial point crashed them)
        parts, T = unpack(zs * scale)
        order = np.concatenate([np.diff(np.concatenate([[0.0], s, [T]])) for s in parts]) / scale
        lowest = -1.0 if traj is None else traj.extremum(limit, "min")[0] / model.scale(limit)
        margins = [BOUND_SLACK - e / model.scale(n) if traj is not None else -1.0 for n, e in _excess(traj, bounded)]
        return np.concatenate([[lowest], margins, order])

    if problem.terminal and len(problem.terminal) == z0.size:
        # as many unknowns as terminal conditions (one switch and a free T, the minimum-time case): a root
        res = root(terminal, z0 / scale, method="hybr", options={"xtol": 1e-12})
        residual = float(np.max(np.abs(terminal(np.asarray(res.x)))))
        if not res.success and residual < ROOT_TOLERANCE:
            # MINPACK's step test fails at the integrator's noise level although the equations hold
            res.success, res.message = True, f"terminal residuals {residual:.1e} of their scales"
        if res.success and float(np.min(path(np.asarray(res.x)))) < -HYPEREXTENSION:
            res.success, res.message = False, "the exact model's path goes past the limit state or a path bound"
    else:
        value_scale = _value_scale(problem, solution, run(z0 / scale))  # what cost() divides by
        constraints = [{"type": "ineq", "fun": path}]
        if problem.terminal:
            constraints.append({"type": "eq", "fun": terminal})

        polish = earliest_form(problem, z0)

        def spent(zs: Any) -> None:
            if runs[0] >= MAX_SHOT_SIMULATIONS:
                raise StopIteration  # SciPy returns the current iterate, unconverged
            if polish and runs[0] >= POLISHED_SHOT_SIMULATIONS and inactive(path(np.asarray(zs)), problem):
                raise StopIteration  # shot_polish.earliest finishes a timing off its bounds from where SLSQP is

        res = minimize(
            cost,
            z0 / scale,
            method="SLSQP",
            bounds=[(0.0, highest_T / scale)] * (z0.size - int(free))  # the switches, then a free T
            + [(lowest_T / scale, highest_T / scale)] * int(free),
            constraints=constraints,
            options={"ftol": 1e-10, "maxiter": 100},
            callback=spent,
        )
        if runs[0] >= (POLISHED_SHOT_SIMULATIONS if polish else MAX_SHOT_SIMULATIONS) and not res.success:
            res.message = f"stopped after {runs[0]} simulations, its budget, before converging"
        if not res.success:
            # an unconverged SLSQP ends where it stopped, which may be worse than a point it simulated on the way:
            # report the best feasible point instead (the stopped iterate of one budget-limited maximisation held
            # 56 N where the search had passed 5482 N)
            if best["z"] is not None and best["cost"] < cost(np.asarray(res.x)):
                res.x = best["z"]
                res.message = f"{res.message}; the best feasible point it simulated is reported"
        if polish and run(np.asarray(res.x))[0] is not None:
            res = polished(res, problem, run, terminal, path, scale, (lowest_T / scale, highest_T / scale), runs, cost)
        elif not problem.terminal and res.success:
            res = newton_polished(res, cost, path, (lowest_T / scale, highest_T / scale) if free else None)
    z = np.asarray(res.x) * scale
    traj, T = run(np.asarray(res.x))
    parts, _ = unpack(z)
    exact = tuple(BangBang(b.name, b.values, tuple(float(v) for v in s)) for b, s in zip(structure, parts, strict=True))
    if traj is None:
        miss = {n: math.nan for n in problem.terminal}
        value, min_limit = math.nan, math.nan
        finals = {n: math.nan for n in dict.fromkeys((*objective.quantities(), *problem.terminal))}
        peaks = {n: math.nan for n in objective.quantities()}
        violations = {n: math.nan for n, _, _ in bounded}
    else:
        miss = {n: float(traj.value_at(n, T) - v) for n, v in problem.terminal.items()}
        value = exact_objective(problem, traj, T)
        min_limit = traj.extremum(limit, "min")[0] if limit is not None else math.nan
        finals = {n: float(traj.value_at(n, T)) for n in dict.fromkeys((*objective.quantities(), *problem.terminal))}
        peaks = {n: float(traj.extremum(n, "max")[0]) for n in objective.quantities()}
        violations = dict(_excess(traj, bounded))
    return ExactSwitching(
        inputs=exact,
        t_final=T,
        objective=value,
        terminal_miss=miss,
        min_limit_state=float(min_limit),
        success=bool(res.success) and traj is not None,
        message=str(res.message),
        simulations=runs[0],
        seconds=time.perf_counter() - started,
        mesh_switches=tuple(b.switches for b in structure),
        mesh_t_final=solution.t_final,
        finals=finals,
        peaks=peaks,
        bound_violations=violations,
    )


def _excess(traj: Trajectory | None, bounded: list[tuple[str, float | None, float | None]]) -> list[tuple[str, float]]:
    """How far [the quantity's unit] the trajectory passes each bound at worst (negative: inside it by that much;
    ``inf`` without a trajectory)."""
    out = []
    for name, lo, hi in bounded:
        if traj is None:
            out.append((name, math.inf))
            continue
        excess = -math.inf
        if lo is not None:
            excess = max(excess, lo - traj.extremum(name, "min")[0])
        if hi is not None:
            excess = max(excess, traj.extremum(name, "max")[0] - hi)
        out.append((name, float(excess)))
    return out


def _value_scale(problem: OcpProblem, solution: Solution, start: tuple[Trajectory | None, float]) -> float:
    """What the shooting's cost is divided by: the objective's magnitude at the starting point on the exact model
    (else the collocation optimum's). SLSQP's ``ftol`` is absolute on that cost, so it must be of order 1: divided by
    a timing problem's objective (``T`` ≈ 0.46 s) a 5482 N maximum cost 1.2e4, ``ftol`` asked for 1e-14 relative,
    below the simulations' noise, and SLSQP never converged (docs/decisions.md#shooting-scale)."""
    traj, T = start
    if traj is not None:
        value = abs(exact_objective(problem, traj, T))
        if value > 0.0:
            return value
    return abs(solution.objective) or 1.0


def _time_range(problem: OcpProblem) -> tuple[float, float]:
    """The final times [s] a shooting may try: a free ``T``'s bounds, or the fixed ``T`` itself. SLSQP's unknowns are
    bounded by it (every switch within ``[0, T_max]``), and a point outside it is not simulated, so that no step asks
    for a simulation far outside the problem (docs/decisions.md#exact-maximum-lead)."""
    if isinstance(problem.final_time, FreeTime):
        return problem.final_time.lower, problem.final_time.upper
    return float(problem.final_time), float(problem.final_time)
