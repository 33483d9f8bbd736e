"""The problem registry shared by ``solve`` and the studies: ``--starts K`` means K starts, defaults are the
problem's own guesses, and ``convergence`` refuses ``--nodes`` (it solves each mesh of ``--meshes``)."""

from __future__ import annotations

import pytest

from dynamics import Burst
from problems.cli import main
from problems.max_force import guess_controls
from problems.min_time import BrakeGuess
from problems.registry import PROBLEMS, guesses
from problems.studies.spec import StudySpec


@pytest.mark.parametrize("variant", ["peak", "extension", "impulse"])
@pytest.mark.parametrize("starts", [1, 2, 5, 7])
def test_max_force_runs_exactly_the_starts_asked(variant: str, starts: int) -> None:
    entry = PROBLEMS["max-force"]
    problem = entry.build("minimal", StudySpec().params(), variant, None)
    tries = guesses(entry, variant, starts, 0, problem)
    assert len(tries) == starts
    assert tries[0] == Burst(0.0, 0.2)  # the thesis' burst first (problems/max_force.py guess_controls)


def test_default_starts_are_the_problems_own_guesses() -> None:
    assert StudySpec("min-time").starts == 1
    assert StudySpec("max-force", variant="peak").starts == len(guess_controls("peak")) == 4
    assert StudySpec("max-force", variant="impulse").starts == len(guess_controls("impulse")) == 3
    assert StudySpec("max-force", starts=1).starts == 1


def test_min_time_alternatives_follow_the_brake_guess() -> None:
    # min-time's own guess is the brake guess, which is the plain simulated guess on a one-input model
    entry = PROBLEMS["min-time"]
    problem = entry.build("minimal", StudySpec().params(), "", None)
    first, *rest = guesses(entry, "", 3, 0, problem)
    assert isinstance(first, BrakeGuess) and rest == [Burst(0.0, 0.15), Burst(0.0, 0.3)]


def test_convergence_refuses_nodes(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["convergence", "min-time", "--nodes", "50"]) == 2
    assert "--meshes" in capsys.readouterr().err


def test_starts_below_one_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solve", "max-force", "--starts", "0"]) == 2
    assert main(["compare", "max-force", "--starts", "0"]) == 2
    assert capsys.readouterr().err.count("--starts must be >= 1, got 0") == 2
