"""Forward simulation of a knee model under a neural input, with an adaptive stiff integrator.

``simulate(model, params, control, t_final, x0)`` integrates the model's :func:`~dynamics.base.ode_function`
with scipy's ``solve_ivp`` (implicit method, Jacobian from CasADi), restarting at each breakpoint of the input,
and returns a :class:`Trajectory` shaped like ``OdeResult``: ``t``, states and outputs by name, ``success``,
``message``, step and evaluation counts, and dense output for any time.

Integrator choice, measured on run 8 (complete model, 3 s, rtol 1e-8; all three agree to 1e-7 on the table's
figures): LSODA 0.17 s (1860 steps, 3165 evaluations), BDF 0.48 s (1450 steps, 4202), Radau 0.75 s (1175 steps,
10388). LSODA, which switches between Adams and BDF by its own stiffness detection and uses the CasADi
Jacobian when it is in BDF mode, is the default; ``method="BDF"`` or ``"Radau"`` are there to cross-check.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from .base import OUTPUT_UNITS, STATE_UNITS, KneeModel, jacobian_function, ode_function, outputs_function
from .components import Smoothing
from .controls import Control, as_control
from .parameters import KneeParameters

STATE_SCALE: dict[str, float] = {
    "phi": 1.0,
    "phi_dot": 10.0,
    "Ft": 1000.0,
    "lm": 0.1,
    "lm_dot": 0.5,
    "a": 1.0,
}
"""Typical magnitude of each state, for absolute tolerances (``atol = atol_scale·scale``)."""


class SimulationFailed(RuntimeError):
    """The integrator did not reach the final time; the message is the integrator's."""


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated trajectory: ``t`` (the integrator's accepted steps), states and outputs by name.

    At an input breakpoint the sample is the end of the segment before it (the left limit), so ``n`` there
    is the earlier segment's value, while ``control(t)`` gives the value of the segment that starts there.
    """

    model: KneeModel
    params: KneeParameters
    control: Control
    t: np.ndarray
    states: dict[str, np.ndarray]
    outputs: dict[str, np.ndarray]
    n: np.ndarray
    success: bool
    message: str
    nfev: int
    njev: int
    nlu: int
    n_steps: int
    wall_time_s: float
    smoothing: Smoothing | None = None
    _segments: list[Any] = field(default_factory=list, repr=False)

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "t":
            return self.t
        if name == "n":
            return self.n
        if name in self.states:
            return self.states[name]
        if name in self.outputs:
            return self.outputs[name]
        raise KeyError(
            f"trajectory has no {name!r}; states: {', '.join(self.states)}; outputs: {', '.join(self.outputs)}"
        )

    def state_at(self, t: float | np.ndarray) -> np.ndarray:
        """States from the integrator's dense output, shape ``(n_states,)`` or ``(n_states, len(t))``."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((self.model.n_states, tt.size))
        ends = np.array([seg[1] for seg in self._segments])
        for j, tj in enumerate(tt):
            k = min(int(np.searchsorted(ends, tj)), len(self._segments) - 1)
            t0, t1, sol = self._segments[k]
            out[:, j] = sol(np.clip(tj, t0, t1))
        return out[:, 0] if np.ndim(t) == 0 else out

    def value_at(self, name: str, t: float) -> float:
        """A state or output at time ``t`` from dense output."""
        x = self.state_at(float(t))
        if name in self.model.state_names:
            return float(x[self.model.index(name)])
        n = self.control(float(t))
        f = outputs_function(self.model, self.smoothing)
        return float(f(x, n, self.params.vector())[list(OUTPUT_UNITS).index(name)])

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
        }

    def columns(self) -> dict[str, tuple[str, np.ndarray]]:
        """Every column with its unit: ``t``, the states, ``n`` and the outputs."""
        cols = {"t": ("s", self.t)}
        cols.update({k: (STATE_UNITS[k], v) for k, v in self.states.items()})
        cols["n"] = ("-", self.n)
        cols.update({k: (OUTPUT_UNITS[k], v) for k, v in self.outputs.items() if k not in self.states})
        return cols


def _segment_times(control: Control, t0: float, tf: float) -> list[float]:
    """Restart times: the input's breakpoints inside ``(t0, tf)``, dropping any closer than 1e-12·span to the
    previous one (rounding duplicates would give the integrator an empty segment)."""
    gap = 1e-12 * (tf - t0)
    times = [t0]
    for b in sorted(control.breakpoints()):
        if times[-1] + gap < b < tf - gap:
            times.append(b)
    return [*times, tf]


def simulate(
    model: KneeModel,
    params: KneeParameters | None = None,
    control: Control | Callable[[float], float] | None = None,
    t_final: float = 3.0,
    x0: np.ndarray | None = None,
    *,
    t0: float = 0.0,
    method: str = "LSODA",
    rtol: float = 1e-8,
    atol_scale: float = 1e-9,
    max_step: float = np.inf,
    smoothing: Smoothing | None = None,
) -> Trajectory:
    """Integrate ``model`` from ``x0`` (default: at rest hanging) under ``control`` on ``[t0, t_final]``.

    Raises :class:`SimulationFailed` with the integrator's message if it stops early, ``ValueError`` on bad
    input. ``smoothing=None`` integrates the exact model (the default, and what replay uses).
    """
    p = params if params is not None else KneeParameters()
    model.check_parameters(p)
    control = as_control(control)
    if not np.isfinite(t_final) or t_final <= t0:
        raise ValueError(f"t_final must be a finite time > t0 = {t0:g} s, got {t_final:g}")
    x = model.rest_state(p) if x0 is None else np.asarray(x0, dtype=float).copy()
    if x.shape != (model.n_states,) or not np.all(np.isfinite(x)):
        raise ValueError(f"x0 must be {model.n_states} finite values ({', '.join(model.state_names)}), got {x0!r}")
    if method not in ("BDF", "Radau", "LSODA"):
        raise ValueError(f"method must be one of BDF, Radau, LSODA (stiff integrators), got {method!r}")

    f = ode_function(model, smoothing)
    jac = jacobian_function(model, smoothing)
    pv = np.array(p.vector())
    atol = atol_scale * np.array([STATE_SCALE[s] for s in model.state_names])

    dx0 = np.asarray(f(x, as_control(control)(t0), pv)).ravel()
    if not np.all(np.isfinite(dx0)):
        raise SimulationFailed(f"{model.name}: the state derivative at the initial state is not finite: x0 = {x}")

    ts: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    ns: list[np.ndarray] = []
    segments: list[Any] = []
    nfev = njev = nlu = 0
    success, message = True, "reached the final time"
    started = time.perf_counter()
    bounds = _segment_times(control, t0, t_final)
    for k, (ta, tb) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        nfun = control.on_segment(ta, tb)

        def rhs(t: float, y: np.ndarray, nfun: Callable[[float], float] = nfun) -> np.ndarray:
            dy = np.asarray(f(y, nfun(t), pv)).ravel()
            if not np.all(np.isfinite(dy)):
                raise ValueError(f"non-finite state derivative at t = {t:.6g} s (state {y})")
            return dy

        def rjac(t: float, y: np.ndarray, nfun: Callable[[float], float] = nfun) -> np.ndarray:
            return np.asarray(jac(y, nfun(t), pv))

        try:
            res = solve_ivp(
                rhs, (ta, tb), x, method=method, jac=rjac, rtol=rtol, atol=atol, dense_output=True, max_step=max_step
            )
        except (ValueError, ArithmeticError) as exc:  # scipy raises these on inf/NaN states or degenerate spans
            raise SimulationFailed(f"{model.name}: {method} failed on [{ta:.6g}, {tb:.6g}] s: {exc}") from exc
        nfev += res.nfev
        njev += res.njev
        nlu += res.nlu
        if not res.success:
            success, message = False, f"{method} stopped at t = {res.t[-1]:.6g} s: {res.message}"
            break
        first = 0 if k == 0 else 1
        ts.append(res.t[first:])
        ys.append(res.y[:, first:])
        ns.append(np.array([nfun(t) for t in res.t[first:]]))
        segments.append((ta, tb, res.sol))
        x = res.y[:, -1]
    wall = time.perf_counter() - started
    if not success:
        raise SimulationFailed(f"{model.name}: {message}")

    t = np.concatenate(ts)
    y = np.concatenate(ys, axis=1)
    nvals = np.concatenate(ns)
    fo = outputs_function(model, smoothing).map(t.size)
    outs = fo(y, nvals.reshape(1, -1), np.repeat(pv.reshape(-1, 1), t.size, axis=1))
    outputs = {name: np.asarray(v).ravel() for name, v in zip(OUTPUT_UNITS, outs, strict=True)}
    states = {name: y[i] for i, name in enumerate(model.state_names)}
    return Trajectory(
        model=model,
        params=p,
        control=control,
        t=t,
        states=states,
        outputs=outputs,
        n=nvals,
        success=success,
        message=message,
        nfev=nfev,
        njev=njev,
        nlu=nlu,
        n_steps=t.size - 1,
        wall_time_s=wall,
        smoothing=smoothing,
        _segments=segments,
    )
