"""Direct collocation: coefficients and the transcription of an :class:`~ocp.problem.OcpProblem` into an NLP.

Time is normalised, ``t = T·τ`` with ``τ ∈ [0, 1]`` split into ``N`` intervals of lengths ``h_k = T·φ_k``
(equal, ``φ_k = 1/N``, unless the options grade the mesh). On interval ``k`` the neural input is one constant
``n_k ∈ [0, 1]`` and the state is a polynomial through the scheme's points:

* ``lgr``: Legendre–Gauss–Radau of degree ``d`` (points ``0, τ₁ … τ_d = 1``), collocation at ``τ₁ … τ_d``
  (Radau IIA, order ``2d − 1``);
* ``hermite-simpson``: separated form, points ``0, ½, 1``, midpoint state a variable, order 4;
* ``trapezoidal``: points ``0, 1``, order 2.

The end point of one interval is the start point of the next (one shared variable), so continuity needs no
constraint. A free final time is posed sparsely: each interval carries its own copy ``T_k`` of the final time
with the linking constraints ``T_k = T_{k−1}``, ``h_k = φ_k·T_k`` and ``T = Σ h_k``, instead of one ``T`` that
couples every defect (a dense column in the Jacobian and a dense row and column in the Hessian, which slows MUMPS'
factorisation by orders of magnitude; see docs/decisions.md#sparse-free-final-time).

The NLP is built in MX, vectorised: the dynamics are evaluated at all collocation points in one mapped call of
:func:`dynamics.ode_function` (its smoothed form), path outputs in one mapped call of
:func:`dynamics.outputs_function`, and the defects are sparse linear combinations of those
(``CollocationOptions.expand`` then turns it into SX for faster iterations). Variables are scaled by each state's
typical magnitude and the defects by the same scales; they are laid out interval by interval (``n_k``, ``T_k``,
then the states of the interval's points) so that the KKT matrix is banded.

Every state, at every point of every interval, carries the bounds ``φ ≥ 0``, (where ``a`` is a state)
``0 ≤ a ≤ 1``; ``lm``, where it is a state, is kept where the force–length curve is positive
(``|lm/lmopt − 1| < 0.95·w``), the region where the model is meaningful. The model's own sign conditions (the
reduced model's ``Ft ≥ 0``) hold at the mesh nodes only: between them the collocation polynomial may dip below 0
by its transcription error, where the model stays defined (compression stiffness ``kc``), while bounding the
interior points too produced a spurious optimum (see docs/decisions.md#node-sign-bounds).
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
    input_scale: np.ndarray
    """``(N,)``: ``n_k = w[control_index[k]]·input_scale[k]`` (the same for intervals sharing an input)."""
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
        U = w[self.control_index] * self.input_scale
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
        w[self.control_index] = np.asarray(U) / self.input_scale
        if self.step_index is not None:
            w[self.step_index] = T / self.time_scale
        return np.clip(w, self.lbx, self.ubx)

    def point_times(self, T: float) -> np.ndarray:
        """Times of all state points, ``(N·m + 1,)``."""
        return point_times(self.options.mesh_fractions(), self.scheme.tau, T)


def _sparse(a: np.ndarray) -> ca.DM:
    """A numeric matrix as a sparse CasADi DM (only its nonzeros enter the expression graph)."""
    cols, rows = np.nonzero(a.T)  # column-major, the order of CasADi's nonzeros
    sp = ca.Sparsity.triplet(a.shape[0], a.shape[1], rows.tolist(), cols.tolist())
    return ca.DM(sp, a[rows, cols].tolist())


def _defect_matrices(sch: Scheme, N: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Where the dynamics are evaluated and how defects combine states and derivatives.

    Returns ``(cols, ks, A, B, def_k)``: evaluation ``e`` is at point ``cols[e]`` with interval ``ks[e]``'s input;
    defect ``d`` (of interval ``def_k[d]``) is ``Σ_c X[:, c]·A[c, d] − h·Σ_e F[:, e]·B[e, d]``.
    """
    m = sch.m
    n_points = N * m + 1
    if sch.name == "lgr":
        cols = (np.arange(N)[:, None] * m + np.arange(1, m + 1)[None, :]).ravel()
        ks = np.repeat(np.arange(N), m)
        A = np.zeros((n_points, N * m))
        for k in range(N):
            for j in range(1, m + 1):
                A[k * m : k * m + m + 1, k * m + j - 1] = sch.derivative[:, j]
        return cols, ks, A, np.eye(N * m), ks.copy()
    # Hermite–Simpson and trapezoidal: evaluate at every point of the interval with its own input
    cols = (np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]).ravel()
    ks = np.repeat(np.arange(N), m + 1)
    if sch.name == "hermite-simpson":
        A = np.zeros((n_points, 2 * N))
        B = np.zeros((3 * N, 2 * N))
        for k in range(N):
            c0 = 2 * k
            A[[c0, c0 + 1, c0 + 2], 2 * k] = [-0.5, 1.0, -0.5]  # x_m − (x0 + x1)/2 − h/8·(f0 − f1)
            B[[3 * k, 3 * k + 2], 2 * k] = [1.0 / 8.0, -1.0 / 8.0]
            A[[c0, c0 + 2], 2 * k + 1] = [-1.0, 1.0]  # x1 − x0 − h/6·(f0 + 4 f_m + f1)
            B[[3 * k, 3 * k + 1, 3 * k + 2], 2 * k + 1] = [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0]
        return cols, ks, A, B, np.repeat(np.arange(N), 2)
    A = np.zeros((n_points, N))
    B = np.zeros((2 * N, N))
    for k in range(N):
        A[[k, k + 1], k] = [-1.0, 1.0]  # x1 − x0 − h/2·(f0 + f1)
        B[[2 * k, 2 * k + 1], k] = [0.5, 0.5]
    return cols, ks, A, B, np.arange(N)


def point_times(fractions: np.ndarray, tau: np.ndarray, T: float) -> np.ndarray:
    """Times of all collocation points of a mesh with interval ``fractions`` of ``T``."""
    nodes = np.concatenate([[0.0], np.cumsum(fractions)])
    nodes[-1] = 1.0
    inner = nodes[:-1, None] + fractions[:, None] * tau[None, 1:]
    return T * np.concatenate([[0.0], inner.ravel()])


def _state_bounds(problem: OcpProblem, node: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the states at a mesh node (``node``) or at an interior collocation point, where
    the model's sign conditions do not apply (module docstring)."""
    model, p = problem.model, problem.params
    lo = np.full(model.n_states, -np.inf)
    hi = np.full(model.n_states, np.inf)
    lo[model.index("phi")] = 0.0
    for name in model.nonnegative if node else ():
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
    inner_lo, inner_hi = _state_bounds(problem, node=False)
    x0 = problem.initial_state()

    n_points = N * m + 1
    free = problem.free_time
    frac = options.mesh_fractions()
    group = np.arange(N) if options.shared_inputs is None else np.asarray(options.shared_inputs)
    n_w = ns * n_points + int(group[-1]) + 1 + (N if free else 0)
    w = ca.MX.sym("w", n_w)
    lbx, ubx = np.full(n_w, -np.inf), np.full(n_w, np.inf)
    state_index = np.zeros((ns, n_points), dtype=int)
    control_index = np.zeros(N, dtype=int)
    step_index = np.zeros(N, dtype=int) if free else None
    state_index[:, 0] = np.arange(ns)
    pos = ns
    for k in range(N):
        if k > 0 and group[k] == group[k - 1]:
            control_index[k] = control_index[k - 1]  # one input shared with the interval before
        else:
            control_index[k] = pos
            pos += 1
        if step_index is not None:
            step_index[k] = pos
            pos += 1
        for j in range(1, m + 1):
            state_index[:, k * m + j] = np.arange(pos, pos + ns)
            pos += ns

    lbx[state_index] = (inner_lo / scale)[:, None]
    ubx[state_index] = (inner_hi / scale)[:, None]
    lbx[state_index[:, ::m]] = (x_lo / scale)[:, None]
    ubx[state_index[:, ::m]] = (x_hi / scale)[:, None]
    lbx[state_index[:, 0]] = ubx[state_index[:, 0]] = x0 / scale
    span = np.bincount(group, weights=frac)[group]  # the length of each interval's input (shared or not)
    input_scale = (1.0 / (N * span)) ** options.input_scaling
    lbx[control_index], ubx[control_index] = 0.0, 1.0 / input_scale
    for name, value in problem.terminal.items():
        if name in model.state_names:
            i = model.index(name)
            lbx[state_index[i, -1]] = ubx[state_index[i, -1]] = value / scale[i]

    if step_index is not None:
        ft = problem.final_time
        assert isinstance(ft, FreeTime)
        time_scale = ft.guess
        # w[step_index[k]] = T_k/time_scale ≈ 1 (one copy of T per interval), h_k = φ_k·T_k
        steps = w[step_index].T * ca.DM(time_scale * frac).T
        lbx[step_index], ubx[step_index] = ft.lower / time_scale, ft.upper / time_scale
        g_link = w[step_index[1:]] - w[step_index[:-1]]
    else:
        time_scale = float(problem.final_time)
        steps = ca.DM(time_scale * frac).T
        g_link = ca.MX(0, 1)
    T = ca.sum2(steps)

    # all states as one (ns, n_points) matrix in physical units; the inputs as a row
    Xall = ca.reshape(w[state_index.T.ravel()], ns, n_points) * ca.repmat(ca.DM(scale), 1, n_points)
    U = (w[control_index] * ca.DM(input_scale)).T
    S = ca.DM(scale)

    def evaluate(fun: ca.Function, cols: np.ndarray, ks: np.ndarray) -> list[ca.MX]:
        """``fun`` at the points ``cols`` with interval ``ks``' input, all in one mapped call."""
        mapped = fun.map(int(cols.size), "serial")
        res = mapped(Xall[:, cols.tolist()], U[:, ks.tolist()], ca.repmat(p, 1, int(cols.size)))
        return list(res) if isinstance(res, tuple | list) else [res]

    # dynamics: defects = (X·A − (F·B) ∘ h) / scale, one column per defect, interval by interval
    cols, ks, A, B, def_k = _defect_matrices(sch, N)
    F = evaluate(f, cols, ks)[0]
    H = ca.repmat(steps[:, def_k.tolist()], ns, 1)
    defects = (ca.mtimes(Xall, _sparse(A)) - ca.mtimes(F, _sparse(B)) * H) / ca.repmat(S, 1, int(def_k.size))
    g_dyn = ca.vec(defects)

    # path bounds on outputs at every point (interval k's input at its points; the start with n_0)
    path_names = [k for k in problem.bounds if k not in model.state_names]
    pcols = np.arange(n_points)
    pks = np.concatenate([[0], np.repeat(np.arange(N), m)])
    g_path_parts, path_lo, path_hi = [], [], []
    if path_names:
        outs = evaluate(fo, pcols, pks)
        for name in path_names:
            oscale = OUTPUT_SCALE[OUTPUT_UNITS[name]]
            g_path_parts.append(outs[out_names.index(name)].T / oscale)
            lo, hi = problem.bounds[name]
            path_lo.append(np.full(n_points, -np.inf if lo is None else lo / oscale))
            path_hi.append(np.full(n_points, np.inf if hi is None else hi / oscale))
    g_path = ca.vertcat(*g_path_parts) if g_path_parts else ca.MX(0, 1)

    x_end = Xall[:, -1]
    u_end = U[:, -1]
    end_outputs = fo(x_end, u_end, p)
    g_term_parts, term_lo, term_hi = [], [], []
    for name, value in problem.terminal.items():
        if name not in model.state_names:
            oscale = OUTPUT_SCALE[OUTPUT_UNITS[name]]
            g_term_parts.append(end_outputs[out_names.index(name)] / oscale)
            term_lo.append(value / oscale)
            term_hi.append(value / oscale)
    g_term = ca.vertcat(*g_term_parts) if g_term_parts else ca.MX(0, 1)

    obj = problem.objective
    obj_name = getattr(obj, "name", None)

    def quantity(values: list[ca.MX], X: ca.MX, name: str) -> ca.MX:
        if name in model.state_names:
            return X[model.index(name), :]
        return values[out_names.index(name)]

    if isinstance(obj, MinimizeFinalTime):
        objective_scale = time_scale
        J = T / objective_scale
    elif isinstance(obj, MaximizeFinalOutput):
        objective_scale = OUTPUT_SCALE.get(OUTPUT_UNITS.get(obj.name, "-"), 1.0)
        final = quantity(end_outputs, x_end, obj.name)
        J = -(final - obj.time_weight * T) / objective_scale
    else:
        assert isinstance(obj, MaximizeIntegral) and obj_name is not None
        objective_scale = OUTPUT_SCALE.get(OUTPUT_UNITS.get(obj_name, "-"), 1.0) * time_scale
        qcols = (np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]).ravel()
        qks = np.repeat(np.arange(N), m + 1)
        qvals = evaluate(fo, qcols, qks) if obj_name not in model.state_names else []
        L = quantity(qvals, Xall[:, qcols.tolist()], obj_name)
        weights = ca.repmat(ca.DM(sch.quadrature).T, 1, N) * steps[:, qks.tolist()]
        J = -ca.sum2(L * weights) / objective_scale

    if options.control_regularization > 0:
        dn = U[:, 1:] - U[:, :-1]
        J = J + options.control_regularization * ca.sumsqr(dn)

    g = ca.vertcat(g_dyn, g_link, g_path, g_term)
    n_dyn = int(g_dyn.numel()) + int(g_link.numel())
    n_path = int(g_path.numel())
    lbg = np.concatenate([np.zeros(n_dyn), *path_lo, np.array(term_lo)])
    ubg = np.concatenate([np.zeros(n_dyn), *path_hi, np.array(term_hi)])
    blocks = {
        "dynamics": slice(0, n_dyn),
        "path": slice(n_dyn, n_dyn + n_path),
        "terminal": slice(n_dyn + n_path, n_dyn + n_path + int(g_term.numel())),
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
        input_scale=input_scale,
        step_index=step_index,
        state_scale=scale,
        time_scale=time_scale,
        g_blocks=blocks,
        objective_scale=objective_scale,
    )
