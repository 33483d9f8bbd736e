"""Maximum tendon force: the largest tendon force a neural input can produce from rest hanging, never
hyperextending (the thesis' second open question, Chapter VIII).

The peak's timing is made unique in two solves: the multi-start maximises ``Ft(t_f)`` at a free ``t_f``; since the
hanging rest is (nearly) an equilibrium, that maximum can be reached after any wait at rest, and the mesh uses the
wait to move the motion's transients where its intervals suit them. :func:`earliest_peak` then cuts the optimum's
wait off and solves for the earliest ``t_f`` at which ``Ft`` reaches ``1 − EARLIEST_SHARE`` of that maximum, a
minimum time no wait can shorten (docs/decisions.md#max-force-timing)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dynamics import Burst, Control, KneeParameters, PiecewiseConstant, get_model
from dynamics.components import Smoothing
from ocp import (
    CollocationOptions,
    FreeTime,
    Guess,
    GuessSpec,
    MaximizeFinalOutput,
    MaximizeIntegral,
    MinimizeFinalTime,
    OcpProblem,
    SimulatedGuess,
)
from ocp.guess import GuessRun
from ocp.multistart import MultiStartResult, solve_multistart
from ocp.refine import Accuracy
from ocp.rest import WithoutRest, initial_rest
from ocp.solution import Solution, SolveFailed, after, after_failure
from ocp.solve import solve
from ocp.switching import ExactSwitching

from .settings import antagonist_free
from .smoothing import reactivation_smoothing

VARIANTS = ("peak", "extension", "impulse")

TIE_WEIGHT = 1.0
"""[N/s] The peak is ``Ft(t_f)`` at a free ``t_f``; because the hanging rest is (nearly) an equilibrium, waiting
does not change the reachable peak, so ``t_f`` is not unique. The first solve maximises ``Ft(t_f) − 1 N/s · t_f``;
that tie-break is too weak to remove a wait the mesh exploits (measured: no weight from 1 to 3000 N/s does from
every start), so the timing is made unique by :func:`earliest_peak`."""

EARLIEST_SHARE = 5e-3
"""The peak's timing: :func:`earliest_peak` finds the earliest ``t_f`` at which ``Ft`` reaches ``1 − 5e-3`` of the
largest ``Ft(t_f)`` the multi-start found (the reported peak is 0.5 % below that maximum). The margin is what
refinement needs: its narrower smoothing reaches less force than the default one, and at ``1 − 1e-3`` the narrowed
re-solve of the simplified complete and complete models could not meet the target (500 iterations, infeasible);
at ``1 − 5e-3`` both certify (docs/decisions.md#max-force-timing)."""


def max_tendon_force(
    model: str = "minimal",
    params: KneeParameters | None = None,
    variant: str = "peak",
    t_final: float | None = None,
) -> OcpProblem:
    """The maximum-tendon-force problem; ``variant`` says what is maximised:

    * ``peak`` (default): ``Ft(t_f)`` at a free ``t_f ∈ [0.001, t_final or 1] s`` (minus the tie-break above),
      subject to ``φ ≥ 0``, ``n ∈ [0, 1]``; the leg may move either way before the peak (its countermovement
      switches the quadriceps on again, so a threshold model gets :func:`~problems.smoothing.reactivation_smoothing`).
      Its timing is then made unique by :func:`earliest_peak` (what ``kneeocp solve`` and :func:`solve_max_force`
      report; the studies do not: their ``objective`` column is this maximum's, in N).
    * ``extension``: the same with ``φ̇ ≤ 0`` throughout — the leg only ever extends (the literal reading of
      "the most force in the tendon during extension").
    * ``impulse``: ``∫₀ᵀ Ft dt`` over the fixed horizon ``T = t_final`` (default 0.3 s).
    """
    if variant not in VARIANTS:
        raise ValueError(f"variant must be one of {', '.join(VARIANTS)}, got {variant!r}")
    m = get_model(model)
    p = params or KneeParameters()
    if t_final is not None and not t_final > 0.001:
        raise ValueError(f"t_final must be > 0.001 s, got {t_final:g}")
    if variant == "impulse":
        return OcpProblem(
            name="max-force-impulse",
            model=m,
            params=p,
            objective=MaximizeIntegral("Ft"),
            final_time=0.3 if t_final is None else float(t_final),
            description="maximise the tendon impulse integral of Ft dt over a fixed horizon",
        )
    upper = 1.0 if t_final is None else float(t_final)
    bounds = {"phi_dot": (None, 0.0)} if variant == "extension" else {}
    return OcpProblem(
        name=f"max-force-{variant}",
        model=m,
        params=p,
        objective=MaximizeFinalOutput("Ft", time_weight=TIE_WEIGHT),
        final_time=FreeTime(0.001, upper, min(0.1, upper)),
        bounds=bounds,
        smoothing=Smoothing() if variant == "extension" else reactivation_smoothing(m, Smoothing()),
        description=(
            "maximise the tendon force Ft(t_f) at a free t_f"
            + (" with phi_dot <= 0 throughout (extension only)" if variant == "extension" else "")
        ),
    )


def _rise_fall_rise(t_off: float, t_on: float) -> PiecewiseConstant:
    """Activate, let go, and activate again while the leg falls back (an eccentric contraction)."""
    return PiecewiseConstant(np.array([0.0, t_off, t_on, 10.0]), np.array([1.0, 0.0, 1.0]))


@dataclass(frozen=True, eq=False)
class PullGuess(GuessSpec):
    """The rise-fall-rise guess (quadriceps on, off on ``[t_off, t_on)``, on again) and, when the antagonist is
    free, the hamstrings pulling the leg down while the quadriceps rest (``n_h = 1`` on ``[t_off, t_on)``): the
    structure of the free-antagonist optima, which the starts with silent hamstrings did not reach on the complete
    model (docs/decisions.md#antagonist-pull-guess). One input or a silent antagonist: exactly the rise-fall-rise
    simulation, so those solves are unchanged."""

    t_off: float
    t_on: float
    continues = True

    def __repr__(self) -> str:  # how a multi-start names a failed attempt from it
        return f"pull guess: n off and n_h on over [{self.t_off:g}, {self.t_on:g}) s (one input: rise-fall-rise)"

    def control(self, problem: OcpProblem) -> Any:
        """What is simulated: the rise-fall-rise control, on ``n`` only unless the antagonist is free."""
        rise = _rise_fall_rise(self.t_off, self.t_on)
        names = problem.model.input_names
        if len(names) == 1:
            return rise
        if not antagonist_free(problem):
            return {names[0]: rise}
        pull = PiecewiseConstant(np.array([0.0, self.t_off, self.t_on, 10.0]), np.array([0.0, 1.0, 0.0]))
        return {"n": rise, "n_h": pull}

    def run(self, problem: OcpProblem) -> GuessRun:
        return SimulatedGuess(self.control(problem)).run(problem)

    def make(self, trans: Any, run: GuessRun | None) -> Guess:
        return SimulatedGuess(self.control(trans.problem)).make(trans, run)


def guess_controls(variant: str) -> list[Control | GuessSpec]:
    """The neural inputs whose forward simulations seed the multi-start (the thesis' burst first).

    One guess is not enough here: the burst's peak (at its very start) is a local optimum of ``peak``, and the
    better optima use the leg's fall to stretch the active muscle (``Fv`` up to 2), which no single burst shows.
    The third start is a :class:`PullGuess`: the same rise-fall-rise on one input, the hamstrings pulling with a
    free antagonist. The extension has the burst alone: a guess's ``t_f`` is where its ``Ft`` peaks, the burst's
    first peak at 18.5 ms, before any burst of 0.05 s or longer ends, so the bursts of 0.05 and 0.12 s it also
    had were the same start (bit for bit, and within 1e-6 of the state scales; docs/decisions.md#extension-start).
    """
    burst = Burst(0.0, 0.2)
    if variant == "peak":
        return [burst, _rise_fall_rise(0.1, 0.4), PullGuess(0.15, 0.4), _rise_fall_rise(0.05, 0.3)]
    if variant == "extension":
        return [burst]
    return [burst, Burst(0.0, 0.15), Burst(0.0, 0.25)]


TIMING_NOTE = "timing: "
"""The start of the note :func:`earliest_peak` adds to the timed solution's notes (the CLI prints it as a note, not
a warning)."""


def earliest_problem(problem: OcpProblem, peak: float, share: float = EARLIEST_SHARE) -> OcpProblem:
    """``problem``'s timing problem: minimise ``t_f`` subject to ``Ft(t_f) = (1 − share)·peak``, everything else
    (bounds, smoothing, horizon) as ``problem``. From rest, the earliest time a force is reached is unique: no wait
    at rest can shorten it."""
    target = (1.0 - share) * peak
    return replace(
        problem,
        objective=MinimizeFinalTime(),
        terminal={**problem.terminal, "Ft": target},
        description=f"the earliest t_f at which Ft reaches {target:.6g} N ({1 - share:g} of the maximum {peak:.6g} N)",
    )


def times_peak(problem: OcpProblem) -> bool:
    """Whether :func:`earliest_peak` times ``problem``: the ``peak`` variant, ``Ft(t_f)`` maximised at a free
    ``t_f`` with the tie-break toward early ``t_f`` (not with an effort term). The ``extension`` variant's optimum is
    the burst's initial peak, milliseconds after the onset (docs/decisions.md#max-force-mesh), so it keeps its first
    solve (not measured for a wait)."""
    obj = problem.objective
    return (
        problem.name == "max-force-peak"
        and problem.free_time
        and isinstance(obj, MaximizeFinalOutput)
        and obj.name == "Ft"
        and obj.time_weight > 0
    )


def earliest_peak(
    problem: OcpProblem, solution: Solution, options: CollocationOptions | None = None
) -> tuple[OcpProblem, Solution]:
    """The timing of a peak made unique: from ``solution`` (an optimum of ``problem``) with its initial rest cut
    off (:class:`ocp.rest.WithoutRest`, the motion starting at ``t = 0``), solve :func:`earliest_problem` at its
    ``Ft(t_f)``. Returns the timing problem (before the hyperextension guard's back-off, for refinement) and its
    solution; ``problem`` and ``solution`` unchanged for a problem :func:`times_peak` does not apply to, and, with a
    note saying so, when the timing solve fails."""
    if not times_peak(problem):
        return problem, solution
    peak = float(solution.output("Ft", np.array([solution.t_final]))[0])
    timing = earliest_problem(problem, peak)
    rest = initial_rest(solution, Accuracy().tolerances(problem.model))
    rest = 0.0 if rest >= solution.t_final else rest
    try:
        timed = solve(timing, options, WithoutRest(solution, rest))
    except SolveFailed as exc:
        failed = TIMING_NOTE + (
            f"the earliest-t_f solve failed ({exc.status} after {exc.iterations} iterations): the maximum's own "
            f"t_f = {solution.t_final:.4f} s is reported, and it is not unique (waiting at rest is free)"
        )
        return problem, after_failure(solution, exc, "solve", solution.n_intervals, "the earliest-t_f solve", failed)
    note = TIMING_NOTE + (
        f"the earliest t_f at which Ft reaches {1 - EARLIEST_SHARE:g} of the maximum {peak:.1f} N found at "
        f"t_f = {solution.t_final:.4f} s (after {rest:.4f} s at rest); waiting at rest is free, so the maximum's own "
        "t_f is not unique"
    )
    return timing, after(solution, timed, note)


def exact_timing(posed: OcpProblem, optimum: ExactSwitching) -> OcpProblem | None:
    """The timing problem of :func:`earliest_peak` at the *exact* maximum: the earliest ``t_f`` at which ``Ft``
    reaches 0.995 of ``optimum``'s ``Ft`` (the maximum of ``posed`` shot on the exact model), or ``None`` when that
    shooting did not converge. Its exact shot is the answer that depends on neither the mesh nor the start; the
    mesh's timing target, 0.995 of the mesh's maximum, may lie above the exact maximum (the complete model's:
    2534.2 N against 2520.4 N), where no switching reaches it."""
    peak = optimum.finals.get("Ft")
    if not optimum.success or peak is None or not np.isfinite(peak):
        return None
    return earliest_problem(posed, peak)


def solve_max_force(problem: OcpProblem, options: CollocationOptions | None = None) -> MultiStartResult:
    """Solve a :func:`max_tendon_force` problem from every guess of :func:`guess_controls`, keep the best, and (for
    the peak) time it with :func:`earliest_peak`; ``best`` is the timed solution, ``attempts`` the starts'."""
    variant = problem.name.removeprefix("max-force-")
    result = solve_multistart(problem, options, list(guess_controls(variant)))
    _, best = earliest_peak(problem, result.best, options)
    return MultiStartResult(best, result.attempts)
