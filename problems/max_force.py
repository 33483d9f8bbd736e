"""Maximum tendon force: the largest tendon force a neural input can produce from rest hanging, never
hyperextending (the thesis' second open question, Chapter VIII)."""

from __future__ import annotations

from dataclasses import dataclass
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
    OcpProblem,
    SimulatedGuess,
)
from ocp.guess import GuessRun
from ocp.multistart import MultiStartResult, solve_multistart

from .settings import antagonist_free
from .smoothing import reactivation_smoothing

VARIANTS = ("peak", "extension", "impulse")

TIE_WEIGHT = 1.0
"""[N/s] The peak is ``Ft(t_f)`` at a free ``t_f``; because the hanging rest is an equilibrium, waiting does not
change the reachable peak, so ``t_f`` is not unique. We maximise ``Ft(t_f) − 1 N/s · t_f``: among equal peaks the
earliest wins, and the tie-break costs at most 1 N at ``t_f = 1 s``."""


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
    free antagonist.
    """
    burst = Burst(0.0, 0.2)
    if variant == "peak":
        return [burst, _rise_fall_rise(0.1, 0.4), PullGuess(0.15, 0.4), _rise_fall_rise(0.05, 0.3)]
    if variant == "extension":
        return [burst, Burst(0.0, 0.05), Burst(0.0, 0.12)]
    return [burst, Burst(0.0, 0.15), Burst(0.0, 0.25)]


def solve_max_force(problem: OcpProblem, options: CollocationOptions | None = None) -> MultiStartResult:
    """Solve a :func:`max_tendon_force` problem from every guess of :func:`guess_controls`; keep the best."""
    variant = problem.name.removeprefix("max-force-")
    return solve_multistart(problem, options, list(guess_controls(variant)))
