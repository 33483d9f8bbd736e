"""Honest infeasibility (ocp.reach): when no full-excitation burst reaches the target angle, the reachability
problem (min φ(T) over every admissible input) is solved, and the target is either solved from its optimum or
reported unreachable with the closest approach found."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dynamics import KneeParameters
from ocp import CollocationOptions, FreeTime, IpoptSettings, solve
from ocp.objectives import MinimizeFinalOutput, objective_from_json
from ocp.reach import UNREACHABLE, Unreachable, reachability_problem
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


@pytest.mark.slow
def test_a_weak_muscle_is_reported_unreachable_with_its_closest_approach():
    # Fmax = 1500 N cannot lift the minimal model's leg to extension: the reachability optimum (N = 40, measured)
    # gets to 0.1693 rad on the exact model at T = 1 s, the horizon
    problem = min_time_extension("minimal", KneeParameters().replace(Fmax=1500.0))
    with pytest.raises(Unreachable) as caught:
        solve(problem, QUIET40)
    exc = caught.value
    assert exc.status == UNREACHABLE
    assert 0.1 < exc.best < 0.2
    text = str(exc)
    assert text.startswith("unreachable as far as the solver can tell: the closest any input found gets is phi = ")
    assert f"{exc.best:.5f} rad" in text and text.endswith("the target is phi = 0 rad")


@pytest.mark.slow
def test_the_command_line_exits_1_with_the_certificate(capsys):
    code = main(["solve", "min-time", "--model", "minimal", "--set", "Fmax=1500", "--nodes", "40"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert err[-1].startswith(f"kneeocp: solve failed: {UNREACHABLE}: unreachable as far as the solver can tell: ")
