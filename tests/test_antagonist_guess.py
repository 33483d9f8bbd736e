"""The brake guess of two-input minimum-time extension (problems.min_time.BrakeGuess): the free optima's structure
(quadriceps burst, a pause, the hamstrings to the stop), a leg that stops at the target, and the default guess for
anything else (docs/decisions.md#antagonist-brake-guess)."""

from __future__ import annotations

import numpy as np
import pytest

from ocp import SimulatedGuess
from problems.min_time import BRAKE_GAP, BrakeGuess, min_time_extension


@pytest.fixture(scope="module")
def minimal_run():
    """The brake guess' simulation of the minimal model with the antagonist to ``φ(T) = 0.05`` rad."""
    return BrakeGuess().run(min_time_extension("minimal+hamstrings", target_phi=0.05))


def test_the_braked_leg_stops_at_the_target(minimal_run):
    # the secant stops within 1e-5 rad; T is the stop, so phi_dot(T) = 0 holds in the guess too
    x = minimal_run.trajectory.state_at(np.array([minimal_run.T]))[:, 0]
    assert x[0] == pytest.approx(0.05, abs=1e-5)
    assert abs(x[1]) < 0.05  # [rad/s] at the minimum of phi, sampled on the simulator's output grid


def test_the_quadriceps_burst_is_followed_by_the_hamstrings(minimal_run):
    u = minimal_run.control
    t1 = float(minimal_run.source.split("0-")[1].split(" s")[0])
    assert tuple(u(0.0)) == (1.0, 0.0)
    assert tuple(u(t1 + BRAKE_GAP / 2)) == (0.0, 0.0)
    assert tuple(u(minimal_run.T)) == (0.0, 1.0)
    assert t1 + BRAKE_GAP < minimal_run.T


def test_a_one_input_problem_gets_the_default_guess():
    problem = min_time_extension("minimal")
    run, default = BrakeGuess().run(problem), SimulatedGuess().run(problem)
    assert run.source == default.source
    assert run.T == default.T


@pytest.mark.slow
def test_from_the_brake_guess_the_complete_model_converges_no_slower():
    """Complete model, ``φ(T) = 0.05``, N = 60: from the brake guess the free optimum is no slower than from the
    default guess (0.259341 s, tests/test_antagonist_study.py) and replays within 1e-4 rad, never below 0."""
    from ocp import CollocationOptions, IpoptSettings, replay, solve

    problem = min_time_extension("complete+hamstrings", target_phi=0.05)
    sol = solve(problem, CollocationOptions(n_intervals=60, ipopt=IpoptSettings(print_level=0)), BrakeGuess())
    assert sol.success
    assert sol.t_final <= 0.259341 + 5e-6
    rep = replay(sol)
    assert abs(rep.final_state_error["phi"]) < 1e-4
    assert rep.min_phi >= 0.0
