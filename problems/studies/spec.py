"""What a study solves: a registered problem and how to solve it, enough to rebuild it in another process."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from dynamics import KneeParameters
from ocp import AdaptedMesh, CollocationOptions, GradedMesh, IpoptSettings, OcpProblem, Solution, scheme_from_name
from ocp.multistart import solve_multistart

from ..registry import ProblemEntry, get_problem, guesses
from ..settings import ProblemSettings


@dataclass(frozen=True)
class StudySpec:
    """A problem of :data:`~problems.registry.PROBLEMS` and its solve settings.

    ``starts = None`` means the problem's default: every one of its own guesses (one for min-time); ``settings``
    the target angle, bounds and effort every problem takes (:class:`~problems.settings.ProblemSettings`).
    """

    problem: str = "min-time"
    variant: str = "peak"
    t_final: float | None = None
    nodes: int = 100
    scheme: str = "lgr"
    degree: int = 3
    hessian: str = "limited-memory"
    starts: int | None = None
    seed: int = 0
    changes: dict[str, float] = field(default_factory=dict)
    settings: ProblemSettings = field(default_factory=ProblemSettings)

    def __post_init__(self) -> None:
        entry = get_problem(self.problem)
        if self.starts is None:
            object.__setattr__(self, "starts", entry.default_starts(self.variant))
        if self.starts < 1:
            raise ValueError(f"starts must be >= 1, got {self.starts}")
        self.options()  # --nodes, --scheme, --degree, --hessian checked here, not in every point of a sweep

    @property
    def entry(self) -> ProblemEntry:
        return get_problem(self.problem)

    def build(self, model: str, params: KneeParameters) -> OcpProblem:
        return self.entry.build(model, params, self.variant, self.t_final, self.settings)

    def options(self) -> CollocationOptions:
        grading = self.entry.grading(self.variant)
        return CollocationOptions(
            n_intervals=self.nodes,
            scheme=scheme_from_name(self.scheme, self.degree),
            mesh=AdaptedMesh() if grading == 1.0 else GradedMesh(grading),
            ipopt=IpoptSettings(hessian=self.hessian, print_level=0),
        )

    def guesses(self, problem: OcpProblem) -> list[Any]:
        """Exactly :attr:`starts` guesses (see :func:`problems.registry.guesses`)."""
        assert self.starts is not None
        return guesses(self.entry, self.variant, self.starts, self.seed, problem)

    def params(self) -> KneeParameters:
        """The thesis parameters with :attr:`changes` applied."""
        return KneeParameters().replace(**self.changes) if self.changes else KneeParameters()


def solve_spec(
    spec: StudySpec, model: str, params: KneeParameters, warm: Solution | None = None, workers: int = 1
) -> tuple[Solution, dict[str, Any]]:
    """Solve one problem from the spec's guesses and, if given, the warm start ``warm`` (tried first), the starts in
    ``workers`` processes (1 inside a sweep's worker, which is itself one of the sweep's processes).

    The cold guesses are tried even with a warm start, since a neighbour's optimum can lead IPOPT into a worse
    local optimum (see docs/decisions.md#sweep-cold-guesses). Returns the best solution and a multi-start record; raises
    :class:`~ocp.SolveFailed` if no start converges.
    """
    problem = spec.build(model, params)
    starts = ([warm] if warm is not None else []) + spec.guesses(problem)
    result = solve_multistart(problem, spec.options(), starts, workers)
    return result.best, result.summary()
