"""A path bound the motion starts on (the max-force extension's ``φ̇ ≤ 0`` at the hanging rest): held with
``BOUND_SLACK`` of its scale, solved with it loosened first, then tightened warm (docs/decisions.md#start-on-bound)."""

from __future__ import annotations

import importlib
from dataclasses import replace

import numpy as np
import pytest

from dynamics import Burst
from ocp import CollocationOptions, IpoptSettings, solve
from ocp.problem import BOUND_SLACK
from ocp.solution import SolveFailed
from problems.max_force import max_tendon_force
from problems.min_time import min_time_extension

solve_module = importlib.import_module("ocp.solve")
QUIET = CollocationOptions(ipopt=IpoptSettings(print_level=0))


def test_the_extension_starts_on_its_bound_and_holds_it_with_the_slack():
    problem = max_tendon_force("complete", variant="extension")
    assert problem.bounds_at_start() == {"phi_dot": (False, True)}  # phi_dot = 0 at rest, bound phi_dot <= 0
    assert problem.model.scale("phi_dot") == 10.0
    assert problem.held_bounds()["phi_dot"] == (None, pytest.approx(1e-5, rel=1e-12))  # BOUND_SLACK 1e-6 of 10 rad/s
    assert problem.held_bounds(1e-2)["phi_dot"] == (None, pytest.approx(0.1, rel=1e-12))
    assert max_tendon_force("complete").bounds_at_start() == {}  # the peak has no path bound
    assert min_time_extension("complete").bounds_at_start() == {}


def test_only_a_bound_the_start_lies_on_moves():
    problem = max_tendon_force("minimal", variant="extension")
    away = replace(problem, bounds={"phi_dot": (None, 1.0)})
    assert away.bounds_at_start() == {} and away.held_bounds() == {"phi_dot": (None, 1.0)}
    lower = replace(problem, bounds={"phi_dot": (0.0, None)})
    assert lower.bounds_at_start() == {"phi_dot": (True, False)}
    assert lower.held_bounds()["phi_dot"] == (pytest.approx(-1e-5, rel=1e-12), None)
    inside = replace(problem, bounds={"phi_dot": (None, 0.5 * BOUND_SLACK * 10.0)})  # within the slack: on it
    assert inside.bounds_at_start() == {"phi_dot": (False, True)}


def test_the_complete_extension_from_the_burst_is_the_burst_itself():
    # Posed with phi_dot <= 0 cold, IPOPT spent 2493 iterations and ended waiting 0.145 s at rest (1554.6 N at
    # 0.165 s), or failed at 3000; loosened first, it ends at the exact shot's answer (docs/certified: T = 0.0192 s,
    # Ft(T) = 1556.0 N) with n = 1 but for its first two intervals (measured 2.2e-4 and 0.777: the onset eased so
    # that the leg does not flex at all), 138 + 3 iterations, T 0.019200 s, 1555.925 N
    problem = max_tendon_force("complete", variant="extension")
    sol = solve(problem, QUIET, Burst(0.0, 0.2))
    assert [st.role for st in sol.stages] == ["solve", "tighten"] and sol.stages[-1].kept
    assert sol.stages[0].note == "the bounds the motion starts on loosened by 0.01 of their scale"
    assert sol.problem is problem and sol.problem.bounds == {"phi_dot": (None, 0.0)}
    assert sol.t_final == pytest.approx(0.0192, abs=1e-4)
    assert sol.objective == pytest.approx(1556.0, abs=0.2)
    assert sol.u[0, 2:].min() > 0.99 and sol.t_points[sol.m * 2] < 0.02 * sol.t_final
    phi_dot = sol.evaluate(sol.dense_times())[problem.model.index("phi_dot")]
    assert phi_dot.max() <= BOUND_SLACK * 10.0  # measured 1.64e-6 rad/s: the exact model's own drift from rest


def test_a_failed_tightening_solves_the_problem_as_posed(monkeypatch):
    problem = max_tendon_force("minimal", variant="extension")

    def failing(problem, previous, role="guard"):
        raise SolveFailed("test", "Maximum_Iterations_Exceeded", 7, None, 0.01)

    monkeypatch.setattr(solve_module, "warm_resolve", failing)
    sol = solve(problem, replace(QUIET, guard_hyperextension=False), Burst(0.0, 0.2))
    roles = [(st.role, st.status, st.kept) for st in sol.stages]
    assert roles[0][0] == "solve" and roles[1] == ("tighten", "Maximum_Iterations_Exceeded", False)
    assert roles[-1] == ("solve", "Solve_Succeeded", True) and len(roles) == 3
    assert sol.iterations == sum(st.iterations for st in sol.stages)
    assert sol.notes[-1] == "the tightened re-solve failed (Maximum_Iterations_Exceeded): solved as posed"
    # the posed problem from the burst: its first peak, 2188.9 N at 2.73 ms (docs/certified: 2190.7 N exactly)
    assert sol.objective == pytest.approx(2188.89, abs=0.05) and sol.t_final == pytest.approx(0.00273, abs=2e-5)
    assert np.all(sol.u > 0.99)
