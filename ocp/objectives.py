"""Objectives: each knows its sense, builds its expression from a transcription, and round-trips through JSON.

An objective sees the transcription only through a :class:`Quantities` view (the final time, any state, input or
output at the final point or along the quadrature points, the quadrature weights and times), so it works on every
model and scheme. Its :meth:`Objective.value` is the quantity in physical units (what a solution reports); the NLP
minimises :meth:`Objective.cost`, the value divided by a typical magnitude and negated when maximised. Add an
objective by subclassing :class:`Objective` (a frozen dataclass) and listing it in :data:`OBJECTIVES`.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol

import casadi as ca
import numpy as np


class Quantities(Protocol):
    """What an objective may read of a transcription (all CasADi expressions in physical units)."""

    T: Any
    """The final time [s]."""
    time_scale: float
    """A typical final time [s] (the guess of a free one)."""

    def final(self, name: str) -> Any:
        """A state, input or output at the final time."""

    def along(self, name: str) -> Any:
        """A state, input or output at every quadrature point, a row."""

    def weights(self) -> Any:
        """Quadrature weights [s] of the points of :meth:`along` (``∫ g dt ≈ Σ w·g``), a row."""

    def times(self) -> Any:
        """Times [s] of the points of :meth:`along`, a row."""

    def scale(self, name: str) -> float:
        """Typical magnitude of a state, input or output."""


@dataclass(frozen=True)
class Objective(abc.ABC):
    """Base of every objective: ``maximize`` says the sense; ``value`` the physical quantity."""

    kind: ClassVar[str]
    requires_free_time: ClassVar[bool] = False
    is_final_time: ClassVar[bool] = False
    """Whether the value is the final time ``T`` itself (what an exact shooting may find as the earliest ``T`` at
    which its terminal conditions can be met, :func:`ocp.switching.shoot_switches`)."""

    @property
    @abc.abstractmethod
    def maximize(self) -> bool:
        """Whether the value is maximised (else minimised)."""

    @abc.abstractmethod
    def value(self, q: Quantities) -> Any:
        """The objective in physical units."""

    @abc.abstractmethod
    def scale(self, q: Quantities) -> float:
        """A typical magnitude of the value (the NLP's objective is ``±value/scale``)."""

    @abc.abstractmethod
    def describe(self) -> str:
        """The objective in words, e.g. ``maximise Ft(T)``."""

    def quantities(self) -> tuple[str, ...]:
        """The states, inputs and outputs it reads (checked against the model by the problem)."""
        return ()

    def cost(self, q: Quantities) -> Any:
        """What the NLP minimises: ``value/scale``, negated when maximised."""
        value, scale = self.value(q), self.scale(q)
        return -value / scale if self.maximize else value / scale

    def guess_final_time(self, value_at: Any, times: np.ndarray) -> float | None:
        """A guess of a free final time from a simulated trajectory (``value_at(name, t)``), or ``None``."""
        return None

    def better(self, a: float, b: float) -> bool:
        """Whether value ``a`` is better than ``b`` in this objective's sense."""
        return a > b if self.maximize else a < b

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready record; :func:`objective_from_json` reads it back."""
        d: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):
            d[f.name] = _to_json(getattr(self, f.name))
        return d


def _to_json(value: Any) -> Any:
    if isinstance(value, Objective | Reference):
        return value.to_json()
    if isinstance(value, tuple):
        return [_to_json(v) for v in value]
    return value


@dataclass(frozen=True)
class MinimizeFinalTime(Objective):
    """Minimise the final time ``T`` [s]."""

    kind: ClassVar[str] = "min_final_time"
    requires_free_time: ClassVar[bool] = True
    is_final_time: ClassVar[bool] = True

    @property
    def maximize(self) -> bool:
        return False

    def value(self, q: Quantities) -> Any:
        return q.T

    def scale(self, q: Quantities) -> float:
        return q.time_scale

    def describe(self) -> str:
        return "minimise T"


@dataclass(frozen=True)
class MaximizeFinalOutput(Objective):
    """Maximise a state or output at the final time, minus ``time_weight·T`` (ties broken toward early ``T``;
    ``time_weight`` in the quantity's unit per second)."""

    name: str
    time_weight: float = 0.0
    kind: ClassVar[str] = "max_final_value"

    @property
    def maximize(self) -> bool:
        return True

    def value(self, q: Quantities) -> Any:
        return q.final(self.name) - self.time_weight * q.T

    def scale(self, q: Quantities) -> float:
        return q.scale(self.name)

    def quantities(self) -> tuple[str, ...]:
        return (self.name,)

    def guess_final_time(self, value_at: Any, times: np.ndarray) -> float | None:
        """The time the simulated quantity (less the tie-break) peaks."""
        vals = np.array([value_at(self.name, t) for t in times]) - self.time_weight * times
        return float(times[int(np.argmax(vals))])

    def describe(self) -> str:
        tie = f" - {self.time_weight:g}*T" if self.time_weight else ""
        return f"maximise {self.name}(T){tie}"


@dataclass(frozen=True)
class MinimizeFinalOutput(Objective):
    """Minimise a state or output at the final time: the reachability question "how far can the leg get"
    (``φ(T)`` minimised, :mod:`ocp.reach`)."""

    name: str
    kind: ClassVar[str] = "min_final_value"

    @property
    def maximize(self) -> bool:
        return False

    def value(self, q: Quantities) -> Any:
        return q.final(self.name)

    def scale(self, q: Quantities) -> float:
        return q.scale(self.name)

    def quantities(self) -> tuple[str, ...]:
        return (self.name,)

    def guess_final_time(self, value_at: Any, times: np.ndarray) -> float | None:
        """The time the simulated quantity is smallest."""
        vals = np.array([value_at(self.name, t) for t in times])
        return float(times[int(np.argmin(vals))])

    def describe(self) -> str:
        return f"minimise {self.name}(T)"


@dataclass(frozen=True)
class Reference:
    """A signal sampled at times ``t`` [s] (strictly increasing), linear between samples, held outside them."""

    t: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
            raise ValueError("Reference.t must be >= 2 strictly increasing times")
        if v.shape != t.shape or not np.all(np.isfinite(v)) or not np.all(np.isfinite(t)):
            raise ValueError(f"Reference.values must be {t.size} finite values, got {v.size}")
        object.__setattr__(self, "t", tuple(float(x) for x in t))
        object.__setattr__(self, "values", tuple(float(x) for x in v))

    def at(self, times: Any) -> Any:
        """The signal at symbolic or numeric ``times`` (a row)."""
        f = ca.interpolant("reference", "linear", [list(self.t)], list(self.values))
        n = int(times.numel()) if hasattr(times, "numel") else int(np.size(times))
        held = ca.fmin(ca.fmax(times, self.t[0]), self.t[-1])
        return f.map(n)(held)

    def to_json(self) -> dict[str, Any]:
        return {"t": list(self.t), "values": list(self.values)}


@dataclass(frozen=True)
class Lagrange(Objective):
    """The integral ``∫₀ᵀ (q − r(t))^power dt`` of a state, input or output ``q``, optionally against a reference
    signal ``r``: with ``power = 2`` a tracking or effort term (minimised), with ``power = 1`` and no reference an
    integral such as the tendon impulse ``∫Ft dt`` (maximised with ``maximize_value=True``)."""

    name: str
    reference: Reference | None = None
    power: int = 2
    maximize_value: bool = False
    kind: ClassVar[str] = "lagrange"

    def __post_init__(self) -> None:
        if self.power not in (1, 2):
            raise ValueError(f"Lagrange.power must be 1 or 2, got {self.power!r}")
        if isinstance(self.reference, dict):
            object.__setattr__(self, "reference", Reference(**self.reference))

    @property
    def maximize(self) -> bool:
        return self.maximize_value

    def value(self, q: Quantities) -> Any:
        L = q.along(self.name)
        if self.reference is not None:
            L = L - self.reference.at(q.times())
        if self.power == 2:
            L = L * L
        return ca.sum2(L * q.weights())

    def scale(self, q: Quantities) -> float:
        return q.scale(self.name) ** self.power * q.time_scale

    def quantities(self) -> tuple[str, ...]:
        return (self.name,)

    def describe(self) -> str:
        sense = "maximise" if self.maximize else "minimise"
        integrand = self.name if self.reference is None else f"({self.name} - reference)"
        if self.power == 2:
            integrand = f"{integrand}^2" if self.reference is not None else f"{self.name}^2"
        return f"{sense} integral of {integrand} dt"


def MaximizeIntegral(name: str) -> Lagrange:
    """Maximise ``∫₀ᵀ name dt`` (for example the tendon impulse ``∫Ft dt``)."""
    return Lagrange(name, power=1, maximize_value=True)


@dataclass(frozen=True)
class WeightedSum(Objective):
    """Minimise ``Σ wᵢ·±valueᵢ`` (each term's value in physical units, negated where the term is maximised), scaled
    by the first term's magnitude: for example a tracking term plus an effort penalty."""

    terms: tuple[tuple[float, Objective], ...]
    kind: ClassVar[str] = "weighted_sum"

    def __post_init__(self) -> None:
        terms = tuple((float(w), _objective(o)) for w, o in self.terms)
        if not terms:
            raise ValueError("WeightedSum needs at least one term")
        for w, _ in terms:
            if not (math.isfinite(w) and w >= 0):
                raise ValueError(f"WeightedSum weights must be finite and >= 0, got {w!r}")
        object.__setattr__(self, "terms", terms)

    @property
    def maximize(self) -> bool:
        return False

    @property
    def requires_free_time(self) -> bool:  # type: ignore[override]
        return any(o.requires_free_time for _, o in self.terms)

    def value(self, q: Quantities) -> Any:
        return sum(w * (-o.value(q) if o.maximize else o.value(q)) for w, o in self.terms)

    def scale(self, q: Quantities) -> float:
        return self.terms[0][1].scale(q)

    def quantities(self) -> tuple[str, ...]:
        return tuple(name for _, o in self.terms for name in o.quantities())

    def describe(self) -> str:
        return " + ".join(f"{w:g} x [{o.describe()}]" for w, o in self.terms)

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "terms": [[w, o.to_json()] for w, o in self.terms]}


OBJECTIVES: dict[str, type[Objective]] = {
    cls.kind: cls for cls in (MinimizeFinalTime, MaximizeFinalOutput, MinimizeFinalOutput, Lagrange, WeightedSum)
}
"""Every objective by its JSON ``kind``."""


def _objective(o: Any) -> Objective:
    return o if isinstance(o, Objective) else objective_from_json(o)


def objective_from_json(d: dict[str, Any]) -> Objective:
    """The objective :meth:`Objective.to_json` recorded."""
    if not isinstance(d, dict) or d.get("kind") not in OBJECTIVES:
        kind = d.get("kind") if isinstance(d, dict) else d
        raise ValueError(f"unknown objective kind {kind!r}; known: {', '.join(OBJECTIVES)}")
    args = {k: v for k, v in d.items() if k != "kind"}
    if "terms" in args:
        args["terms"] = tuple((w, objective_from_json(o)) for w, o in args["terms"])
    return OBJECTIVES[d["kind"]](**args)
