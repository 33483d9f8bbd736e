"""Replay-driven mesh refinement (ocp.refine): intervals whose local error is above tolerance are split and the
problem re-solved warm until the exact-model replay meets the accuracy."""

from __future__ import annotations

import numpy as np
import pytest

from dynamics import KneeParameters, get_model
from dynamics.base import breakpoints_function
from dynamics.components import Smoothing
from ocp import CollocationOptions, IpoptSettings, MeshLayout, solve
from ocp.refine import (
    HYPEREXTENSION_TOLERANCE,
    Accuracy,
    kink_cuts,
    local_errors,
    parts_to_split,
    refine,
    split_layout,
    with_kinks,
)
from ocp.solution import SolveFailed
from problems.min_time import min_time_extension

# The default minimal-model optimum (LGR-3, N = 100; docs/decisions.md and the README's main job): its replay
# follows the optimiser to 6.8e-5 rad, within the default accuracy.
T_MINIMAL_N100 = 0.25606911669277016  # 0.2560691167417997 on another CPU (docs/decisions.md#cpu-dependence)
QUIET = IpoptSettings(print_level=0)


def test_split_layout_cuts_intervals_into_equal_parts():
    layout = split_layout(MeshLayout((0.5, 0.25, 0.25), input_scaling=1.0), np.array([2, 1, 3]))
    np.testing.assert_allclose(layout.fractions, [0.25, 0.25, 0.25, 1 / 12, 1 / 12, 1 / 12], rtol=1e-15)
    assert layout.input_scaling == 1.0


def test_split_layout_cuts_at_given_fractions_where_given():
    layout = MeshLayout((0.5, 0.25, 0.25), input_scaling=1.0)
    cut = split_layout(layout, np.array([2, 1, 3]), {0: [0.1, 0.6], 2: []})
    np.testing.assert_allclose(cut.fractions, [0.05, 0.25, 0.2, 0.25, 1 / 12, 1 / 12, 1 / 12], rtol=1e-15)


def test_breakpoints_hold_the_reduced_models_activation_threshold():
    # one argument of the exact reduced model's primitives is a - c (spec 5.22, c = 0.01): it reads 0.29 at a = 0.3
    # and 0.49 at a = 0.5, whatever the other states; exact, its smoothing width is 0, smoothed it is the
    # Smoothing's activation width (1e-3)
    model = get_model("reduced")
    p = KneeParameters()
    x = model.rest_state(p)
    for smoothing, width in ((None, 0.0), (Smoothing(), Smoothing().activation)):
        f = breakpoints_function(model, smoothing)
        values = []
        for a in (0.3, 0.5):
            x[model.index("a")] = a
            b, w = (np.asarray(v).ravel() for v in f(x, [1.0], p.vector()))
            values.append(b)
        rows = np.flatnonzero(np.isclose(values[0], 0.29, atol=1e-12) & np.isclose(values[1], 0.49, atol=1e-12))
        assert rows.size >= 1 and np.all(w[rows] == width)


@pytest.fixture(scope="module")
def reduced_min_time():
    return solve(min_time_extension("reduced"), CollocationOptions(ipopt=QUIET))


def test_kink_cuts_put_a_node_where_the_activation_crosses_c(reduced_min_time):
    # from rest (a = 0) under n = 1, a = 1 - exp(-t / tau_act) crosses c = 0.01 at t = -tau_act ln(0.99) = 12.06 us,
    # 0.1065 into the first interval (113 us); the cut is there to 1e-4 of the interval (measured 5e-6). The other
    # cut (0.078) is the fibre velocity changing sign; the fibre length passing a kink of the parallel spring (at
    # 0.670) spans fewer than KINK_SHARPNESS smoothing widths over the interval and is not cut
    sol = reduced_min_time
    p = KneeParameters()
    t_c = -p.tau_act * np.log(1.0 - p.c)
    cuts = kink_cuts(sol, 0)
    assert len(cuts) == 2 and cuts[0] == pytest.approx(0.078, abs=1e-3)
    assert abs(cuts[1] - t_c / (sol.t[1] - sol.t[0])) < 1e-4
    assert kink_cuts(sol, 50) == []  # mid-motion, full excitation: nothing switches inside an interval


def test_with_kinks_keeps_the_equal_cuts_away_from_the_kinks():
    assert with_kinks(2, []) == [0.5]
    assert with_kinks(2, [0.078, 0.1065]) == [0.078, 0.1065, 0.5]
    assert with_kinks(3, [0.34]) == [0.34, 2 / 3]  # 1/3 is within KINK_MARGIN (0.02) of the kink


def test_a_failed_re_solve_on_the_kink_cuts_is_tried_on_the_equal_split(reduced_min_time, monkeypatch):
    # the reduced min-time optimum's first interval has two kinks (above): its split has 4 parts, the equal one 2;
    # when the first fails (forced), the equal split is re-solved, and the failed try's iterations are counted
    import ocp.refine as refine_module

    real = refine_module.resolve_on_layout
    layouts = []

    def first_fails(solution, layout, problem, second_try=True):
        layouts.append((layout.n_intervals, second_try))
        if len(layouts) == 1:
            raise SolveFailed("forced", "Maximum_Iterations_Exceeded", 500, {}, 1.0)
        return real(solution, layout, problem, second_try)

    monkeypatch.setattr(refine_module, "resolve_on_layout", first_fails)
    result = refine(reduced_min_time, max_rounds=1)
    assert layouts[:2] == [(103, False), (101, True)]  # the kink cuts' try gets no exact-Hessian second try
    assert result.rounds[1].n_intervals == 101 and result.rounds[1].iterations >= 500


def test_a_failed_narrowing_ends_uncertified_with_its_work_in_the_record(reduced_min_time, monkeypatch):
    # the reduced min-time refinement's second re-solve narrows the smoothing (above); forced to fail, the
    # refinement ends with the first re-solve's answer, and its record holds the failed try: the reason names it
    # with its iterations, a stage that is not kept, and the totals include its iterations and seconds
    import ocp.refine as refine_module

    real, calls = refine_module.resolve_on_layout, []

    def narrowing_fails(solution, layout, problem, second_try=True):
        calls.append(layout.n_intervals)
        if len(calls) == 2:
            raise SolveFailed("forced", "Maximum_Iterations_Exceeded", 500, {}, 2.5)
        return real(solution, layout, problem, second_try)

    monkeypatch.setattr(refine_module, "resolve_on_layout", narrowing_fails)
    result = refine(reduced_min_time)
    assert not result.certified and len(result.rounds) == 2
    assert result.reason.endswith(
        "the re-solve with a 10x narrower smoothing failed: Maximum_Iterations_Exceeded after 500 iterations"
    )
    last = result.solution.stages[-1]
    assert (last.role, last.status, last.iterations, last.kept) == ("refine", "Maximum_Iterations_Exceeded", 500, False)
    assert last.note == "the re-solve with a 10x narrower smoothing" and last.solve_seconds == 2.5
    assert sum(st.kept for st in result.solution.stages) == 1
    assert result.solution.iterations == sum(st.iterations for st in result.solution.stages)
    assert result.solution.wall_time_s == pytest.approx(sum(st.solve_seconds for st in result.solution.stages))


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
    assert result.solution.t_final == pytest.approx(T_MINIMAL_N100, rel=1e-8)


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


@pytest.mark.slow
def test_the_reduced_min_time_optimum_certifies_in_two_re_solves(reduced_min_time, monkeypatch):
    # the kink cuts take the first re-solve's own-model error below the tolerance, so the second narrows the
    # smoothing and meets the accuracy (three re-solves with equal splits: 100 -> 101 -> 102 -> 102, measured).
    # Neither re-solve would get an exact-Hessian second try: the kink cuts' has the equal split to fall back on,
    # the narrowing none (docs/decisions.md#narrow-no-fallback)
    import ocp.refine as refine_module

    real, tries = refine_module.resolve_on_layout, []

    def recorded(solution, layout, problem, second_try=True):
        tries.append(second_try)
        return real(solution, layout, problem, second_try)

    monkeypatch.setattr(refine_module, "resolve_on_layout", recorded)
    result = refine(reduced_min_time)
    assert tries == [False, False]
    assert result.certified
    assert [r.n_intervals for r in result.rounds] == [100, 103, 103]
    assert result.rounds[1].own_model_error < 1.0 and result.rounds[2].smoothing_narrowed == 10.0
    assert result.rounds[2].replay_error < 0.1
