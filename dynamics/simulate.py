"""Forward simulation of a knee model under a neural input, with an adaptive stiff integrator.

``simulate(model, params, control, t_final, x0)`` integrates the model's :func:`~dynamics.base.ode_function`,
restarting at each breakpoint of the input, and returns a :class:`Trajectory` shaped like ``OdeResult``: ``t``,
states and outputs by name, ``success``, ``message``, step and evaluation counts, and dense output for any time.

Integrators (``method``):

* ``"cvodes"``, the default: SUNDIALS' CVODES (variable-order BDF, compiled) through ``casadi.integrator``, with
  CasADi's exact Jacobian. :func:`cvodes_integrator` builds one integrator per model, smoothing, tolerances and
  grid size and caches it: it integrates one input segment in normalised time ``τ ∈ [0, 1]`` with the
  segment's length and the input's values at its ends as parameters, so every input that is affine between its
  breakpoints (``Passive``, ``Burst``, ``PiecewiseConstant``, ``PiecewiseLinear``) reuses it across segments and
  runs. Samples: an output grid at most :data:`CVODES_OUTPUT_STEP` (1 ms) apart, power-of-two intervals per
  segment (at least 16, so short segments are sampled densely) and a geometric head after each restart for the
  fast transient of an input jump. Dense output: a cubic Hermite spline through the samples with the slopes
  ``f(x, n, p)``, built (like the outputs) on first use. CVODES runs at a tenth of the nominal tolerances
  (:data:`CVODES_TOLERANCE_FACTOR`). The default because it is many times faster than LSODA on the thesis runs at
  the same table quantities and finishes the runs LSODA stalls on (see docs/decisions.md#cvodes-default).
* ``"LSODA"``, ``"BDF"``, ``"Radau"``: scipy's ``solve_ivp`` with the CasADi Jacobian and the methods' own
  dense output. LSODA switches between Adams and BDF by its own stiffness detection.

What cvodes does not do as well:

* Between samples the Hermite spline is less accurate than LSODA's and Radau's own interpolants at a kink of the
  solution (a state-dependent switch) and just after an input jump; the samples themselves are as accurate as the
  integration (see docs/decisions.md#cvodes-dense-output).
* Sustained activation of the models with muscle mass (complete, simplified complete): at full extension the
  fibre velocity comes to rest where the force–velocity cube root's slope is infinite, the step size collapses and
  CVODES gives up with CV_TOO_MUCH_WORK. ``fallback`` (default Radau) then re-integrates that segment; with
  ``fallback=None`` the failure raises :class:`SimulationFailed` with CasADi's message (see
  docs/decisions.md#cvodes-sustained-activation).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline
from scipy.optimize import minimize_scalar

from .base import Model, jacobian_function, ode_function, outputs_function
from .components import Smoothing
from .controls import AFFINE_CONTROLS, AnyInputs, Inputs, as_inputs

METHODS: tuple[str, ...] = ("cvodes", "LSODA", "BDF", "Radau")
"""Integrators of :func:`simulate`: CasADi's CVODES (compiled BDF) and scipy's three stiff ones."""

DEFAULT_METHOD = "cvodes"
""":func:`simulate`'s default integrator (see docs/decisions.md#cvodes-default)."""

DEFAULT_FALLBACK = "Radau"
"""Where cvodes fails (or cannot take the input), :func:`simulate` integrates the segment with this method: Radau
finished every case we tried, where LSODA stalls on some (see docs/decisions.md#lsoda-stalls)."""

CVODES_OUTPUT_STEP = 1e-3
"""Largest spacing [s] of the cvodes output grid; a segment gets ``2^k >= span/step`` equal intervals."""

CVODES_MIN_INTERVALS = 16
"""Fewest output intervals per segment, so short segments are sampled more densely."""

CVODES_HEAD_GROWTH = 0.05
"""Relative growth of the cvodes output spacing at the start of a segment: the fast transient after an input jump
(time constants down to 0.13 ms) is sampled at ``t_k+1 − t_k = 0.05·(t_k − ta)`` from ``1e-3·step`` on until
the spacing reaches the uniform one (about 200 extra samples per segment)."""

CVODES_TOLERANCE_FACTOR = 0.1
"""cvodes integrates at ``rtol·0.1`` and ``atol_scale·0.1``: at the same nominal tolerance CVODES' global error
across the tendon-stiffness switch at ``Ft = 0`` was far above LSODA's (see
docs/decisions.md#cvodes-tolerance-factor)."""

CVODES_MAX_NUM_STEPS = 100_000
"""CVODES' ``max_num_steps``: most internal steps between two output times before it gives up (CV_TOO_MUCH_WORK);
large enough for a chattering run (see docs/decisions.md#cvodes-max-num-steps)."""

_CVODES_FLAGS = {
    "CV_TOO_MUCH_WORK": "max_num_steps internal steps without reaching the next output time",
    "CV_TOO_MUCH_ACC": "the requested accuracy is below what double precision can deliver",
    "CV_ERR_FAILURE": "the local error test failed repeatedly or at the smallest step",
    "CV_CONV_FAILURE": "the Newton iteration failed repeatedly or at the smallest step (NaN or infinite slope?)",
    "CV_LSETUP_FAIL": "the linear solver's setup (Jacobian factorisation) failed",
    "CV_LSOLVE_FAIL": "the linear solve failed",
    "CV_RHSFUNC_FAIL": "the right-hand side failed unrecoverably",
    "CV_REPTD_RHSFUNC_ERR": "the right-hand side was not finite repeatedly (NaN/inf)",
}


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
    """The integrator that produced the trajectory: a name of :data:`METHODS`, or ``"cvodes+Radau"`` when
    :func:`simulate` re-integrated some segments with its ``fallback`` (``message`` says which)."""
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
        }

    def columns(self) -> dict[str, tuple[str, np.ndarray]]:
        """Every column with its unit: ``t``, the states, the inputs and the outputs."""
        unit = self.model.unit
        cols = {"t": ("s", self.t)}
        cols.update({k: (unit(k), v) for k, v in self.states.items()})
        cols.update({k: (unit(k), v) for k, v in self.inputs.items()})
        cols.update({k: (unit(k), v) for k, v in self.outputs.items() if k not in self.states})
        return cols


def _segment_times(control: Inputs, t0: float, tf: float) -> list[float]:
    """Restart times: the input's breakpoints inside ``(t0, tf)``, dropping any closer than 1e-12·span to the
    previous one (rounding duplicates would give the integrator an empty segment)."""
    gap = 1e-12 * (tf - t0)
    times = [t0]
    for b in sorted(control.breakpoints()):
        if times[-1] + gap < b < tf - gap:
            times.append(b)
    return [*times, tf]


@functools.cache
def _outputs_matrix(model: Model, smoothing: Smoothing | None) -> ca.Function:
    """:func:`~dynamics.base.outputs_function` with the outputs stacked in one column (one conversion to numpy)."""
    f = outputs_function(model, smoothing)
    x, n, p = (ca.SX.sym(f.name_in(i), f.size_in(i)) for i in range(3))
    return ca.Function(f"{f.name()}_stacked", [x, n, p], [ca.vertcat(*f(x, n, p))])


class _LazyOutputs(Mapping[str, np.ndarray]):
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


class _HermiteSegment:
    """Dense output of a cvodes segment: ``scipy.interpolate.CubicHermiteSpline`` through the samples with the
    slopes ``f(x, n, p)`` there, built on the first call (``sol(t)`` -> states, like scipy's ``OdeSolution``)."""

    def __init__(
        self, model: Model, smoothing: Smoothing | None, t: np.ndarray, y: np.ndarray, u: np.ndarray, p: np.ndarray
    ):
        self._args = (model, smoothing, t, y, u, p)
        self._spline: CubicHermiteSpline | None = None

    @property
    def spline(self) -> CubicHermiteSpline:
        if self._spline is None:
            model, smoothing, t, y, u, p = self._args
            dy = np.asarray(ode_function(model, smoothing)(y, u, p))
            self._spline = CubicHermiteSpline(t, y, dy, axis=1)
        return self._spline

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        return self.spline(t)


@dataclass(frozen=True)
class _Piece:
    """One input segment's integration: samples (both ends included), dense output and counters."""

    t: np.ndarray
    y: np.ndarray
    u: np.ndarray
    sol: Callable[[float], np.ndarray]
    counts: dict[str, int]


@functools.cache
def _normalised_grid(intervals: int) -> np.ndarray:
    """Output times in ``τ ∈ [0, 1]``: ``intervals`` equal intervals, the first ones replaced by a geometric
    head (spacing ``CVODES_HEAD_GROWTH·τ`` from ``τ = 1e-3/intervals``) that resolves the transient after a jump."""
    d = 1.0 / intervals
    head = [0.0]
    s = 1e-3 * d
    while s < min(d / CVODES_HEAD_GROWTH, 1.0):
        head.append(s)
        s *= 1.0 + CVODES_HEAD_GROWTH
    uniform = np.arange(1, intervals + 1) * d
    grid = np.concatenate((head, uniform[uniform > head[-1] + 0.5 * d]))
    grid[-1] = 1.0
    return grid


def _grid_intervals(span: float) -> int:
    """Output intervals of a cvodes segment: the power of two ``>= span/CVODES_OUTPUT_STEP``, at least
    :data:`CVODES_MIN_INTERVALS` (powers of two, so that few integrators are built and each is reused)."""
    need = max(CVODES_MIN_INTERVALS, math.ceil(span / CVODES_OUTPUT_STEP - 1e-9))
    return 1 << (need - 1).bit_length()


@functools.lru_cache(maxsize=256)
def cvodes_integrator(
    model: Model,
    smoothing: Smoothing | None,
    rtol: float,
    atol_scale: float,
    intervals: int,
    max_step: float = 0.0,
    max_num_steps: int = CVODES_MAX_NUM_STEPS,
    options: tuple[tuple[str, Any], ...] = (),
) -> ca.Function:
    """CasADi's CVODES on one input segment in normalised time, built once and reused across segments and runs.

    Time ``τ = (t − ta)/T ∈ [0, 1]`` with the segment length ``T`` a parameter, the input affine in ``τ``
    (``u = u_a + (u_b − u_a)·τ``; constant when ``n_a = n_b``), the state scaled by ``model.state_scale``
    (``z = x/scale``, so CVODES' scalar ``abstol = atol_scale`` is the scipy methods' ``atol_scale·scale``):
    ``dz/dτ = T·f(scale·z, n, p)/scale``, parameters ``[n_a, n_b, T, p]``. The output grid is
    :func:`_normalised_grid` (``intervals`` equal intervals from 0 to 1 with a denser head); ``max_step`` (0: none)
    is in ``τ``. The Jacobian is CasADi's, exact. ``rtol`` and ``atol_scale`` are CVODES' own (see
    :data:`CVODES_TOLERANCE_FACTOR` for what :func:`simulate` passes).
    """
    f = ode_function(model, smoothing)
    scale = model.state_scale
    z = ca.SX.sym("z", model.n_states)
    tau, span = ca.SX.sym("tau"), ca.SX.sym("T")
    na, nb = ca.SX.sym("u_a", model.n_inputs), ca.SX.sym("u_b", model.n_inputs)
    p = ca.SX.sym("p", f.size1_in(2))
    ode = span * f(scale * z, na + (nb - na) * tau, p) / scale
    opts: dict[str, Any] = {
        "abstol": atol_scale,
        "reltol": rtol,
        "max_num_steps": max_num_steps,
        "show_eval_warnings": False,  # NaN trial states are rejected steps; a failure raises with CVODES' flag
        "disable_internal_warnings": True,
    }
    if max_step > 0.0:
        opts["max_step_size"] = max_step
    opts.update(options)
    dae = {"x": z, "t": tau, "p": ca.vertcat(na, nb, span, p), "ode": ode}
    name = f"{f.name()}_cvodes_{intervals}"
    return ca.integrator(name, "cvodes", dae, 0.0, _normalised_grid(intervals), opts)


def _cvodes_message(exc: RuntimeError) -> str:
    """CasADi's message (its last line, which names CVODES' flag), with what the flag means."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    text = lines[-1] if lines else repr(exc)
    for flag, meaning in _CVODES_FLAGS.items():
        if f'"{flag}"' in text:
            return f"{text} ({meaning})"
    return text


def _cvodes_piece(
    model: Model,
    smoothing: Smoothing | None,
    x: np.ndarray,
    pv: np.ndarray,
    nfun: Callable[[float], np.ndarray],
    ta: float,
    tb: float,
    rtol: float,
    atol_scale: float,
    max_step: float,
) -> _Piece:
    span = tb - ta
    intervals = _grid_intervals(span)
    step = max_step / span if np.isfinite(max_step) else 0.0
    tol = CVODES_TOLERANCE_FACTOR
    integ = cvodes_integrator(model, smoothing, tol * rtol, tol * atol_scale, intervals, step, CVODES_MAX_NUM_STEPS)
    scale = model.state_scale
    na, nb = np.asarray(nfun(ta), dtype=float), np.asarray(nfun(tb), dtype=float)
    try:
        res = integ(x0=x / scale, p=np.concatenate((na, nb, [span], pv)))
    except RuntimeError as exc:
        where = f"[{ta:.6g}, {tb:.6g}] s"
        raise SimulationFailed(f"{model.name}: cvodes failed on {where}: {_cvodes_message(exc)}") from exc
    y = np.asarray(res["xf"]) * scale[:, None]
    if not np.all(np.isfinite(y)):
        raise SimulationFailed(f"{model.name}: cvodes returned non-finite states on [{ta:.6g}, {tb:.6g}] s")
    st = integ.stats()
    tau = _normalised_grid(intervals)
    t = ta + span * tau
    t[-1] = tb
    u = na[:, None] + (nb - na)[:, None] * tau[None, :]
    counts = {
        "nfev": int(st.get("nfevals", 0)),
        "njev": int(st.get("n_call_jacF", 0)),
        "nlu": int(st.get("nlinsetups", 0)),
        "n_steps": int(st.get("nsteps", 0)),
        "netfails": int(st.get("netfails", 0)),
        "nniters": int(st.get("nniters", 0)),
        "nncfails": int(st.get("nncfails", 0)),
    }
    return _Piece(t, y, u, _HermiteSegment(model, smoothing, t, y, u, pv), counts)


def _scipy_piece(
    model: Model,
    smoothing: Smoothing | None,
    x: np.ndarray,
    pv: np.ndarray,
    nfun: Callable[[float], np.ndarray],
    ta: float,
    tb: float,
    method: str,
    rtol: float,
    atol: np.ndarray,
    max_step: float,
) -> _Piece:
    f = ode_function(model, smoothing)
    jac = jacobian_function(model, smoothing)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        dy = np.asarray(f(y, nfun(t), pv)).ravel()
        if not np.all(np.isfinite(dy)):
            raise ValueError(f"non-finite state derivative at t = {t:.6g} s (state {y})")
        return dy

    def rjac(t: float, y: np.ndarray) -> np.ndarray:
        return np.asarray(jac(y, nfun(t), pv))

    try:
        res = solve_ivp(
            rhs, (ta, tb), x, method=method, jac=rjac, rtol=rtol, atol=atol, dense_output=True, max_step=max_step
        )
    except (ValueError, ArithmeticError) as exc:  # scipy raises these on inf/NaN states or degenerate spans
        raise SimulationFailed(f"{model.name}: {method} failed on [{ta:.6g}, {tb:.6g}] s: {exc}") from exc
    if not res.success:
        raise SimulationFailed(f"{model.name}: {method} stopped at t = {res.t[-1]:.6g} s: {res.message}")
    counts = {"nfev": res.nfev, "njev": res.njev, "nlu": res.nlu, "n_steps": res.t.size - 1}
    return _Piece(res.t, res.y, np.array([nfun(t) for t in res.t]).T, res.sol, counts)


def simulate(
    model: Model,
    params: Any = None,
    control: AnyInputs = None,
    t_final: float = 3.0,
    x0: np.ndarray | None = None,
    *,
    t0: float = 0.0,
    method: str = DEFAULT_METHOD,
    rtol: float = 1e-8,
    atol_scale: float = 1e-9,
    max_step: float = np.inf,
    smoothing: Smoothing | None = None,
    fallback: str | None = DEFAULT_FALLBACK,
) -> Trajectory:
    """Integrate ``model`` from ``x0`` (default: ``model.rest_state``) under ``control`` on ``[t0, t_final]``.

    ``control`` gives the inputs (:data:`~dynamics.controls.AnyInputs`: a control per input name, or one control for a
    one-input model; inputs not given are silent).

    ``method`` is one of :data:`METHODS`. cvodes integrates inputs that are affine between their breakpoints
    (:class:`~dynamics.controls.Passive`, ``Burst``, ``PiecewiseConstant``, ``PiecewiseLinear``). With cvodes,
    ``fallback`` (a scipy method, default Radau) integrates any other input (a callable ``n(t)``) and re-integrates
    any input segment on which CVODES fails (module docstring: sustained activation of the models with muscle
    mass); ``Trajectory.method`` and ``message`` say where. ``fallback=None``: no second try, the failure raises.

    Raises :class:`SimulationFailed` with the integrator's message (CVODES': CasADi's, naming CVODES' flag) if it
    stops early, ``ValueError`` on bad input. ``smoothing=None`` integrates the exact model (the default, and what
    replay uses).
    """
    p = params if params is not None else model.parameters_type()
    model.check_parameters(p)
    control = as_inputs(model.input_names, control)
    if not np.isfinite(t_final) or t_final <= t0:
        raise ValueError(f"t_final must be a finite time > t0 = {t0:g} s, got {t_final:g}")
    x = model.rest_state(p) if x0 is None else np.asarray(x0, dtype=float).copy()
    if x.shape != (model.n_states,) or not np.all(np.isfinite(x)):
        raise ValueError(f"x0 must be {model.n_states} finite values ({', '.join(model.state_names)}), got {x0!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of BDF, Radau, LSODA (scipy) or cvodes (CasADi), got {method!r}")
    if fallback is not None and fallback not in METHODS[1:]:
        raise ValueError(f"fallback must be None or one of {', '.join(METHODS[1:])}, got {fallback!r}")
    notes: list[str] = []
    if method == "cvodes" and not control.affine():
        if fallback is None:
            kinds = ", ".join(c.__name__ for c in AFFINE_CONTROLS)
            raise ValueError(
                f"cvodes integrates only inputs affine between breakpoints ({kinds}), not {control!r}; "
                "pass fallback= or another method"
            )
        method = fallback
        notes.append(f"{fallback}: cvodes integrates only inputs affine between breakpoints")

    f = ode_function(model, smoothing)
    pv = np.array(p.vector())
    atol = atol_scale * model.state_scale

    dx0 = np.asarray(f(x, control(t0), pv)).ravel()
    if not np.all(np.isfinite(dx0)):
        raise SimulationFailed(f"{model.name}: the state derivative at the initial state is not finite: x0 = {x}")

    pieces: list[_Piece] = []
    started = time.perf_counter()
    bounds = _segment_times(control, t0, t_final)
    for ta, tb in zip(bounds[:-1], bounds[1:], strict=True):
        nfun = control.on_segment(ta, tb)
        if method != "cvodes":
            piece = _scipy_piece(model, smoothing, x, pv, nfun, ta, tb, method, rtol, atol, max_step)
        else:
            try:
                piece = _cvodes_piece(model, smoothing, x, pv, nfun, ta, tb, rtol, atol_scale, max_step)
            except SimulationFailed as exc:
                if fallback is None:
                    raise
                try:
                    piece = _scipy_piece(model, smoothing, x, pv, nfun, ta, tb, fallback, rtol, atol, max_step)
                except SimulationFailed as again:
                    raise SimulationFailed(f"{again}; before that, {exc}") from exc
                notes.append(f"[{ta:.6g}, {tb:.6g}] s with {fallback} after {exc}")
        pieces.append(piece)
        x = piece.y[:, -1]

    t = np.concatenate([pc.t[(k > 0) :] for k, pc in enumerate(pieces)])
    y = np.concatenate([pc.y[:, (k > 0) :] for k, pc in enumerate(pieces)], axis=1)
    uvals = np.concatenate([pc.u[:, (k > 0) :] for k, pc in enumerate(pieces)], axis=1)
    wall = time.perf_counter() - started
    used = method if method != "cvodes" or not notes else f"cvodes+{fallback}"
    message = "reached the final time" + (f" ({'; '.join(notes)})" if notes else "")
    states = {name: y[i] for i, name in enumerate(model.state_names)}
    stats: dict[str, int] = {}
    for pc in pieces:
        for key, value in pc.counts.items():
            stats[key] = stats.get(key, 0) + int(value)
    return Trajectory(
        model=model,
        params=p,
        control=control,
        t=t,
        states=states,
        outputs=_LazyOutputs(model, smoothing, y, uvals, pv),
        u=uvals,
        success=True,
        message=message,
        nfev=stats["nfev"],
        njev=stats["njev"],
        nlu=stats["nlu"],
        n_steps=stats["n_steps"],
        wall_time_s=wall,
        smoothing=smoothing,
        method=used,
        stats=stats,
        _segments=[(ta, tb, pc.sol) for ta, tb, pc in zip(bounds[:-1], bounds[1:], pieces, strict=True)],
    )
