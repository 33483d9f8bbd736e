"""Declaring an optimal control problem, apart from the method that solves it (no numerics here).

An :class:`OcpProblem` names a model, its parameters, the initial state, an objective (:mod:`ocp.objectives`), the
final time (fixed or :class:`FreeTime`), terminal conditions and path bounds by state, input or output name. The
model's own bounds always hold on top of them (the inputs in ``[0, 1]``, the knee's no-hyperextension ``φ(t) ≥ 0``);
a problem can narrow them but not switch them off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dynamics import Model, Smoothing

from .objectives import Objective, objective_from_json

BOUND_SLACK = 1e-6
"""How far, in the quantity's scale, the motion may pass a path bound it starts on (the max-force extension's
``φ̇ ≤ 0`` at the hanging rest), on the optimiser's mesh and on the exact shooting's path alike (the shooting holds
every path bound with it, so that a bound the motion starts on is not an active constraint of zero gradient for
SLSQP). The exact models drift from rest before a force builds (the complete model under full excitation from
``t = 0``: ``φ̇`` up to 1.03e-6 rad/s, 1.03e-7 of its scale): held at 0, IPOPT found that mesh problem infeasible
(docs/decisions.md#start-on-bound)."""


@dataclass(frozen=True)
class FreeTime:
    """A free final time ``lower ≤ T ≤ upper`` [s] with an initial guess (used when no better guess exists)."""

    lower: float
    upper: float
    guess: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper) and math.isfinite(self.guess)):
            raise ValueError("FreeTime bounds and guess must be finite")
        if not 0.0 < self.lower < self.upper:
            raise ValueError(f"FreeTime needs 0 < lower < upper, got lower={self.lower:g}, upper={self.upper:g} s")
        if not self.lower <= self.guess <= self.upper:
            raise ValueError(f"FreeTime.guess must lie in [{self.lower:g}, {self.upper:g}] s, got {self.guess:g}")


@dataclass(frozen=True, eq=False)
class OcpProblem:
    """One optimal control problem for one knee model.

    ``terminal`` fixes states or outputs at ``T``; ``bounds`` limits states, inputs or outputs along the whole path,
    ``(lower, upper)`` with ``None`` for no limit. ``smoothing`` is the smoothed model form the optimiser uses
    (its replay always uses the exact model).
    """

    name: str
    model: Model
    params: Any
    objective: Objective
    final_time: float | FreeTime
    x0: tuple[float, ...] | None = None
    terminal: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, tuple[float | None, float | None]] = field(default_factory=dict)
    smoothing: Smoothing = field(default_factory=Smoothing)
    description: str = ""

    def __post_init__(self) -> None:
        model = self.model
        model.check_parameters(self.params)
        if not isinstance(self.objective, Objective):
            raise TypeError(f"objective must be an ocp.objectives.Objective, got {self.objective!r}")
        known = set(model.quantity_names)
        listed = ", ".join(model.quantity_names)
        named = [("terminal condition", n) for n in self.terminal] + [("bound", n) for n in self.bounds]
        named += [("objective", n) for n in self.objective.quantities()]
        for kind, name in named:
            if name not in known:
                raise KeyError(f"{kind} on unknown quantity {name!r}; the {model.name} model has: {listed}")
        for name, value in self.terminal.items():
            if name in model.input_names:
                raise KeyError(f"terminal condition on the input {name!r}: fix states or outputs at T")
            if not math.isfinite(value):
                raise ValueError(f"terminal condition {name} must be finite, got {value!r}")
        for name, (lo, hi) in self.bounds.items():
            if lo is not None and hi is not None and lo > hi:
                raise ValueError(f"bound on {name}: lower {lo:g} > upper {hi:g}")
        if isinstance(self.final_time, FreeTime):
            pass
        elif not (isinstance(self.final_time, int | float) and math.isfinite(self.final_time) and self.final_time > 0):
            raise ValueError(f"final_time must be a FreeTime or a duration > 0 s, got {self.final_time!r}")
        if self.objective.requires_free_time and not isinstance(self.final_time, FreeTime):
            raise ValueError(f"{self.objective.describe()} needs a FreeTime final_time")
        x0 = self.initial_state()
        if x0.shape != (model.n_states,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be {model.n_states} finite values ({', '.join(model.state_names)})")
        for name, (lo, hi) in model.state_bounds(self.params).items():
            v = x0[model.index(name)]
            if not lo <= v <= hi:
                raise ValueError(f"x0: {name} must lie in [{lo:g}, {hi:g}] {model.unit(name)}, got {v:g}")
            if name in self.terminal and not lo <= self.terminal[name] <= hi:
                raise ValueError(
                    f"terminal {name} = {self.terminal[name]:g} {model.unit(name)} is unreachable: "
                    f"{name} stays in [{lo:g}, {hi:g}]"
                )

    def initial_state(self) -> np.ndarray:
        """``x0``, by default at rest hanging (``φ = π/2``)."""
        if self.x0 is None:
            return self.model.rest_state(self.params)
        return np.asarray(self.x0, dtype=float)

    def bounds_at_start(self) -> dict[str, tuple[bool, bool]]:
        """The path bounds on states that the initial state lies on (within :data:`BOUND_SLACK` of the state's
        scale): for each such state, whether its lower and whether its upper bound is one."""
        model, x0 = self.model, self.initial_state()
        out = {}
        for name, (lo, hi) in self.bounds.items():
            if name not in model.state_names:
                continue
            v, near = x0[model.index(name)], BOUND_SLACK * model.scale(name)
            on = (lo is not None and abs(v - lo) <= near, hi is not None and abs(v - hi) <= near)
            if any(on):
                out[name] = on
        return out

    def held_bounds(self, share: float = BOUND_SLACK) -> dict[str, tuple[float | None, float | None]]:
        """The path bounds as the optimiser holds them: each bound the initial state lies on moved out by
        ``share`` of its state's scale (:data:`BOUND_SLACK` by default), the others as given."""
        out = dict(self.bounds)
        for name, (on_lo, on_hi) in self.bounds_at_start().items():
            lo, hi = self.bounds[name]
            slack = share * self.model.scale(name)
            out[name] = (lo - slack if on_lo else lo, hi + slack if on_hi else hi)
        return out

    @property
    def free_time(self) -> bool:
        return isinstance(self.final_time, FreeTime)

    def time_guess(self) -> float:
        return self.final_time.guess if isinstance(self.final_time, FreeTime) else float(self.final_time)

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description (for solution files and summaries)."""
        ft = self.final_time
        return {
            "name": self.name,
            "model": self.model.name,
            "objective": self.objective.describe(),
            "objective_spec": self.objective.to_json(),
            "final_time": (
                {"free": True, "lower": ft.lower, "upper": ft.upper, "guess": ft.guess}
                if isinstance(ft, FreeTime)
                else {"free": False, "value": float(ft)}
            ),
            "x0": [float(v) for v in self.initial_state()],
            "terminal": dict(self.terminal),
            "bounds": {k: list(v) for k, v in self.bounds.items()},
            "smoothing": vars(self.smoothing).copy(),
            "description": self.description,
        }

    @staticmethod
    def from_description(d: dict[str, Any], model: Model, params: Any) -> OcpProblem:
        """The problem :meth:`describe` described (``objective_spec``), for ``model`` and ``params``."""
        ft = d["final_time"]
        final_time: float | FreeTime = (
            FreeTime(ft["lower"], ft["upper"], ft["guess"]) if ft["free"] else float(ft["value"])
        )
        return OcpProblem(
            name=d["name"],
            model=model,
            params=params,
            objective=objective_from_json(d["objective_spec"]),
            final_time=final_time,
            x0=tuple(d["x0"]),
            terminal={k: float(v) for k, v in d["terminal"].items()},
            bounds={k: (v[0], v[1]) for k, v in d["bounds"].items()},
            smoothing=Smoothing(**d["smoothing"]),
            description=d.get("description", ""),
        )
