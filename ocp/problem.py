"""Declaring an optimal control problem, apart from the method that solves it (no numerics here).

An :class:`OcpProblem` names a model, its parameters, the initial state, an objective, the final time (fixed or
:class:`FreeTime`), terminal conditions and path bounds by state or output name. The OCP layer always adds the
neural-input bounds ``0 ≤ n(t) ≤ 1`` and the no-hyperextension constraint ``φ(t) ≥ 0``; a problem cannot switch
them off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dynamics import OUTPUT_UNITS, KneeModel, KneeParameters, Smoothing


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


@dataclass(frozen=True)
class MinimizeFinalTime:
    """Minimise the final time ``T``."""

    def describe(self) -> str:
        return "minimise T"


@dataclass(frozen=True)
class MaximizeFinalOutput:
    """Maximise a state or output at the final time, minus ``time_weight·T`` (ties broken toward early ``T``).

    ``time_weight`` is in the output's unit per second.
    """

    name: str
    time_weight: float = 0.0

    def describe(self) -> str:
        tie = f" - {self.time_weight:g}*T" if self.time_weight else ""
        return f"maximise {self.name}(T){tie}"


@dataclass(frozen=True)
class MaximizeIntegral:
    """Maximise ``∫₀ᵀ name dt`` (for example the tendon impulse ``∫Ft dt``)."""

    name: str

    def describe(self) -> str:
        return f"maximise integral of {self.name} dt"


Objective = MinimizeFinalTime | MaximizeFinalOutput | MaximizeIntegral


@dataclass(frozen=True, eq=False)
class OcpProblem:
    """One optimal control problem for one knee model.

    ``terminal`` fixes states or outputs at ``T``; ``bounds`` limits states or outputs along the whole path,
    ``(lower, upper)`` with ``None`` for no limit. ``smoothing`` is the smoothed model form the optimiser uses
    (its replay always uses the exact model).
    """

    name: str
    model: KneeModel
    params: KneeParameters
    objective: Objective
    final_time: float | FreeTime
    x0: tuple[float, ...] | None = None
    terminal: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, tuple[float | None, float | None]] = field(default_factory=dict)
    smoothing: Smoothing = field(default_factory=Smoothing)
    description: str = ""

    def __post_init__(self) -> None:
        self.model.check_parameters(self.params)
        known = set(self.model.state_names) | set(OUTPUT_UNITS)
        for kind, names in (("terminal condition", self.terminal), ("bound", self.bounds)):
            for name in names:
                if name not in known:
                    raise KeyError(f"{kind} on unknown quantity {name!r}; states: {', '.join(self.model.state_names)}")
        for name, (lo, hi) in self.bounds.items():
            if lo is not None and hi is not None and lo > hi:
                raise ValueError(f"bound on {name}: lower {lo:g} > upper {hi:g}")
        obj_name = getattr(self.objective, "name", None)
        if obj_name is not None and obj_name not in known:
            raise KeyError(f"objective on unknown quantity {obj_name!r}")
        if isinstance(self.final_time, FreeTime):
            pass
        elif not (isinstance(self.final_time, int | float) and math.isfinite(self.final_time) and self.final_time > 0):
            raise ValueError(f"final_time must be a FreeTime or a duration > 0 s, got {self.final_time!r}")
        if isinstance(self.objective, MinimizeFinalTime) and not isinstance(self.final_time, FreeTime):
            raise ValueError("minimising the final time needs a FreeTime final_time")
        x0 = self.initial_state()
        if x0.shape != (self.model.n_states,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be {self.model.n_states} finite values ({', '.join(self.model.state_names)})")
        if x0[self.model.index("phi")] < 0:
            raise ValueError(f"x0: phi must be >= 0 rad (no hyperextension), got {x0[self.model.index('phi')]:g}")
        if "a" in self.model.state_names and not 0.0 <= x0[self.model.index("a")] <= 1.0:
            raise ValueError("x0: activation a must lie in [0, 1]")
        if self.terminal.get("phi", 0.0) < 0:
            raise ValueError(f"terminal phi = {self.terminal['phi']:g} rad is unreachable: phi >= 0 always holds")

    def initial_state(self) -> np.ndarray:
        """``x0``, by default at rest hanging (``φ = π/2``)."""
        if self.x0 is None:
            return self.model.rest_state(self.params)
        return np.asarray(self.x0, dtype=float)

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
            "objective_type": type(self.objective).__name__,
            "objective_args": {k: v for k, v in vars(self.objective).items()},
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
