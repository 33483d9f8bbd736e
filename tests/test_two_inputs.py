"""A two-input toy model through the unchanged ocp layer: a cart with a push and a brake, driven from rest to rest
over 1 m in minimum time, replayed, saved and loaded (issue 12: inputs sized by the model, carried by name)."""

from __future__ import annotations

import dataclasses
import math
import types
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import pytest

from dynamics import Burst, Model
from ocp import (
    AdaptedMesh,
    CollocationOptions,
    FreeTime,
    IpoptSettings,
    LinearGuess,
    MinimizeFinalTime,
    OcpProblem,
    SimulatedGuess,
    Solution,
    SolutionFileError,
    replay,
    solve,
)

DISTANCE = 1.0
"""[m] From x = 0 to x = 1 m, at rest at both ends."""


@dataclass(frozen=True)
class CartParameters:
    """The cart's mass [kg] and the force [N] of full push or full brake (the parameter protocol of
    ``dynamics.base.Model``: ``vector()``, ``as_dict()``, ``symbolic(kind)``)."""

    mass: float = 2.0
    force: float = 8.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"CartParameters.{f.name} must be a finite number > 0, got {value!r}")

    @staticmethod
    def names() -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(CartParameters))

    def vector(self) -> list[float]:
        return [getattr(self, n) for n in self.names()]

    def as_dict(self) -> dict[str, float]:
        return {n: getattr(self, n) for n in self.names()}

    @staticmethod
    def symbolic(kind: type = ca.SX) -> tuple[Any, Any]:
        v = kind.sym("p", len(CartParameters.names()))
        return v, types.SimpleNamespace(**{n: v[i] for i, n in enumerate(CartParameters.names())})


class Cart(Model):
    """``ẋ = v``, ``v̇ = F·(push − brake)/mass``; both inputs in ``[0, 1]``, no limit state (the guard only replays)."""

    name = "cart"
    label = "cart (push and brake)"
    state_names = ("x", "v")
    input_names = ("push", "brake")
    output_names = ("net_force",)
    parameters_type = CartParameters
    extra_units = {"x": "m", "v": "m/s", "push": "-", "brake": "-", "net_force": "N"}
    extra_scales = {"x": 1.0, "v": 1.0, "net_force": 10.0}

    def evaluate(self, x: Any, u: Any, p: Any, s: Any) -> tuple[list[Any], dict[str, Any]]:
        net_force = p.force * (u[0] - u[1])
        return [x[1], net_force / p.mass], {"net_force": net_force}

    def rest_state(self, p: CartParameters) -> np.ndarray:
        return np.zeros(2)


def optimal_time(p: CartParameters, distance: float = DISTANCE) -> float:
    """Bang-bang minimum time over ``distance``, from rest to rest: push for half, brake for half,
    ``T = 2·sqrt(d·mass/F)``."""
    return 2.0 * math.sqrt(distance * p.mass / p.force)


def cart_problem(p: CartParameters | None = None) -> OcpProblem:
    return OcpProblem(
        name="cart-min-time",
        model=Cart(),
        params=p or CartParameters(),
        objective=MinimizeFinalTime(),
        final_time=FreeTime(0.2, 5.0, 1.5),
        terminal={"x": DISTANCE, "v": 0.0},
        description="cart from rest at x = 0 to rest at x = 1 m in minimum time",
    )


def solve_cart(n_intervals: int = 40, print_level: int = 0) -> Solution:
    """The cart's minimum-time solution from a linear guess (for the tests, and for a plot of a two-input solution).

    A linear guess has no trajectory to adapt a mesh to, so the mesh is uniform; with an even ``n_intervals`` the
    optimum's one switch (at ``T/2``) falls on a node and LGR is exact for the piecewise-quadratic motion.
    """
    options = CollocationOptions(n_intervals=n_intervals, ipopt=IpoptSettings(print_level=print_level))
    return solve(cart_problem(), options, LinearGuess())


@pytest.fixture(scope="module")
def cart_solution() -> Solution:
    return solve_cart()


def test_the_cart_declares_its_quantities():
    cart = Cart()
    assert [cart.unit(n) for n in cart.quantity_names] == ["m", "m/s", "-", "-", "N"]
    assert list(cart.state_scale) == [1.0, 1.0] and cart.scale("net_force") == 10.0
    assert cart.input_bounds() == {"push": (0.0, 1.0), "brake": (0.0, 1.0)} and cart.limit_state is None
    with pytest.raises(TypeError, match="the cart model takes CartParameters"):
        OcpProblem("wrong", cart, object(), MinimizeFinalTime(), FreeTime(0.2, 5.0, 1.5))


def test_cart_minimum_time_is_the_bang_bang_optimum(cart_solution):
    sol = cart_solution
    T = optimal_time(CartParameters())
    assert T == 1.0
    # uniform mesh, switch on the node N/2: measured T - T* = -8.8e-9 s (the NLP tolerance), 12 iterations
    assert sol.mesh.fractions == pytest.approx(np.full(40, 1 / 40), rel=1e-14)
    assert sol.t_final == pytest.approx(T, abs=1e-6)
    assert sol.max_constraint_violation < 1e-7  # measured 9.4e-9
    assert set(sol.inputs) == {"push", "brake"} and sol.u.shape == (2, 40)
    push, brake = sol.inputs["push"], sol.inputs["brake"]
    assert np.all(push[:20] > 0.999) and np.all(brake[:20] < 1e-3), "push first"
    assert np.all(push[20:] < 1e-3) and np.all(brake[20:] > 0.999), "then brake"
    assert [st.role for st in sol.stages] == ["solve"] and sol.guess == "linear" and sol.notes == ()
    assert math.isnan(sol.min_phi) and sol.phi_backoff == 0.0


def test_cart_on_a_mesh_adapted_to_a_simulated_guess():
    # a 0.5 s push simulated over the guess T = 1.5 s puts the short intervals at T/3, not at the optimum's switch
    # at T/2, which then falls inside an interval: T is longer by a second-order error in that interval's length
    # (measured T/T* - 1 = 1.47e-3 at N = 20, 3.54e-4 at N = 40: ratio 4.2)
    guess = SimulatedGuess({"push": Burst(0.0, 0.5)})
    errors = []
    for N in (20, 40):
        sol = solve(cart_problem(), CollocationOptions(n_intervals=N, ipopt=IpoptSettings(print_level=0)), guess)
        assert sol.options.mesh == AdaptedMesh() and sol.guess.startswith("simulation: {'push': Burst(")
        assert sol.mesh.array().max() / sol.mesh.array().min() > 25.0, "adapted: measured the cap, 50"
        errors.append(sol.t_final / optimal_time(CartParameters()) - 1.0)
    assert 0.0 < errors[1] < 1e-3 and errors[0] / errors[1] == pytest.approx(4.0, rel=0.25)


def test_cart_replay_lands_on_the_target(cart_solution):
    report = replay(cart_solution)
    assert report is cart_solution.replay_report, "solve's guard replayed it (no limit state: replay only)"
    assert report.success and math.isnan(report.min_phi)
    # measured: x 1.8e-8 m short, v 6.4e-14 m/s (integrator at rtol 1e-10 against the NLP's 1e-8 tolerance)
    assert abs(report.final_state_error["x"]) < 1e-6 and abs(report.final_state_error["v"]) < 1e-6
    assert report.max_abs_error["v"] < 1e-6  # measured 3.1e-8 m/s
    assert "final_angle" not in report.summary()
    x_end, v_end = report.replay_states[:, -1]
    assert x_end == pytest.approx(DISTANCE, abs=1e-6) and v_end == pytest.approx(0.0, abs=1e-6)


def test_cart_solution_survives_save_and_load(cart_solution, tmp_path):
    path = tmp_path / "cart.npz"
    cart_solution.save(str(path))
    with pytest.raises(SolutionFileError, match="unknown model 'cart'"):
        Solution.load(str(path))
    back = Solution.load(str(path), model=Cart())
    for name in ("t_points", "x_points", "u"):
        assert np.array_equal(getattr(back, name), getattr(cart_solution, name)), name
    assert back.t_final == cart_solution.t_final and back.problem.params == cart_solution.problem.params
    assert back.mesh == cart_solution.mesh and back.stages == cart_solution.stages
    assert list(back.inputs) == ["push", "brake"]
    assert all(np.array_equal(back.inputs[n], cart_solution.inputs[n]) for n in ("push", "brake"))
    t = np.linspace(0.0, back.t_final, 29)
    assert np.array_equal(back.evaluate(t), cart_solution.evaluate(t))


def test_cart_solution_is_plotted_with_both_inputs(cart_solution, tmp_path):
    # the generic figure of any model: one panel per state (optimum and replay) and one of every input
    from matplotlib.image import imread

    from problems.plots.solutions import plot_states_and_inputs

    path = plot_states_and_inputs(cart_solution, replay(cart_solution), tmp_path / "cart.png")
    image = imread(path)
    assert image.shape[0] > 600 and image.shape[1] > 600  # 8 in wide at the figures' dpi, three panels tall
    assert image[..., :3].std() > 0.05  # not a blank canvas: lines and text were drawn
