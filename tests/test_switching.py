"""Exact switching times (ocp.switching): a bang-bang optimum is recognised from its mesh inputs and its switch
times are found by shooting on the exact model."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ocp import CollocationOptions, IpoptSettings, solve
from ocp.switching import _one_input, bang_bang_structure, shoot_switches
from problems.min_time import min_time_extension


def _mesh(u: list[float], h: float = 0.001) -> SimpleNamespace:
    """The two attributes of a solution the structure reads: node times and the final time."""
    t = h * np.arange(len(u) + 1)
    return SimpleNamespace(t=t, t_final=float(t[-1]))


def test_one_partial_interval_is_a_switch_that_keeps_the_integral():
    u = [1.0] * 50 + [0.6] + [0.0] * 50
    values, switches = _one_input(_mesh(u), np.array(u), 0.0, 1.0)
    assert values == (1.0, 0.0)
    assert switches == pytest.approx((0.0506,), abs=1e-15)  # 50 ms at n = 1, then 0.6 of the 1 ms interval


def test_two_switches_and_an_upper_bound_below_one():
    u = [0.0] * 40 + [0.2] + [0.8] * 60 + [0.0] * 40
    values, switches = _one_input(_mesh(u), np.array(u), 0.0, 0.8)
    assert values == (0.0, 0.8, 0.0)
    # 0 → 0.8 in interval 40 (0.2 of 0.8 there: the switch 3/4 into it), 0.8 → 0 at node 101
    assert switches == pytest.approx((0.04075, 0.101), abs=1e-15)


@pytest.mark.parametrize(
    "u",
    [
        [1.0] * 50 + [0.5] * 3 + [0.0] * 50,  # a 3 ms window in 103 ms: more than 2 % of T
        [1.0] * 50 + [0.5] + [1.0] * 50,  # a dip between two arcs at the same bound
        [0.5] * 100,  # a plateau
        [0.5] + [1.0] * 99,  # an intermediate first interval
    ],
)
def test_intermediate_levels_are_not_bang_bang(u):
    assert _one_input(_mesh(u), np.array(u), 0.0, 1.0) is None


@pytest.fixture(scope="module")
def minimal_optimum():
    problem = min_time_extension("minimal")
    return problem, solve(problem, CollocationOptions(ipopt=IpoptSettings(print_level=0)))


@pytest.mark.slow
def test_the_minimal_min_time_optimum_switches_once(minimal_optimum):
    _, solution = minimal_optimum
    (n,) = bang_bang_structure(solution)
    assert n.name == "n" and n.values == (1.0, 0.0)
    # n = 1 then 0: the switch time is ∫n dt (to the 3.6e-8 s the arcs' values sit off 0 and 1, IPOPT's bound tolerance)
    assert n.switches == pytest.approx((float(np.sum(np.diff(solution.t) * solution.u[0])),), abs=1e-7)


@pytest.mark.slow
def test_shooting_hits_full_extension_on_the_exact_model(minimal_optimum):
    problem, solution = minimal_optimum
    exact = shoot_switches(solution, problem)
    assert exact is not None and exact.success
    assert abs(exact.terminal_miss["phi"]) < 1e-9 and abs(exact.terminal_miss["phi_dot"]) < 1e-8  # measured 1e-13
    assert exact.min_limit_state > -1e-7
    # the mesh optimum (LGR-3, N = 100) is within its replay accuracy of the exact one: T 1.6e-6 s, switch 8e-6 s
    assert abs(exact.t_final - solution.t_final) < 1e-5
    assert abs(exact.switch_times["n"][0] - exact.mesh_switches[0][0]) < 5e-5
    assert exact.objective == pytest.approx(exact.t_final, rel=1e-15)  # min-time: the objective is T
    assert exact.describe()["switch_times"] == {"n": [exact.switch_times["n"][0]]}
