"""The result of a forward simulation: :class:`Trajectory` (shaped like scipy's ``OdeResult``: ``t``, states,
inputs and outputs by name, counters, dense output) and :class:`SimulationFailed`."""

from __future__ import annotations

import functools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import minimize_scalar

from .base import Model, outputs_function
from .components import Smoothing
from .controls import Inputs


class SimulationFailed(RuntimeError):
    """The integrator did not reach the final time; the message is the integrator's."""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated trajectory: ``t`` (samples), states and outputs by name.

    The samples are the integrator's accepted steps for the scipy methods and the output grid (every
    :data:`CVODES_OUTPUT_STEP` or closer) for cvodes; ``n_steps``, ``nfev``, ``njev`` and ``nlu`` always count
    the integrator's own steps, right-hand-side and Jacobian evaluations and LU factorisations (``stats`` has
    CVODES' further counters). Dense output between samples is the scipy method's own interpolant, or for cvodes
    a cubic Hermite spline through the samples with the slopes ``f(x, n, p)`` there.

    At an input breakpoint the sample is the end of the segment before it (the left limit), so ``n`` there
    is the earlier segment's value, while ``control(t)`` gives the value of the segment that starts there.
    """

    model: Model
    params: Any
    control: Inputs
    t: np.ndarray
    states: dict[str, np.ndarray]
    outputs: Mapping[str, np.ndarray]
    u: np.ndarray
    """The inputs at the samples, ``(n_inputs, len(t))`` in the model's input order (also by name: ``inputs``)."""
    success: bool
    message: str
    nfev: int
    njev: int
    nlu: int
    n_steps: int
    wall_time_s: float
    smoothing: Smoothing | None = None
    method: str = ""
    """The integrator that produced the trajectory: one of ``dynamics.simulate.METHODS``, or ``"cvodes+Adams"``,
    ``"cvodes+Radau"``, ``"cvodes+Adams+Radau"`` when :func:`simulate` re-integrated some segments with CVODES'
    Adams method or its ``fallback`` (``message`` says which)."""
    stats: dict[str, int] = field(default_factory=dict, repr=False)
    _segments: list[Any] = field(default_factory=list, repr=False)
    """``(t0, t1, sol)`` per input segment, ``sol(t)`` the states at ``t0 <= t <= t1``."""

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name in self.model.input_names:
            return self.u[self.model.input_index(name)]
        if name in self.states:
            return self.states[name]
        if name in self.outputs:
            return self.outputs[name]
        raise KeyError(
            f"trajectory has no {name!r}; states: {', '.join(self.states)}; inputs: "
            f"{', '.join(self.model.input_names)}; outputs: {', '.join(self.outputs)}"
        )

    @property
    def inputs(self) -> dict[str, np.ndarray]:
        """The inputs at the samples, by name."""
        return {name: self.u[i] for i, name in enumerate(self.model.input_names)}

    def state_at(self, t: float | np.ndarray) -> np.ndarray:
        """States from the integrator's dense output, shape ``(n_states,)`` or ``(n_states, len(t))``."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((self.model.n_states, tt.size))
        ends = np.array([seg[1] for seg in self._segments])
        which = np.minimum(np.searchsorted(ends, tt), len(self._segments) - 1)
        for k in np.unique(which):
            t0, t1, sol = self._segments[k]
            at = which == k
            out[:, at] = np.asarray(sol(np.clip(tt[at], t0, t1))).reshape(self.model.n_states, -1)
        return out[:, 0] if np.ndim(t) == 0 else out

    def value_at(self, name: str, t: float) -> float:
        """A state or output at time ``t`` from dense output."""
        x = self.state_at(float(t))
        if name in self.model.state_names:
            return float(x[self.model.index(name)])
        if name in self.model.input_names:
            return float(self.control[name](float(t)))
        u = self.control(float(t))
        f = outputs_function(self.model, self.smoothing)
        return float(f(x, u, self.params.vector())[self.model.output_names.index(name)])

    def extremum(self, name: str, kind: str = "max", absolute: bool = False) -> tuple[float, float]:
        """``(value, time)`` of the largest (``kind="max"``) or smallest value of a state or output.

        Located on the accepted steps, then refined on the dense output between the neighbouring steps.
        """
        sign = 1.0 if kind == "max" else -1.0
        values = self[name]
        score = sign * (np.abs(values) if absolute else values)
        i = int(np.argmax(score))
        lo, hi = self.t[max(i - 1, 0)], self.t[min(i + 1, self.t.size - 1)]
        best_t, best = float(self.t[i]), float(score[i])
        if hi > lo:

            def neg(tt: float) -> float:
                v = self.value_at(name, tt)
                return -sign * (abs(v) if absolute else v)

            res = minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-7})
            if -res.fun > best:
                best_t, best = float(res.x), float(-res.fun)
        return sign * best, best_t

    def summary(self) -> dict[str, Any]:
        """The CLI's ``--json`` summary (SI units), extrema from dense output."""
        vmax, t_vmax = self.extremum("phi_dot", "max", absolute=True)
        fmax, t_fmax = self.extremum("Ft", "max")
        amin, t_amin = self.extremum("phi", "min")
        amax, t_amax = self.extremum("phi", "max")
        return {
            "model": self.model.name,
            "success": bool(self.success),
            "peak_angular_speed": vmax,
            "t_peak_angular_speed": t_vmax,
            "peak_tendon_force": fmax,
            "t_peak_tendon_force": t_fmax,
            "min_angle": amin,
            "t_min_angle": t_amin,
            "max_angle": amax,
            "t_max_angle": t_amax,
            "final_angle": float(self.states["phi"][-1]),
            **self._antagonist_summary(),
        }

    def _antagonist_summary(self) -> dict[str, float]:
        """The hamstrings' peak tendon force and its time, for a model with the antagonist (else nothing)."""
        if "Ft_h" not in self.model.quantity_names:
            return {}
        fmax, t_fmax = self.extremum("Ft_h", "max")
        return {"peak_antagonist_force": fmax, "t_peak_antagonist_force": t_fmax}

    def columns(self) -> dict[str, tuple[str, np.ndarray]]:
        """Every column with its unit: ``t``, the states, the inputs and the outputs."""
        unit = self.model.unit
        cols = {"t": ("s", self.t)}
        cols.update({k: (unit(k), v) for k, v in self.states.items()})
        cols.update({k: (unit(k), v) for k, v in self.inputs.items()})
        cols.update({k: (unit(k), v) for k, v in self.outputs.items() if k not in self.states})
        return cols


@functools.cache
def _outputs_matrix(model: Model, smoothing: Smoothing | None) -> ca.Function:
    """:func:`~dynamics.base.outputs_function` with the outputs stacked in one column (one conversion to numpy)."""
    f = outputs_function(model, smoothing)
    x, n, p = (ca.SX.sym(f.name_in(i), f.size_in(i)) for i in range(3))
    return ca.Function(f"{f.name()}_stacked", [x, n, p], [ca.vertcat(*f(x, n, p))])


class LazyOutputs(Mapping[str, np.ndarray]):
    """The outputs at the samples, evaluated (all at once) on first access: the states alone need no outputs."""

    def __init__(self, model: Model, smoothing: Smoothing | None, y: np.ndarray, u: np.ndarray, p: np.ndarray):
        self._args = (model, smoothing, y, u, p)
        self._names = model.output_names
        self._values: dict[str, np.ndarray] | None = None

    def _evaluate(self) -> dict[str, np.ndarray]:
        if self._values is None:
            model, smoothing, y, u, p = self._args
            out = np.asarray(_outputs_matrix(model, smoothing)(y, u, p)).reshape(len(self._names), -1)
            self._values = {name: out[i] for i, name in enumerate(self._names)}
        return self._values

    def __getitem__(self, name: str) -> np.ndarray:
        return self._evaluate()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __repr__(self) -> str:
        return f"<outputs {', '.join(self._names)}{'' if self._values else ' (not evaluated yet)'}>"
