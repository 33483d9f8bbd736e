"""Direct collocation: coefficients and the transcription of an :class:`~ocp.problem.OcpProblem` into an NLP.

Time is normalised, ``t = T·τ`` with ``τ ∈ [0, 1]`` split into ``N`` intervals of lengths ``h_k = T·φ_k``
(equal, ``φ_k = 1/N``, unless the options grade the mesh). On interval ``k`` the neural input is one constant ``n_k ∈ [0, 1]`` and the
state is a polynomial through the scheme's points:

* ``lgr``: Legendre–Gauss–Radau of degree ``d`` (points ``0, τ₁ … τ_d = 1``), collocation at ``τ₁ … τ_d``
  (Radau IIA, order ``2d − 1``);
* ``hermite-simpson``: separated form, points ``0, ½, 1``, midpoint state a variable, order 4;
* ``trapezoidal``: points ``0, 1``, order 2.

The end point of one interval is the start point of the next (one shared variable), so continuity needs no
constraint. A free final time is posed sparsely: each interval carries its own copy ``T_k`` of the final time
with the linking constraints ``T_k = T_{k−1}``, ``h_k = φ_k·T_k`` and ``T = Σ h_k``, instead of one ``T`` that couples every defect (a dense column
in the Jacobian and a dense row and column in the Hessian, which made MUMPS' factorisation blow up at N = 200). The model's dynamics come only from :func:`dynamics.ode_function` (its smoothed form), the path
outputs only from :func:`dynamics.outputs_function`. Variables are scaled by each state's typical magnitude
and the defects by the same scales; they are laid out interval by interval (``n_k``, then the states of the
interval's points) so that the KKT matrix is banded apart from the ``T`` column.

Every state, at every point of every interval, carries the bounds ``φ ≥ 0``, (where ``a`` is a state)
``0 ≤ a ≤ 1`` and the model's own sign conditions (the reduced model's ``Ft ≥ 0``); ``lm``, where it is a state, is kept where the force–length curve is positive
(``|lm/lmopt − 1| < 0.95·w``), the region where the model is meaningful.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from dynamics import OUTPUT_UNITS, ode_function, outputs_function
from dynamics.simulate import STATE_SCALE

from .options import CollocationOptions
from .problem import FreeTime, MaximizeFinalOutput, MaximizeIntegral, MinimizeFinalTime, OcpProblem

OUTPUT_SCALE = {"N": 1000.0, "m": 0.1, "m/s": 0.5, "N*m": 10.0, "N/m": 1e5, "-": 1.0, "rad/s^2": 100.0}


@dataclass(frozen=True)
class Scheme:
    """Points of one interval in normalised time, and how to build its defects and quadrature."""

    name: str
    tau: np.ndarray
    """Points in [0, 1]; the first is the interval's start, the last its end."""
    quadrature: np.ndarray
    """Weights of ``∫₀¹ g dτ ≈ Σ w_j g(τ_j)`` over all points."""
    derivative: np.ndarray | None = None
    """LGR only: ``C[r, j] = dℓ_r/dτ(τ_j)`` for the Lagrange basis ``ℓ_r``."""

    @property
    def m(self) -> int:
        """Number of new points per interval (all but the shared start)."""
        return self.tau.size - 1


def lagrange_basis(tau: np.ndarray) -> list[np.poly1d]:
    """The Lagrange polynomials through the points ``tau``."""
    basis = []
    for r in range(tau.size):
        poly = np.poly1d([1.0])
        for s in range(tau.size):
            if s != r:
                poly *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
        basis.append(poly)
    return basis


def make_scheme(options: CollocationOptions) -> Scheme:
    if options.scheme == "lgr":
        tau = np.array([0.0, *ca.collocation_points(options.degree, "radau")])
        basis = lagrange_basis(tau)
        deriv = np.array([[basis[r].deriv()(tau[j]) for j in range(tau.size)] for r in range(tau.size)])
        quad = np.array([basis[r].integ()(1.0) for r in range(tau.size)])
        return Scheme("lgr", tau, quad, deriv)
    if options.scheme == "hermite-simpson":
        return Scheme("hermite-simpson", np.array([0.0, 0.5, 1.0]), np.array([1.0, 4.0, 1.0]) / 6.0)
    return Scheme("trapezoidal", np.array([0.0, 1.0]), np.array([0.5, 0.5]))


@dataclass(frozen=True, eq=False)
class Transcription:
    """The NLP of one problem and the maps from its flat variable vector back to named arrays."""

    problem: OcpProblem
    options: CollocationOptions
    scheme: Scheme
    nlp: dict[str, Any]
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    state_index: np.ndarray
    """``(n_states, N·m + 1)`` indices into the variable vector, point by point."""
    control_index: np.ndarray
    """``(N,)`` indices of ``n_k``."""
    step_index: np.ndarray | None
    """``(N,)`` indices of the interval steps ``h_k`` (free final time), or ``None``."""
    state_scale: np.ndarray
    time_scale: float
    g_blocks: dict[str, slice]
    objective_scale: float

    @property
    def n_intervals(self) -> int:
        return self.options.n_intervals

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """``(states (n_states, N·m + 1), controls (N,), T)`` in physical units."""
        w = np.asarray(w, dtype=float).ravel()
        X = w[self.state_index] * self.state_scale[:, None]
        U = w[self.control_index]
        T = self.time_of(w)
        return X, U, T

    def time_of(self, w: np.ndarray) -> float:
        if self.step_index is None:
            return float(self.problem.final_time)
        return float(np.dot(w[self.step_index], self.options.mesh_fractions())) * self.time_scale

    def pack(self, X: np.ndarray, U: np.ndarray, T: float) -> np.ndarray:
        """The flat, scaled variable vector of physical-unit arrays (for initial guesses)."""
        w = np.zeros(self.lbx.size)
        w[self.state_index] = np.asarray(X) / self.state_scale[:, None]
        w[self.control_index] = U
        if self.step_index is not None:
            w[self.step_index] = T / self.time_scale
        return np.clip(w, self.lbx, self.ubx)

    def point_times(self, T: float) -> np.ndarray:
        """Times of all state points, ``(N·m + 1,)``."""
        return point_times(self.options.mesh_fractions(), self.scheme.tau, T)


def point_times(fractions: np.ndarray, tau: np.ndarray, T: float) -> np.ndarray:
    """Times of all collocation points of a mesh with interval ``fractions`` of ``T``."""
    nodes = np.concatenate([[0.0], np.cumsum(fractions)])
    nodes[-1] = 1.0
    inner = nodes[:-1, None] + fractions[:, None] * tau[None, 1:]
    return T * np.concatenate([[0.0], inner.ravel()])


def _state_bounds(problem: OcpProblem) -> tuple[np.ndarray, np.ndarray]:
    model, p = problem.model, problem.params
    lo = np.full(model.n_states, -np.inf)
    hi = np.full(model.n_states, np.inf)
    lo[model.index("phi")] = 0.0
    for name in model.nonnegative:
        lo[model.index(name)] = 0.0
    if "a" in model.state_names:
        lo[model.index("a")], hi[model.index("a")] = 0.0, 1.0
    if "lm" in model.state_names:
        i = model.index("lm")
        lo[i], hi[i] = p.lmopt * (1.0 - 0.95 * p.w), p.lmopt * (1.0 + 0.95 * p.w)
    for name, (blo, bhi) in problem.bounds.items():
        if name in model.state_names:
            i = model.index(name)
            if blo is not None:
                lo[i] = max(lo[i], blo)
            if bhi is not None:
                hi[i] = min(hi[i], bhi)
    return lo, hi


def transcribe(problem: OcpProblem, options: CollocationOptions) -> Transcription:
    """Build the NLP ``min f(w) s.t. lbg ≤ g(w) ≤ ubg, lbx ≤ w ≤ ubx`` of ``problem``."""
    model, sch, N = problem.model, make_scheme(options), options.n_intervals
    ns, m = model.n_states, sch.m
    f = ode_function(model, problem.smoothing)
    fo = outputs_function(model, problem.smoothing)
    out_names = list(OUTPUT_UNITS)
    p = ca.DM(problem.params.vector())
    scale = np.array([STATE_SCALE[s] for s in model.state_names])
    x_lo, x_hi = _state_bounds(problem)
    x0 = problem.initial_state()

    n_points = N * m + 1
    free = problem.free_time
    n_w = ns * n_points + N + (N if free else 0)
    w = ca.SX.sym("w", n_w)
    lbx, ubx = np.full(n_w, -np.inf), np.full(n_w, np.inf)
    state_index = np.zeros((ns, n_points), dtype=int)
    control_index = np.zeros(N, dtype=int)
    step_index = np.zeros(N, dtype=int) if free else None
    state_index[:, 0] = np.arange(ns)
    pos = ns
    for k in range(N):
        control_index[k] = pos
        pos += 1
        if step_index is not None:
            step_index[k] = pos
            pos += 1
        for j in range(1, m + 1):
            state_index[:, k * m + j] = np.arange(pos, pos + ns)
            pos += ns

    for col in range(n_points):
        lbx[state_index[:, col]] = x_lo / scale
        ubx[state_index[:, col]] = x_hi / scale
    lbx[state_index[:, 0]] = ubx[state_index[:, 0]] = x0 / scale
    lbx[control_index], ubx[control_index] = 0.0, 1.0
    for name, value in problem.terminal.items():
        if name in model.state_names:
            i = model.index(name)
            lbx[state_index[i, -1]] = ubx[state_index[i, -1]] = value / scale[i]

    frac = options.mesh_fractions()
    g_link: list[ca.SX] = []
    if step_index is not None:
        ft = problem.final_time
        assert isinstance(ft, FreeTime)
        time_scale = ft.guess
        # w[step_index[k]] = T_k/time_scale ≈ 1, so that h_k = φ_k·T_k
        steps = [w[step_index[k]] * time_scale * float(frac[k]) for k in range(N)]
        T = sum(steps)
        lbx[step_index], ubx[step_index] = ft.lower / time_scale, ft.upper / time_scale
        g_link = [w[step_index[k]] - w[step_index[k - 1]] for k in range(1, N)]
    else:
        time_scale = float(problem.final_time)
        T = time_scale
        steps = [T * float(frac[k]) for k in range(N)]

    def X(col: int) -> ca.SX:
        return w[state_index[:, col]] * scale

    path_names = [k for k in problem.bounds if k not in model.state_names]
    g_dyn, g_path = [], []
    path_lo, path_hi = [], []
    quad_terms = []
    obj_name = getattr(problem.objective, "name", None)
    for k in range(N):
        u = w[control_index[k]]
        h = steps[k]
        pts = [X(k * m + j) for j in range(m + 1)]
        fx = [f(pts[j], u, p) for j in range(m + 1)]
        if sch.name == "lgr":
            for j in range(1, m + 1):
                dx = sum(float(sch.derivative[r, j]) * pts[r] for r in range(m + 1))
                g_dyn.append((dx - h * fx[j]) / scale)
        elif sch.name == "hermite-simpson":
            g_dyn.append((pts[1] - 0.5 * (pts[0] + pts[2]) - h / 8.0 * (fx[0] - fx[2])) / scale)
            g_dyn.append((pts[2] - pts[0] - h / 6.0 * (fx[0] + 4.0 * fx[1] + fx[2])) / scale)
        else:
            g_dyn.append((pts[1] - pts[0] - h / 2.0 * (fx[0] + fx[1])) / scale)
        need_outputs = path_names or (isinstance(problem.objective, MaximizeIntegral) and obj_name in out_names)
        if need_outputs:
            outs = [fo(pts[j], u, p) for j in range(m + 1)]
            for j in range(0 if k == 0 else 1, m + 1):
                for name in path_names:
                    oscale = OUTPUT_SCALE[OUTPUT_UNITS[name]]
                    g_path.append(outs[j][out_names.index(name)] / oscale)
                    lo, hi = problem.bounds[name]
                    path_lo.append(-np.inf if lo is None else lo / oscale)
                    path_hi.append(np.inf if hi is None else hi / oscale)
        if isinstance(problem.objective, MaximizeIntegral):
            if obj_name in model.state_names:
                vals = [pts[j][model.index(obj_name)] for j in range(m + 1)]
            else:
                vals = [outs[j][out_names.index(obj_name)] for j in range(m + 1)]
            quad_terms.append(h * sum(float(sch.quadrature[j]) * vals[j] for j in range(m + 1)))

    g_term, term_lo, term_hi = [], [], []
    x_end = X(n_points - 1)
    u_end = w[control_index[N - 1]]
    for name, value in problem.terminal.items():
        if name not in model.state_names:
            oscale = OUTPUT_SCALE[OUTPUT_UNITS[name]]
            g_term.append(fo(x_end, u_end, p)[out_names.index(name)] / oscale)
            term_lo.append(value / oscale)
            term_hi.append(value / oscale)

    obj = problem.objective
    if isinstance(obj, MinimizeFinalTime):
        objective_scale = time_scale
        J = T / objective_scale
    elif isinstance(obj, MaximizeFinalOutput):
        unit = "N" if obj.name in ("Ft",) else OUTPUT_UNITS.get(obj.name, "-")
        objective_scale = OUTPUT_SCALE.get(unit, 1.0)
        if obj.name in model.state_names:
            final = x_end[model.index(obj.name)]
        else:
            final = fo(x_end, u_end, p)[out_names.index(obj.name)]
        J = -(final - obj.time_weight * T) / objective_scale
    else:
        unit = OUTPUT_UNITS.get(obj.name, "-")
        objective_scale = OUTPUT_SCALE.get(unit, 1.0) * time_scale
        J = -sum(quad_terms) / objective_scale

    if options.control_regularization > 0:
        dn = [w[control_index[k]] - w[control_index[k - 1]] for k in range(1, N)]
        J = J + options.control_regularization * sum(d * d for d in dn)

    g_all = g_dyn + g_link + g_path + g_term
    g = ca.vertcat(*g_all)
    n_dyn = sum(int(gi.numel()) for gi in g_dyn) + len(g_link)
    n_path = len(g_path)
    lbg = np.concatenate([np.zeros(n_dyn), np.array(path_lo), np.array(term_lo)])
    ubg = np.concatenate([np.zeros(n_dyn), np.array(path_hi), np.array(term_hi)])
    blocks = {
        "dynamics": slice(0, n_dyn),
        "path": slice(n_dyn, n_dyn + n_path),
        "terminal": slice(n_dyn + n_path, n_dyn + n_path + len(g_term)),
    }
    return Transcription(
        problem=problem,
        options=options,
        scheme=sch,
        nlp={"x": w, "f": J, "g": g},
        lbx=lbx,
        ubx=ubx,
        lbg=lbg,
        ubg=ubg,
        state_index=state_index,
        control_index=control_index,
        step_index=step_index,
        state_scale=scale,
        time_scale=time_scale,
        g_blocks=blocks,
        objective_scale=objective_scale,
    )
