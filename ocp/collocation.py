"""Direct collocation: coefficients and the transcription of an :class:`~ocp.problem.OcpProblem` into an NLP.

Time is normalised, ``t = T·τ`` with ``τ ∈ [0, 1]`` split into ``N`` intervals of lengths ``h_k = T·φ_k``
(a :class:`~ocp.mesh.MeshLayout`). On interval ``k`` each input is one constant ``u_k`` and the state is a
polynomial through the scheme's points (:mod:`ocp.schemes`).

The end point of one interval is the start point of the next (one shared variable), so continuity needs no
constraint. A free final time is posed sparsely: each interval carries its own copy ``T_k`` of the final time
with the linking constraints ``T_k = T_{k−1}``, ``h_k = φ_k·T_k`` and ``T = Σ h_k``, instead of one ``T`` that
couples every defect (a dense column in the Jacobian and a dense row and column in the Hessian, which slows MUMPS'
factorisation by orders of magnitude; see docs/decisions.md#sparse-free-final-time).

The NLP is built in MX, vectorised: the dynamics are evaluated at all collocation points in one mapped call of
:func:`dynamics.ode_function` (its smoothed form), path outputs in one mapped call of
:func:`dynamics.outputs_function`, and the defects are sparse linear combinations of those
(``CollocationOptions.expand`` then turns it into SX for faster iterations). Variables are scaled by each state's
typical magnitude (``Model.scale``) and the defects by the same scales; they are laid out interval by interval
(``u_k``, ``T_k``, then the states of the interval's points) so that the KKT matrix is banded.

Every state, at every point of every interval, carries the model's ``state_bounds`` (the knee's ``φ ≥ 0``,
``0 ≤ a ≤ 1``, the fibre-length range) and the problem's bounds (one the initial state lies on held with
:data:`~ocp.problem.BOUND_SLACK`: ``OcpProblem.held_bounds``); the model's ``node_bounds`` (the reduced model's
``Ft ≥ 0``) hold at the mesh nodes only: between them the collocation polynomial may dip below 0 by its
transcription error, where the model stays defined (compression stiffness ``kc``), while bounding the interior
points too produced a spurious optimum (see docs/decisions.md#node-sign-bounds).

:func:`transcribe` runs the steps in order: variable layout, variable bounds, time, defects, path constraints,
terminal conditions, objective.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sps

from dynamics import Model, ode_function, outputs_function

from .mesh import MeshLayout
from .options import CollocationOptions
from .problem import FreeTime, OcpProblem
from .schemes import Scheme

EMPTY = ca.MX(0, 1)


@dataclass(frozen=True, eq=False)
class Transcription:
    """The NLP of one problem and the maps from its flat variable vector back to named arrays."""

    problem: OcpProblem
    options: CollocationOptions
    layout: MeshLayout
    nlp: dict[str, Any]
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    state_index: np.ndarray
    """``(n_states, N·m + 1)`` indices into the variable vector, point by point."""
    control_index: np.ndarray
    """``(n_inputs, N)`` indices of the interval inputs ``u_k``."""
    input_scale: np.ndarray
    """``(N,)``: ``u_k = w[control_index[:, k]]·input_scale[k]``."""
    step_index: np.ndarray | None
    """``(N,)`` indices of the interval copies ``T_k`` of a free final time, or ``None``."""
    time_scale: float
    g_blocks: dict[str, slice]
    objective_value: ca.Function
    """``w -> objective`` in physical units (without the control regularisation)."""

    @property
    def scheme(self) -> Scheme:
        return self.options.scheme

    @property
    def n_intervals(self) -> int:
        return self.layout.n_intervals

    @property
    def state_scale(self) -> np.ndarray:
        return self.problem.model.state_scale

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """``(states (n_states, N·m + 1), inputs (n_inputs, N), T)`` in physical units."""
        w = np.asarray(w, dtype=float).ravel()
        X = w[self.state_index] * self.state_scale[:, None]
        U = w[self.control_index] * self.input_scale[None, :]
        return X, U, self.time_of(w)

    def time_of(self, w: np.ndarray) -> float:
        if self.step_index is None:
            return float(self.problem.final_time)
        return float(np.dot(w[self.step_index], self.layout.array())) * self.time_scale

    def pack(self, X: np.ndarray, U: np.ndarray, T: float) -> np.ndarray:
        """The flat, scaled variable vector of physical-unit arrays (for initial guesses)."""
        w = np.zeros(self.lbx.size)
        w[self.state_index] = np.asarray(X) / self.state_scale[:, None]
        w[self.control_index] = np.asarray(U).reshape(self.control_index.shape) / self.input_scale[None, :]
        if self.step_index is not None:
            w[self.step_index] = T / self.time_scale
        return np.clip(w, self.lbx, self.ubx)

    def point_times(self, T: float) -> np.ndarray:
        """Times of all state points, ``(N·m + 1,)``."""
        return point_times(self.layout.array(), self.scheme.tau, T)


def point_times(fractions: np.ndarray, tau: np.ndarray, T: float) -> np.ndarray:
    """Times of all collocation points of a mesh with interval ``fractions`` of ``T``."""
    nodes = np.concatenate([[0.0], np.cumsum(fractions)])
    nodes[-1] = 1.0
    inner = nodes[:-1, None] + fractions[:, None] * tau[None, 1:]
    return T * np.concatenate([[0.0], inner.ravel()])


def _sparse(a: np.ndarray | sps.spmatrix) -> ca.DM:
    """A numeric matrix (dense or scipy.sparse) as a sparse CasADi DM (only its nonzeros enter the expression
    graph), nonzeros in column-major order, the order of CasADi's."""
    if sps.issparse(a):
        csc = sps.csc_matrix(a)
        csc.eliminate_zeros()
        csc.sort_indices()
        sp = ca.Sparsity(csc.shape[0], csc.shape[1], csc.indptr.tolist(), csc.indices.tolist())
        return ca.DM(sp, csc.data.tolist())
    cols, rows = np.nonzero(a.T)  # column-major, the order of CasADi's nonzeros
    sp = ca.Sparsity.triplet(a.shape[0], a.shape[1], rows.tolist(), cols.tolist())
    return ca.DM(sp, a[rows, cols].tolist())


# --- step 1: variable layout ------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Layout:
    state_index: np.ndarray
    control_index: np.ndarray
    step_index: np.ndarray | None
    n_w: int


def _variable_layout(model: Model, m: int, N: int, free: bool) -> _Layout:
    """Interval by interval: the inputs, the interval's copy of ``T`` (free final time), the points' states."""
    ns, nu = model.n_states, model.n_inputs
    n_points = N * m + 1
    state_index = np.zeros((ns, n_points), dtype=int)
    control_index = np.zeros((nu, N), dtype=int)
    step_index = np.zeros(N, dtype=int) if free else None
    state_index[:, 0] = np.arange(ns)
    pos = ns
    for k in range(N):
        control_index[:, k] = np.arange(pos, pos + nu)
        pos += nu
        if step_index is not None:
            step_index[k] = pos
            pos += 1
        for j in range(1, m + 1):
            state_index[:, k * m + j] = np.arange(pos, pos + ns)
            pos += ns
    return _Layout(state_index, control_index, step_index, pos)


# --- step 2: variable bounds ------------------------------------------------------------------------------


def _state_bounds(problem: OcpProblem, node: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper state bounds at a mesh node (``node``) or at an interior collocation point: the model's
    state bounds, its node bounds at nodes, and the problem's bounds as held (module docstring)."""
    model, p = problem.model, problem.params
    lo = np.full(model.n_states, -np.inf)
    hi = np.full(model.n_states, np.inf)
    sources = [model.state_bounds(p), model.node_bounds(p) if node else {}, problem.held_bounds()]
    for bounds in sources:
        for name, (blo, bhi) in bounds.items():
            if name in model.state_names:
                i = model.index(name)
                if blo is not None:
                    lo[i] = max(lo[i], blo)
                if bhi is not None:
                    hi[i] = min(hi[i], bhi)
    return lo, hi


def input_bounds(problem: OcpProblem) -> tuple[np.ndarray, np.ndarray]:
    """The model's input bounds narrowed by the problem's, in input order."""
    model = problem.model
    lo, hi = (np.array(v, dtype=float) for v in zip(*(model.input_bounds()[n] for n in model.input_names), strict=True))
    for name, (blo, bhi) in problem.bounds.items():
        if name in model.input_names:
            i = model.input_index(name)
            lo[i] = lo[i] if blo is None else max(lo[i], blo)
            hi[i] = hi[i] if bhi is None else min(hi[i], bhi)
    return lo, hi


def _variable_bounds(
    problem: OcpProblem, lay: _Layout, m: int, input_scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    model = problem.model
    scale = model.state_scale
    lbx, ubx = np.full(lay.n_w, -np.inf), np.full(lay.n_w, np.inf)
    x_lo, x_hi = _state_bounds(problem)
    inner_lo, inner_hi = _state_bounds(problem, node=False)
    si = lay.state_index
    lbx[si] = (inner_lo / scale)[:, None]
    ubx[si] = (inner_hi / scale)[:, None]
    lbx[si[:, ::m]] = (x_lo / scale)[:, None]
    ubx[si[:, ::m]] = (x_hi / scale)[:, None]
    lbx[si[:, 0]] = ubx[si[:, 0]] = problem.initial_state() / scale
    u_lo, u_hi = input_bounds(problem)
    lbx[lay.control_index] = u_lo[:, None] / input_scale[None, :]
    ubx[lay.control_index] = u_hi[:, None] / input_scale[None, :]
    for name, value in problem.terminal.items():
        if name in model.state_names:
            i = model.index(name)
            lbx[si[i, -1]] = ubx[si[i, -1]] = value / scale[i]
    return lbx, ubx


# --- step 3: time -----------------------------------------------------------------------------------------


def _time(
    problem: OcpProblem, w: ca.MX, lay: _Layout, frac: np.ndarray, lbx: np.ndarray, ubx: np.ndarray
) -> tuple[ca.MX, ca.MX, float]:
    """Interval lengths ``h_k`` (a row), the linking constraints ``T_k = T_{k−1}`` and the time scale; a free
    final time gets one copy per interval (``w[step_index[k]] = T_k/time_scale``, ``h_k = φ_k·T_k``)."""
    ft = problem.final_time
    if lay.step_index is None:
        time_scale = float(ft)
        return ca.DM(time_scale * frac).T, EMPTY, time_scale
    assert isinstance(ft, FreeTime)
    time_scale = ft.guess
    steps = w[lay.step_index].T * ca.DM(time_scale * frac).T
    lbx[lay.step_index], ubx[lay.step_index] = ft.lower / time_scale, ft.upper / time_scale
    return steps, w[lay.step_index[1:]] - w[lay.step_index[:-1]], time_scale


# --- steps 4-7: the expressions ---------------------------------------------------------------------------


class _Points:
    """The transcription's states and inputs as matrices, and the model evaluated on them (the :class:`~ocp.
    objectives.Quantities` view the objective reads)."""

    def __init__(self, problem: OcpProblem, scheme: Scheme, w: ca.MX, lay: _Layout, steps: Any, input_scale: Any):
        model = problem.model
        self.problem, self.model, self.scheme = problem, model, scheme
        self.N = lay.control_index.shape[1]
        self.n_points = lay.state_index.shape[1]
        ns, nu = model.n_states, model.n_inputs
        self.X = ca.reshape(w[lay.state_index.T.ravel()], ns, self.n_points) * ca.repmat(
            ca.DM(model.state_scale), 1, self.n_points
        )
        self.U = ca.reshape(w[lay.control_index.T.ravel()], nu, self.N) * ca.repmat(ca.DM(input_scale).T, nu, 1)
        self.p = ca.DM(problem.params.vector())
        self.steps = steps
        self.T = ca.sum2(steps)
        self.time_scale = problem.time_guess()
        self.f = ode_function(model, problem.smoothing)
        self.fo = outputs_function(model, problem.smoothing)
        m = scheme.m
        self.qcols = (np.arange(self.N)[:, None] * m + np.arange(m + 1)[None, :]).ravel()
        self.qks = np.repeat(np.arange(self.N), m + 1)
        self._end_outputs: Any = None
        self._q_outputs: Any = None

    def evaluate(self, fun: ca.Function, cols: np.ndarray, ks: np.ndarray) -> list[ca.MX]:
        """``fun`` at the points ``cols`` with interval ``ks``' inputs, all in one mapped call."""
        mapped = fun.map(int(cols.size), "serial")
        res = mapped(self.X[:, cols.tolist()], self.U[:, ks.tolist()], ca.repmat(self.p, 1, int(cols.size)))
        return list(res) if isinstance(res, tuple | list) else [res]

    def end_outputs(self) -> Any:
        if self._end_outputs is None:
            self._end_outputs = self.fo(self.X[:, -1], self.U[:, -1], self.p)
        return self._end_outputs

    # the Quantities protocol
    def final(self, name: str) -> Any:
        model = self.model
        if name in model.state_names:
            return self.X[:, -1][model.index(name), :]
        if name in model.input_names:
            return self.U[model.input_index(name), -1]
        return self.end_outputs()[model.output_names.index(name)]

    def along(self, name: str) -> Any:
        model = self.model
        if name in model.state_names:
            return self.X[:, self.qcols.tolist()][model.index(name), :]
        if name in model.input_names:
            return self.U[model.input_index(name), self.qks.tolist()]
        if self._q_outputs is None:
            self._q_outputs = self.evaluate(self.fo, self.qcols, self.qks)
        return self._q_outputs[model.output_names.index(name)]

    def weights(self) -> Any:
        return ca.repmat(ca.DM(self.scheme.quadrature).T, 1, self.N) * self.steps[:, self.qks.tolist()]

    def times(self) -> Any:
        starts = ca.horzcat(ca.MX(1, 1), ca.cumsum(self.steps, 1)[:, :-1])
        tau = ca.DM(np.tile(self.scheme.tau, self.N)).T
        return starts[:, self.qks.tolist()] + self.steps[:, self.qks.tolist()] * tau

    def scale(self, name: str) -> float:
        return self.model.scale(name)


def _defects(pts: _Points) -> ca.MX:
    """Collocation defects ``(X·A − (F·B) ∘ h) / scale``, one column per defect, interval by interval."""
    cols, ks, A, B, def_k = pts.scheme.defect_matrices(pts.N)
    F = pts.evaluate(pts.f, cols, ks)[0]
    ns = pts.model.n_states
    H = ca.repmat(pts.steps[:, def_k.tolist()], ns, 1)
    S = ca.repmat(ca.DM(pts.model.state_scale), 1, int(def_k.size))
    return ca.vec((ca.mtimes(pts.X, _sparse(A)) - ca.mtimes(F, _sparse(B)) * H) / S)


def _path_constraints(pts: _Points) -> tuple[ca.MX, np.ndarray, np.ndarray]:
    """The problem's bounds on outputs that are not states (those are variable bounds) at every point (interval
    ``k``'s inputs at its points; the start with ``u_0``), scaled by the outputs' magnitudes."""
    model, problem = pts.model, pts.problem
    names = [k for k in problem.bounds if k in model.output_names and k not in model.state_names]
    if not names:
        return EMPTY, np.zeros(0), np.zeros(0)
    m = pts.scheme.m
    pks = np.concatenate([[0], np.repeat(np.arange(pts.N), m)])
    outs = pts.evaluate(pts.fo, np.arange(pts.n_points), pks)
    parts, lo_all, hi_all = [], [], []
    for name in names:
        oscale = model.scale(name)
        parts.append(outs[model.output_names.index(name)].T / oscale)
        lo, hi = problem.bounds[name]
        lo_all.append(np.full(pts.n_points, -np.inf if lo is None else lo / oscale))
        hi_all.append(np.full(pts.n_points, np.inf if hi is None else hi / oscale))
    return ca.vertcat(*parts), np.concatenate(lo_all), np.concatenate(hi_all)


def _terminal_constraints(pts: _Points) -> tuple[ca.MX, np.ndarray]:
    """Terminal conditions on outputs (those on states are variable bounds), scaled."""
    model, problem = pts.model, pts.problem
    parts, values = [], []
    for name, value in problem.terminal.items():
        if name in model.output_names:
            oscale = model.scale(name)
            parts.append(pts.final(name) / oscale)
            values.append(value / oscale)
    return (ca.vertcat(*parts) if parts else EMPTY), np.array(values)


def _objective(pts: _Points, options: CollocationOptions) -> tuple[ca.MX, ca.MX]:
    """The NLP's objective (the problem's cost plus the control regularisation) and the physical objective."""
    objective = pts.problem.objective
    J = objective.cost(pts)
    if options.control_regularization > 0:
        dn = pts.U[:, 1:] - pts.U[:, :-1]
        J = J + options.control_regularization * ca.sumsqr(dn)
    return J, objective.value(pts)


def transcribe(problem: OcpProblem, options: CollocationOptions, layout: MeshLayout | None = None) -> Transcription:
    """Build the NLP ``min f(w) s.t. lbg ≤ g(w) ≤ ubg, lbx ≤ w ≤ ubx`` of ``problem`` on ``layout`` (default: the
    options' mesh kind without a trajectory)."""
    scheme, N = options.scheme, options.n_intervals
    layout = layout or MeshLayout(tuple(options.mesh.fractions(N)))
    if layout.n_intervals != N:
        raise ValueError(f"the mesh layout has {layout.n_intervals} intervals, the options {N}")
    frac = layout.array()
    lay = _variable_layout(problem.model, scheme.m, N, problem.free_time)
    w = ca.MX.sym("w", lay.n_w)
    input_scale = (1.0 / (N * frac)) ** layout.input_scaling
    lbx, ubx = _variable_bounds(problem, lay, scheme.m, input_scale)
    steps, g_link, time_scale = _time(problem, w, lay, frac, lbx, ubx)
    pts = _Points(problem, scheme, w, lay, steps, input_scale)
    g_dyn = _defects(pts)
    g_path, path_lo, path_hi = _path_constraints(pts)
    g_term, term = _terminal_constraints(pts)
    J, value = _objective(pts, options)

    g = ca.vertcat(g_dyn, g_link, g_path, g_term)
    n_dyn = int(g_dyn.numel()) + int(g_link.numel())
    n_path = int(g_path.numel())
    blocks = {
        "dynamics": slice(0, n_dyn),
        "path": slice(n_dyn, n_dyn + n_path),
        "terminal": slice(n_dyn + n_path, n_dyn + n_path + int(g_term.numel())),
    }
    return Transcription(
        problem=problem,
        options=options,
        layout=layout,
        nlp={"x": w, "f": J, "g": g},
        lbx=lbx,
        ubx=ubx,
        lbg=np.concatenate([np.zeros(n_dyn), path_lo, term]),
        ubg=np.concatenate([np.zeros(n_dyn), path_hi, term]),
        state_index=lay.state_index,
        control_index=lay.control_index,
        input_scale=input_scale,
        step_index=lay.step_index,
        time_scale=time_scale,
        g_blocks=blocks,
        objective_value=ca.Function("objective", [w], [value]),
    )
