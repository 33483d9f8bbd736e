"""The antagonist study's claims (docs/antagonist.md): the registry's guesses drive a two-input model's quadriceps,
and on the complete model the free antagonist is no slower than the silent one, with a replay that lands on the
optimiser's final angle and never hyperextends."""

from __future__ import annotations

import pytest

from dynamics import Control, KneeParameters, PiecewiseConstant
from problems.max_force import PullGuess, guess_controls
from problems.registry import get_problem, guesses
from problems.settings import ProblemSettings


@pytest.mark.parametrize("variant", ["peak", "extension", "impulse"])
def test_max_force_guesses_drive_the_quadriceps_of_a_two_input_model(variant):
    """A bare burst made a two-input model's guess simulation raise TypeError (``kneeocp compare max-force
    --antagonist`` crashed); each guess, the multi-start's alternatives included, is now ``{"n": control}``."""
    entry = get_problem("max-force")
    problem = entry.build("minimal+hamstrings", KneeParameters(), variant, None, ProblemSettings())
    tries = guesses(entry, variant, 8, 0, problem)
    assert len(tries) == 8
    # "linear" needs no input mapping; the peak's PullGuess maps its own inputs (tested below)
    controls = [g for g in tries if not isinstance(g, str | PullGuess)]
    assert controls and all(isinstance(g, dict) and set(g) == {"n"} for g in controls)
    assert all(isinstance(g["n"], Control) for g in controls)


def test_the_pull_guess_lets_a_free_antagonist_pull_during_the_quadriceps_rest():
    """With a free antagonist the third peak start adds ``n_h = 1`` while ``n`` rests (docs/decisions.md
    #antagonist-pull-guess); with one input it is the plain rise-fall-rise control, with a silent antagonist that
    control on ``n`` only, so those solves are unchanged."""
    entry = get_problem("max-force")
    pull = entry.first_guesses("peak")[2]
    assert isinstance(pull, PullGuess)
    rise = [0.0, 0.15, 0.4, 10.0]
    one = pull.control(entry.build("minimal", KneeParameters(), "peak", None, ProblemSettings()))
    assert isinstance(one, PiecewiseConstant) and list(one.t) == rise and list(one.values) == [1.0, 0.0, 1.0]
    silent_settings = ProblemSettings(bounds={"n_h": (0.0, 0.0)})
    silent = pull.control(entry.build("minimal+hamstrings", KneeParameters(), "peak", None, silent_settings))
    assert set(silent) == {"n"} and list(silent["n"].values) == [1.0, 0.0, 1.0]
    free = pull.control(entry.build("minimal+hamstrings", KneeParameters(), "peak", None, ProblemSettings()))
    assert set(free) == {"n", "n_h"}
    assert list(free["n_h"].t) == rise and list(free["n_h"].values) == [0.0, 1.0, 0.0]


def test_one_input_guesses_are_unchanged():
    """Without the antagonist the guesses are the very controls of ``guess_controls`` (numerics unchanged)."""
    entry = get_problem("max-force")
    problem = entry.build("minimal", KneeParameters(), "peak", None, ProblemSettings())
    assert [repr(g) for g in guesses(entry, "peak", 4, 0, problem)] == [repr(g) for g in guess_controls("peak")]


@pytest.fixture(scope="module")
def complete_pair() -> tuple:
    """The complete model's min-time optima to ``φ(T) = 0.05`` rad with the antagonist free and silent
    (``n_h`` bounded to 0), N = 60, defaults otherwise (the model cannot reach full extension with the passive
    hamstrings: docs/antagonist.md)."""
    from ocp import CollocationOptions, IpoptSettings, solve

    entry = get_problem("min-time")
    options = CollocationOptions(n_intervals=COMPLETE_NODES, ipopt=IpoptSettings(print_level=0))
    free_settings = ProblemSettings(target_angle=0.05)
    silent_settings = ProblemSettings(target_angle=0.05, bounds={"n_h": (0.0, 0.0)})
    build = entry.build
    free = solve(build("complete+hamstrings", KneeParameters(), "", None, free_settings), options)
    silent = solve(build("complete+hamstrings", KneeParameters(), "", None, silent_settings), options)
    return free, silent


COMPLETE_NODES = 60
"""Mesh intervals of the complete model's pair (N = 100 in docs/antagonist.md: 0.259058 against 0.262679 s)."""

COMPLETE_FREE_T = 0.259341
"""[s] Free antagonist, N = 60 (docs/decisions.md#the-antagonist-study)."""

COMPLETE_SILENT_T = 0.262701
"""[s] Silent antagonist, N = 60 (docs/decisions.md#the-antagonist-study)."""


@pytest.mark.slow
def test_the_complete_models_free_antagonist_is_no_slower_than_the_silent_one(complete_pair):
    # the free optimum contains the silent one (1.3 % faster at N = 60)
    free, silent = complete_pair
    assert free.success and silent.success
    assert free.t_final <= silent.t_final * (1 + 1e-6)
    assert free.t_final == pytest.approx(COMPLETE_FREE_T, abs=5e-4)
    assert silent.t_final == pytest.approx(COMPLETE_SILENT_T, abs=5e-4)
    assert float(free.inputs["n_h"].max()) > 0.5  # the hamstrings fire: a brake, not a passive spring


@pytest.mark.slow
def test_the_complete_models_replays_land_on_the_optimisers_angle(complete_pair):
    from ocp import replay

    for sol in complete_pair:
        rep = replay(sol)
        assert abs(rep.final_state_error["phi"]) < 1e-4
        assert rep.min_phi >= 0.0
