"""Minimum-time knee extension solved by this toolbox and by the peers rockit and opty, on the same smoothed model.

Run from the repository root (needs the ``bench`` extra: ``pip install -e '.[bench]'``; opty needs cyipopt, which
builds against Debian's ``coinor-libipopt-dev``)::

    PYTHONPATH=. python benchmarks/bench_min_time.py [--models minimal complete] [--nodes 50 100 200]
        [--repeats 3] [--tools ours rockit opty] [--out benchmarks/results]

The problem is :func:`problems.min_time.min_time_extension`: from rest hanging (``φ = π/2``, ``lm = lms`` where
``lm`` is a state, everything else 0) to ``φ(T) = 0``, ``φ̇(T) = 0``, with ``φ ≥ 0``, ``0 ≤ a ≤ 1`` (and, for the
complete model, ``lm`` inside the positive force–length region, as our transcription bounds it),
``n ∈ [0, 1]`` constant per interval, ``T ∈ [0.05, 1]`` s; minimise ``T``.

The tools:

* ``ours``: ``ocp.solve`` with its defaults (LGR degree 3, L-BFGS with memory 3, state scaling, a 1e-6
  control-increment regulariser), ``N`` mesh intervals placed by :mod:`ocp.mesh` (adapted to the guess'
  trajectory; the peers' meshes are uniform), and for ``N ≥ 150`` the mesh continuation from ``N/4`` (its
  iterations and seconds are included in ours).
* ``rockit``: ``Ocp(T=FreeTime(0.3))`` with ``DirectCollocation(N=N, M=1, degree=3, scheme="radau")`` -- the same
  Radau IIA collocation as ours -- whose ODE is our own ``dynamics.ode_function(model, s)`` with ``s``
  the problem's smoothing called on rockit's state vector (so the same smoothed model by construction; checked at
  start-up against ``F``), the same state scales as ours (rockit's ``state(scale=...)``), piecewise-constant
  control, IPOPT with ``expand: True`` and L-BFGS like ours (``rockit-exact`` in ``--tools`` adds a run with
  rockit's default exact Hessian).
* ``opty``: our smoothed minimal and complete models in SymPy, generated from ``ode_function(model, s)`` by
  ``benchmarks/casadi_to_sympy.py`` (its SX instructions translated one by one: the same expression graph, the
  parameters as numbers), backward Euler on ``N + 1`` nodes, a free node interval ``h`` (``T = N·h``), IPOPT
  through cyipopt (L-BFGS; opty has no exact Hessian). The SymPy models are checked against
  ``ode_function(model, s)`` before use (random states and states inside every smoothing window, relative
  error < 1e-9), and opty's compiled constraint function is checked against backward-Euler residuals of ``F``;
  a model that disagrees is not benchmarked.

Every tool starts from the same initial guess: our default simulation guess (a full-activation burst whose
length is found so that the leg just reaches ``φ = 0``), computed once per ``(model, N)``; ours computes it again
inside its build time, the peers get it for free. IPOPT options are the same for all: ``tol = 1e-8``,
``max_iter = 3000``, MUMPS, adaptive ``mu``. CasADi (ours, rockit) bundles IPOPT 3.14; cyipopt (opty) links the
system IPOPT (Debian's 3.11) with Debian's MUMPS and reference BLAS.

Columns: ``build_s`` is everything before the IPOPT call (ours: transcription, guess and ``nlpsol``, median of
the repeats; rockit: the transcription and solver construction of its first ``solve()``; opty: SymPy
discretisation, code generation and Cython compilation); ``solve_s`` is the IPOPT call alone, median of
``--repeats`` solves from the same guess (rockit and opty re-solve their built problem). ``replay_phi_T`` is
``φ(T)`` when the tool's optimal control is integrated on our EXACT (unsmoothed) model with the control between
nodes exactly as the tool's transcription assumes it: piecewise constant on each interval for ours and rockit,
and for opty's backward Euler the value at each interval's right node (``n_{k+1}`` on ``[t_k, t_{k+1}]``).
``ratio`` is the tool's ``solve_s`` over ours for the same model and ``N``.

Writes ``min_time.csv`` and ``min_time.png`` (solve time against ``N``) into ``--out``, atomically.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import math
import os
import statistics
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from dynamics import MODELS, KneeParameters, PiecewiseConstant, ode_function, outputs_function, simulate
from dynamics.components import fibre_length_range
from ocp import CollocationOptions, IpoptSettings, SimulatedGuess, SolveFailed, UniformMesh, replay, solve, transcribe
from ocp.atomic import write_atomic
from ocp.guess import Guess
from problems.min_time import min_time_extension, min_time_smoothing

TOOLS = ("ours", "rockit", "opty", "rockit-exact")
DEFAULT_TOOLS = ("ours", "rockit", "opty")
IPOPT_COMMON: dict[str, Any] = {"tol": 1e-8, "max_iter": 3000, "linear_solver": "mumps", "mu_strategy": "adaptive"}
CHECK_TOL = 1e-9
"""Largest accepted ``|peer − ours| / max(1, |ours|)`` of a peer's model at the check states."""


@dataclass
class Row:
    tool: str
    model: str
    N: int
    scheme: str
    converged: bool = False
    status: str = ""
    T: float = math.nan
    iterations: int = -1
    build_s: float = math.nan
    solve_s: float = math.nan
    solve_all: list[float] = field(default_factory=list)
    replay_phi_T: float = math.nan
    ratio: float = math.nan
    n_vars: int = -1
    n_cons: int = -1
    note: str = ""


@dataclass(frozen=True)
class Case:
    """One ``(model, N)``: the problem, our transcription's shared initial guess, and where it lies."""

    model_name: str
    N: int
    problem: Any
    guess: Guess
    point_times: np.ndarray
    """Times of the guess' states (our LGR points)."""
    guess_s: float


def make_case(model_name: str, N: int) -> Case:
    problem = min_time_extension(model_name)
    started = time.perf_counter()
    trans = transcribe(problem, CollocationOptions(n_intervals=N, mesh=UniformMesh()))
    guess = SimulatedGuess().make(trans, None)
    return Case(model_name, N, problem, guess, trans.point_times(guess.T), time.perf_counter() - started)


def replay_phi_T(model_name: str, t_mesh: np.ndarray, n_per_interval: np.ndarray, T: float) -> float:
    """``φ(T)`` of a piecewise-constant control on the exact model (the integrator settings of ``ocp.replay``)."""
    model = MODELS[model_name]
    p = KneeParameters()
    control = PiecewiseConstant(np.asarray(t_mesh, dtype=float), np.clip(np.asarray(n_per_interval), 0.0, 1.0))
    traj = simulate(model, p, control, T, model.rest_state(p), rtol=1e-10, atol_scale=1e-11, smoothing=None)
    return float(traj.state_at(T)[model.index("phi")])


def one_line(exc: BaseException) -> str:
    text = f"{type(exc).__name__}: {exc}".replace("\n", " ")
    return text if len(text) <= 160 else text[:157] + "..."


@contextlib.contextmanager
def quiet_fds():
    """Silence C-level stdout/stderr (IPOPT's banner, compiler warnings) inside the block."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(os.devnull, "wb") as null:
        os.dup2(null.fileno(), 1)
        os.dup2(null.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


# --- ours ---------------------------------------------------------------------------------------------


def run_ours(case: Case, repeats: int) -> Row:
    row = Row("ours", case.model_name, case.N, "lgr-3")
    opts = CollocationOptions(n_intervals=case.N, ipopt=IpoptSettings(print_level=0))
    builds, solves, sol = [], [], None
    for _ in range(repeats):
        started = time.perf_counter()
        try:
            sol = solve(case.problem, opts)
        except SolveFailed as exc:
            row.status, row.iterations, row.note = exc.status, exc.iterations, "IPOPT did not converge"
            row.solve_all.append(time.perf_counter() - started)
            row.solve_s = statistics.median(row.solve_all)
            return row
        builds.append(sol.build_time_s)
        solves.append(sol.wall_time_s)
    assert sol is not None
    row.converged, row.status, row.T, row.iterations = True, sol.status, sol.t_final, sol.iterations
    row.build_s, row.solve_all = statistics.median(builds), solves
    row.solve_s = statistics.median(solves)
    row.replay_phi_T = replay(sol).final_angle  # φ_replay(T): the target is 0 (backed off by sol.phi_backoff)
    trans = transcribe(case.problem, opts)
    row.n_vars, row.n_cons = int(trans.lbx.size), int(trans.lbg.size)
    return row


# --- rockit -------------------------------------------------------------------------------------------


def rockit_available() -> str | None:
    try:
        import rockit  # noqa: F401
    except Exception as exc:  # any import failure means: skip the peer
        return one_line(exc)
    return None


def run_rockit(case: Case, repeats: int, hessian: str) -> Row:
    from rockit import DirectCollocation, FreeTime, Ocp

    name = "rockit" if hessian == "limited-memory" else "rockit-exact"
    row = Row(name, case.model_name, case.N, "radau-3")
    model, p, prob, g = MODELS[case.model_name], KneeParameters(), case.problem, case.guess
    F = ode_function(model, prob.smoothing)
    started = time.perf_counter()
    ocp = Ocp(T=FreeTime(0.3))
    xs = [ocp.state(scale=model.scale(s)) for s in model.state_names]
    u = ocp.control()
    X = ca.vertcat(*xs)
    xdot = F(X, u, ca.DM(p.vector()))
    for i, x in enumerate(xs):
        ocp.set_der(x, xdot[i])
    ocp.subject_to(ocp.at_t0(X) == ca.DM(prob.initial_state()))
    for name_, value in prob.terminal.items():
        ocp.subject_to(ocp.at_tf(xs[model.index(name_)]) == value)
    ocp.subject_to(0 <= (u <= 1))
    ocp.subject_to(xs[model.index("phi")] >= 0)
    ocp.subject_to(xs[model.index("phi")] >= 0, grid="integrator_roots")  # at every collocation point, as ours
    ia = model.index("a")
    ocp.subject_to(0 <= (xs[ia] <= 1))
    ocp.subject_to(0 <= (xs[ia] <= 1), grid="integrator_roots")
    if "lm" in model.state_names:
        il = model.index("lm")
        lo, hi = fibre_length_range(p)
        ocp.subject_to(lo <= (xs[il] <= hi))
        ocp.subject_to(lo <= (xs[il] <= hi), grid="integrator_roots")
    ft = prob.final_time
    ocp.subject_to(ft.lower <= (ocp.T <= ft.upper))
    ocp.add_objective(ocp.T)
    ipopt = {**IPOPT_COMMON, "print_level": 0, "sb": "yes", "hessian_approximation": hessian}
    ocp.solver(
        "ipopt", {"expand": True, "print_time": False, "record_time": True, "error_on_fail": False, "ipopt": ipopt}
    )
    ocp.method(DirectCollocation(N=case.N, M=1, degree=3, scheme="radau"))
    # the shared guess, as functions of time on rockit's grid (states) and per interval (control)
    ocp.set_initial(ocp.T, g.T)
    for i, x in enumerate(xs):
        ocp.set_initial(x, ca.interpolant(f"guess_{i}", "linear", [case.point_times], g.X[i])(ocp.t))
    ocp.set_initial(u, np.asarray(g.U, dtype=float)[0])
    setup = time.perf_counter() - started

    check_rockit_ode(ocp, F, model)

    solves, sol, stats = [], None, {}
    for k in range(repeats):
        t0 = time.perf_counter()
        with quiet_fds():
            sol = ocp.solve()
        wall = time.perf_counter() - t0
        stats = ocp._method.opti.stats()
        solves.append(float(stats["t_wall_total"]))
        if k == 0:
            row.build_s = setup + wall - solves[0]
    row.solve_all, row.solve_s = solves, statistics.median(solves)
    row.status, row.iterations = str(stats["return_status"]), int(stats["iter_count"])
    row.converged = bool(stats.get("success", False))
    row.T = float(sol.value(ocp.T))
    row.n_vars, row.n_cons = int(ocp._method.opti.nx), int(ocp._method.opti.ng)
    t_grid, n_grid = sol.sample(u, grid="control")
    t_grid, n_grid = np.asarray(t_grid, dtype=float), np.asarray(n_grid, dtype=float).ravel()
    row.replay_phi_T = replay_phi_T(case.model_name, t_grid, n_grid[: case.N], row.T)
    if not row.converged:
        row.note = "IPOPT did not converge"
    return row


def check_rockit_ode(ocp: Any, F: ca.Function, model: Any) -> None:
    """rockit's own ODE function (what its transcription calls) equals ours at random states."""
    f_rk = ocp._ode()
    rng = np.random.default_rng(1)
    pv = KneeParameters().vector()
    for _ in range(20):
        x = np.array([rng.uniform(-1, 1) * model.scale(s) for s in model.state_names])
        x[model.index("a")] = rng.uniform(0, 1)
        if "lm" in model.state_names:
            x[model.index("lm")] = rng.uniform(0.06, 0.15)
        n = rng.uniform(0, 1)
        got = np.asarray(f_rk(x=x, u=n, z=ca.DM(0, 1), p=ca.DM(0, 1), t=0.0)["ode"]).ravel()
        ref = np.asarray(F(x, n, pv)).ravel()
        if not np.all(np.abs(got - ref) <= CHECK_TOL * np.maximum(1.0, np.abs(ref))):
            raise RuntimeError(f"rockit's ODE differs from ode_function at x={x}, n={n}: {got} vs {ref}")


# --- opty: the smoothed models in SymPy, generated from ode_function -----------------------------------------

BENCH_MODELS = ("complete", "minimal")
"""The models ``--models`` offers: :func:`check_states` knows their state layouts."""


def control_inputs(F: ca.Function) -> list[tuple[str, int]]:
    """Name and size of each input of ``F`` other than the states ``x`` and the parameters ``p``."""
    return [(F.name_in(i), F.size1_in(i)) for i in range(F.n_in()) if F.name_in(i) not in ("x", "p")]


def sympy_ode(F: ca.Function, states: list[Any], controls: list[list[Any]]) -> list[Any]:
    """``F(x, u, p)`` of ``ode_function`` as SymPy expressions of ``states`` and ``controls`` (one list per entry
    of :func:`control_inputs`), the parameters as numbers; translated instruction by instruction."""
    from casadi_to_sympy import casadi_to_sympy

    given = iter(controls)
    args = [
        states if F.name_in(i) == "x" else KneeParameters().vector() if F.name_in(i) == "p" else next(given)
        for i in range(F.n_in())
    ]
    (xdot,) = casadi_to_sympy(F, args)
    return list(xdot)


def check_states(model_name: str, rng: np.random.Generator) -> list[tuple[np.ndarray, float]]:
    """About 20 random states plus states inside each smoothing window of the model, with an input each."""
    model, p, s = MODELS[model_name], KneeParameters(), min_time_smoothing(model_name)
    fo = outputs_function(model, s)
    names = list(fo.name_out())
    out: list[tuple[np.ndarray, float]] = []

    def window(eps: float) -> float:
        return rng.uniform(-0.9, 0.9) * eps

    if model_name == "minimal":
        for _ in range(20):
            out.append((np.array([rng.uniform(0, 2), rng.uniform(-25, 25), rng.uniform(0, 1)]), rng.uniform(0, 1)))
        phi_of_lm = lambda lm: (lm + p.lts - p.l0) / p.rp  # noqa: E731
        vel = p.Vmax / p.rp
        special = [
            [phi_of_lm(p.lms + window(s.length)), 1.0, 0.5],  # Fp kink at lms
            [phi_of_lm(p.lmc + window(s.length)), 1.0, 0.5],  # Fp kink at lmc
            [phi_of_lm(p.lmopt * (1 + p.w)) + window(s.velocity), 1.0, 0.5],  # Fl floor
            [1.0, window(s.velocity) * vel, 0.3],  # cube root near 0
            [1.0, (1 + window(s.velocity)) * vel, 0.3],  # Fv saturation at +Vmax
            [1.0, (-1 + window(s.velocity)) * vel, 0.3],  # Fv saturation at −Vmax
        ]
        for x in special:
            out.append((np.array(x), rng.uniform(0, 1)))
        for _ in range(3):  # the τ switch: n − a inside its window
            a = rng.uniform(0.1, 0.9)
            out.append((np.array([1.0, -3.0, a]), a + window(s.activation)))
        for _ in range(3):  # max(0, Fact + Fp + Fd) inside its window: solve for the activation
            phi, phi_dot = rng.uniform(0.2, 1.5), rng.uniform(-5, 5)
            o1 = dict(zip(names, fo([phi, phi_dot, 1.0], 0.0, p.vector()), strict=True))
            a = (window(s.force) - float(o1["Fp"]) - float(o1["Fd"])) / float(o1["Fact"])
            out.append((np.array([phi, phi_dot, a]), 0.5))
        return out
    for _ in range(20):
        x = [rng.uniform(0, 2), rng.uniform(-25, 25), rng.uniform(-100, 4000), rng.uniform(0.06, 0.15)]
        out.append((np.array([*x, rng.uniform(-0.7, 0.7), rng.uniform(0, 1)]), rng.uniform(0, 1)))
    Ftc = p.Ftc
    base = [1.0, -2.0, 500.0, 0.1, -0.2, 0.5]
    tweaks = [
        (2, window(s.force)),  # Kt switch at Ft = 0
        (2, Ftc + window(s.force)),  # Kt clip at Ftc
        (3, p.lms + window(s.length)),  # Fp kink at lms
        (3, p.lmc + window(s.length)),  # Fp kink at lmc
        (3, p.lmopt * (1 - p.w) * (1 + window(s.velocity))),  # Fl floor
        (4, window(s.velocity) * p.Vmax),  # cube root near 0
        (4, (1 + window(s.velocity)) * p.Vmax),  # Fv saturation
        (4, (-1 + window(s.velocity)) * p.Vmax),
        (5, window(s.activation)),  # clip of a (series modulation; off by default)
        (5, 1 + window(s.activation)),
    ]
    for i, v in tweaks:
        x = np.array(base)
        x[i] = v
        out.append((x, rng.uniform(0, 1)))
    for _ in range(3):
        x = np.array(base)
        out.append((x, x[5] + window(s.activation)))
    return out


def verify_sympy_model(model_name: str) -> tuple[float, int]:
    """Largest relative difference of the generated SymPy model from ``ode_function(model, s)`` (the problem's
    smoothing) at :func:`check_states`. Raises if it exceeds the tolerance."""
    import sympy as sm

    model, p, s = MODELS[model_name], KneeParameters(), min_time_smoothing(model_name)
    F = ode_function(model, s)
    if [size for _, size in control_inputs(F)] != [1]:
        raise ValueError(f"{F.name()} has inputs {control_inputs(F)}; this benchmark drives one scalar input")
    xs = list(sm.symbols(f"x0:{model.n_states}", real=True))
    us = [list(sm.symbols(f"{name}_0:{size}", real=True)) for name, size in control_inputs(F)]
    f_sym = sm.lambdify([xs, *us], sympy_ode(F, xs, us), "numpy", cse=True)
    worst, states = 0.0, check_states(model_name, np.random.default_rng(0))
    for x, u in states:
        ref = np.asarray(F(x, u, p.vector())).ravel()
        with np.errstate(all="ignore"):  # numpy's select evaluates the unselected pieces too
            got = np.array([float(v) for v in f_sym(x, [u])])
        err = float(np.max(np.abs(got - ref) / np.maximum(1.0, np.abs(ref))))
        worst = max(worst, err)
        if not err <= CHECK_TOL:
            raise RuntimeError(f"SymPy {model_name} model differs from ode_function by {err:.2e} at x={x}, n={u}")
    return worst, len(states)


def opty_available() -> str | None:
    try:
        import cyipopt  # noqa: F401
        import opty  # noqa: F401
        import sympy  # noqa: F401
    except Exception as exc:  # any import failure means: skip the peer
        return one_line(exc)
    return None


def _patch_opty_printer() -> None:
    """opty's C printer appends ``_`` to every printed function, which breaks ``Heaviside`` (the derivative of
    Min/Max) and prints ``false``/``true`` undeclared; print both as plain C expressions. It also declares each
    common subexpression as ``double <assignment>``, which SymPy prints as an ``if`` statement when the value is
    a ``Piecewise`` (the generated models' ``if_else``); print those assignments with C's conditional operator.
    Comparisons get a zero derivative and ``DiracDelta`` (the derivative of ``sign``) prints as 0, as in CasADi."""
    import opty.utils as ou
    import sympy as sm

    def heaviside(self: Any, expr: Any) -> str:
        arg = self._print(expr.args[0])
        return f"(({arg}) > 0 ? 1.0 : (({arg}) < 0 ? 0.0 : 0.5))"

    def conditional(self: Any, expr: Any) -> str:
        text = "NAN"
        for value, cond in reversed(expr.args):
            text = (
                f"({self._print(value)})"
                if cond is sm.true
                else f"(({self._print(cond)}) ? ({self._print(value)}) : {text})"
            )
        return text

    assignment = ou.OptyC99CodePrinter._print_Assignment

    def assign(self: Any, expr: Any) -> str:
        if isinstance(expr.rhs, sm.Piecewise):
            return f"{self._print(expr.lhs)} = {conditional(self, expr.rhs)};"
        return assignment(self, expr)

    ou.OptyC99CodePrinter._print_Heaviside = heaviside
    ou.OptyC99CodePrinter._print_BooleanFalse = lambda self, expr: "0"
    ou.OptyC99CodePrinter._print_BooleanTrue = lambda self, expr: "1"
    ou.OptyC99CodePrinter._print_Piecewise = conditional
    ou.OptyC99CodePrinter._print_DiracDelta = lambda self, expr: "0.0"  # sign's derivative, 0 as in CasADi's
    # opty's Jacobian differentiates every common subexpression, the conditions too: a comparison's derivative is
    # 0 (where it is defined), as in CasADi's differentiation of the same function
    sm.core.relational.Relational.diff = lambda self, *symbols, **kwargs: sm.S.Zero
    if not getattr(assignment, "_bench_patched", False):
        assign._bench_patched = True  # type: ignore[attr-defined]
        ou.OptyC99CodePrinter._print_Assignment = assign


def run_opty(case: Case, repeats: int) -> Row:
    import sympy as sm
    import sympy.physics.mechanics as me
    from opty import Problem

    _patch_opty_printer()
    row = Row("opty", case.model_name, case.N, "backward-euler")
    model, p, s, N, g = MODELS[case.model_name], KneeParameters(), case.problem.smoothing, case.N, case.guess
    started = time.perf_counter()
    t = sm.Symbol("t", real=True)
    h = sm.Symbol("h", positive=True)
    states = [sm.Function(name)(t) for name in model.state_names]
    F = ode_function(model, s)
    ((input_name, _),) = control_inputs(F)  # one scalar input (verify_sympy_model checked it)
    n = sm.Function(input_name)(t)
    rhs = sympy_ode(F, states, [[n]])
    eom = sm.Matrix([x.diff(t) - r for x, r in zip(states, rhs, strict=True)])
    x0 = case.problem.initial_state()
    inst = [x.func(0 * h) - float(v) for x, v in zip(states, x0, strict=True)]
    inst += [states[model.index(k)].func(N * h) - float(v) for k, v in case.problem.terminal.items()]
    ft = case.problem.final_time
    bounds = {states[model.index("phi")]: (0.0, 10.0), states[model.index("a")]: (0.0, 1.0), n: (0.0, 1.0)}
    bounds[h] = (ft.lower / N, ft.upper / N)
    if "lm" in model.state_names:
        bounds[states[model.index("lm")]] = fibre_length_range(p)

    def obj(free: np.ndarray) -> float:
        return N * free[-1]

    def obj_grad(free: np.ndarray) -> np.ndarray:
        grad = np.zeros_like(free)
        grad[-1] = N
        return grad

    with tempfile.TemporaryDirectory(prefix="opty_") as tmp, quiet_fds():
        prob = Problem(
            obj, obj_grad, eom, states, N + 1, h, instance_constraints=inst, bounds=bounds, time_symbol=t, tmp_dir=tmp
        )
    row.build_s = time.perf_counter() - started
    me.dynamicsymbols._t = sm.Symbol("t")  # opty sets SymPy's global time symbol; leave it as it was
    check_opty_constraints(prob, model, N)
    for key, value in {**IPOPT_COMMON, "print_level": 0, "sb": "yes"}.items():
        prob.add_option(key, value)

    # the shared guess at the nodes (the first LGR point of each interval is the mesh node)
    Xn = np.asarray(g.X)[:, :: (case.point_times.size - 1) // N]
    U = np.asarray(g.U, dtype=float)[0]
    free0 = np.concatenate([Xn.ravel(), [U[0]], U, [g.T / N]])
    solves, sol, info = [], None, {}
    for _ in range(repeats):
        prob.obj_value = []
        t0 = time.perf_counter()
        with quiet_fds():
            sol, info = prob.solve(free0.copy())
        solves.append(time.perf_counter() - t0)
    assert sol is not None
    row.solve_all, row.solve_s = solves, statistics.median(solves)
    row.iterations = len(prob.obj_value) - 1  # the callback also runs at iteration 0
    status = int(info["status"])
    row.status = info["status_msg"].decode() if isinstance(info["status_msg"], bytes) else str(info["status_msg"])
    row.status = {0: "Solve_Succeeded", 1: "Solved_To_Acceptable_Level"}.get(status, f"status {status}")
    row.converged = status in (0, 1)
    row.T = N * float(sol[-1])
    row.n_vars, row.n_cons = int(prob.num_free), int(prob.num_constraints)
    ns = model.n_states
    u_nodes = sol[ns * (N + 1) : ns * (N + 1) + N + 1]
    t_mesh = np.linspace(0.0, row.T, N + 1)
    row.replay_phi_T = replay_phi_T(case.model_name, t_mesh, u_nodes[1:], row.T)  # backward Euler: n_{k+1}
    if not row.converged:
        row.note = "IPOPT did not converge"
    return row


def check_opty_constraints(prob: Any, model: Any, N: int) -> None:
    """opty's compiled constraints equal backward-Euler residuals ``(x_k − x_{k−1})/h − F(x_k, n_k)`` of ours."""
    rng = np.random.default_rng(2)
    ns = model.n_states
    X = np.array([rng.uniform(-1, 1, N + 1) * model.scale(s) for s in model.state_names])
    X[model.index("a")] = rng.uniform(0, 1, N + 1)
    if "lm" in model.state_names:
        X[model.index("lm")] = rng.uniform(0.06, 0.15, N + 1)
    U = rng.uniform(0, 1, N + 1)
    h = 0.3 / N
    con = np.asarray(prob.con(np.concatenate([X.ravel(), U, [h]])))[: ns * N].reshape(ns, N)
    F = ode_function(model, min_time_smoothing(model.name)).map(N)
    ref = (X[:, 1:] - X[:, :-1]) / h - np.asarray(
        F(X[:, 1:], U[1:].reshape(1, -1), np.tile(KneeParameters().vector(), (N, 1)).T)
    )
    err = float(np.max(np.abs(con - ref) / np.maximum(1.0, np.abs(ref))))
    if not err <= CHECK_TOL:
        raise RuntimeError(f"opty's compiled {model.name} constraints differ from ode_function by {err:.2e}")


# --- table, CSV, plot -------------------------------------------------------------------------------------

COLUMNS = (
    "tool",
    "model",
    "N",
    "scheme",
    "converged",
    "T [s]",
    "iter",
    "build [s]",
    "solve [s]",
    "phi(T) replay",
    "ratio",
    "ms/iter",
    "NLP vars/cons",
)


def fmt(row: Row) -> list[str]:
    def num(v: float, spec: str) -> str:
        return "-" if not math.isfinite(v) else format(v, spec)

    return [
        row.tool,
        row.model,
        str(row.N),
        row.scheme,
        "yes" if row.converged else "NO",
        num(row.T, ".5f"),
        str(row.iterations) if row.iterations >= 0 else "-",
        num(row.build_s, ".2f"),
        num(row.solve_s, ".3f"),
        num(row.replay_phi_T, "+.2e"),
        num(row.ratio, ".2f"),
        num(1e3 * row.solve_s / row.iterations if row.iterations > 0 else math.nan, ".1f"),
        f"{row.n_vars}/{row.n_cons}" if row.n_vars >= 0 else "-",
    ]


def table(rows: list[Row]) -> str:
    cells = [list(COLUMNS)] + [fmt(r) for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(COLUMNS))]
    lines = [
        "  ".join(c.rjust(w) if i >= 4 else c.ljust(w) for i, (c, w) in enumerate(zip(cell, widths, strict=True)))
        for cell in cells
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    for r in rows:
        if r.note:
            lines.append(f"  note: {r.tool} {r.model} N={r.N}: {r.note}")
    return "\n".join(lines)


def write_csv(path: str, rows: list[Row]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        [
            "tool",
            "model",
            "N",
            "scheme",
            "converged",
            "status",
            "T_s",
            "iterations",
            "build_s",
            "solve_s",
            "solve_s_repeats",
            "replay_phi_T_rad",
            "solve_ratio_vs_ours",
            "ms_per_iteration",
            "nlp_variables",
            "nlp_constraints",
            "note",
        ]
    )
    for r in rows:
        w.writerow(
            [
                r.tool,
                r.model,
                r.N,
                r.scheme,
                r.converged,
                r.status,
                f"{r.T:.8g}",
                r.iterations,
                f"{r.build_s:.4g}",
                f"{r.solve_s:.4g}",
                ";".join(f"{v:.4g}" for v in r.solve_all),
                f"{r.replay_phi_T:.4g}",
                f"{r.ratio:.4g}",
                f"{1e3 * r.solve_s / r.iterations:.4g}" if r.iterations > 0 else "nan",
                r.n_vars,
                r.n_cons,
                r.note,
            ]
        )
    write_atomic(path, lambda handle: handle.write(buf.getvalue().encode("utf-8")))


def write_plot(path: str, rows: list[Row], models: list[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(1, len(models), figsize=(5.5 * len(models), 4.2), squeeze=False)
    markers = {"ours": "o", "rockit": "s", "rockit-exact": "D", "opty": "^"}
    for ax, model in zip(axes[0], models, strict=True):
        for tool in TOOLS:
            pts = sorted((r.N, r.solve_s, r.converged) for r in rows if r.tool == tool and r.model == model)
            pts = [q for q in pts if math.isfinite(q[1])]
            if not pts:
                continue
            line = ax.plot([q[0] for q in pts], [q[1] for q in pts], marker=markers[tool], label=tool)[0]
            bad = [q for q in pts if not q[2]]
            if bad:
                ax.plot(
                    [q[0] for q in bad],
                    [q[1] for q in bad],
                    "x",
                    color="red",
                    markersize=10,
                    label=f"{tool}: not converged",
                )
            line.set_markerfacecolor(line.get_color())
        ax.set_xscale("log")
        ax.set_yscale("log")
        ns = sorted({r.N for r in rows if r.model == model})
        ax.set_xticks(ns, [str(v) for v in ns])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("mesh intervals N")
        ax.set_ylabel("IPOPT solve time [s] (median)")
        ax.set_title(f"minimum-time extension, {model} model")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(path, lambda handle: handle.write(buf.getvalue()))


# --- main -----------------------------------------------------------------------------------------------------


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", nargs="+", default=["minimal", "complete"], choices=BENCH_MODELS)
    ap.add_argument("--nodes", nargs="+", type=int, default=[50, 100, 200], help="mesh intervals N")
    ap.add_argument("--repeats", type=int, default=3, help="solves per (tool, model, N); the median is reported")
    ap.add_argument("--tools", nargs="+", default=list(DEFAULT_TOOLS), choices=TOOLS)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results"))
    args = ap.parse_args(argv)
    if args.repeats < 1 or any(v < 2 for v in args.nodes):
        ap.error("--repeats must be >= 1 and every --nodes value >= 2")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    tools = list(dict.fromkeys(args.tools))
    skipped: dict[str, str] = {}
    for tool, check in (("rockit", rockit_available), ("opty", opty_available)):
        if tool in tools or (tool == "rockit" and "rockit-exact" in tools):
            reason = check()
            if reason:
                skipped[tool] = reason
    for tool, reason in skipped.items():
        print(f"skipping {tool}: it does not import ({reason})")
    if "rockit" in skipped:
        tools = [t for t in tools if not t.startswith("rockit")]
    tools = [t for t in tools if t not in skipped]

    opty_models: set[str] = set()
    if "opty" in tools:
        for model in args.models:
            try:
                worst, count = verify_sympy_model(model)
            except Exception as exc:  # a model that disagrees (or fails to build) is not benchmarked
                print(f"opty: not benchmarking the {model} model: {one_line(exc)}")
                continue
            opty_models.add(model)
            print(
                f"opty: SymPy {model} model matches ode_function(model, its smoothing) at {count} states "
                f"(largest relative difference {worst:.1e})"
            )

    rows: list[Row] = []
    for model in args.models:
        for N in args.nodes:
            case = make_case(model, N)
            print(
                f"{model} N={N}: shared initial guess T={case.guess.T:.4f} s ({case.guess_s:.2f} s to compute)",
                flush=True,
            )
            for tool in tools:
                if tool == "opty" and model not in opty_models:
                    continue
                started = time.perf_counter()
                try:
                    if tool == "ours":
                        row = run_ours(case, args.repeats)
                    elif tool == "opty":
                        row = run_opty(case, args.repeats)
                    else:
                        row = run_rockit(case, args.repeats, "exact" if tool == "rockit-exact" else "limited-memory")
                except Exception as exc:  # one failing peer run must not stop the benchmark
                    traceback.print_exc(limit=3)
                    row = Row(tool, model, N, "-", note=f"failed: {one_line(exc)}")
                print(
                    f"  {tool:12s} T={row.T:.5f} iter={row.iterations} build={row.build_s:.2f} s "
                    f"solve={row.solve_s:.3f} s ({time.perf_counter() - started:.0f} s in all) {row.status}",
                    flush=True,
                )
                rows.append(row)
    ours = {(r.model, r.N): r.solve_s for r in rows if r.tool == "ours" and r.converged}
    for r in rows:
        if (r.model, r.N) in ours:
            r.ratio = r.solve_s / ours[(r.model, r.N)]
    print()
    print(table(rows))
    os.makedirs(args.out, exist_ok=True)
    csv_path, png_path = os.path.join(args.out, "min_time.csv"), os.path.join(args.out, "min_time.png")
    write_csv(csv_path, rows)
    write_plot(png_path, rows, args.models)
    print(f"\nwrote {csv_path} and {png_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
