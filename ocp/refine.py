"""Replay-driven mesh refinement: re-solve on a finer mesh where the exact model disagrees with the optimiser.

After a solve, the optimal control is replayed on the exact model. The replay's deviation from the optimiser's
trajectory over the whole horizon (not only at the end) is measured against an :class:`Accuracy`: the model's
limit state (the knee's ``φ``) within an absolute tolerance, every other state within a fraction of its scale.
If it misses, each mesh interval's *local* error is measured — the optimiser's own (smoothed) model integrated
across that interval alone from the optimiser's state at its start, under its constant inputs — and every interval
whose local error exceeds its share of the tolerance, or whose interpolant dips below ``φ = 0`` between collocation
points, is split into equal parts and also at each sharp kink of its model inside it (:func:`kink_cuts`; if that
mesh's re-solve fails, the equal split's). The problem is re-solved warm on the new mesh (and guarded again),
until the replay meets the accuracy or the round or interval budget is spent. This is the h-part of GPOPS-II's
hp-adaptive refinement, with the exact-model replay as the error estimate. Where the mesh is not the cause — the control
replayed on the optimiser's own smoothed model follows the optimiser, the exact model does not — the model's
smoothing is narrowed instead and the problem re-solved on the same mesh.

Each round is recorded (:class:`RefinementRound`); :class:`Refinement` says whether the result is certified and,
if not, why.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dynamics import SimulationFailed, simulate
from dynamics.base import breakpoints_function

from .backoff import guard_hyperextension
from .guess import WarmStart
from .mesh import MeshLayout
from .options import MAX_INTERVALS
from .problem import OcpProblem
from .replay import ReplayReport, replay
from .solution import Solution, SolveFailed, after, after_failure
from .solve import WARM_IPOPT, solve_on_mesh, warm_resolve

HYPEREXTENSION_TOLERANCE = 1e-7
"""How far [rad] the limit state may go below 0 on a dense grid (optimiser's interpolant or replay) and still count
as not hyperextending: the bound holds at the collocation points to IPOPT's bound tolerance (about 1e-8)."""

LOCAL_SHARE = 0.25
"""An interval is split when its local error exceeds this share of the tolerance (errors of neighbouring intervals
add up along the replay, so each may spend only part of it)."""

MAX_SPLIT = 4
"""At most this many parts per interval and round."""

OWN_MODEL_SHARE = 1.0
"""A round that misses first replays the control on the optimiser's own smoothed model: if that replay stays within
this share of the tolerance (and nothing dips below 0), the mesh already meets the accuracy on the model it solves,
so splitting cannot remove the miss and the smoothing is narrowed; otherwise the intervals whose local errors exceed
their share are split (or, if none does, the largest halved, as their errors add up along the replay); see
docs/decisions.md#narrow-first."""

SHARPENING = 10.0
"""When the smoothing, not the mesh, is the cause, every smoothing width is divided by this and the problem
re-solved warm on the same mesh (at most ``max_sharpenings`` times): the narrower model is closer to the exact one
(on the default complete min-time optimum, 10x narrower takes the replay's ``lm_dot`` deviation from 2.3 to 0.6
tolerances in 19 iterations; docs/decisions.md#refinement)."""

REFINE_MAX_ITER = 500
"""IPOPT's iteration limit for a refinement re-solve: it starts at the previous mesh's optimum (measured: 9 to 364
iterations; a re-solve that fails spends this, not the 3000 of a cold solve)."""

SAMPLES_PER_INTERVAL = 10
"""Points per interval at which the local error is compared."""


@dataclass(frozen=True)
class Accuracy:
    """How closely the exact-model replay must follow the optimiser: the model's limit state (``φ``) within
    ``limit_state`` [its unit, rad for the knee], every other state within ``relative`` of its scale
    (``Model.scale``), on a dense grid over the whole trajectory."""

    limit_state: float = 1e-4
    relative: float = 1e-3

    def __post_init__(self) -> None:
        for name in ("limit_state", "relative"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"Accuracy.{name} must be a finite number > 0, got {value!r}")

    def tolerances(self, model: Any) -> np.ndarray:
        """The tolerance of each state, in the model's state order and units."""
        return np.array(
            [self.limit_state if s == model.limit_state else self.relative * model.scale(s) for s in model.state_names]
        )

    def describe(self) -> dict[str, float]:
        return {"limit_state": self.limit_state, "relative": self.relative}


@dataclass(frozen=True)
class RefinementRound:
    """One round: the mesh solved (``n_intervals``), its worst interval by local error (index and error in
    tolerances), the replay's worst deviation over the trajectory in tolerances (``replay_error``; ≤ 1 meets the
    accuracy), the smallest limit state on the optimiser's interpolant and on the replay, the IPOPT iterations and
    seconds of the solve that produced it, how many times narrower than the problem's its model's smoothing was,
    and the control's deviation replayed on that smoothed model (the mesh's share of the miss; 0 when the round
    met the accuracy). The local errors are only measured when the mesh is to blame (NaN otherwise)."""

    n_intervals: int
    worst_interval: int
    worst_local_error: float
    replay_error: float
    worst_state: str
    min_limit_optimum: float
    min_limit_replay: float
    iterations: int
    seconds: float
    smoothing_narrowed: float = 1.0
    own_model_error: float = 0.0

    def describe(self) -> dict[str, Any]:
        return dict(vars(self))


@dataclass(frozen=True)
class Refinement:
    """The refined solution, its rounds, whether the replay meets ``accuracy`` without hyperextension
    (``certified``) and, when it does not, why (``reason``)."""

    solution: Solution
    rounds: tuple[RefinementRound, ...]
    accuracy: Accuracy
    certified: bool
    reason: str

    def describe(self) -> dict[str, Any]:
        return {
            "accuracy": self.accuracy.describe(),
            "certified": self.certified,
            "reason": self.reason,
            "rounds": [r.describe() for r in self.rounds],
        }


def local_errors(solution: Solution, accuracy: Accuracy, samples: int = SAMPLES_PER_INTERVAL) -> np.ndarray:
    """Each interval's local error in tolerances, the mesh's alone: the problem's own (smoothed) model integrated
    across the interval from the optimiser's state at its start under the solution's inputs, against the
    optimiser's interpolant (``samples + 1`` points per interval; ``inf`` where the integration fails)."""
    problem = solution.problem
    model = problem.model
    tol = accuracy.tolerances(model)[:, None]
    nodes = solution.t
    x_nodes = solution.x_points[:, :: solution.m]
    control = solution.control_function()
    errors = np.empty(solution.n_intervals)
    for k in range(solution.n_intervals):
        tt = np.linspace(nodes[k], nodes[k + 1], samples + 1)
        try:
            traj = simulate(
                model,
                problem.params,
                control,
                nodes[k + 1],
                x_nodes[:, k],
                t0=nodes[k],
                rtol=1e-10,
                atol_scale=1e-11,
                smoothing=problem.smoothing,
            )
        except SimulationFailed:
            errors[k] = math.inf
            continue
        errors[k] = float(np.max(np.abs(traj.state_at(tt) - solution.evaluate(tt)) / tol))
    return errors


def own_model_errors(solution: Solution, accuracy: Accuracy) -> np.ndarray:
    """Per state, the worst deviation, in tolerances, of the control replayed on the optimiser's own (smoothed)
    model from the optimiser's trajectory: what the mesh alone costs (``inf`` everywhere if the integration fails)."""
    problem = solution.problem
    try:
        traj = simulate(
            problem.model,
            problem.params,
            solution.control_function(),
            solution.t_final,
            problem.initial_state(),
            rtol=1e-10,
            atol_scale=1e-11,
            smoothing=problem.smoothing,
        )
    except SimulationFailed:
        return np.full(problem.model.n_states, math.inf)
    t = solution.dense_times()
    tol = accuracy.tolerances(problem.model)[:, None]
    return np.max(np.abs(traj.state_at(t) - solution.evaluate(t)) / tol, axis=1)


def own_model_error(solution: Solution, accuracy: Accuracy) -> float:
    """The largest of :func:`own_model_errors`: the own-model replay's worst deviation over every state."""
    return float(np.max(own_model_errors(solution, accuracy)))


def replay_error(report: ReplayReport, model: Any, accuracy: Accuracy) -> tuple[float, str]:
    """The replay's worst deviation from the optimiser over the dense grid, in tolerances, and the state it is in."""
    tol = accuracy.tolerances(model)
    ratios = [report.max_abs_error[s] / tol[i] for i, s in enumerate(model.state_names)]
    worst = int(np.argmax(ratios))
    return float(ratios[worst]), model.state_names[worst]


def dips(solution: Solution, per_interval: int = 20) -> np.ndarray:
    """Intervals in which the optimiser's interpolant of the limit state goes below ``−HYPEREXTENSION_TOLERANCE``."""
    name = solution.model.limit_state
    if name is None:
        return np.zeros(solution.n_intervals, dtype=bool)
    t = solution.dense_times(per_interval)[:-1].reshape(solution.n_intervals, per_interval)
    values = solution.output(name, t.ravel()).reshape(t.shape)
    return values.min(axis=1) < -HYPEREXTENSION_TOLERANCE


def split_layout(layout: MeshLayout, parts: np.ndarray, cuts: dict[int, list[float]] | None = None) -> MeshLayout:
    """``layout`` with interval ``k`` cut into ``parts[k]`` equal intervals, or at ``cuts[k]`` (fractions of the
    interval, increasing) where given (``input_scaling`` kept)."""
    cuts = cuts or {}
    widths = layout.array()
    pieces = [
        widths[k] * np.diff(np.concatenate([[0.0], cuts[k], [1.0]])) if cuts.get(k) else np.full(p, widths[k] / p)
        for k, p in enumerate(parts)
    ]
    return MeshLayout(tuple(np.concatenate(pieces)), layout.input_scaling)


KINK_SAMPLES = 50
"""Points per interval at which :func:`kink_cuts` evaluates the model's breakpoint arguments."""

KINK_MARGIN = 0.02
"""A sign change within this fraction of an interval's ends (or of the previous cut) is not cut at: the node is
there."""

KINK_SHARPNESS = 10.0
"""A kink is cut at only when its argument spans more than this many smoothing widths over the interval: a wider
smoothing than that is a transition the interval's polynomial follows (the max-force problems' wide activation
window, problems/smoothing.py)."""


def kink_cuts(solution: Solution, k: int, samples: int = KINK_SAMPLES) -> list[float]:
    """Where inside interval ``k`` (fractions of it, increasing) the optimiser's interpolant crosses a sharp kink of
    its model: a sign change of an argument of :func:`dynamics.base.breakpoints_function` under the interval's
    inputs that spans more than :data:`KINK_SHARPNESS` smoothing widths over the interval, placed by linear
    interpolation between ``samples + 1`` points. A polynomial cannot follow a kink inside an interval, but can on
    each side of a node placed at it; empty when there is none (or more than ``MAX_SPLIT − 1``: the interval is
    then cut into equal parts only; :func:`with_kinks`)."""
    nodes = solution.t
    tt = np.linspace(nodes[k], nodes[k + 1], samples + 1)
    f = breakpoints_function(solution.model, solution.problem.smoothing)
    u = np.repeat(solution.control(np.array([0.5 * (nodes[k] + nodes[k + 1])])), tt.size, axis=1)
    p = np.repeat(np.asarray(solution.problem.params.vector())[:, None], tt.size, axis=1)
    b, w = (np.asarray(v) for v in f.map(tt.size)(solution.evaluate(tt), u, p))
    s = (tt - nodes[k]) / (nodes[k + 1] - nodes[k])
    found = []
    for row, width in zip(b, w[:, 0], strict=True):
        if np.ptp(row) <= KINK_SHARPNESS * width:
            continue
        for j in np.flatnonzero(np.sign(row[:-1]) * np.sign(row[1:]) < 0):
            found.append(s[j] + (s[j + 1] - s[j]) * row[j] / (row[j] - row[j + 1]))
    cuts: list[float] = []
    for c in sorted(found):
        if KINK_MARGIN < c < 1.0 - KINK_MARGIN and (not cuts or c - cuts[-1] > KINK_MARGIN):
            cuts.append(float(c))
    return cuts if len(cuts) <= MAX_SPLIT - 1 else []


def with_kinks(parts: int, kinks: list[float]) -> list[float]:
    """The cuts of an interval split into ``parts`` equal parts, with a cut at each of ``kinks`` (fractions of the
    interval) and without the equal cuts within :data:`KINK_MARGIN` of one: the equal parts take the smooth error,
    the kink cuts the kinks (a kink cut alone left the minimal model's max-force impulse uncertified)."""
    equal = [j / parts for j in range(1, parts)]
    kept = [c for c in equal if all(abs(c - k) > KINK_MARGIN for k in kinks)]
    return sorted([*kinks, *kept])


def parts_to_split(errors: np.ndarray, dipping: np.ndarray, order: int) -> np.ndarray:
    """How many parts each interval is cut into: ``⌈(e/share)^(1/(order+1))⌉`` (the local error of a scheme of
    ``order`` falls as ``h^(order+1)``), between 2 and :data:`MAX_SPLIT` where the local error ``e`` exceeds
    :data:`LOCAL_SHARE` or the interpolant dips below 0, 1 elsewhere."""
    ratio = np.where(np.isfinite(errors), errors, 1e12) / LOCAL_SHARE
    parts = np.ones(errors.size, dtype=int)
    over = ratio > 1.0
    parts[over] = np.clip(np.ceil(ratio[over] ** (1.0 / (order + 1))), 2, MAX_SPLIT).astype(int)
    parts[dipping & ~over] = 2
    return parts


def _hyperextension(solution: Solution, report: ReplayReport) -> tuple[float, float]:
    """The smallest limit state on the optimiser's dense interpolant and on the replay (NaN without one)."""
    return float(solution.min_phi), float(report.min_phi)


def sharpened(problem: OcpProblem, factor: float) -> OcpProblem:
    """``problem`` with every smoothing width divided by ``factor``."""
    sm = problem.smoothing
    narrow = {name: getattr(sm, name) / factor for name in ("length", "force", "velocity", "activation")}
    return replace(problem, smoothing=replace(sm, **narrow))


FALLBACK_HESSIAN = "exact"
"""The Hessian of a refinement re-solve's second try, when the first, with L-BFGS, spends :data:`REFINE_MAX_ITER`:
near the previous mesh's optimum the exact Hessian converges where L-BFGS's dual infeasibility wobbles at 1e-3 to
1e-2 (measured on the complete model's timed max-force peak, 126 and 143 intervals: 215 and 353 iterations against
500 without convergence; docs/decisions.md#max-force-timing). A re-solve that converges with L-BFGS is unchanged. A
re-solve with a narrower smoothing gets no second try: on the reduced model's max-force peak it failed too, after
another 500 iterations, and no such try converged in the certification report (docs/decisions.md#narrow-no-fallback)."""


def resolve_on_layout(solution: Solution, layout: MeshLayout, problem: OcpProblem, second_try: bool = True) -> Solution:
    """``problem`` solved on ``layout``, warm-started from ``solution`` (primal, :data:`ocp.solve.WARM_IPOPT`), then
    guarded against hyperextension like every solve (the back-off measured anew on the new mesh). An L-BFGS re-solve
    that spends its iterations is tried once more with :data:`FALLBACK_HESSIAN` (both tries' iterations and
    seconds counted) unless ``second_try`` is off (a mesh with kink cuts, whose equal split is tried next)."""
    options = solution.options
    ipopt = options.ipopt
    warm_options = replace(
        options,
        n_intervals=layout.n_intervals,
        continuation=False,
        ipopt=replace(ipopt, max_iter=min(ipopt.max_iter, REFINE_MAX_ITER), extra=WARM_IPOPT + ipopt.extra),
    )
    try:
        resolved = solve_on_mesh(problem, warm_options, WarmStart(solution), layout, role="refine")
    except SolveFailed as exc:
        if not second_try or exc.status != "Maximum_Iterations_Exceeded" or ipopt.hessian != "limited-memory":
            raise
        exact = replace(warm_options, ipopt=replace(warm_options.ipopt, hessian=FALLBACK_HESSIAN))
        try:
            resolved = solve_on_mesh(problem, exact, WarmStart(solution), layout, role="refine")
        except SolveFailed as again:  # both tries' work is what the failure cost
            again.iterations += exc.iterations
            again.wall_time_s += exc.wall_time_s
            raise
        resolved = replace(
            resolved,
            iterations=exc.iterations + resolved.iterations,
            wall_time_s=exc.wall_time_s + resolved.wall_time_s,
            notes=(
                *resolved.notes,
                f"a refinement re-solve on {layout.n_intervals} intervals spent {exc.iterations} L-BFGS iterations; "
                f"re-solved with the {FALLBACK_HESSIAN} Hessian",
            ),
        )
    resolved = replace(resolved, options=replace(options, n_intervals=layout.n_intervals))
    if options.guard_hyperextension:
        resolved = guard_hyperextension(resolved, warm_resolve)
    return resolved


def refine(
    solution: Solution,
    accuracy: Accuracy | None = None,
    problem: OcpProblem | None = None,
    max_rounds: int = 4,
    max_intervals: int = MAX_INTERVALS,
    max_sharpenings: int = 2,
) -> Refinement:
    """Refine ``solution``'s mesh until its exact-model replay meets ``accuracy`` without hyperextension (see the
    module docstring), at most ``max_rounds`` re-solves and ``max_intervals`` intervals. ``problem`` is what is
    re-solved (default ``solution.problem``; pass the problem before the hyperextension guard backed ``φ ≥ 0`` off,
    so that each mesh gets only the back-off it needs). A solution that already
    meets it is returned unchanged with one round recorded. A failed re-solve ends the refinement with the last
    good solution, uncertified, and the failure as the reason."""
    accuracy = accuracy or Accuracy()
    problem = problem or solution.problem
    model = solution.model
    order = solution.options.scheme.order
    rounds: list[RefinementRound] = []
    current = solution
    iterations, seconds = solution.iterations, solution.wall_time_s
    reason = ""
    sharpenings = 0
    for round_index in range(max_rounds + 1):
        report = replay(current)
        error, state = replay_error(report, model, accuracy)
        min_opt, min_rep = _hyperextension(current, report)
        dipping = dips(current)
        hyper = min_rep < -HYPEREXTENSION_TOLERANCE or bool(dipping.any())
        met = report.success and error <= 1.0 and not hyper
        # the mesh follows the optimiser's own model (its replay on it stays within a share of the tolerance): the
        # miss is the smoothing's, and local errors need not be measured
        own = own_model_error(current, accuracy) if not met else 0.0
        smoothing_cause = not met and report.success and own <= OWN_MODEL_SHARE and not dipping.any()
        local = (
            local_errors(current, accuracy) if not (met or smoothing_cause) else np.full(current.n_intervals, np.nan)
        )
        worst = int(np.nanargmax(local)) if np.isfinite(local).any() else -1
        rounds.append(
            RefinementRound(
                current.n_intervals,
                worst,
                float(local[worst]) if worst >= 0 else math.nan,
                error,
                state,
                min_opt,
                min_rep,
                iterations,
                seconds,
                SHARPENING**sharpenings,
                own,
            )
        )
        if met:
            return Refinement(current, tuple(rounds), accuracy, True, "")
        reason = _miss(report, error, state, accuracy, min_opt, min_rep, model)
        if round_index == max_rounds:
            reason += f"; {max_rounds} refinement rounds spent"
            break
        plain = None  # the split without kink cuts, when the kink cuts changed it (tried if their re-solve fails)
        if smoothing_cause:
            if sharpenings == max_sharpenings:
                reason += (
                    f"; the mesh is not the cause (the optimiser's own smoothed model replays within {own:.2g} "
                    f"tolerances) but the smoothing, already narrowed {SHARPENING**sharpenings:g}x"
                )
                break
            sharpenings += 1
            problem = sharpened(problem, SHARPENING)
            layout, change = current.mesh, f"the re-solve with a {SHARPENING**sharpenings:g}x narrower smoothing"
        else:
            parts = parts_to_split(local, dipping, order)
            if not np.any(parts > 1):
                # no interval misses on its own but their errors add up along the replay: halve the largest ones
                parts[local >= 0.25 * local[worst]] = 2
            # an interval with a sharp kink of its model inside is also cut there
            cuts = {int(k): with_kinks(parts[k], kink_cuts(current, int(k))) for k in np.flatnonzero(parts > 1)}
            layout = split_layout(current.mesh, parts, cuts)
            equal = split_layout(current.mesh, parts)
            plain = equal if equal != layout else None
            change = f"the re-solve on {layout.n_intervals} intervals"
        if layout.n_intervals > max_intervals:
            reason += f"; refining to {layout.n_intervals} intervals would exceed the budget of {max_intervals}"
            break
        started = time.perf_counter()
        try:
            resolved = resolve_on_layout(current, layout, problem, second_try=plain is None and not smoothing_cause)
        except SolveFailed as exc:
            if plain is None:
                reason += f"; {change} failed: {exc.status} after {exc.iterations} iterations"
                current = after_failure(current, exc, "refine", layout.n_intervals, change)
                break
            # the kink cuts' mesh did not converge: the equal split's, as without them (its iterations counted)
            try:
                resolved = resolve_on_layout(current, plain, problem)
            except SolveFailed as again:
                reason += (
                    f"; {change} failed: {exc.status} after {exc.iterations} iterations, on {plain.n_intervals} "
                    f"without the kink cuts: {again.status} after {again.iterations}"
                )
                current = after_failure(current, exc, "refine", layout.n_intervals, change)
                current = after_failure(current, again, "refine", plain.n_intervals, f"{change} without the kink cuts")
                break
            resolved = replace(
                resolved,
                iterations=exc.iterations + resolved.iterations,
                wall_time_s=exc.wall_time_s + resolved.wall_time_s,
            )
        iterations, seconds = resolved.iterations, time.perf_counter() - started
        current = _combined(current, resolved)
    return Refinement(current, tuple(rounds), accuracy, False, reason)


def _combined(original: Solution, refined: Solution) -> Solution:
    """``refined`` with the record of every solve behind it: ``original``'s stages, then the refinement's, and the
    iterations and seconds of all."""
    return replace(after(original, refined), guess=original.guess)


def _miss(
    report: ReplayReport,
    error: float,
    state: str,
    accuracy: Accuracy,
    min_opt: float,
    min_rep: float,
    model: Any,
) -> str:
    """Why a round does not meet the accuracy, in words."""
    if not report.success:
        return f"the replay failed: {report.message}"
    parts = []
    if error > 1.0:
        tol = accuracy.tolerances(model)[model.state_names.index(state)]
        unit = model.unit(state)
        parts.append(
            f"the replay's {state} deviates by {report.max_abs_error[state]:.3g} {unit} (tolerance {tol:.3g} {unit})"
        )
    name = model.limit_state
    if min_opt < -HYPEREXTENSION_TOLERANCE:
        parts.append(f"the optimiser's {name} dips to {min_opt:.3g} between collocation points")
    if min_rep < -HYPEREXTENSION_TOLERANCE:
        parts.append(f"the replay's {name} goes to {min_rep:.3g}")
    return "; ".join(parts)
