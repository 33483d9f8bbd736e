"""The problem registry: each problem the CLI and the studies solve, by its CLI name, with how it is solved.

An entry says how to build the problem (its factory), whether its objective is maximised, the mesh grading it is
solved on, and its default initial guesses; :func:`guesses` adds the multi-start's alternatives. ``kneeocp solve``,
``compare``, ``convergence`` and ``sweep`` all read it, so a new problem is one entry here and its factory.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np

from dynamics import Burst, Control, KneeParameters, PiecewiseConstant
from ocp import CollocationOptions, OcpProblem, Solution
from ocp.switching import ExactSwitching

from .max_force import VARIANTS, earliest_peak, exact_timing, guess_controls, max_tendon_force
from .min_time import BrakeGuess, min_time_extension, min_time_smoothing
from .settings import ProblemSettings, antagonist_free

ALTERNATIVE_BURSTS = (0.15, 0.3, 0.1, 0.25, 0.2)
"""Burst lengths [s] of the multi-start's first alternatives, tried in this order after a problem's own guesses."""


DEFAULT_SETTINGS = ProblemSettings()
"""No target angle, no extra bounds, no effort: the problem exactly as its factory defines it."""


class ProblemFactory(Protocol):
    """``build(model, params, variant, t_final, settings)``: the :class:`~ocp.OcpProblem` of a registered problem.

    ``settings`` (:class:`~problems.settings.ProblemSettings`) holds what a user may add to any problem; a factory
    refuses, with ``ValueError``, a setting its problem has no use for (a target angle for max-force).
    """

    def __call__(
        self,
        model: str,
        params: KneeParameters,
        variant: str,
        t_final: float | None,
        settings: ProblemSettings = DEFAULT_SETTINGS,
    ) -> OcpProblem: ...


@dataclass(frozen=True)
class Headline:
    """What a study's answer line reports of each solve: a row's ``column`` in ``unit``, in ``words``, the better
    value the larger one if ``maximize``; ``exact`` the column of its exact-model value, reported instead where
    every row has one (the shot bang-bang ``T``: the same whatever mesh or start found the optimum)."""

    column: str
    unit: str
    words: str
    maximize: bool
    exact: str | None = None


@dataclass(frozen=True)
class ProblemEntry:
    """One registered problem: its factory, the sense of its objective, its mesh grading and default guesses.

    ``build(model, params, variant, t_final, settings)`` returns the :class:`~ocp.OcpProblem` (see
    :class:`ProblemFactory`); ``grading(variant)`` is the
    first/last interval length ratio of its mesh; ``first_guesses(variant)`` the guesses a default solve tries;
    ``always_multistart`` says that even one start is reported as a multi-start (max-force always was);
    ``headline`` what the studies' answer lines report; ``settle(problem, best, options)``, if set, what a solve
    does with the best start's optimum before refining it: it returns the problem to refine and its solution (the
    max-force peak's timing, :func:`~problems.max_force.earliest_peak`); ``exact_settle(posed, optimum)``, if set,
    the settled problem re-posed from the exact optimum of the problem as posed, which the answer's exact shooting
    then solves (the timing at 0.995 of the exact maximum, :func:`~problems.max_force.exact_timing`; ``None``: keep
    the settled problem).
    """

    name: str
    variants: tuple[str, ...]
    objective_label: str
    build: ProblemFactory
    grading: Callable[[str], float]
    first_guesses: Callable[[str], list[Any]]
    always_multistart: bool
    headline: Headline
    settle: Callable[[OcpProblem, Solution, CollocationOptions | None], tuple[OcpProblem, Solution]] | None = None
    exact_settle: Callable[[OcpProblem, ExactSwitching], OcpProblem | None] | None = None
    settle_words: str = "settling"
    """What ``settle`` does, in the report's time line (``timing solve``)."""

    def default_starts(self, variant: str) -> int:
        """The number of starts of a default solve: every one of :attr:`first_guesses`."""
        return len(self.first_guesses(variant))


def _min_time(
    model: str,
    params: KneeParameters,
    variant: str,
    t_final: float | None,
    settings: ProblemSettings = DEFAULT_SETTINGS,
) -> OcpProblem:
    """Min-time extension to ``φ(T) = settings.target_angle``, with the settings' bounds and effort (and the
    smoothing of a silent antagonist when the bounds hold ``n_h`` at 0)."""
    problem = settings.apply(min_time_extension(model, params, target_phi=settings.target_angle))
    if problem.model.antagonist and not antagonist_free(problem):
        return replace(problem, smoothing=min_time_smoothing(model, silent_antagonist=True))
    return problem


def _max_force(
    model: str,
    params: KneeParameters,
    variant: str,
    t_final: float | None,
    settings: ProblemSettings = DEFAULT_SETTINGS,
) -> OcpProblem:
    """Max-force of ``variant``, with the settings' bounds and effort; it has no target angle."""
    if settings.target_angle != 0.0:
        raise ValueError(f"a target angle is a min-time setting; max-force has none (got {settings.target_angle:g})")
    return settings.apply(max_tendon_force(model, params, variant=variant, t_final=t_final))


PROBLEMS: Mapping[str, ProblemEntry] = MappingProxyType(
    {
        "min-time": ProblemEntry(
            name="min-time",
            variants=(),
            objective_label="T [s]",
            build=_min_time,
            grading=lambda variant: 1.0,
            first_guesses=lambda variant: [BrakeGuess()],
            always_multistart=False,
            headline=Headline("final_time", "s", "the extension time T", maximize=False, exact="exact_final_time"),
        ),
        "max-force": ProblemEntry(
            name="max-force",
            variants=VARIANTS,
            objective_label="objective",
            build=_max_force,
            grading=lambda variant: 10.0 if variant == "extension" else 1.0,
            first_guesses=lambda variant: list(guess_controls(variant)),
            always_multistart=True,
            headline=Headline(
                "peak_tendon_force", "N", "the peak tendon force", maximize=True, exact="exact_peak_tendon_force"
            ),
            settle=earliest_peak,
            exact_settle=exact_timing,
            settle_words="timing solve",
        ),
    }
)
"""Every problem by its CLI name."""


def get_problem(name: str) -> ProblemEntry:
    """The entry called ``name``; ``ValueError`` naming the registered problems otherwise."""
    if name not in PROBLEMS:
        raise ValueError(f"problem must be one of {', '.join(PROBLEMS)}, got {name!r}")
    return PROBLEMS[name]


def guesses(entry: ProblemEntry, variant: str, starts: int, seed: int, problem: OcpProblem) -> list[Any]:
    """Exactly ``starts`` guesses: the problem's own first, then bursts of :data:`ALTERNATIVE_BURSTS`, the linear
    guess, and random piecewise-constant inputs drawn with ``seed``."""
    if starts < 1:
        raise ValueError(f"starts must be >= 1, got {starts}")
    first = [_on_first_input(g, problem) for g in entry.first_guesses(variant)]
    if starts <= len(first):
        return first[:starts]
    rng = np.random.default_rng(seed)
    extra: list[Any] = []
    while len(first) + len(extra) < starts:
        i = len(extra)
        if i < len(ALTERNATIVE_BURSTS):
            extra.append(Burst(0.0, ALTERNATIVE_BURSTS[i]))
        elif i == len(ALTERNATIVE_BURSTS):
            extra.append("linear")
        else:
            t = np.linspace(0.0, problem.time_guess(), 11)
            extra.append(PiecewiseConstant(t, rng.uniform(0.0, 1.0, 10)))
    return first + [_on_first_input(g, problem) for g in extra]


def _on_first_input(guess: Any, problem: OcpProblem) -> Any:
    """A single :class:`~dynamics.Control` guess drives the model's first input (the quadriceps' ``n``); with a
    second input (the antagonist) it becomes ``{"n": control}``, the hamstrings silent in the guess, since a
    two-input model refuses a bare control. One-input models get the guess unchanged."""
    names = problem.model.input_names
    if isinstance(guess, Control) and len(names) > 1:
        return {names[0]: guess}
    return guess
