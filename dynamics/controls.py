"""Neural inputs ``n(t) ∈ [0, 1]`` for forward simulation and replay, one :class:`Control` per model input.

Each input names its discontinuities (``breakpoints``) so that the integrator restarts there, and gives, for
one segment between breakpoints, a smooth function of time (``on_segment``). A piecewise-constant input takes
its segment's value throughout the segment, so a step exactly at a breakpoint is never ambiguous.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np


def _check_levels(values: np.ndarray, what: str) -> None:
    if values.size and not np.all(np.isfinite(values)):
        raise ValueError(f"{what}: neural input n must be finite")
    if values.size and (values.min() < 0.0 or values.max() > 1.0):
        bad = values[(values < 0.0) | (values > 1.0)][0]
        raise ValueError(f"{what}: neural input n must lie in [0, 1], got {bad:g}")


class Control:
    """Interface of a neural input."""

    def breakpoints(self) -> tuple[float, ...]:
        return ()

    def on_segment(self, t_start: float, t_end: float) -> Callable[[float], float]:
        raise NotImplementedError

    def __call__(self, t: float) -> float:
        """``n(t)``; at a breakpoint, the value of the segment that starts there."""
        bps = [b for b in self.breakpoints() if b <= t]
        start = max(bps) if bps else -np.inf
        later = [b for b in self.breakpoints() if b > t]
        end = min(later) if later else np.inf
        return self.on_segment(start, end)(t)


@dataclass(frozen=True)
class Burst(Control):
    """``n = level`` on ``[t_on, t_off]``, 0 elsewhere (the thesis' burst: ``n = 1`` on ``[0, 0.2]`` s)."""

    t_on: float = 0.0
    t_off: float = 0.2
    level: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.t_on) and np.isfinite(self.t_off)):
            raise ValueError("Burst: t_on and t_off must be finite")
        if self.t_off < self.t_on:
            raise ValueError(f"Burst: t_off must be >= t_on = {self.t_on:g} s, got {self.t_off:g}")
        _check_levels(np.array([self.level]), "Burst.level")

    def breakpoints(self) -> tuple[float, ...]:
        return (self.t_on, self.t_off)

    def on_segment(self, t_start: float, t_end: float) -> Callable[[float], float]:
        mid = 0.5 * (max(t_start, self.t_on - 1.0) + min(t_end, self.t_off + 1.0))
        value = self.level if self.t_on <= mid < self.t_off else 0.0
        return lambda t: value


@dataclass(frozen=True)
class Passive(Control):
    """No neural input, ``n = 0``."""

    def on_segment(self, t_start: float, t_end: float) -> Callable[[float], float]:
        return lambda t: 0.0


@dataclass(frozen=True, eq=False)
class PiecewiseConstant(Control):
    """``n = values[k]`` on ``[t[k], t[k+1])``; ``len(values) == len(t) − 1``; 0 outside ``[t[0], t[-1]]``."""

    t: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
            raise ValueError("PiecewiseConstant.t must be a strictly increasing array of >= 2 times")
        if v.shape != (t.size - 1,):
            raise ValueError(f"PiecewiseConstant.values must have {t.size - 1} entries, got {v.shape}")
        _check_levels(v, "PiecewiseConstant.values")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", v)

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(self.t)

    def on_segment(self, t_start: float, t_end: float) -> Callable[[float], float]:
        mid = 0.5 * (max(t_start, self.t[0] - 1.0) + min(t_end, self.t[-1] + 1.0))
        if mid < self.t[0] or mid >= self.t[-1]:
            return lambda t: 0.0
        value = float(self.values[np.searchsorted(self.t, mid, side="right") - 1])
        return lambda t: value


@dataclass(frozen=True, eq=False)
class PiecewiseLinear(Control):
    """Linear interpolation of ``values`` at times ``t`` (held at the end values outside)."""

    t: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        v = np.asarray(self.values, dtype=float)
        if t.ndim != 1 or t.size < 2 or np.any(np.diff(t) <= 0):
            raise ValueError("PiecewiseLinear.t must be a strictly increasing array of >= 2 times")
        if v.shape != t.shape:
            raise ValueError(f"PiecewiseLinear.values must have {t.size} entries, got {v.shape}")
        _check_levels(v, "PiecewiseLinear.values")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", v)

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(self.t)

    def on_segment(self, t_start: float, t_end: float) -> Callable[[float], float]:
        return lambda t: float(np.interp(t, self.t, self.values))


@dataclass(frozen=True, eq=False)
class FunctionControl(Control):
    """Any callable ``n(t)``; its values are checked against [0, 1] as the integrator evaluates them.

    ``breakpoints`` lists the times where it jumps, if any, so the integrator restarts there.
    """

    fn: Callable[[float], float]
    points: tuple[float, ...] = field(default=())

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(self.points)

    def on_segment(self, t_start: float, t_end: float) -> Callable[[float], float]:
        def checked(t: float) -> float:
            value = float(self.fn(t))
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"control function: neural input n must lie in [0, 1], got {value:g} at t={t:g}")
            return value

        return checked


def as_control(control: Control | Callable[[float], float] | None) -> Control:
    """Accept a :class:`Control`, any callable ``n(t)``, or ``None`` (passive)."""
    if control is None:
        return Passive()
    if isinstance(control, Control):
        return control
    if callable(control):
        return FunctionControl(control)
    raise TypeError(f"control must be a Control or a callable n(t), got {type(control).__name__}")


class Inputs:
    """The inputs of a model over time: one :class:`Control` per input name (in the model's input order).

    This is what the simulator integrates: its breakpoints are the union of the inputs' breakpoints, and on one
    segment between them every input is a smooth function of time.
    """

    def __init__(self, names: tuple[str, ...], controls: Mapping[str, Control]):
        unknown = sorted(set(controls) - set(names))
        if unknown:
            raise KeyError(f"no input named {unknown[0]!r}; the model's inputs: {', '.join(names)}")
        self.names = tuple(names)
        self.controls = {name: as_control(controls.get(name)) for name in self.names}

    def __getitem__(self, name: str) -> Control:
        return self.controls[name]

    def breakpoints(self) -> tuple[float, ...]:
        return tuple(sorted({b for c in self.controls.values() for b in c.breakpoints()}))

    def on_segment(self, t_start: float, t_end: float) -> Callable[[float], np.ndarray]:
        parts = [self.controls[name].on_segment(t_start, t_end) for name in self.names]
        return lambda t: np.array([f(t) for f in parts])

    def __call__(self, t: float) -> np.ndarray:
        """The inputs' values at ``t``, in the model's input order."""
        return np.array([self.controls[name](t) for name in self.names])

    def affine(self) -> bool:
        """Whether every input is affine in time between the breakpoints (what the cvodes backend integrates)."""
        return all(type(c) in AFFINE_CONTROLS for c in self.controls.values())

    def __repr__(self) -> str:
        return ", ".join(f"{name}: {control!r}" for name, control in self.controls.items())


AFFINE_CONTROLS = (Passive, Burst, PiecewiseConstant, PiecewiseLinear)
"""Control classes that are affine in time between their breakpoints."""

AnyInputs = Inputs | Control | Callable[[float], float] | Mapping[str, Control] | None
"""What the simulator accepts as a model's inputs: :class:`Inputs`, a mapping from input names to controls (missing
inputs are silent, ``n = 0``), or for a one-input model a single control or callable; ``None`` is all silent."""


def as_inputs(names: tuple[str, ...], inputs: AnyInputs) -> Inputs:
    """Inputs for a model with input ``names`` from any of :data:`AnyInputs`."""
    if isinstance(inputs, Inputs):
        if inputs.names != tuple(names):
            raise ValueError(f"inputs are for {', '.join(inputs.names)}; the model's inputs: {', '.join(names)}")
        return inputs
    if isinstance(inputs, Mapping):
        return Inputs(names, inputs)
    if inputs is None:
        return Inputs(names, {})
    if len(names) != 1:
        raise TypeError(
            f"a model with inputs {', '.join(names)} takes a mapping from input names to controls, "
            f"got {type(inputs).__name__}"
        )
    return Inputs(names, {names[0]: as_control(inputs)})
