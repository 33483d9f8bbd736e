"""Polishing an exact-model shooting's answer (:mod:`ocp.switching`) beyond where SLSQP stops.

SLSQP's forward differences see the simulations' noise, so it stops a little short of an optimum, differently from
each start. Two polishes finish it: :func:`newton_polished` takes Newton steps on central differences with the
active constraints held (a maximum, or a timing on an active bound), and :func:`earliest` finds the earliest final
time at which one terminal condition can be met (a timing off its bounds) as the root of a smooth maximisation.
Both work on the shooting's callables (its cost, path margins and terminal misses in scaled unknowns), not on a
model, so the Newton polish is tested on smooth functions with added noise as well as on the models' shots.
"""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
from scipy.optimize import minimize

from dynamics import Trajectory

from .problem import OcpProblem

ACTIVE_BOUND_ROUNDING = 1e-9
"""A share of :data:`~ocp.problem.BOUND_SLACK` by which an active path bound may be passed and still hold: SLSQP
ends on an active bound to its rounding (the minimal model's extension wait: ``φ̇`` 1.0000000000003e-5 rad/s against
the slack's 1e-5)."""

EARLIEST_T_TOLERANCE = 1e-10
"""[share of the mesh's ``T``] The earliest-``T`` iteration (:func:`earliest`) stops when a step moves ``T`` by
less than this (4e-11 s on the max-force timing, where the simulations' noise moves the best ``Ft(T)`` by about
1e-6 N, 1e-12 s of ``T``)."""

EARLIEST_MAX_STEPS = 12
"""Most steps in ``T`` of :func:`earliest` (each a maximisation over the switches); 3 to 6 were taken."""

EARLIEST_FTOL = 1e-12
"""SLSQP's ``ftol`` in :func:`earliest`'s maximisations (absolute, on the terminal miss in its scale)."""

EARLIEST_MISS = 1e-7
"""A best miss (in its scale) at which :func:`earliest` has met the condition: 1e-4 N of ``Ft``, 2e-7 of the
max-force timing's ``T``. The maximisations' own noise is about 1.4e-8 (SLSQP ends a little differently each time)."""

POLISH_MARGIN = 1e-6
"""[share of the scale] SLSQP's timing answer is polished by :func:`earliest` only when the limit state and every
path bound keep at least this margin: on an active one (the reduced model's timing ends on ``φ = 0``, 1.6e-11 rad)
the polish's maximisations spent its whole budget without converging."""

EARLIEST_STEP = 1e-6
"""SLSQP's finite-difference step in :func:`earliest`'s maximisations (in the switch times over the mesh's ``T``:
about 0.4 µs). Its default, 1.5e-8, differences the simulations' noise (1e-9 of ``Ft``'s scale) into gradient
errors of 0.07, and the maximum was missed by up to 4e-4 N, 3e-7 s of ``T``."""

EARLIEST_MAX_SIMULATIONS = 400
"""The simulations :func:`earliest` may spend after SLSQP: each step in ``T`` is a maximisation (10-60
simulations), and the max-force timings' polishes took 3-6 steps (docs/decisions.md#timing-envelope)."""


def polished(
    res: Any,
    problem: OcpProblem,
    run: Any,
    terminal: Any,
    path: Any,
    time_scale: float,
    t_range: Any,
    runs: list[int],
    cost: Any,
) -> Any:
    """SLSQP's timing answer (``res``, converged or where it stopped) polished by :func:`earliest`: SLSQP ends a
    few µs of ``T`` from the earliest ``T``, differently from each start. On an active path bound or limit state
    (:data:`POLISH_MARGIN`), where the polish's maximisations did not converge within its budget, a converged answer
    is polished by :func:`newton_polished` instead, the bound and the terminal condition held. SLSQP's answer
    stands, with a message saying so, when the polish does not converge."""
    if not inactive(path(np.asarray(res.x)), problem):
        return newton_polished(res, cost, path, t_range, terminal) if res.success else res
    polished = earliest(problem, run, terminal, path, np.asarray(res.x), time_scale, t_range, runs)
    if polished.success:
        return SimpleNamespace(x=polished.x, success=True, message=f"{res.message}; polished: {polished.message}")
    return SimpleNamespace(x=res.x, success=res.success, message=f"{res.message}; not polished: {polished.message}")


FAILED_COST = 1e6
"""The cost a shooting gives a point it cannot simulate (the objective itself is scaled to about 1)."""

NEWTON_STEP = 1e-4
"""The central differences of :func:`newton_polished`, in the switch times and ``T`` over the mesh's ``T`` (about
40 µs). The simulations' noise (about 1e-10 of the objective) then puts errors of 1e-6 into the gradient and of
4e-2 into a Hessian of order 1: the step lands within about 1e-5 of the optimum, where the objective is flat to
1e-10."""

NEWTON_MAX_STEPS = 4
"""Most Newton steps of :func:`newton_polished`; it stops earlier when a step moves no unknown by more than
:data:`NEWTON_TOLERANCE`."""

NEWTON_TOLERANCE = 1e-7
"""[share of the mesh's ``T``] A Newton step this small ends :func:`newton_polished`: the optimum is found."""

NEWTON_CURVATURE = 0.1
"""The least curvature (of the cost along the constraints it holds, over the cost's size) :func:`newton_polished`
steps along. Central second differences at :data:`NEWTON_STEP` of values with noise 1e-10 err by about 4e-2 of the
cost; the complete model's maximum with its wait at rest had 1.2e-3 along the wait, the reduced model's 1.9 at
least."""

NEWTON_CORRECTIONS = 3
"""Gauss-Newton corrections after a Newton step of :func:`newton_polished`, back onto the constraints it holds
(the reduced model's timing step of 1.2e-4 missed its terminal condition by 3.5e-5 of its scale)."""

NEWTON_LARGEST = 1e-2
"""[share of the mesh's ``T``] A Newton step larger than this leaves the quadratic model's neighbourhood: the polish
stops there and SLSQP's answer stands."""


def newton_polished(res: Any, cost: Any, path: Any, t_range: tuple[float, float] | None, terminal: Any = None) -> Any:
    """SLSQP's converged optimum of a shooting polished by Newton steps on central-difference derivatives, with the
    ``terminal`` conditions (if any) and the active path constraints held: the max-force maximum's countermovement
    reaches ``φ = 0``, whose path minimum is then a smooth function of the switches. SLSQP's forward differences at
    its default step (1.5e-8) see the simulations' noise. It stopped up to 2.6e-3 N of ``Ft`` below the maximum from a
    start 2 ms off, and the max-force timing's target is 0.995 of that maximum, which moved its ``T`` by 4.6e-6; the
    reduced model's timing, on ``φ = 0``, stopped 2.3e-5 s late. A step is kept only when it lowers the cost and
    keeps every constraint (a terminal condition within :data:`EARLIEST_MISS`, an active path constraint within
    :data:`ACTIVE_BOUND_ROUNDING`, the others above :data:`POLISH_MARGIN`); the answer is SLSQP's otherwise."""
    z = np.asarray(res.x, dtype=float)
    n, h = z.size, NEWTON_STEP
    if t_range is not None and not t_range[0] + 2 * h < z[-1] < t_range[1] - 2 * h:
        return res
    if np.any(z - 2 * h <= 0.0):
        return res
    margins = np.asarray(path(z), dtype=float)
    active = margins <= POLISH_MARGIN
    equalities = 0 if terminal is None else len(np.atleast_1d(terminal(z)))
    if np.any(margins < -ACTIVE_BOUND_ROUNDING) or int(np.sum(active)) + equalities >= n:
        return res  # infeasible, or held at a vertex: nothing to move

    def held(x: np.ndarray) -> np.ndarray:
        """The constraints held as equalities: the terminal conditions, then the active path constraints."""
        parts = [np.atleast_1d(np.asarray(terminal(x), dtype=float))] if terminal is not None else []
        return np.concatenate([*parts, np.asarray(path(x), dtype=float)[active]])

    def derivatives(x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """Cost, gradient, Hessian; the active constraints' values, gradients and Hessians (central differences)."""
        eye = np.eye(n) * h
        points = {(0, 0, 0, 0): x}
        for i in range(n):
            points[i, 1, i, 0] = x + eye[i]
            points[i, -1, i, 0] = x - eye[i]
            for j in range(i + 1, n):
                for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
                    points[i, si, j, sj] = x + si * eye[i] + sj * eye[j]
        f = {k: float(cost(v)) for k, v in points.items()}
        if max(f.values()) >= FAILED_COST:  # a stencil point could not be simulated: no derivatives here
            return None
        g = {k: held(v) for k, v in points.items()}

        def second(values: dict) -> tuple[Any, Any]:
            grad = np.array([(values[i, 1, i, 0] - values[i, -1, i, 0]) / (2 * h) for i in range(n)])
            hess = np.zeros((n, n) + np.shape(values[0, 0, 0, 0]))
            for i in range(n):
                hess[i, i] = (values[i, 1, i, 0] - 2 * values[0, 0, 0, 0] + values[i, -1, i, 0]) / h**2
                for j in range(i + 1, n):
                    c = values[i, 1, j, 1] - values[i, 1, j, -1] - values[i, -1, j, 1] + values[i, -1, j, -1]
                    hess[i, j] = hess[j, i] = c / (4 * h**2)
            return grad, hess

        fg, fh = second(f)
        gg, gh = second(g)
        return f[0, 0, 0, 0], fg, fh, g[0, 0, 0, 0], gg.reshape(n, -1), gh.reshape(n, n, -1)

    start = f0 = float(cost(z))
    steps = 0
    for _ in range(NEWTON_MAX_STEPS):
        d = derivatives(z)
        if d is None:
            break
        f0, grad, hess, g0, jac, ghess = d
        m = jac.shape[1]
        lam = np.linalg.lstsq(jac, grad, rcond=None)[0] if m else np.zeros(0)  # ∇f = J λ at a KKT point
        lagrangian = hess - np.tensordot(ghess, lam, axes=([2], [0])) if m else hess
        kkt = np.block([[lagrangian, jac], [jac.T, np.zeros((m, m))]])
        try:
            solved = np.linalg.solve(kkt, np.concatenate([-grad, -g0]))
        except np.linalg.LinAlgError:
            break
        step = solved[:n]
        basis = np.linalg.svd(jac.T)[2][m:].T if m else np.eye(n)  # the directions along the active constraints
        curvatures = np.linalg.eigvalsh(basis.T @ lagrangian @ basis)
        if float(np.min(curvatures)) <= NEWTON_CURVATURE * abs(f0):
            break  # not a minimum along them, or a direction as flat as the noise (a wait at rest): no Newton step
        if float(np.max(np.abs(step))) > NEWTON_LARGEST:
            break
        trial = z + step
        for _ in range(NEWTON_CORRECTIONS):  # back onto the held constraints along their gradients (Gauss-Newton)
            miss = held(trial)
            if m == 0 or float(np.max(np.abs(miss))) <= ACTIVE_BOUND_ROUNDING:
                break
            trial = trial - jac @ np.linalg.solve(jac.T @ jac, miss)
        after = np.asarray(path(trial), dtype=float)
        if np.any(after[active] < -ACTIVE_BOUND_ROUNDING) or np.any(after[~active] <= POLISH_MARGIN):
            break
        if terminal is not None and float(np.max(np.abs(terminal(trial)))) > EARLIEST_MISS:
            break
        f1 = float(cost(trial))
        if not f1 < f0:
            break
        z, f0, steps = trial, f1, steps + 1
        if float(np.max(np.abs(step))) < NEWTON_TOLERANCE:
            break
    if steps == 0:
        return res
    return SimpleNamespace(
        x=z, success=True, message=f"{res.message}; polished by {steps} Newton steps (cost {start:.12g} -> {f0:.12g})"
    )


def inactive(margins: np.ndarray, problem: OcpProblem) -> bool:
    """Whether the limit state and every path bound keep :data:`POLISH_MARGIN` (``margins``: a shooting's path)."""
    return float(np.min(margins[: 1 + len(path_bounds(problem))])) > POLISH_MARGIN


def earliest_form(problem: OcpProblem, z0: np.ndarray) -> bool:
    """Whether a shooting is :func:`earliest`'s: the final time minimised, free, against one terminal condition,
    with at least one switch to move besides ``T`` (the minimum-time case of one switch and two conditions is a
    root)."""
    return problem.free_time and problem.objective.is_final_time and len(problem.terminal) == 1 and z0.size >= 2


def earliest(
    problem: OcpProblem,
    run: Any,
    terminal: Any,
    path: Any,
    z0: np.ndarray,
    time_scale: float,
    t_range: tuple[float, float],
    runs: list[int],
) -> SimpleNamespace:
    """The earliest ``T`` at which the one terminal condition ``g(x(T)) = c`` can be met (all in the shooting's
    scaled unknowns: the switches, then ``T``). At that ``T`` the switches that bring ``g(T)`` closest to ``c``
    reach it exactly: ``T`` is the root of ``m(T) = best over the switches of ±(g(T) − c)``, the sign that of the
    approach (from below when ``g`` starts below ``c``). Each ``m(T)`` is a smooth maximisation over the switches
    (SLSQP, the path and order constraints held), and its value is insensitive to the switches' rounding, so the
    root in ``T`` (secant steps within a bracket, else halving) is found to 1e-7 of the condition's scale. It polishes
    SLSQP's answer: minimising ``T`` with ``g(T) = c`` as an equality ended 1-7 µs above the earliest ``T`` on the
    max-force timing, differently from each start (docs/decisions.md#timing-envelope)."""
    name, target = next(iter(problem.terminal.items()))
    traj0, _ = run(z0)
    start = traj0.value_at(name, 0.0) if traj0 is not None else target - 1.0
    sense = 1.0 if start < target else -1.0
    lowest, highest = t_range
    switches = np.array(z0[:-1], dtype=float)
    budget = runs[0] + EARLIEST_MAX_SIMULATIONS

    def best(T: float, s: np.ndarray) -> tuple[float, np.ndarray, bool, str]:
        """``m(T)`` and the switches that attain it, whether SLSQP converged and its message."""

        def cost(sw: np.ndarray) -> float:
            z = np.append(sw, T)
            return -sense * float(terminal(z)[0]) if run(z)[0] is not None else 1e3  # no such control: worst

        def spent(_: Any) -> None:
            if runs[0] >= budget:
                raise StopIteration

        res = minimize(
            cost,
            np.minimum(s, T * (1.0 - 1e-9)),
            method="SLSQP",
            bounds=[(0.0, T)] * s.size,
            constraints=[{"type": "ineq", "fun": lambda sw: path(np.append(sw, T))}],
            options={"ftol": EARLIEST_FTOL, "maxiter": 100, "eps": EARLIEST_STEP},
            callback=spent,
        )
        return -float(res.fun), np.asarray(res.x, dtype=float), bool(res.success), str(res.message)

    T_a = float(z0[-1])
    m_a, switches, ok, message = best(T_a, switches)
    if not ok:
        return SimpleNamespace(x=np.append(switches, T_a), success=False, message=f"at the start's T: {message}")
    traj, _ = run(np.append(switches, T_a))
    # d m/dT is the approach's rate d g/dt at T (in the scaled units): a Newton step first
    slope = sense * rate(traj, name, T_a * time_scale) * time_scale / problem.model.scale(name) if traj else 0.0
    step = -m_a / slope if slope > 0.0 else -math.copysign(1e-3 * T_a, m_a)
    T_b = float(np.clip(T_a + np.clip(step, -0.05 * T_a, 0.05 * T_a), lowest, highest))
    below, above = (T_a, math.inf) if m_a < 0.0 else (-math.inf, T_a)  # m < 0: T too early
    kept = np.append(switches, T_a) if m_a >= 0.0 else None  # the earliest T met so far, with its switches
    converged = False
    for _ in range(EARLIEST_MAX_STEPS):
        m_b, sw_b, ok, message = best(T_b, switches)
        if not ok:
            break
        switches = sw_b
        if m_b >= 0.0:
            above = min(above, T_b)
            kept = np.append(sw_b, T_b)
        else:
            below = max(below, T_b)
        if abs(T_b - T_a) < EARLIEST_T_TOLERANCE * float(z0[-1]) or abs(m_b) <= EARLIEST_MISS:
            kept, converged = np.append(sw_b, T_b), True
            break
        T_c = T_b - m_b * (T_b - T_a) / (m_b - m_a) if m_b != m_a else T_b
        if not below < T_c < above:
            T_c = 0.5 * (below + above) if math.isfinite(below) and math.isfinite(above) else T_b + (T_b - T_a)
        T_a, m_a, T_b = T_b, m_b, float(np.clip(T_c, lowest, highest))
    if kept is None:
        return SimpleNamespace(
            x=np.append(switches, T_b), success=False, message=f"the condition was not reached: {message}"
        )
    if not converged:
        stop = f"after {EARLIEST_MAX_SIMULATIONS} simulations, its budget" if runs[0] >= budget else message
        return SimpleNamespace(x=kept, success=False, message=f"the earliest T not converged ({stop})")
    return SimpleNamespace(x=kept, success=True, message="the earliest T at which the switches' best meets it")


def rate(traj: Trajectory, name: str, T: float) -> float:
    """``d name/dt`` at ``T`` [s] (its unit per second): a backward difference over 1e-5 s of the trajectory."""
    h = 1e-5
    return (traj.value_at(name, T) - traj.value_at(name, T - h)) / h


def path_bounds(problem: OcpProblem) -> list[tuple[str, float | None, float | None]]:
    """The problem's path bounds on states and outputs (``name, lower, upper``): a bound on an input is already its
    arcs' values."""
    inputs = set(problem.model.input_names)
    return [(n, lo, hi) for n, (lo, hi) in problem.bounds.items() if n not in inputs]
