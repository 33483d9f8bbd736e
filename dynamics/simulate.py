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
* Sustained activation of the models with muscle mass (complete, simplified complete): where the fibre velocity
  comes to rest on the force–velocity cube root (infinite slope), BDF's step size collapses and CVODES gives up
  with CV_TOO_MUCH_WORK (docs/decisions.md#cvodes-sustained-activation). That segment is integrated again by
  CVODES' Adams method at a thousandth of the tolerances, unless the model is stiff there
  (:data:`ADAMS_MAX_STIFFNESS`), and if that fails too by ``fallback`` (default Radau); with ``fallback=None`` the
  first failure raises :class:`SimulationFailed` with CasADi's message (docs/decisions.md#cvodes-adams-retry).
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from .base import Model, jacobian_function, ode_function
from .components import Smoothing
from .controls import AFFINE_CONTROLS, AnyInputs, Inputs, as_inputs
from .integrators import Piece, WorkBudget, cvodes_piece, cvodes_samples, scipy_piece
from .trajectory import LazyOutputs, SimulationFailed, Trajectory

METHODS: tuple[str, ...] = ("cvodes", "LSODA", "BDF", "Radau")
"""Integrators of :func:`simulate`: CasADi's CVODES (compiled BDF) and scipy's three stiff ones."""

DEFAULT_METHOD = "cvodes"
""":func:`simulate`'s default integrator (see docs/decisions.md#cvodes-default)."""

DEFAULT_FALLBACK = "Radau"
"""Where cvodes fails (or cannot take the input), :func:`simulate` integrates the segment with this method: Radau
finished every case we tried, where LSODA stalls on some (see docs/decisions.md#lsoda-stalls)."""


MAX_T_FINAL = 3600.0
"""Longest horizon [s] :func:`simulate` integrates: an hour, 1200 times the thesis' 3 s runs; the cvodes output grid
(1 ms) of one hour is 2^22 samples, about 200 MB for six states."""

MAX_OUTPUT_SAMPLES = 5_000_000
"""Most cvodes output samples of one simulation, over all its input segments (each at least a few hundred: see
:func:`~dynamics.integrators.cvodes_samples`); more would exhaust the memory before the integration starts."""

ADAMS_MAX_STIFFNESS = 1e6
"""[1/s] The Adams retry of a segment CVODES' BDF failed on runs only where the fastest mode at the segment's start
is slower than this (spectral radius of ``∂f/∂x``): Adams is a non-stiff method. The segments it finished start at
up to 2.3e5 1/s; with ``Mm = 1e-9`` the spectral radius is 2.6e11 1/s and every Adams try ran out of
steps, 1.4 s each (docs/decisions.md#cvodes-adams-retry)."""

MAX_EVALUATIONS = 1_000_000
"""Default work budget of one simulation: right-hand-side evaluations of the scipy methods (Radau's 24 thesis runs
took about 11 000 each; an input that makes the model infinitely stiff, e.g. ``Mm = 1e-9, Bm = 0``, would otherwise
run without end). cvodes is bounded by its ``max_num_steps`` per output interval instead."""


def _segment_times(control: Inputs, t0: float, tf: float) -> list[float]:
    """Restart times: the input's breakpoints inside ``(t0, tf)``, dropping any closer than 1e-12·span to the
    previous one (rounding duplicates would give the integrator an empty segment)."""
    gap = 1e-12 * (tf - t0)
    times = [t0]
    for b in sorted(control.breakpoints()):
        if times[-1] + gap < b < tf - gap:
            times.append(b)
    return [*times, tf]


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
    max_evaluations: int = MAX_EVALUATIONS,
    max_seconds: float = math.inf,
) -> Trajectory:
    """Integrate ``model`` from ``x0`` (default: ``model.rest_state``) under ``control`` on ``[t0, t_final]``.

    ``control`` gives the inputs (:data:`~dynamics.controls.AnyInputs`: a control per input name, or one control for a
    one-input model; inputs not given are silent).

    ``method`` is one of :data:`METHODS`. cvodes integrates inputs that are affine between their breakpoints
    (:class:`~dynamics.controls.Passive`, ``Burst``, ``PiecewiseConstant``, ``PiecewiseLinear``). With cvodes,
    ``fallback`` (a scipy method, default Radau) integrates any other input (a callable ``n(t)``) and re-integrates
    any input segment on which CVODES fails, BDF and then Adams (module docstring: sustained activation of the
    models with muscle mass); ``Trajectory.method`` and ``message`` say where. ``fallback=None``: no second try,
    the failure raises.

    ``max_evaluations`` and ``max_seconds`` are the work budget of the scipy methods (right-hand-side evaluations
    over the whole simulation, wall time); spent, the simulation raises :class:`SimulationFailed` naming it. The
    horizon is at most :data:`MAX_T_FINAL` and the cvodes output grid at most :data:`MAX_OUTPUT_SAMPLES` samples.

    Raises :class:`SimulationFailed` with the integrator's message (CVODES': CasADi's, naming CVODES' flag) if it
    stops early, ``ValueError`` on bad input. ``smoothing=None`` integrates the exact model (the default, and what
    replay uses).
    """
    p = params if params is not None else model.parameters_type()
    model.check_parameters(p)
    control = as_inputs(model.input_names, control)
    if not np.isfinite(t_final) or t_final <= t0:
        raise ValueError(f"t_final must be a finite time > t0 = {t0:g} s, got {t_final:g}")
    if t_final - t0 > MAX_T_FINAL:
        raise ValueError(f"the horizon t_final - t0 = {t_final - t0:g} s exceeds MAX_T_FINAL = {MAX_T_FINAL:g} s")
    if isinstance(max_evaluations, bool) or not isinstance(max_evaluations, int) or max_evaluations < 1:
        raise ValueError(f"max_evaluations must be an integer >= 1, got {max_evaluations!r}")
    if not max_seconds > 0:
        raise ValueError(f"max_seconds must be > 0, got {max_seconds!r}")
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

    pieces: list[Piece] = []
    retried: set[str] = set()
    started = time.perf_counter()
    bounds = _segment_times(control, t0, t_final)
    if method == "cvodes":
        samples = sum(cvodes_samples(tb - ta) for ta, tb in zip(bounds[:-1], bounds[1:], strict=True))
        if samples > MAX_OUTPUT_SAMPLES:
            raise ValueError(
                f"cvodes would sample {samples} output times ({len(bounds) - 1} input segments over "
                f"{t_final - t0:g} s), more than MAX_OUTPUT_SAMPLES = {MAX_OUTPUT_SAMPLES}: shorten the horizon or "
                "use fewer input breakpoints"
            )
    budget = WorkBudget(max_evaluations, max_seconds, started)
    for ta, tb in zip(bounds[:-1], bounds[1:], strict=True):
        nfun = control.on_segment(ta, tb)
        if method != "cvodes":
            piece = scipy_piece(model, smoothing, x, pv, nfun, ta, tb, method, rtol, atol, max_step, budget)
        else:
            try:
                piece = cvodes_piece(model, smoothing, x, pv, nfun, ta, tb, rtol, atol_scale, max_step)
            except SimulationFailed as exc:
                if fallback is None:
                    raise
                piece, how, note = _retry(
                    model, smoothing, x, pv, nfun, ta, tb, fallback, rtol, atol_scale, max_step, budget, exc
                )
                notes.append(note)
                retried.add(how)
        pieces.append(piece)
        x = piece.y[:, -1]

    t = np.concatenate([pc.t[(k > 0) :] for k, pc in enumerate(pieces)])
    y = np.concatenate([pc.y[:, (k > 0) :] for k, pc in enumerate(pieces)], axis=1)
    uvals = np.concatenate([pc.u[:, (k > 0) :] for k, pc in enumerate(pieces)], axis=1)
    wall = time.perf_counter() - started
    used = method if method != "cvodes" or not retried else "+".join(("cvodes", *sorted(retried)))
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
        outputs=LazyOutputs(model, smoothing, y, uvals, pv),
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


def _retry(
    model: Model,
    smoothing: Smoothing | None,
    x: np.ndarray,
    pv: np.ndarray,
    nfun: Any,
    ta: float,
    tb: float,
    fallback: str,
    rtol: float,
    atol_scale: float,
    max_step: float,
    budget: WorkBudget,
    failure: SimulationFailed,
) -> tuple[Piece, str, str]:
    """A segment CVODES' BDF failed on: CVODES' Adams method at a thousandth of the tolerances, then ``fallback``
    (docs/decisions.md#cvodes-adams-retry); the piece, which finished it (``"Adams"`` or ``fallback``) and the
    note saying so."""
    where = f"[{ta:.6g}, {tb:.6g}] s"
    causes = [str(failure)]
    rho = stiffness(model, smoothing, x, nfun(ta), pv)
    if rho <= ADAMS_MAX_STIFFNESS:
        try:
            piece = cvodes_piece(model, smoothing, x, pv, nfun, ta, tb, rtol, atol_scale, max_step, adams=True)
            return piece, "Adams", f"{where} with cvodes' Adams method after {failure}"
        except SimulationFailed as adams:
            causes.append(str(adams))
    else:
        causes.append(f"too stiff for Adams: spectral radius {rho:.3g} 1/s > ADAMS_MAX_STIFFNESS")
    atol = atol_scale * model.state_scale
    try:
        piece = scipy_piece(model, smoothing, x, pv, nfun, ta, tb, fallback, rtol, atol, max_step, budget)
    except SimulationFailed as again:
        raise SimulationFailed(f"{again}; before that, " + "; before that, ".join(reversed(causes))) from failure
    return piece, fallback, f"{where} with {fallback} after " + "; then ".join(causes)


def stiffness(model: Model, smoothing: Smoothing | None, x: np.ndarray, u: np.ndarray, pv: np.ndarray) -> float:
    """The spectral radius [1/s] of ``∂f/∂x`` at ``(x, u)``: how fast the fastest mode of the model is there."""
    jac = np.asarray(jacobian_function(model, smoothing)(x, u, pv), dtype=float)
    return float(np.max(np.abs(np.linalg.eigvals(jac)))) if np.all(np.isfinite(jac)) else math.inf
