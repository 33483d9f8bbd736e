"""Honest infeasibility (ocp.reach): when no full-excitation burst reaches the target angle, the reachability
problem (min φ(T) over every admissible input) is solved, and the target is either solved from its optimum or
reported unreachable with the closest approach found."""

from __future__ import annotations

import importlib
import json

import numpy as np
import pytest

from dynamics import KneeParameters, simulate
from ocp import CollocationOptions, FreeTime, IpoptSettings, solve
from ocp.guess import UnreachableByBurst, guess_run
from ocp.objectives import MinimizeFinalOutput, objective_from_json
from ocp.reach import (
    FIRST_ORDER_NOISE,
    UNREACHABLE,
    Unreachable,
    descend,
    first_order_check,
    full_excitation,
    reachability_problem,
)
from ocp.solution import SolveFailed
from ocp.switching import BangBang
from problems.cli import main
from problems.min_time import min_time_extension

QUIET40 = CollocationOptions(n_intervals=40, ipopt=IpoptSettings(print_level=0))


def test_minimize_final_output_round_trips_and_guesses_the_minimum():
    objective = MinimizeFinalOutput("phi")
    assert objective_from_json(json.loads(json.dumps(objective.to_json()))) == objective
    assert not objective.maximize and objective.describe() == "minimise phi(T)"
    times = np.linspace(0.0, 1.0, 11)
    assert objective.guess_final_time(lambda name, t: (t - 0.3) ** 2, times) == pytest.approx(0.3)


def test_reachability_problem_keeps_model_start_bounds_and_horizon():
    problem = min_time_extension("minimal")
    reach = reachability_problem(problem)
    assert reach.name == "reachability" and reach.terminal == {}
    assert reach.objective == MinimizeFinalOutput("phi")
    assert reach.final_time == problem.final_time == FreeTime(0.05, 1.0, 0.3)
    assert reach.bounds == problem.bounds and np.array_equal(reach.initial_state(), problem.initial_state())


def test_full_excitation_drives_the_first_input_and_leaves_the_antagonist_silent():
    arcs = full_excitation(reachability_problem(min_time_extension("minimal+hamstrings")))
    assert arcs == (BangBang("n", (1.0,), ()), BangBang("n_h", (0.0,), ()))


def _weak_reach():
    """The minimal model with Fmax = 1500 N: too weak to lift the leg to extension within the 1 s horizon."""
    return reachability_problem(min_time_extension("minimal", KneeParameters().replace(Fmax=1500.0)))


def test_first_order_check_accepts_full_excitation_of_a_weak_muscle():
    # n = 1 until the horizon's end (T = 1 s): every move of n off 1, on any of the 20 windows, raises phi(T)
    # (the least by 5.3e-5 rad, measured: the last window's), and phi(T - dt) is above phi(T) (still falling)
    check = first_order_check(_weak_reach(), (BangBang("n", (1.0,), ()),), 1.0)
    assert check.holds and check.windows == 20 and check.lowered == () and check.at_horizon
    assert 1e-5 < check.smallest_rise < 1e-4 and check.time_change > FIRST_ORDER_NOISE
    assert check.describe().startswith("first-order optimal on the exact model: moving any input 0.05 off its bound")
    assert check.describe().endswith("a longer horizon gets closer")


def test_first_order_check_rejects_a_silent_muscle_and_names_the_window():
    # n = 0 throughout: switching n on lowers phi(T) on the windows before T (12 of 20), most on [0.8, 0.85] s (by
    # 0.037 rad, measured: the activation and tendon force it builds peak near T)
    check = first_order_check(_weak_reach(), (BangBang("n", (0.0,), ()),), 1.0)
    assert not check.holds and len(check.lowered) == 12
    name, start, end, change = min(check.lowered, key=lambda m: m[3])
    assert name == "n" and (start, end) == pytest.approx((0.8, 0.85)) and change == pytest.approx(-0.037, abs=5e-4)
    assert (
        check.describe()
        == "not first-order optimal: n moved 0.05 off its bound on [0.8, 0.85] s lowers phi(T) by 0.037"
    )
    # that move is a closer approach: simulated on the exact model it reaches phi(T) = phi_final + change
    problem = _weak_reach()
    moved = simulate(problem.model, problem.params, check.best_move, 1.0, problem.initial_state(), rtol=1e-10)
    assert moved.value_at("phi", 1.0) == pytest.approx(check.phi_final + change, abs=1e-8)


def test_a_descent_from_a_silent_muscle_ends_at_full_excitation_and_its_certificate():
    # from n = 0 throughout, the test's moves switch n on window by window (each doubled up to 1) until no move
    # lowers phi(T): the input is then full excitation, whose phi(T) = 0.16930 rad the test certifies above
    reach = _weak_reach()
    full = first_order_check(reach, (BangBang("n", (1.0,), ()),), 1.0)
    descent = descend(reach, (BangBang("n", (0.0,), ()),), 1.0)
    assert descent.test.holds and descent.ended == "" and descent.T == 1.0
    assert descent.phi == pytest.approx(full.phi_final, abs=1e-9) and descent.phi == pytest.approx(0.16930, abs=1e-5)
    assert np.array_equal(descent.control["n"].values, np.ones(20))  # measured: 20 moves, 206 simulations
    assert descent.describe().startswith("a descent along the test's moves (20 moves, ")
    # the same number from a run that starts at a window's start from the state a run from t = 0 reaches there
    moved = simulate(reach.model, reach.params, descent.control, 1.0, reach.initial_state(), rtol=1e-10)
    assert moved.value_at("phi", 1.0) == pytest.approx(descent.phi, abs=1e-9)


def test_a_descent_out_of_simulations_says_so():
    # the budget is checked after a test: one test (21 simulations) and its round of moves, then the next test
    reach = _weak_reach()
    descent = descend(reach, (BangBang("n", (0.0,), ()),), 1.0, simulations=30)
    assert descent.ended == "simulations spent" and not descent.test.holds
    assert 30 <= descent.simulations <= 30 + 2 * 21 + 20 * 5  # two tests and one round's moves with their doublings
    assert "stopped: simulations spent" in descent.describe()


def test_a_descent_out_of_moves_says_so():
    reach = _weak_reach()
    descent = descend(reach, (BangBang("n", (0.0,), ()),), 1.0, steps=3)
    assert descent.steps == 3 and descent.ended == "moves spent" and not descent.test.holds
    # lower than n = 0's phi(T) (the leg hanging, pi/2; measured 0.731 rad after 3 moves), not yet full excitation's
    silent = first_order_check(reach, (BangBang("n", (0.0,), ()),), 1.0).phi_final
    assert silent == pytest.approx(np.pi / 2, abs=1e-3) and 0.16930 + 0.1 < descent.phi < silent - 0.5
    assert descent.describe().endswith(descent.test.describe()) and "stopped: moves spent" in descent.describe()


@pytest.mark.slow
def test_a_weak_muscle_is_reported_unreachable_with_its_closest_approach():
    # Fmax = 1500 N cannot lift the minimal model's leg to extension: full excitation, shot on the exact model,
    # gets to 0.16930 rad at T = 1 s, the horizon (measured), as close as the reachability optimum's replay (N = 40),
    # and passes the first-order test; the closest burst (0.6 s) gets to 0.19075 rad there
    problem = min_time_extension("minimal", KneeParameters().replace(Fmax=1500.0))
    with pytest.raises(Unreachable) as caught:
        solve(problem, QUIET40)
    exc = caught.value
    assert exc.status == UNREACHABLE
    assert exc.best == pytest.approx(0.16930, abs=1e-5)
    text = str(exc)
    assert text.startswith(
        "unreachable as far as the solver can tell: the closest any input found gets on the exact model is phi = "
        "0.16930 rad (n = 1 throughout, T = 1 s (the horizon's end), simulated on the exact model; "
        "first-order optimal on the exact model"
    )
    assert "the closest full-excitation burst of up to 0.6 s gets to 0.19075 rad on the exact model" in text
    assert text.endswith("the target is phi = 0 rad")


@pytest.mark.slow
def test_the_complete_model_at_Bm_500_is_unreachable_on_the_exact_model_where_the_smoothed_one_gets_there():
    # Bm = 500 N s/m: the reachability optimum on the smoothed model gets to phi(T) = -1e-8 rad, its replay on the
    # exact model to 0.0227 rad; full excitation on the exact model gets to 0.00991 rad at the horizon's end (1 s)
    # and passes the first-order test; the closest burst: 0.00719 rad smoothed, 0.01098 rad exact (measured)
    problem = min_time_extension("complete", KneeParameters().replace(Bm=500.0))
    with pytest.raises(Unreachable) as caught:
        solve(problem, CollocationOptions(ipopt=IpoptSettings(print_level=0)))
    exc = caught.value
    assert exc.best == pytest.approx(0.00991, abs=1e-5)
    text = str(exc)
    assert "is phi = 0.00991 rad (n = 1 throughout, T = 1 s (the horizon's end)" in text
    assert "first-order optimal on the exact model" in text and "a longer horizon gets closer" in text
    assert "gets to 0.01098 rad on the exact model (0.00719 rad on the smoothed one)" in text


@pytest.mark.slow
def test_the_command_line_exits_1_with_the_certificate(capsys):
    code = main(["solve", "min-time", "--model", "minimal", "--set", "Fmax=1500", "--nodes", "40"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert err[-1].startswith(f"kneeocp: solve failed: {UNREACHABLE}: unreachable as far as the solver can tell: ")


def test_a_failed_reachability_solve_still_reports_the_exact_approach(monkeypatch):
    # the reachability NLP ends Maximum_Iterations_Exceeded (forced here): the verdict is still Unreachable_Target,
    # with full excitation's 0.16930 rad on the exact model (as in the test above) and IPOPT's status in its words
    module = importlib.import_module("ocp.solve")
    problem = min_time_extension("minimal", KneeParameters().replace(Fmax=1500.0))
    with pytest.raises(UnreachableByBurst) as burst:
        guess_run(problem)

    def failing(*_args, **_kwargs):
        raise SolveFailed("stopped", "Maximum_Iterations_Exceeded", 3000, {"T": 0.5}, 4.0)

    monkeypatch.setattr(module, "solve", failing)
    with pytest.raises(Unreachable) as caught:
        module._solve_past_the_burst_search(problem, QUIET40, burst.value)
    exc = caught.value
    assert exc.status == UNREACHABLE and exc.iterations == 3000 and exc.iterate == {"T": 0.5}
    assert exc.best == pytest.approx(0.16930, abs=1e-5)
    assert "T up to 1 s) did not converge: Maximum_Iterations_Exceeded; the closest full-excitation burst" in str(exc)
