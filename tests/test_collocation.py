"""The transcription against analytic answers: a double integrator's minimum time and each scheme's order."""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynamics import KneeParameters, Model
from ocp import (
    LGR,
    SCHEMES,
    CollocationOptions,
    ExplicitMesh,
    FreeTime,
    HermiteSimpson,
    IpoptSettings,
    MaximizeFinalOutput,
    MeshLayout,
    MinimizeFinalTime,
    OcpProblem,
    SimulatedGuess,
    Trapezoidal,
    UniformMesh,
    scheme_from_name,
    solve,
    transcribe,
)
from ocp.schemes import scheme_from_description
from ocp.solution import SolveFailed
from ocp.solve import solve_on_mesh
from problems.min_time import min_time_extension

U_MAX = 1.0
DISTANCE = 1.0
QUIET = IpoptSettings(print_level=0)


class _SecondOrder(Model):
    """A toy ``φ̈ = acceleration(φ, n)`` on the knee's state names and parameters; its one output is ``phi_ddot``;
    ``φ ≥ 0`` as for the knee."""

    state_names = ("phi", "phi_dot")
    input_names = ("n",)
    output_names = ("phi_ddot",)
    parameters_type = KneeParameters
    limit_state = "phi"

    def rest_state(self, p):
        return np.array([DISTANCE, 0.0])

    def state_bounds(self, p):
        return {"phi": (0.0, math.inf)}

    def acceleration(self, phi, n):
        raise NotImplementedError

    def evaluate(self, x, u, p, s):
        acc = self.acceleration(x[0], u[0])
        return [x[1], acc], {"phi_ddot": acc}


class DoubleIntegrator(_SecondOrder):
    """``φ̈ = U_MAX·(1 − 2n)``: full input brakes, none accelerates back (a sliding mass on the knee's names)."""

    name = "double_integrator"
    label = "double integrator"

    def acceleration(self, phi, n):
        return U_MAX * (1.0 - 2.0 * n)


class Pendulum(_SecondOrder):
    """``φ̈ = −sin(φ − 2)``, no input: a smooth nonlinear test of the collocation equations alone."""

    name = "pendulum"
    label = "pendulum"

    def acceleration(self, phi, n):
        return -ca.sin(phi - 2.0) + 0.0 * n


def _double_integrator_problem() -> OcpProblem:
    return OcpProblem(
        name="min-time",
        model=DoubleIntegrator(),
        params=KneeParameters(),
        objective=MinimizeFinalTime(),
        final_time=FreeTime(0.5, 5.0, 1.5),
        x0=(DISTANCE, 0.0),
        terminal={"phi": 0.0, "phi_dot": 0.0},
    )


@pytest.mark.parametrize("scheme", ["lgr", "hermite-simpson", "trapezoidal"])
def test_double_integrator_minimum_time(scheme):
    # T* = 2·sqrt(d/u_max); with an even N the switch falls on a node and every scheme is exact for this
    # piecewise-quadratic motion, so T is recovered to the NLP tolerance.
    sol = solve(_double_integrator_problem(), CollocationOptions(n_intervals=10, scheme=scheme, ipopt=QUIET), "linear")
    assert sol.status == "Solve_Succeeded"
    assert sol.t_final == pytest.approx(2.0 * math.sqrt(DISTANCE / U_MAX), abs=1e-6)
    n = sol.inputs["n"]
    assert np.all(n[:5] > 0.999) and np.all(n[5:] < 1e-3), "bang-bang: brake first, then accelerate back"
    assert sol.max_constraint_violation < 1e-7


def test_an_unknown_scheme_is_an_error_naming_the_choices():
    # never a fallback to the trapezoidal rule (issue 12): every spelling of a scheme goes through SCHEMES
    choices = ", ".join(SCHEMES)
    assert choices == "lgr, hermite-simpson, trapezoidal"
    for make in (
        lambda: CollocationOptions(scheme="rk4"),
        lambda: scheme_from_name("rk4"),
        lambda: scheme_from_description({"name": "rk4"}),
    ):
        with pytest.raises(ValueError, match=f"unknown collocation scheme 'rk4'; choose one of: {choices}"):
            make()
    with pytest.raises(TypeError, match="must be a Scheme or a scheme's name"):
        CollocationOptions(scheme=3)
    assert scheme_from_name("lgr", 5) == LGR(5) and scheme_from_name("trapezoidal") == Trapezoidal()
    assert CollocationOptions(scheme="hermite-simpson").scheme == HermiteSimpson()


def _pendulum_error(scheme, N: int) -> float:
    prob = OcpProblem(
        name="feasibility",
        model=Pendulum(),
        params=KneeParameters(),
        objective=MaximizeFinalOutput("phi"),
        final_time=2.0,
        x0=(2.8, 0.0),
    )
    opts = CollocationOptions(n_intervals=N, scheme=scheme, ipopt=IpoptSettings(print_level=0, tol=1e-12))
    sol = solve(prob, opts, "linear")
    exact = solve_ivp(lambda t, y: [y[1], -math.sin(y[0] - 2.0)], (0, 2.0), [2.8, 0.0], rtol=1e-13, atol=1e-13)
    return abs(sol.states["phi"][-1] - exact.y[0, -1])


@pytest.mark.parametrize(
    ("scheme", "meshes"),
    [
        (Trapezoidal(), (8, 16, 32)),
        (HermiteSimpson(), (4, 8, 16)),
        (LGR(2), (4, 8, 16)),
        (LGR(3), (2, 4, 8)),
    ],
    ids=str,
)
def test_measured_order_matches_declared(scheme, meshes):
    errors = [_pendulum_error(scheme, N) for N in meshes]
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(len(errors) - 1)]
    assert errors[-1] < errors[0]
    assert orders[-1] == pytest.approx(scheme.order, abs=0.5), f"errors {errors}, orders {orders}"


def test_input_scaling_changes_the_variables_not_the_problem():
    # n_k = ũ_k·(T/(N·h_k))^p: the bounds of ũ_k follow the interval's length, and the optimum stays the same.
    # The solver decides the scaling (the continuation's fine stage); here both solves use one explicit mesh.
    problem = min_time_extension("minimal")
    fr = np.linspace(1.0, 4.0, 20) / np.linspace(1.0, 4.0, 20).sum()
    options = CollocationOptions(n_intervals=20, mesh=ExplicitMesh(tuple(fr)), ipopt=QUIET)
    layout = MeshLayout(options.mesh.given)
    scaled = MeshLayout(options.mesh.given, input_scaling=1.0)
    trans = transcribe(problem, options, scaled)
    assert np.allclose(trans.ubx[trans.control_index], 20 * fr, rtol=1e-12)
    U = np.linspace(0.0, 1.0, 20)[None, :]
    X = np.ones((problem.model.n_states, trans.state_index.shape[1]))
    _, U_back, _ = trans.unpack(trans.pack(X, U, 0.25))
    assert np.allclose(U_back, U, rtol=1e-12, atol=1e-15)
    a = solve_on_mesh(problem, options, SimulatedGuess(), layout)
    b = solve_on_mesh(problem, options, SimulatedGuess(), input_scaling=1)  # the options' explicit mesh, scaled
    assert a.mesh == layout and b.mesh == scaled, "the solution records the variables it used"
    assert solve_on_mesh(problem, options, SimulatedGuess(), scaled).t_final == b.t_final
    with pytest.raises(ValueError, match="a given layout carries its own"):
        solve_on_mesh(problem, options, SimulatedGuess(), layout, input_scaling=1)
    # measured: T 0.2567868 against 0.2567847 s, n within 9.4e-4 (both stop at IPOPT's acceptable level)
    assert b.t_final == pytest.approx(a.t_final, rel=5e-5)
    assert np.max(np.abs(b.inputs["n"] - a.inputs["n"])) < 5e-3
    with pytest.raises(ValueError, match="input_scaling must lie in"):
        MeshLayout(tuple(fr), input_scaling=-1.0)


@pytest.mark.slow
def test_mumps_pivot_order_reaches_ipopt_and_is_checked():
    # the ordering changes only the rounding of MUMPS' factors: AMD (the default) and MUMPS' automatic choice
    # reach the same optimum (measured: minimal LGR N = 30, T = 0.2560911 s both, 22 iterations)
    assert IpoptSettings().options()["mumps_pivot_order"] == 0
    assert "mumps_pivot_order" not in IpoptSettings(linear_solver="ma27").options()
    problem = min_time_extension("minimal")
    runs = [
        solve(problem, CollocationOptions(n_intervals=30, ipopt=IpoptSettings(print_level=0, mumps_pivot_order=order)))
        for order in (0, 7)
    ]
    assert runs[0].t_final == pytest.approx(runs[1].t_final, rel=1e-5)
    assert all(r.max_constraint_violation < 1e-7 for r in runs)  # measured 9.7e-9 both
    assert all(r.iterations <= 66 for r in runs)  # measured 22 both: the ordering must not cost iterations
    with pytest.raises(ValueError, match="mumps_pivot_order must be one of 0, 2, 3, 4, 5, 6, 7"):
        IpoptSettings(mumps_pivot_order=1)


@pytest.mark.slow
def test_sign_conditions_hold_at_the_mesh_nodes():
    # the reduced model's Ft >= 0 is bounded at the mesh nodes, not at interior collocation points: bounded there
    # too, the first interval's input stopped at 0.46 (a spurious optimum, T 0.248449 s at LGR-3 N = 200)
    problem = min_time_extension("reduced")
    options = CollocationOptions(n_intervals=200, ipopt=QUIET)
    uniform = replace(options, mesh=UniformMesh())
    trans = transcribe(problem, uniform)
    i_ft = problem.model.index("Ft")
    lo = trans.lbx[trans.state_index[i_ft]]
    assert np.all(lo[3::3] == 0.0) and np.all(np.isneginf(np.delete(lo, np.arange(0, lo.size, 3))))
    user = transcribe(replace(problem, bounds={"Ft": (-2.0, None)}), uniform)
    assert np.allclose(user.lbx[user.state_index[i_ft, 1:3]], -2.0 / trans.state_scale[i_ft])
    sol = solve(problem, options)
    ft = sol.x_points[i_ft]
    assert sol.inputs["n"][0] > 0.999, "full excitation from the first interval on"
    # measured: T = 0.248432 s (Hermite-Simpson and trapezoidal at N = 200: 0.248431, 0.248432 s; LGR-3 N = 100
    # 0.248425 s), interior Ft down to -0.016 N against a 1575 N peak, nodes >= 0
    assert sol.t_final == pytest.approx(0.248432, rel=5e-5)
    assert ft[::3].min() >= -1e-9 and ft.min() > -1.0
    assert sol.replay_report.min_phi >= 0.0


def test_an_option_ipopt_rejects_is_a_failure_of_zero_iterations():
    # an HSL solver without the HSL library: IPOPT rejects the option before its first iteration, and its iteration
    # counter then holds no count (measured 89 and -1660697264 before ocp.solve.BEFORE_ITERATING)
    with pytest.raises(ValueError, match="IpoptSettings.linear_solver must be one of mumps, ma27, .*got 'mumsp'"):
        IpoptSettings(linear_solver="mumsp")
    hsl = IpoptSettings(print_level=0, linear_solver="ma27")
    try:
        solve(min_time_extension("minimal"), CollocationOptions(n_intervals=10, ipopt=hsl))
    except SolveFailed as failure:
        assert (failure.status, failure.iterations) == ("Invalid_Option", 0)
        assert "after 0 iterations" in str(failure) and "IpoptSettings.linear_solver" in str(failure)
    else:
        pytest.skip("the HSL library is installed here: MA27 solves")
