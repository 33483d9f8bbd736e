"""Replay-driven mesh refinement (ocp.refine): intervals whose local error is above tolerance are split and the
problem re-solved warm until the exact-model replay meets the accuracy."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics import get_model
from ocp import CollocationOptions, IpoptSettings, MeshLayout, solve
from ocp.refine import (
    HYPEREXTENSION_TOLERANCE,
    Accuracy,
    local_errors,
    parts_to_split,
    refine,
    split_layout,
)
from problems.min_time import min_time_extension

# The default minimal-model optimum (LGR-3, N = 100; docs/decisions.md and the README's main job): its replay
# follows the optimiser to 6.8e-5 rad, within the default accuracy.
T_MINIMAL_N100 = 0.25606911669277016
QUIET = IpoptSettings(print_level=0)


def test_split_layout_cuts_intervals_into_equal_parts():
    layout = split_layout(MeshLayout((0.5, 0.25, 0.25), input_scaling=1.0), np.array([2, 1, 3]))
    np.testing.assert_allclose(layout.fractions, [0.25, 0.25, 0.25, 1 / 12, 1 / 12, 1 / 12], rtol=1e-15)
    assert layout.input_scaling == 1.0


def test_parts_follow_the_schemes_order():
    # order 3: local error ~ h^4, so an error 16 shares over needs h/2 and 100 shares h/3.16 (capped at 4 parts)
    share = 0.25
    errors = np.array([0.1, share * 16, share * 100, 0.0, np.inf, share * 1.5])
    dipping = np.array([False, False, False, True, False, False])
    np.testing.assert_array_equal(parts_to_split(errors, dipping, order=3), [1, 2, 4, 2, 4, 2])


@pytest.mark.parametrize("field", ["limit_state", "relative"])
@pytest.mark.parametrize("value", [0.0, -1e-4, float("nan"), float("inf")])
def test_accuracy_must_be_a_positive_number(field, value):
    with pytest.raises(ValueError, match=rf"^Accuracy\.{field} must be a finite number > 0, got"):
        Accuracy(**{field: value})


def test_tolerances_are_absolute_on_phi_and_relative_to_scale_elsewhere():
    model = get_model("minimal")
    tol = Accuracy(limit_state=2e-4, relative=1e-2).tolerances(model)
    expected = [2e-4 if s == "phi" else 1e-2 * model.scale(s) for s in model.state_names]
    np.testing.assert_array_equal(tol, expected)


@pytest.fixture(scope="module")
def coarse_refinement():
    # trapezoidal on 20 intervals: the replay misses by 52 tolerances (measured), so refinement must act
    problem = min_time_extension("minimal")
    options = CollocationOptions(n_intervals=20, scheme="trapezoidal", ipopt=QUIET)
    solution = solve(problem, options)
    return solution, refine(solution, problem=problem)


@pytest.mark.slow
def test_refinement_meets_the_accuracy_on_a_coarse_trapezoidal_mesh(coarse_refinement):
    solution, result = coarse_refinement
    rounds = result.rounds
    assert rounds[0].n_intervals == 20 and rounds[0].replay_error > 10.0  # measured 52.6
    assert result.certified and result.reason == ""
    assert rounds[-1].replay_error <= 1.0
    assert [r.n_intervals for r in rounds] == sorted({r.n_intervals for r in rounds})  # each round finer
    assert result.solution.n_intervals == rounds[-1].n_intervals
    # the refined optimum agrees with the fine LGR one to the trapezoidal rule's accuracy (measured 1.0e-5 s)
    assert abs(result.solution.t_final - T_MINIMAL_N100) < 5e-5
    assert result.solution.min_phi >= -HYPEREXTENSION_TOLERANCE


@pytest.mark.slow
def test_refinement_records_every_solve(coarse_refinement):
    solution, result = coarse_refinement
    stages = result.solution.stages
    assert stages[: len(solution.stages)] == tuple(
        type(st)(**{**st.describe(), "kept": False}) for st in solution.stages
    )
    assert sum(st.role == "refine" for st in stages) == len(result.rounds) - 1
    assert result.solution.iterations == sum(st.iterations for st in stages)
    assert sum(st.kept for st in stages) == 1
    assert result.describe()["rounds"][0]["n_intervals"] == 20


@pytest.mark.slow
def test_an_accurate_solution_is_returned_unchanged():
    problem = min_time_extension("minimal")
    solution = solve(problem, CollocationOptions(ipopt=QUIET))
    result = refine(solution, problem=problem)
    assert result.certified and result.solution is solution and len(result.rounds) == 1
    assert result.rounds[0].replay_error < 1.0  # measured 0.68 (6.8e-5 rad)
    assert result.solution.t_final == T_MINIMAL_N100


@pytest.mark.slow
def test_a_spent_budget_is_reported_not_certified(coarse_refinement):
    solution, _ = coarse_refinement
    result = refine(solution, max_rounds=0, problem=solution.problem)
    assert not result.certified and result.solution is solution
    assert result.reason.startswith("the replay's phi deviates by") and result.reason.endswith(
        "; 0 refinement rounds spent"
    )
    too_few = refine(solution, max_intervals=21, problem=solution.problem)
    assert not too_few.certified and "would exceed the budget of 21" in too_few.reason
    assert float(np.max(local_errors(solution, Accuracy()))) > 10.0  # the mesh is the cause (measured 48)


@pytest.mark.slow
def test_a_mesh_that_meets_the_accuracy_on_its_own_model_narrows_the_smoothing_first():
    # the default complete-model optimum (N = 100): its own smoothed model replays within 0.62 tolerances, the exact
    # model misses by 2.29 (on lm_dot; measured, docs/decisions.md#narrow-first), so splitting cannot remove the miss:
    # one re-solve with a 10x narrower smoothing on the same mesh meets the accuracy (measured 0.61 tolerances)
    problem = min_time_extension("complete")
    result = refine(solve(problem, CollocationOptions(ipopt=QUIET)), problem=problem)
    first, last = result.rounds[0], result.rounds[-1]
    assert first.replay_error > 1.0 and first.own_model_error <= 1.0
    assert result.certified and len(result.rounds) == 2
    assert last.n_intervals == first.n_intervals == 100 and last.smoothing_narrowed == 10.0
    assert last.replay_error <= 1.0
