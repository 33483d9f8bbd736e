"""The max-force timing shot polished to the earliest ``T`` at which the switches' best meets the target
(docs/decisions.md#timing-envelope): the same ``T`` from different starts, where SLSQP alone differed by 1.4e-5."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ocp.shot_polish import earliest_form
from ocp.switching import BangBang, shoot_switches
from problems.max_force import earliest_problem, max_tendon_force
from problems.min_time import min_time_extension

SIMPLIFIED_TARGET = 2512.7152518916932
"""[N] 0.995 of the simplified complete model's exact max-force peak (docs/certified/, the timing's Ft(T))."""


def _timing_shot(model: str, target: float, switches: tuple[float, float], t_final: float):
    """The timing shot of the rise-fall-rise answer from these switch times and final time [s]."""
    timing = earliest_problem(max_tendon_force(model), target / 0.995)
    start = SimpleNamespace(t_final=t_final, objective=t_final, problem=timing)
    return shoot_switches(start, timing, (BangBang("n", (1.0, 0.0, 1.0), switches),))


def test_the_polish_applies_to_a_free_time_minimised_against_one_condition() -> None:
    timing = earliest_problem(max_tendon_force("minimal"), 5482.0)
    assert earliest_form(timing, np.array([0.2, 0.4, 0.45]))
    assert not earliest_form(timing, np.array([0.45]))  # nothing to move but T
    assert not earliest_form(min_time_extension("minimal"), np.array([0.2, 0.25]))  # two conditions: a root
    assert not earliest_form(max_tendon_force("minimal"), np.array([0.2, 0.4, 0.45]))  # a maximum, no condition


@pytest.mark.slow
def test_the_simplified_complete_timing_is_the_same_from_two_starts() -> None:
    # SLSQP alone: 0.4053504256 s from the refined mesh's switching, 0.4053559675 s from the unrefined mesh's (below)
    near = _timing_shot("simplified_complete", SIMPLIFIED_TARGET, (0.247066793605122, 0.38279801736639985), 0.40535043)
    far = _timing_shot("simplified_complete", SIMPLIFIED_TARGET, (0.24887901452410702, 0.3938714053251425), 0.41512934)
    for shot in (near, far):
        assert shot.success and "polished: the earliest T" in shot.message
        assert abs(shot.terminal_miss["Ft"]) < 1e-3  # N
        assert shot.min_limit_state > 0.0
    assert near.t_final == pytest.approx(0.4053494, abs=2e-7)
    assert abs(near.t_final - far.t_final) < 2e-7  # s; 5e-7 relative


@pytest.mark.slow
def test_a_timing_on_the_limit_state_is_polished_by_newton_steps() -> None:
    # the reduced model's timing ends on phi = 0 (1.6e-11 rad), where the earliest-T polish did not converge in 400
    # simulations; it is polished by Newton steps with phi = 0 and Ft(T) held (docs/decisions.md#newton-polish), to
    # the same T from its own answer and from switches 1 ms off (SLSQP alone: 2.3e-5 s apart between starts)
    near = _timing_shot("reduced", 2621.530063085296, (0.22094983961646567, 0.3618558011294939), 0.38433104)
    far = _timing_shot("reduced", 2621.530063085296, (0.22194983961646567, 0.3628558011294939), 0.38533104)
    for shot in (near, far):
        assert shot.success and "polished: the earliest T" not in shot.message
        assert abs(shot.min_limit_state) < 1e-7 and abs(shot.terminal_miss["Ft"]) < 1e-3
    assert "Newton steps" in near.message or "Newton steps" in far.message
    assert near.t_final == pytest.approx(0.3843310, abs=1e-6)
    assert abs(near.t_final - far.t_final) < 1e-8  # s
