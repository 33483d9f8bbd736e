"""Two-input minimum-time extension (quadriceps and a free hamstrings antagonist) solved by FATROP on a stage-form
LGR-3 transcription, against our default solve, timed in the same run (issue 14: "a two-input min-time solve at
N = 100 in under 2 s on every model"; could a structure-exploiting OCP solver get there?).

Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_fatrop.py [--models complete reduced] [--nodes 100] [--repeats 1]
        [--out benchmarks/results/fatrop.txt] [--convexify eigen-clip] [--stage-hessian exact]

Per model (``M+hamstrings``, at the target of ``benchmarks/bench_antagonist.py``: ``φ(T) = 0`` on the minimal
model, 0.05 rad on the others), three rows:

- ``ours``: ``ocp.solve`` with the defaults of ``kneeocp solve min-time`` from :class:`problems.min_time.BrakeGuess`
  (the ``brake`` row of ``bench_antagonist.py``), the baseline;
- ``fatrop``: the same problem as a stage-form CasADi ``Opti`` problem (below) solved by FATROP, exact Hessian;
- ``ipopt``: that stage-form problem solved by IPOPT with our :class:`ocp.IpoptSettings` options (L-BFGS, MUMPS).

The stage-form problem is built from the problem and from our own transcription of it on the same adapted mesh
(:func:`ocp.solve.mesh_layout`, :func:`ocp.collocation.transcribe`): the mesh fractions, the scaled variables and
their bounds (the model's, the problem's, the initial state and the terminal target, read off the transcription's
``lbx``/``ubx``), the time scale, the objective ``T/time_scale``, the start point (the brake guess, packed as ours)
and the model's smoothed ODE (:func:`dynamics.ode_function`) with the scheme's derivative matrix for the defects.
Stage ``k`` has the state ``x_k`` (the node's scaled states and the scaled final time ``T_k``, kept constant by the
dynamics) and the control ``u_k`` (the interval's inputs and its three collocation states); its constraints are, in
this order, the gap ``x_{k+1} = (c_3, T_k)`` (the last collocation state is the next node), the bounds on ``x_k``
(at stage 0 the initial state and the bounds on ``T``), the three defects and the bounds on ``u_k``. FATROP's
automatic structure detection accepts the problem only with the variables declared in stage order
(``x_0, u_0, x_1, u_1, …``) and each stage's gap constraint declared first. Unlike ours it has no control
regularisation (``Σ (u_k − u_{k−1})²`` couples two stages) and no guard re-solve.

``wall`` is the whole call (mesh, transcription, guess, building the solver, the solve; ours also its guard replay),
``solver`` the solver call's seconds (ours: IPOPT's over every stage; the stage form: CasADi's ``t_wall_total``), split
into ``hess`` (CasADi's exact-Hessian function) and, for FATROP, its own ``steps`` (the search directions, its Riccati
recursion in place of MUMPS) and ``evals`` (every function evaluation with its copy into the stage blocks); ``Hessians``
counts the Hessian evaluations, which include FATROP's restoration iterations (its ``iter`` does not). Seconds are
medians of ``--repeats``; a failed solve is timed once. ``replay miss`` is ``φ(T)`` of the exact (unsmoothed) model
integrated under the optimum's piecewise-constant inputs with ``ocp.replay``'s integrator settings, minus the target.
Nothing is tuned: FATROP gets ``tol = 1e-8`` and ``max_iter = 3000`` (IPOPT's), its other options at their defaults.
``--convexify`` passes CasADi's ``convexify_strategy`` to FATROP (its Hessian made positive definite before FATROP sees
it); ``--stage-hessian exact`` solves the stage form by IPOPT with the exact Hessian, FATROP's, to tell the Hessian's
part from the solver's.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from dynamics import KneeParameters, PiecewiseConstant, ode_function, simulate
from ocp import LGR, CollocationOptions, IpoptSettings, OcpProblem, SolveFailed, solve
from ocp.atomic import write_text_atomic
from ocp.collocation import Transcription, transcribe
from ocp.replay import DEFAULTS as REPLAY_DEFAULTS
from ocp.solve import mesh_layout
from problems.min_time import BrakeGuess
from problems.registry import get_problem
from problems.settings import ProblemSettings

MODELS = ("complete", "simplified_complete", "reduced", "minimal")
TARGETS = {"minimal": 0.0, "complete": 0.05, "simplified_complete": 0.05, "reduced": 0.05}
"""[rad] The target each model reaches with the antagonist (as in ``benchmarks/bench_antagonist.py``)."""

GOAL_S = 2.0
"""[s] The issue's figure for a two-input solve at N = 100."""

FATROP_OPTIONS: dict[str, Any] = {"tol": 1e-8, "max_iter": 3000, "print_level": 0}
"""FATROP's own options (IPOPT's ``tol`` and ``max_iter``); it has no Hessian approximation (``hessian_approximation``
is rejected: "Fatrop option not supported") and only a monotone barrier update."""


@dataclass(frozen=True)
class Timing:
    """Median wall and solver seconds of the repeats, the optimum's ``T``, iterations and replay, or the failure."""

    wall_s: float
    solver_s: float
    T: float
    iterations: int
    status: str
    success: bool
    replay_phi: float
    parts: tuple[tuple[str, float], ...] = ()
    """Named shares of ``solver_s`` [s] (medians): the exact Hessian's evaluations, FATROP's own split."""
    hessians: int = 0
    """Exact-Hessian evaluations (FATROP counts its restoration iterations only here)."""


def build_problem(model: str, target: float) -> OcpProblem:
    """The min-time problem of ``kneeocp solve min-time --model MODEL --target-angle TARGET``."""
    entry = get_problem("min-time")
    return entry.build(model, KneeParameters(), "", None, ProblemSettings(target_angle=target))


def time_ours(problem: OcpProblem, options: CollocationOptions, repeats: int) -> Timing:
    """``repeats`` default solves of ``problem`` from the brake guess (the baseline)."""
    walls: list[float] = []
    ipopts: list[float] = []
    sol = None
    for _ in range(repeats):
        started = time.perf_counter()
        try:
            sol = solve(problem, options, BrakeGuess())
        except SolveFailed as exc:
            wall = time.perf_counter() - started
            nan = float("nan")
            return Timing(wall, exc.wall_time_s, nan, exc.iterations, exc.status, False, nan)
        walls.append(time.perf_counter() - started)
        ipopts.append(sol.wall_time_s)
    assert sol is not None
    phi = sol.replay_report.final_angle if sol.replay_report is not None else float("nan")
    return Timing(
        statistics.median(walls),
        statistics.median(ipopts),
        sol.t_final,
        sol.iterations,
        sol.status,
        True,
        phi,
    )


def _bound(opti: ca.Opti, v: Any, lo: np.ndarray, hi: np.ndarray) -> None:
    """``lo ≤ v ≤ hi`` entry by entry: equalities where ``lo = hi``, one- or two-sided bounds where finite."""
    groups: dict[str, list[int]] = {"eq": [], "both": [], "lo": [], "hi": []}
    for i, (a, b) in enumerate(zip(lo, hi, strict=True)):
        if a == b:
            groups["eq"].append(i)
        elif np.isfinite(a) and np.isfinite(b):
            groups["both"].append(i)
        elif np.isfinite(a):
            groups["lo"].append(i)
        elif np.isfinite(b):
            groups["hi"].append(i)

    def pick(idx: list[int]) -> Any:
        return ca.vertcat(*(v[i] for i in idx))

    if groups["eq"]:
        opti.subject_to(pick(groups["eq"]) == ca.DM(lo[groups["eq"]]))
    if groups["both"]:
        opti.subject_to(opti.bounded(ca.DM(lo[groups["both"]]), pick(groups["both"]), ca.DM(hi[groups["both"]])))
    if groups["lo"]:
        opti.subject_to(pick(groups["lo"]) >= ca.DM(lo[groups["lo"]]))
    if groups["hi"]:
        opti.subject_to(pick(groups["hi"]) <= ca.DM(hi[groups["hi"]]))


@dataclass(frozen=True, eq=False)
class StageForm:
    """The stage-form problem: ``opti`` with its node variables ``xs`` (scaled states, ``T/time_scale``) and
    interval variables ``us`` (inputs, the scaled collocation states), and the transcription it was read from."""

    opti: ca.Opti
    xs: list[Any]
    us: list[Any]
    trans: Transcription


def stage_form(problem: OcpProblem, options: CollocationOptions) -> StageForm:
    """The stage-form LGR transcription of ``problem`` (see the module docstring), started at the brake guess."""
    scheme = options.scheme
    if not isinstance(scheme, LGR):
        raise ValueError(f"the stage form is written for an LGR scheme, got {scheme}")
    guess = BrakeGuess()
    layout, run = mesh_layout(problem, options, guess)
    trans = transcribe(problem, options, layout)
    if trans.step_index is None or trans.g_blocks["terminal"].stop > trans.g_blocks["dynamics"].stop:
        raise ValueError("the stage form takes a free final time and terminal conditions on states only")
    g0 = guess.make(trans, run)
    w0 = trans.pack(g0.X, g0.U, g0.T)
    model = problem.model
    ns, nu, m, N = model.n_states, model.n_inputs, scheme.m, trans.n_intervals
    S = ca.DM(model.state_scale)
    frac = layout.array()
    D = scheme.derivative[:, 1:]  # D[r, j - 1] = dℓ_r/dτ(τ_j): the defects' weights of the interval's points
    f = ode_function(model, problem.smoothing).map(m, "serial")
    p = ca.repmat(ca.DM(problem.params.vector()), 1, m)
    si, ci = trans.state_index, trans.control_index
    t_lo, t_hi = trans.lbx[trans.step_index[0]], trans.ubx[trans.step_index[0]]

    opti = ca.Opti()
    xs: list[Any] = []
    us: list[Any] = []
    for k in range(N + 1):  # stage order: x0, u0, x1, u1, ...
        xs.append(opti.variable(ns + 1))
        if k < N:
            us.append(opti.variable(nu + m * ns))
    for k in range(N + 1):
        x, Tk = xs[k][:ns], xs[k][ns]
        node = si[:, k * m]
        if k < N:
            c = [us[k][nu + j * ns : nu + (j + 1) * ns] for j in range(m)]
            opti.subject_to(xs[k + 1] == ca.vertcat(c[-1], Tk))  # the gap first
        _bound(opti, x, trans.lbx[node], trans.ubx[node])  # at stage 0 the initial state
        if k == 0:
            opti.subject_to(opti.bounded(t_lo, Tk, t_hi))
        if k == N:
            continue
        u = us[k][:nu] * trans.input_scale[k]
        points = ca.horzcat(x, *c) * ca.repmat(S, 1, m + 1)  # physical states at τ_0 ... τ_m
        h = Tk * trans.time_scale * frac[k]
        F = f(points[:, 1:], ca.repmat(u, 1, m), p)
        opti.subject_to(ca.vec((ca.mtimes(points, ca.DM(D)) - h * F) / ca.repmat(S, 1, m)) == 0)
        for j in range(m - 1):  # the interior points (the last is the next node, bounded there)
            pt = si[:, k * m + j + 1]
            _bound(opti, c[j], trans.lbx[pt], trans.ubx[pt])
        _bound(opti, us[k][:nu], trans.lbx[ci[:, k]], trans.ubx[ci[:, k]])
    opti.minimize(xs[0][ns])  # T/time_scale, the cost of MinimizeFinalTime
    for k in range(N + 1):
        opti.set_initial(xs[k], np.concatenate([w0[si[:, k * m]], [w0[trans.step_index[min(k, N - 1)]]]]))
        if k < N:
            opti.set_initial(us[k], np.concatenate([w0[ci[:, k]], w0[si[:, k * m + 1 : k * m + m + 1]].T.ravel()]))
    return StageForm(opti, xs, us, trans)


def replay_phi(form: StageForm, sol: Any) -> float:
    """``φ(T)`` of the exact model under the optimum's piecewise-constant inputs (``ocp.replay``'s settings)."""
    trans = form.trans
    problem, model = trans.problem, trans.problem.model
    T = float(sol.value(form.xs[0][-1])) * trans.time_scale
    U = np.array([np.asarray(sol.value(u[: model.n_inputs])).ravel() for u in form.us]).T * trans.input_scale
    nodes = trans.point_times(T)[:: trans.scheme.m]
    lo = np.array([model.input_bounds()[n][0] for n in model.input_names])[:, None]
    hi = np.array([model.input_bounds()[n][1] for n in model.input_names])[:, None]
    U = np.clip(U, lo, hi)
    controls = {n: PiecewiseConstant(nodes, U[i]) for i, n in enumerate(model.input_names)}
    method, rtol, atol_scale = REPLAY_DEFAULTS
    traj = simulate(
        model,
        problem.params,
        controls,
        T,
        problem.initial_state(),
        method=method,
        rtol=rtol,
        atol_scale=atol_scale,
        smoothing=None,
    )
    return float(traj.state_at(np.array([T]))[model.index("phi"), 0])


NLPSOL_OPTIONS: dict[str, Any] = {"expand": True, "print_time": False, "record_time": True}
"""CasADi's options of both stage-form solvers: expanded to SX as ours, the solver call timed (``t_wall_total``)."""


def solver_parts(stats: dict[str, Any]) -> dict[str, float]:
    """Shares of the solver call [s] from ``Opti.stats()``: CasADi's exact-Hessian function (``hess``); for FATROP
    also its own split, the search directions (``steps``, the Riccati recursion that replaces MUMPS) and every
    function evaluation with its copy into the stage blocks (``evals``)."""
    parts = {}
    if "t_wall_nlp_hess_l" in stats:
        parts["hess"] = float(stats["t_wall_nlp_hess_l"])
    own = stats.get("fatrop")
    if own:
        parts["steps"] = float(own["compute_sd_time"])
        parts["evals"] = sum(float(v) for k, v in own.items() if k.startswith("eval_") and k.endswith("_time"))
    return parts


def solver_status(stats: dict[str, Any]) -> str:
    """IPOPT's return status, or FATROP's CasADi status with its numeric flag."""
    status = stats.get("return_status", "unknown")
    return status if isinstance(status, str) else f"{stats.get('unified_return_status')}, flag {status}"


def time_stage_form(
    problem: OcpProblem, options: CollocationOptions, solver: str, repeats: int, convexify: str | None = None
) -> Timing:
    """``repeats`` solves of the stage-form problem by ``solver`` (``fatrop`` or ``ipopt`` with ``options.ipopt``);
    ``convexify``: CasADi's ``convexify_strategy`` of FATROP's Hessian (default: none)."""
    walls: list[float] = []
    own: list[float] = []
    parts: list[dict[str, float]] = []
    result: tuple[float, int, str, float, int] = (float("nan"), -1, "", float("nan"), 0)
    for _ in range(repeats):
        started = time.perf_counter()
        form = stage_form(problem, options)
        opti = form.opti
        if solver == "fatrop":
            extra = {} if convexify is None else {"convexify_strategy": convexify}
            opti.solver("fatrop", {**NLPSOL_OPTIONS, **extra, "structure_detection": "auto", "fatrop": FATROP_OPTIONS})
        else:
            opti.solver("ipopt", NLPSOL_OPTIONS, options.ipopt.options())
        try:
            sol = opti.solve()
        except RuntimeError:
            wall = time.perf_counter() - started
            stats = opti.stats()
            return Timing(
                wall,
                float(stats.get("t_wall_total", float("nan"))),
                float("nan"),
                int(stats.get("iter_count", -1)),
                solver_status(stats),
                False,
                float("nan"),
                tuple(solver_parts(stats).items()),
                int(stats.get("n_call_nlp_hess_l", 0)),
            )
        walls.append(time.perf_counter() - started)
        stats = sol.stats()
        own.append(float(stats["t_wall_total"]))
        parts.append(solver_parts(stats))
        T = float(sol.value(form.xs[0][-1])) * form.trans.time_scale
        hessians = int(stats.get("n_call_nlp_hess_l", 0))
        result = (T, int(stats["iter_count"]), solver_status(stats), replay_phi(form, sol), hessians)
    T, iterations, status, phi, hessians = result
    medians = tuple((k, statistics.median(p[k] for p in parts)) for k in parts[0])
    return Timing(statistics.median(walls), statistics.median(own), T, iterations, status, True, phi, medians, hessians)


def _parts(t: Timing) -> str:
    shares = "".join(f", {name} {value:.2f} s" for name, value in t.parts)
    return shares + (f", {t.hessians} Hessians" if t.hessians else "")


def describe(label: str, t: Timing, target: float, baseline: Timing | None = None) -> str:
    if not t.success:
        return (
            f"  {label:<7} FAILED {t.status} after {t.iterations} iterations, {t.wall_s:.2f} s wall, "
            f"solver {t.solver_s:.2f} s{_parts(t)} (timed once)"
        )
    per_iter = 1e3 * t.solver_s / max(t.iterations, 1)
    text = (
        f"  {label:<7} T={t.T:.6f} s iter={t.iterations} wall={t.wall_s:.3f} s solver={t.solver_s:.3f} s "
        f"({per_iter:.1f} ms/iter{_parts(t)}) replay miss {t.replay_phi - target:.1e} rad ({t.status})"
    )
    if baseline is not None and baseline.success:
        text += f"; wall/ours {t.wall_s / baseline.wall_s:.2f}, iter/ours {t.iterations / baseline.iterations:.2f}"
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", default="benchmarks/results/fatrop.txt")
    ap.add_argument(
        "--convexify",
        choices=("regularize", "eigen-reflect", "eigen-clip"),
        help="CasADi's convexify_strategy for FATROP's exact Hessian (default: none)",
    )
    ap.add_argument(
        "--stage-hessian",
        choices=("limited-memory", "exact"),
        default="limited-memory",
        help="IPOPT's Hessian on the stage form (ours keeps L-BFGS)",
    )
    args = ap.parse_args()
    options = CollocationOptions(n_intervals=args.nodes, ipopt=IpoptSettings(print_level=0))
    stage_options = replace(options, ipopt=replace(options.ipopt, hessian=args.stage_hessian))
    lines = [
        f"two-input min-time from the brake guess, N = {args.nodes}, LGR-3, median of {args.repeats}; "
        f"FATROP options {FATROP_OPTIONS}, convexify_strategy {args.convexify or 'none'}; IPOPT on the stage form "
        f"with the {args.stage_hessian} Hessian; ratios against ours in the same run"
    ]
    for name in args.models:
        target = TARGETS[name]
        problem = build_problem(f"{name}+hamstrings", target)
        ours = time_ours(problem, options, args.repeats)
        fatrop = time_stage_form(problem, options, "fatrop", args.repeats, args.convexify)
        ipopt = time_stage_form(problem, stage_options, "ipopt", args.repeats)
        under = [label for label, t in (("ours", ours), ("fatrop", fatrop)) if t.success and t.wall_s < GOAL_S]
        block = [
            f"{name}+hamstrings, target phi(T) = {target:g} rad:",
            describe("ours", ours, target),
            describe("fatrop", fatrop, target, ours),
            describe("ipopt", ipopt, target, ours),
            f"  under {GOAL_S:g} s: {', '.join(under) or 'none'}",
        ]
        print("\n".join(block), flush=True)
        lines += block
    written = write_text_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {written}")


if __name__ == "__main__":
    main()
