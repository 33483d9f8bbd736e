"""The antagonist study's claims (docs/antagonist.md): the registry's guesses drive a two-input model's quadriceps,
and on the complete model the free antagonist is no slower than the silent one, with a replay that lands on the
optimiser's final angle and never hyperextends."""

from __future__ import annotations

import pytest

from dynamics import Control, KneeParameters
from problems.max_force import guess_controls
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
    controls = [g for g in tries if not isinstance(g, str)]  # "linear" needs no input mapping
    assert controls and all(isinstance(g, dict) and set(g) == {"n"} for g in controls)
    assert all(isinstance(g["n"], Control) for g in controls)


def test_one_input_guesses_are_unchanged():
    """Without the antagonist the guesses are the very controls of ``guess_controls`` (numerics unchanged)."""
    entry = get_problem("max-force")
    problem = entry.build("minimal", KneeParameters(), "peak", None, ProblemSettings())
    assert [repr(g) for g in guesses(entry, "peak", 4, 0, problem)] == [repr(g) for g in guess_controls("peak")]
