"""The replay's verdict (ocp.replay.certify) on terminal conditions without a tolerance of their own."""

from __future__ import annotations

import pytest

from ocp import CollocationOptions, IpoptSettings, replay, solve
from problems.min_time import min_time_extension


def test_a_terminal_condition_without_its_own_tolerance_is_checked_at_one_percent_of_its_scale():
    """The timed max-force peak fixes ``Ft(T)``; it was not checked at all, so the complete model's default peak
    read certified with its replay 58 N short (docs/decisions.md#certify-any-terminal). ``Ft`` (an output of the
    minimal model, scale 1000 N) now misses beyond 10 N."""
    from ocp.replay import CERTIFY_SCALE_SHARE, certify

    sol = solve(min_time_extension("minimal"), CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    report = replay(sol)
    reached = report.trajectory.value_at("Ft", sol.t_final)
    assert CERTIFY_SCALE_SHARE * sol.model.scale("Ft") == pytest.approx(10.0)
    assert certify(report, {"Ft": reached + 5.0}) == []
    (miss,) = certify(report, {"Ft": reached + 20.0})
    assert miss.startswith("Ft(T) = ") and "(tolerance 10)" in miss
