"""The integrator back ends of :func:`~dynamics.simulate.simulate`: CasADi's CVODES on one input segment in
normalised time (built once per model, smoothing, tolerances and grid size, and reused) and scipy's ``solve_ivp``
methods; each integrates one segment between input breakpoints into a :class:`Piece`."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicHermiteSpline

from .base import Model, jacobian_function, ode_function
from .components import Smoothing
from .trajectory import SimulationFailed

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

CVODES_ADAMS_TOLERANCE_FACTOR = 1e-3
"""A segment on which CVODES' BDF fails is integrated again by CVODES' Adams method at ``rtol·1e-3`` and
``atol_scale·1e-3`` before :func:`~dynamics.simulate.simulate`'s scipy fallback: where the fibre velocity comes to
rest on the force–velocity cube root (infinite slope) BDF collapses; Adams at the tighter tolerance finishes in
about a fiftieth of Radau's time, as accurately (docs/decisions.md#cvodes-adams-retry)."""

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


class HermiteSegment:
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
class Piece:
    """One input segment's integration: samples (both ends included), dense output and counters."""

    t: np.ndarray
    y: np.ndarray
    u: np.ndarray
    sol: Callable[[float], np.ndarray]
    counts: dict[str, int]


@dataclass
class WorkBudget:
    """The work a simulation may spend in the scipy methods: right-hand-side evaluations (``max_evaluations``,
    over all segments) and wall time (``max_seconds`` from ``started``, a ``time.perf_counter()``)."""

    max_evaluations: int
    max_seconds: float
    started: float
    evaluations: int = 0

    def spend(self, t: float) -> None:
        """Count one evaluation (at time ``t``); raise :class:`WorkBudgetSpent` when the budget is used up."""
        self.evaluations += 1
        if self.evaluations > self.max_evaluations:
            raise WorkBudgetSpent(
                f"work budget spent: {self.max_evaluations} right-hand-side evaluations "
                f"(max_evaluations, --max-evaluations) without reaching the final time, at t = {t:.6g} s"
            )
        if self.evaluations % 1000 == 0 and time.perf_counter() - self.started > self.max_seconds:
            raise WorkBudgetSpent(
                f"work budget spent: {self.max_seconds:g} s of wall time (max_seconds), at t = {t:.6g} s"
            )


class WorkBudgetSpent(Exception):
    """Raised inside the right-hand side when the :class:`WorkBudget` is used up (caught by :func:`scipy_piece`)."""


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


def cvodes_samples(span: float) -> int:
    """Output samples of a cvodes segment of length ``span`` [s]: its grid's size, or for grids beyond 2^16
    intervals (which are not built here) an upper bound, the intervals plus the geometric head."""
    intervals = _grid_intervals(span)
    if intervals <= 1 << 16:
        return int(_normalised_grid(intervals).size)
    d = 1.0 / intervals
    growth = math.log(min(d / CVODES_HEAD_GROWTH, 1.0) / (1e-3 * d)) / math.log1p(CVODES_HEAD_GROWTH)
    return intervals + 2 + math.ceil(growth)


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


def cvodes_piece(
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
    adams: bool = False,
) -> Piece:
    """One input segment ``[ta, tb]`` by CVODES: its BDF method at :data:`CVODES_TOLERANCE_FACTOR` of the nominal
    tolerances, or with ``adams`` its Adams method at :data:`CVODES_ADAMS_TOLERANCE_FACTOR` of them (the retry of a
    segment BDF fails on). Raises :class:`SimulationFailed` with CVODES' flag. Remembered: the same piece asked
    for again (:data:`PIECE_MEMORY`) is the same object, its arrays read-only."""
    na, nb = np.asarray(nfun(ta), dtype=float), np.asarray(nfun(tb), dtype=float)
    arrays = (np.asarray(x, dtype=float), np.asarray(pv, dtype=float), na, nb)
    keys = tuple(a.tobytes() for a in arrays)
    return _remembered_piece(model, smoothing, *keys, float(ta), float(tb), rtol, atol_scale, max_step, adams)


PIECE_MEMORY = 64
"""How many CVODES pieces :func:`cvodes_piece` remembers. A piece is a pure function of its start state, inputs,
span and tolerances, so a simulation that shares a prefix with a recent one (the shooting's finite differences in
a later switch time or in ``T``) takes those pieces from memory, bit for bit (docs/decisions.md#piece-memory).
64 find every reuse 256 do on the complete peak's shot (16 miss a quarter), and bound what a long run keeps."""


@functools.lru_cache(maxsize=PIECE_MEMORY)
def _remembered_piece(
    model: Model,
    smoothing: Smoothing | None,
    x_bytes: bytes,
    pv_bytes: bytes,
    na_bytes: bytes,
    nb_bytes: bytes,
    ta: float,
    tb: float,
    rtol: float,
    atol_scale: float,
    max_step: float,
    adams: bool,
) -> Piece:
    """CVODES on ``[ta, tb]`` from the state ``x`` with the input affine from ``na`` to ``nb`` (:func:`cvodes_piece`),
    each array given as its bytes (hashable, exact); the piece's arrays read-only, since every simulation that asks
    for the same piece shares it."""
    x, pv, na, nb = (np.frombuffer(b, dtype=float) for b in (x_bytes, pv_bytes, na_bytes, nb_bytes))
    span = tb - ta
    intervals = _grid_intervals(span)
    step = max_step / span if np.isfinite(max_step) else 0.0
    tol = CVODES_ADAMS_TOLERANCE_FACTOR if adams else CVODES_TOLERANCE_FACTOR
    options = (("linear_multistep_method", "adams"),) if adams else ()
    integ = cvodes_integrator(
        model, smoothing, tol * rtol, tol * atol_scale, intervals, step, CVODES_MAX_NUM_STEPS, options
    )
    scale = model.state_scale
    try:
        res = integ(x0=x / scale, p=np.concatenate((na, nb, [span], pv)))
    except RuntimeError as exc:
        where = f"[{ta:.6g}, {tb:.6g}] s"
        how = "cvodes (Adams)" if adams else "cvodes"
        raise SimulationFailed(f"{model.name}: {how} failed on {where}: {_cvodes_message(exc)}") from exc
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
    for array in (t, y, u):
        array.setflags(write=False)
    return Piece(t, y, u, HermiteSegment(model, smoothing, t, y, u, pv), counts)


def scipy_piece(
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
    budget: WorkBudget | None = None,
) -> Piece:
    f = ode_function(model, smoothing)
    jac = jacobian_function(model, smoothing)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        if budget is not None:
            budget.spend(t)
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
    except WorkBudgetSpent as exc:
        raise SimulationFailed(f"{model.name}: {method} on [{ta:.6g}, {tb:.6g}] s: {exc}") from None
    except (ValueError, ArithmeticError) as exc:  # scipy raises these on inf/NaN states or degenerate spans
        raise SimulationFailed(f"{model.name}: {method} failed on [{ta:.6g}, {tb:.6g}] s: {exc}") from exc
    if not res.success:
        raise SimulationFailed(f"{model.name}: {method} stopped at t = {res.t[-1]:.6g} s: {res.message}")
    counts = {"nfev": res.nfev, "njev": res.njev, "nlu": res.nlu, "n_steps": res.t.size - 1}
    return Piece(res.t, res.y, np.array([nfun(t) for t in res.t]).T, res.sol, counts)
