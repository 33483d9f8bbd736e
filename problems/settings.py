"""The settings every registered problem takes on top of its model and variant: the min-time target angle, path
bounds on any state, input or output, and an effort penalty on the inputs (issue 14, item 3).

Defaults leave a problem exactly as its factory builds it (same objective object, same bounds), so a solve without
them is bit-identical to one before they existed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ocp import Lagrange, Objective, OcpProblem, WeightedSum
from ocp.collocation import input_bounds
from ocp.solution import Solution

Bound = tuple[float | None, float | None]
"""``(lower, upper)`` of a path bound, ``None`` for no limit (as in :attr:`ocp.OcpProblem.bounds`)."""

TARGET_RANGE = (0.0, math.pi / 2)
"""[rad] The min-time target ``φ(T)`` lies in ``[0, π/2)``: 0 is full extension, ``π/2`` hanging (the start)."""


class BoundError(ValueError):
    """A path bound that leaves nothing of the allowed range of its quantity (the message starts ``bound NAME``)."""


@dataclass(frozen=True)
class ProblemSettings:
    """What a problem factory of :data:`problems.registry.PROBLEMS` takes besides model, parameters and variant.

    ``target_angle`` [rad] is min-time's ``φ(T)`` (0 = full extension; other problems refuse a non-zero one);
    ``bounds`` limit states, inputs or outputs along the whole path, intersected with the problem's own; ``effort``
    is the weight ``W`` of ``W·∫Σu² dt`` added to the objective (0 = off).
    """

    target_angle: float = 0.0
    bounds: dict[str, Bound] = field(default_factory=dict)
    effort: float = 0.0

    def __post_init__(self) -> None:
        lo, hi = TARGET_RANGE
        if not (math.isfinite(self.target_angle) and lo <= self.target_angle < hi):
            raise ValueError(f"target_angle must lie in [0, pi/2) = [0, {hi:.6g}) rad, got {self.target_angle!r}")
        if not (math.isfinite(self.effort) and self.effort >= 0.0):
            raise ValueError(f"effort must be a finite weight >= 0, got {self.effort!r}")
        for name, (blo, bhi) in self.bounds.items():
            for side in (blo, bhi):
                if side is not None and not math.isfinite(side):
                    raise ValueError(f"bound on {name}: limits must be finite or None, got {side!r}")
            if blo is not None and bhi is not None and blo > bhi:
                raise ValueError(f"bound on {name}: lower {blo:g} > upper {bhi:g}")

    @property
    def is_default(self) -> bool:
        """Whether these are the defaults (the factory's problem is left as it is)."""
        return self == ProblemSettings()

    def apply(self, problem: OcpProblem) -> OcpProblem:
        """``problem`` with :attr:`bounds` intersected into its bounds and the effort term added to its objective;
        ``problem`` itself when neither is set (so the default solve is unchanged)."""
        if not self.bounds and self.effort == 0.0:
            return problem
        objective = with_effort(problem.objective, problem.model.input_names, self.effort)
        return dataclasses.replace(problem, bounds=intersect_bounds(problem, self.bounds), objective=objective)


def _intersect(a: Bound, b: Bound) -> Bound:
    """The intersection of two bounds (``None`` = no limit on that side)."""
    lo = [v for v in (a[0], b[0]) if v is not None]
    hi = [v for v in (a[1], b[1]) if v is not None]
    return (max(lo) if lo else None, min(hi) if hi else None)


def intersect_bounds(problem: OcpProblem, bounds: dict[str, Bound]) -> dict[str, Bound]:
    """The problem's bounds narrowed by ``bounds``; ``KeyError`` for a name the model lacks, ``ValueError`` when a
    bound leaves nothing of the problem's own or of the model's range of a state or input (``n=2:3``, a
    :class:`BoundError`)."""
    model = problem.model
    known = model.quantity_names
    own = {**model.state_bounds(problem.params), **model.input_bounds()}
    out = dict(problem.bounds)
    for name, bound in bounds.items():
        if name not in known:
            raise KeyError(
                f"bound on unknown quantity {name!r}; the {model.name} model has: {', '.join(dict.fromkeys(known))}"
            )
        narrowed = _intersect(out.get(name, (None, None)), bound)
        lo, hi = _intersect(narrowed, own.get(name, (None, None)))
        if lo is not None and hi is not None and lo > hi:
            allowed = _intersect(out.get(name, (None, None)), own.get(name, (None, None)))
            shown = ":".join("" if v is None else f"{v:g}" for v in bound)
            unit = "" if model.unit(name) == "-" else f" {model.unit(name)}"
            raise BoundError(
                f"bound {name}={shown} is empty against the allowed range "
                f"[{_side(allowed[0], '-inf')}, {_side(allowed[1], 'inf')}]{unit}"
            )
        out[name] = narrowed
    return out


def _side(value: float | None, none: str) -> str:
    return none if value is None else f"{value:g}"


def with_effort(objective: Objective, inputs: tuple[str, ...], weight: float) -> Objective:
    """``objective + W·∫Σ_inputs u² dt`` as a :class:`~ocp.WeightedSum` (a maximised objective enters negated, so a
    maximum becomes ``−value + W·∫Σu² dt``, minimised); ``objective`` itself when ``W = 0``."""
    if weight == 0.0:
        return objective
    return WeightedSum(((1.0, objective), *((weight, Lagrange(name)) for name in inputs)))


def effort_weight(objective: Objective, inputs: tuple[str, ...]) -> float:
    """The ``W`` of an objective :func:`with_effort` built (0 for any other objective), for the record."""
    if not isinstance(objective, WeightedSum) or len(objective.terms) != 1 + len(inputs) or not inputs:
        return 0.0
    weight = objective.terms[1][0]
    if objective.terms[0][0] != 1.0 or objective.terms[1:] != tuple((weight, Lagrange(n)) for n in inputs):
        return 0.0
    return weight


def effort_integral(solution: Solution) -> float:
    """``∫₀ᵀ Σ_inputs u² dt`` [s] of a solution, exact for its inputs held constant on each mesh interval:
    ``Σ_k Σ_inputs u_k² h_k``."""
    h = solution.t[1:] - solution.t[:-1]
    return float(sum(float((u * u) @ h) for u in solution.inputs.values()))


def antagonist_free(problem: OcpProblem) -> bool:
    """Whether ``problem`` has the hamstrings' input ``n_h`` and lets it act: its upper bound, the model's
    intersected with the problem's own, above 0 (a silent antagonist is ``--bound n_h=0:0``)."""
    if problem.model.input_names != ("n", "n_h"):
        return False
    _, hi = input_bounds(problem)
    return bool(hi[problem.model.input_index("n_h")] > 0.0)
