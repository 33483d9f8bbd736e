"""Exact switching times (ocp.switching): a bang-bang optimum is recognised from its mesh inputs and its switch
times are found by shooting on the exact model."""

from __future__ import annotations

import sys
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from exact_shots import TIMED_PEAK as SHOT_BASE

from ocp import CollocationOptions, IpoptSettings, solve
from ocp.switching import BangBang, _one_input, bang_bang_structure, shoot_switches, without_arc
from problems.max_force import max_tendon_force
from problems.min_time import min_time_extension

switching = sys.modules["ocp.switching"]
PEAK_PROBLEM = max_tendon_force("minimal")


def _mesh(u: list[float], h: float = 0.001) -> SimpleNamespace:
    """The two attributes of a solution the structure reads: node times and the final time."""
    t = h * np.arange(len(u) + 1)
    return SimpleNamespace(t=t, t_final=float(t[-1]))


def test_one_partial_interval_is_a_switch_that_keeps_the_integral():
    u = [1.0] * 50 + [0.6] + [0.0] * 50
    values, switches = _one_input(_mesh(u), np.array(u), 0.0, 1.0)
    assert values == (1.0, 0.0)
    assert switches == pytest.approx((0.0506,), abs=1e-15)  # 50 ms at n = 1, then 0.6 of the 1 ms interval


def test_two_switches_and_an_upper_bound_below_one():
    u = [0.0] * 40 + [0.2] + [0.8] * 60 + [0.0] * 40
    values, switches = _one_input(_mesh(u), np.array(u), 0.0, 0.8)
    assert values == (0.0, 0.8, 0.0)
    # 0 → 0.8 in interval 40 (0.2 of 0.8 there: the switch 3/4 into it), 0.8 → 0 at node 101
    assert switches == pytest.approx((0.04075, 0.101), abs=1e-15)


@pytest.mark.parametrize(
    ("u", "switch"),
    [
        # the complete model's optimum at Bm = 257.1 N*s/m warm-started from 180 inside a sweep: one interval at 0.943
        # inside the full arc (mean distance 0.057 from 1), then the switch interval at 0.378
        ([1.0] * 50 + [0.943] + [1.0] * 20 + [0.378] + [0.0] * 20, 0.071378),
        # the cold optimum at Bm = 180 after a resume: the switch window, then a blip of 0.058 and 0.273 over the last
        # two intervals (mean distance 0.166 from 0)
        ([1.0] * 50 + [0.874, 0.09, 0.09] + [0.0] * 120 + [0.058, 0.273], 0.051054),
        ([0.9] + [1.0] * 50 + [0.0] * 20, 0.051),  # a first interval near the first arc's bound
    ],
)
def test_noise_near_an_arcs_bound_joins_the_arc(u, switch):
    values, switches = _one_input(_mesh(u), np.array(u), 0.0, 1.0)
    assert values == (1.0, 0.0)
    assert switches == pytest.approx((switch,), abs=1e-12)  # the switch window's integral kept, the noise ignored


def test_a_switch_window_of_three_intervals_is_a_switch_however_long():
    # the minimal model's untimed max-force optimum at Bm = 180 N*s/m: 0 -> 1 over three 6.9 ms intervals at 0.34,
    # 0.966, 0.998, 21 ms against 2 % of T = 11.6 ms; ocp.switching.WINDOW_INTERVALS
    u = [0.0] * 22 + [0.34, 0.966, 0.998] + [1.0] * 30 + [0.0] * 29
    values, switches = _one_input(_mesh(u, h=0.0069), np.array(u), 0.0, 1.0)
    assert values == (0.0, 1.0, 0.0)
    # the window keeps its integral: 1 on [t_s, t_25) holds (0.34 + 0.966 + 0.998) * 6.9 ms
    assert switches[0] == pytest.approx(0.0069 * (25 - (0.34 + 0.966 + 0.998)), abs=1e-12)


@pytest.mark.parametrize(
    "u",
    [
        [1.0] * 50 + [0.5] * 4 + [0.0] * 50,  # a 4 ms window in 104 ms: more than 2 % of T and 3 intervals
        [1.0] * 50 + [0.5] * 4 + [1.0] * 50,  # a dip of 4 ms between two arcs at one bound: as long, not a pulse
        [1.0] * 50 + [0.6] * 2 + [1.0] * 50,  # a short dip nearer its arcs' bound than the other: not a pulse
        [0.5] * 100,  # a plateau
        [0.5] + [1.0] * 99,  # an intermediate first interval
    ],
)
def test_intermediate_levels_are_not_bang_bang(u):
    assert _one_input(_mesh(u), np.array(u), 0.0, 1.0) is None


@pytest.mark.parametrize(
    ("u", "h", "values", "switches"),
    [
        # a short pulse off between two full arcs: an off arc of its 2 ms
        ([1.0] * 50 + [0.0] * 2 + [1.0] * 50, 0.001, (1.0, 0.0, 1.0), (0.050, 0.052)),
        # a dip half-way to the other bound for one interval: an off arc of half of it, centred
        ([1.0] * 50 + [0.5] + [1.0] * 50, 0.001, (1.0, 0.0, 1.0), (0.05025, 0.05075)),
        # the complete model's untimed max-force optimum (docs/decisions.md#short-pulse): 0.238 and 0.969 over two
        # 6.76 ms intervals between off arcs: an on arc of (0.238 + 0.969) intervals, centred on the excess'
        # centroid (0.238*23.5 + 0.969*24.5)/1.207 = 24.3028 intervals
        (
            [1.0] * 10 + [0.0] * 13 + [0.238, 0.969] + [0.0] * 11 + [1.0] * 10,
            0.00676,
            (1.0, 0.0, 1.0, 0.0, 1.0),
            tuple(
                0.00676 * k
                for k in (
                    10,
                    (0.238 * 23.5 + 0.969 * 24.5) / 1.207 - 0.6035,
                    (0.238 * 23.5 + 0.969 * 24.5) / 1.207 + 0.6035,
                    36,
                )
            ),
        ),
    ],
)
def test_a_short_pulse_between_arcs_at_one_bound_is_a_short_arc(u, h, values, switches):
    # the pulse keeps the window's integral of u, as a switch window does
    got_values, got = _one_input(_mesh(u, h=h), np.array(u), 0.0, 1.0)
    assert got_values == values
    assert got == pytest.approx(switches, abs=1e-12)


@pytest.fixture(scope="module")
def minimal_optimum():
    problem = min_time_extension("minimal")
    return problem, solve(problem, CollocationOptions(ipopt=IpoptSettings(print_level=0)))


@pytest.mark.slow
def test_the_minimal_min_time_optimum_switches_once(minimal_optimum):
    _, solution = minimal_optimum
    (n,) = bang_bang_structure(solution)
    assert n.name == "n" and n.values == (1.0, 0.0)
    # n = 1 then 0: the switch time is ∫n dt (to the 3.6e-8 s the arcs' values sit off 0 and 1, IPOPT's bound tolerance)
    assert n.switches == pytest.approx((float(np.sum(np.diff(solution.t) * solution.u[0])),), abs=1e-7)


@pytest.mark.slow
def test_shooting_hits_full_extension_on_the_exact_model(minimal_optimum):
    problem, solution = minimal_optimum
    exact = shoot_switches(solution, problem)
    assert exact is not None and exact.success
    assert abs(exact.terminal_miss["phi"]) < 1e-9 and abs(exact.terminal_miss["phi_dot"]) < 1e-8  # measured 1e-13
    assert exact.min_limit_state > -1e-7
    # the mesh optimum (LGR-3, N = 100) is within its replay accuracy of the exact one: T 1.6e-6 s, switch 8e-6 s
    assert abs(exact.t_final - solution.t_final) < 1e-5
    assert abs(exact.switch_times["n"][0] - exact.mesh_switches[0][0]) < 5e-5
    assert exact.objective == pytest.approx(exact.t_final, rel=1e-15)  # min-time: the objective is T
    assert exact.describe()["switch_times"] == {"n": [exact.switch_times["n"][0]]}


@pytest.mark.slow
def test_the_exact_time_is_the_same_from_a_cold_and_a_warm_start():
    # complete model, default mesh: cold T = 0.27143678 s, warm-started from the Bm = 100 N*s/m optimum (what a
    # sweep does) T = 0.27139100 s, 1.7e-4 relative apart; shot on the exact model both give 0.2713624 s
    from dynamics import KneeParameters

    options = CollocationOptions(ipopt=IpoptSettings(print_level=0))
    problem = min_time_extension("complete")
    cold = solve(problem, options)
    warm = solve(problem, options, solve(min_time_extension("complete", KneeParameters(Bm=100.0)), options))
    assert abs(cold.t_final - warm.t_final) > 1e-5  # the mesh optima differ (measured 4.6e-5 s)
    exact_cold, exact_warm = shoot_switches(cold, problem), shoot_switches(warm, problem)
    assert exact_cold.success and exact_warm.success
    assert exact_cold.t_final == pytest.approx(exact_warm.t_final, rel=1e-9)  # measured 2.6e-10
    assert exact_cold.t_final == pytest.approx(0.2713624, abs=1e-7)


def test_study_answers_report_the_exact_time_when_every_row_has_one():
    from problems.cli.answer import compare_answer
    from problems.registry import PROBLEMS

    rows = [
        {"model": "complete", "success": True, "final_time": 0.271437, "exact_final_time": 0.2713624},
        {"model": "minimal", "success": True, "final_time": 0.256069, "exact_final_time": 0.2560707},
    ]
    assert compare_answer(rows, PROBLEMS["min-time"].headline, 100) == (
        "The extension time T (exact model): shortest on the minimal model (0.25607 s), longest on the complete "
        "model (0.27136 s); 2/2 models solved at N = 100."
    )
    rows[1]["exact_final_time"] = None  # one row without: the mesh's T for all
    assert "(0.27144 s)" in compare_answer(rows, PROBLEMS["min-time"].headline, 100)


def test_a_sliver_between_two_inputs_switches_is_no_crash():
    # the warm-started Fmax_h = 2333 N point of the antagonist's sweep (tests/data, saved from that sweep's chain
    # 1548 -> 1804 -> 2333 N): n switches off 64 us before n_h switches on; SLSQP's trial points squeeze that
    # segment until its dense output cannot be built (scipy: "x must be strictly increasing"), which crashed the
    # sweep point; such a trial point is now a failed simulation
    from pathlib import Path

    from dynamics import KneeParameters
    from ocp import Solution

    solution = Solution.load(Path(__file__).parent / "data" / "minimal-hamstrings-Fmax_h-2333.npz")
    problem = min_time_extension("minimal+hamstrings", KneeParameters().replace(Fmax_h=2333.0))
    n, n_h = bang_bang_structure(solution)
    assert n.values == (1.0, 0.0) and n_h.values == (0.0, 1.0)
    assert 0 < n_h.switches[0] - n.switches[0] < 1e-4  # measured 6.4e-5 s
    exact = shoot_switches(solution, problem)
    assert exact is not None and exact.simulations > 1
    assert set(exact.switch_times) == {"n", "n_h"}


@pytest.mark.slow
def test_the_exact_time_is_the_same_in_a_sweep_and_a_resumed_sweep(sweep_and_resume):
    # issue 13, item 5, through the sweep's own code paths (run_sweep, its journal and --resume): the complete model
    # over Bm = 100, 180, 257.1 N*s/m in one chain. Uninterrupted, 180 is warm-started from 100 and 257.1 from 180;
    # resumed from a journal holding only the Bm = 100 point (what a sweep killed after it leaves: the journal and
    # sweep_config.json), 180 is solved cold and 257.1 warm from that. The mesh optima differ by 1e-4 relative (T at
    # 257.1: 0.2713791 s in the sweep, 0.2713646 s resumed, 0.2714368 s cold) and two of them hold noise near the
    # bounds (NOISE_SHARE); shot on the exact model they agree to 3e-10 (docs/certified.md): 0.2625400 s at 180,
    # 0.2713624 s at 257.1, the cold solve's exact T
    from problems.studies.spec import StudySpec

    spec, vary = StudySpec(problem="min-time"), [("Bm", [100.0, 180.0, 257.1])]
    swept, resumed = sweep_and_resume(spec, "complete", vary)
    assert resumed[0] == {k: v for k, v in swept[0].items() if k != "_key"}  # the journal's point, kept
    assert swept[1]["warm_started"] and not resumed[1]["warm_started"]  # two different paths to Bm = 180
    for in_sweep, after_resume, exact in zip(swept[1:], resumed[1:], (0.2625400, 0.2713624), strict=True):
        assert abs(in_sweep["final_time"] - after_resume["final_time"]) > 1e-6  # the mesh optima differ
        assert after_resume["exact_final_time"] == pytest.approx(in_sweep["exact_final_time"], rel=1e-6)
        assert in_sweep["exact_final_time"] == pytest.approx(exact, abs=1e-7)


@pytest.fixture(scope="module")
def minimal_peak():
    """The minimal model's timed max-force peak (the multi-start's best) and the untimed problem as posed, whose
    objective is ``Ft(t_f) - 1 N/s * t_f``: a maximisation with a free final time, shot by SLSQP."""
    from dataclasses import replace

    from dynamics import KneeParameters
    from problems.max_force import solve_max_force
    from problems.registry import get_problem
    from problems.settings import ProblemSettings

    problem = get_problem("max-force").build("minimal", KneeParameters(), "peak", None, ProblemSettings())
    best = solve_max_force(problem, CollocationOptions(ipopt=IpoptSettings(print_level=0))).best
    return best, replace(best.problem, objective=problem.objective, terminal={})


@pytest.mark.slow
def test_a_maximisation_by_shooting_stays_within_the_final_time_bounds(minimal_peak):
    # the minimal model's timed max-force peak re-shot for the untimed maximum of Ft(t_f) - 1 N/s * t_f: without
    # SLSQP's bounds a step asked for t_f = 3267 s (4 million trajectory points, the machine's memory); with them the
    # shooting ends inside the problem's 0.05-1 s, at about the mesh's maximum (5481.9 N in docs/, measured 5482.0 N)
    best, untimed = minimal_peak
    exact = shoot_switches(best, untimed)
    assert exact is not None
    assert untimed.final_time.lower <= exact.t_final <= untimed.final_time.upper
    assert all(0.0 < s < exact.t_final for b in exact.inputs for s in b.switches)
    peak = exact.objective + exact.t_final  # the objective is Ft(t_f) - 1 N/s * t_f
    assert abs(peak - 5481.9) < 0.01 * 5481.9


@pytest.mark.slow
def test_a_maximisation_scaled_by_its_own_objective_converges(minimal_peak):
    # the cost is divided by the objective at the start on the exact model (about 5481 N), not by the timed
    # solution's objective (its t_f, 0.48 s): with the latter SLSQP's absolute ftol of 1e-10 asked for 1e-14
    # relative and it spent its whole budget of 250 simulations; scaled, it converges in 38-46 from each of the three
    # countermovement starts, their Ft within 1.9e-8 relative of each other (docs/decisions.md#shooting-scale)
    best, untimed = minimal_peak
    exact = shoot_switches(best, untimed)
    assert exact is not None and exact.success, exact.message
    assert exact.simulations < 100
    assert exact.finals["Ft"] == pytest.approx(5482.0075, abs=1e-3)  # the three starts: 5482.00746-5482.00756 N
    assert exact.min_limit_state >= -1e-7


def test_an_interior_arc_goes_with_its_two_switches():
    b = BangBang("n", (1.0, 0.0, 1.0, 0.0, 1.0), (0.02, 0.09, 0.3, 0.45))
    assert without_arc(b, 1) == BangBang("n", (1.0, 0.0, 1.0), (0.3, 0.45))
    assert without_arc(b, 2) == BangBang("n", (1.0, 0.0, 1.0), (0.02, 0.45))
    assert without_arc(b, 3) == BangBang("n", (1.0, 0.0, 1.0), (0.02, 0.09))
    assert without_arc(BangBang("n", (1.0, 0.0, 1.0), (0.25, 0.4)), 1) == BangBang("n", (1.0,), ())
    for k in (0, 4):
        with pytest.raises(ValueError, match=f"arc {k} of n is not interior"):
            without_arc(b, k)


def _with_early_off(best, off: tuple[float, float]) -> tuple[BangBang, ...]:
    """The minimal model's exact maximum (n 1 -> 0 -> 1 at 0.2331, 0.4743 s, t_f = 0.4778 s; docs/certified),
    scaled into ``best``'s final time, with an extra ``n = 0`` arc on ``off``."""
    r = (best.t_final - 0.003) / 0.4778
    return (BangBang("n", (1.0, 0.0, 1.0, 0.0, 1.0), (*off, 0.2331 * r, 0.4743 * r)),)


@pytest.mark.slow
@pytest.mark.parametrize("off", [(0.02, 0.05), (0.1, 0.12)])
def test_an_arc_the_exact_model_does_better_without_is_removed(minimal_peak, off):
    # an extra early n = 0 arc: SLSQP keeps it (shrunk to microseconds or milliseconds, or stopped where its two
    # switches meet) below the exact maximum; shot without it, the exact maximum is the known one, 5482.0075 N (the
    # minimal model's exact optimum, docs/certified.md), and the answer names the arc it went without
    # (docs/decisions.md#arc-reduction)
    best, untimed = minimal_peak
    arcs = _with_early_off(best, off)
    kept = shoot_switches(best, untimed, structure=arcs)
    assert kept is not None and len(kept.inputs[0].values) == 5
    reduced = shoot_switches(best, untimed, structure=arcs, reduce=True)
    assert reduced is not None and reduced.success, reduced.message
    assert reduced.inputs[0].values == (1.0, 0.0, 1.0)
    assert reduced.finals["Ft"] == pytest.approx(5482.0075, abs=1e-3)
    assert reduced.objective > kept.objective
    assert len(reduced.removed) == 1 and reduced.removed[0].startswith("n = 0 on [")
    assert f"without the mesh's {reduced.removed[0]}" in reduced.message
    assert reduced.simulations > kept.simulations  # every shot and start counted
    assert reduced.mesh_switches == kept.mesh_switches


@pytest.mark.slow
def test_a_wait_at_rest_is_dropped_and_the_maximum_polished(minimal_peak):
    # the minimal model's exact maximum after a wait of 10 ms at rest (n = 0 -> 1 -> 0 -> 1): the wait costs the
    # tie-break only (1 N/s * 10 ms), so the maximum goes without it, at the known Ft and 0.01 better in objective;
    # polished by Newton steps, Ft agrees with the maximum shot without the wait to 1e-5 N (SLSQP alone: 6e-6 N
    # between starts here, 2.6e-3 N on the reduced model; docs/decisions.md#newton-polish)
    best, untimed = minimal_peak
    (b,) = _with_early_off(best, (0.02, 0.05))
    direct = shoot_switches(best, untimed, structure=(BangBang("n", (1.0, 0.0, 1.0), b.switches[2:]),), reduce=True)
    assert direct.success, direct.message
    s1, s2 = direct.inputs[0].switches
    waiting = (BangBang("n", (0.0, 1.0, 0.0, 1.0), (0.01, s1 + 0.01, s2 + 0.01)),)
    kept = switching._shoot(best, untimed, waiting, waiting, direct.t_final + 0.01)
    assert np.isfinite(kept.objective) and kept.inputs[0].switches[0] > 1e-3  # SLSQP keeps a wait
    dropped = switching.shoot_reduced(best, untimed, kept)
    assert dropped.success, dropped.message
    assert len(dropped.removed) == 1 and dropped.removed[0].startswith("wait at rest on [0, ")  # where SLSQP left it
    assert dropped.inputs[0].values == (1.0, 0.0, 1.0)
    assert dropped.objective > kept.objective
    assert dropped.finals["Ft"] == pytest.approx(direct.finals["Ft"], abs=1e-5)
    assert dropped.finals["Ft"] == pytest.approx(5482.0075, abs=1e-3)


def test_a_reduction_far_below_the_shot_is_not_shot(monkeypatch):
    # the complete peak's 3-arc maximum (2523.7 N) without its off arc started at 581 N: its shot took 28 s for
    # nothing (ocp.switching.REDUCTION_GAP); a start within 10 % is shot
    shots = []
    monkeypatch.setattr(switching, "_shoot", lambda *a, **k: shots.append(a[2]) or replace(SHOT_BASE, success=False))
    for value, expected in ((581.0, 0), (2400.0, 1)):
        monkeypatch.setattr(switching, "_start_value", lambda *a, v=value: v)
        shots.clear()
        switching.shoot_reduced(None, PEAK_PROBLEM, replace(SHOT_BASE, objective=2523.7))
        assert len(shots) == expected, value


@pytest.mark.slow
def test_a_shooting_that_spends_its_budget_says_so_and_reports_its_best_feasible_point(minimal_peak, monkeypatch):
    # a budget of 12 simulations stops SLSQP early: the result is unconverged, says why, and is the best feasible
    # point it simulated (never worse than the start, which is feasible), not wherever the search stopped
    import ocp.switching as switching

    best, untimed = minimal_peak
    full = shoot_switches(best, untimed)
    monkeypatch.setattr(switching, "MAX_SHOT_SIMULATIONS", 12)
    stopped = shoot_switches(best, untimed)
    assert stopped is not None and full is not None
    assert not stopped.success and "its budget" in stopped.message
    assert 12 <= stopped.simulations < 12 + 20  # the budget is checked once per SLSQP step
    assert stopped.min_limit_state >= -switching.HYPEREXTENSION
    start = best.output("Ft", np.array([best.t_final]))[0] - best.t_final  # the start's objective, on the mesh
    assert start - 1.0 < stopped.objective <= full.objective + 1e-6 * abs(full.objective)


@pytest.fixture(scope="module")
def coarse_minimal():
    """The minimal model's min-time optimum on 20 LGR intervals (half a second) and its exact shot."""
    problem = min_time_extension("minimal")
    solution = solve(problem, CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    return problem, solution, shoot_switches(solution, problem)


def test_a_path_bound_is_checked_on_the_exact_shot(coarse_minimal):
    # the problem's path bounds hold on the shot's exact trajectory too (the max-force extension's phi_dot <= 0): the
    # exact min-time motion's fastest extension is -8.5648 rad/s, so phi_dot >= -30 is 21.4 rad/s inside and
    # phi_dot >= -5 is passed by 3.56 rad/s, which the root's path check reports as unconverged
    from dataclasses import replace

    problem, solution, _ = coarse_minimal
    inside = shoot_switches(solution, replace(problem, bounds={"phi_dot": (-30.0, None)}))
    passed = shoot_switches(solution, replace(problem, bounds={"phi_dot": (-5.0, None)}))
    assert inside.success and inside.misses(solution.model) == []
    assert inside.bound_violations["phi_dot"] == pytest.approx(-30.0 + 8.5648, abs=1e-3)
    # the same trajectory: lower bound minus the slowest phi_dot, whichever the bound
    assert passed.bound_violations["phi_dot"] - inside.bound_violations["phi_dot"] == pytest.approx(25.0, abs=1e-9)
    assert not passed.success and "path bound" in passed.message
    assert passed.misses(solution.model)[-1] == "the exact shot's phi_dot passes its bound by 3.56 rad/s"


def test_what_keeps_a_shot_from_certifying_its_answer(coarse_minimal):
    # ExactSwitching.misses: the terminal conditions within the replay's tolerances (phi 1e-4 rad, phi_dot 0.05 rad/s,
    # ocp.replay.CERTIFY_TOLERANCE), the limit state above -1e-7 rad and each path bound within 1e-6 of its scale
    # (phi_dot: 10 rad/s, so 1e-5 rad/s; ocp.switching.BOUND_SLACK)
    from dataclasses import replace

    _, solution, shot = coarse_minimal
    model = solution.model
    assert shot.success and shot.misses(model) == []  # the exact optimum misses phi(T) = 0 by about 1e-13 rad
    assert replace(shot, terminal_miss={"phi": 9e-5, "phi_dot": -0.04}).misses(model) == []
    assert replace(shot, terminal_miss={"phi": 2e-4, "phi_dot": 0.0}).misses(model) == [
        "the exact shot misses phi(T) by 0.0002 (tolerance 0.0001)"
    ]
    assert replace(shot, min_limit_state=-2e-7).misses(model) == ["the exact shot's phi goes to -2e-07"]
    assert replace(shot, bound_violations={"phi_dot": 9e-6}).misses(model) == []
    assert replace(shot, bound_violations={"phi_dot": 2e-5}).misses(model) == [
        "the exact shot's phi_dot passes its bound by 2e-05 rad/s"
    ]
    assert replace(shot, success=False, message="Iteration limit").misses(model) == [
        "the exact shooting did not converge (Iteration limit)"
    ]


def test_the_initial_off_arcs_last_until_the_first_switch_of_inputs_that_start_off():
    from ocp.switching import BangBang, _leading_off

    lows = np.array([0.0, 0.0])
    off_then_on = (BangBang("n", (0.0, 1.0), (0.038,)), BangBang("n_h", (0.0, 1.0, 0.0), (0.05, 0.07)))
    assert _leading_off(off_then_on, lows) == 0.038
    assert _leading_off((BangBang("n", (1.0, 0.0), (0.2,)),), lows[:1]) == 0.0  # starts on: no wait
    assert _leading_off((BangBang("n", (0.0,), ()),), lows[:1]) == 0.0  # never switches


def test_an_unconverged_shot_starts_again_without_its_initial_wait(monkeypatch):
    # the complete model's max-force extension waits 0.146 s at rest on the mesh, which the exact model's drift
    # from rest turns into phi_dot > 0 (docs/decisions.md#shot-certificate): when the mesh's start does not converge,
    # the shooting starts again with every switch and T moved earlier by the wait, the wait's arc dropped
    from dataclasses import replace

    import ocp.switching as switching

    problem, solution, shot = _coarse()
    wait = (switching.BangBang("n", (0.0, 1.0, 0.0), (0.04, 0.2)),)
    starts = []

    def fake(solution, problem, structure, first, t_start):
        starts.append(([b.values for b in structure], [b.switches for b in first], t_start))
        return replace(shot, success=len(starts) == 2, message=f"try {len(starts)}", simulations=10, seconds=0.5)

    monkeypatch.setattr(switching, "_shoot", fake)
    result = switching.shoot_switches(solution, problem, structure=wait)
    # the second start shoots n = 1 from t = 0 until 0.16 s, then 0, T shortened by the 0.04 s wait
    assert starts == [
        ([(0.0, 1.0, 0.0)], [(0.04, 0.2)], solution.t_final),
        ([(1.0, 0.0)], [(pytest.approx(0.16),)], pytest.approx(solution.t_final - 0.04)),
    ]
    assert result.success and result.simulations == 20 and result.seconds == 1.0
    assert result.mesh_switches == ((0.04, 0.2),)  # the mesh's estimate, whatever the start
    assert (
        result.message == "try 2 (from the mesh's switching without its initial wait; from the mesh's switching: try 1)"
    )


def test_a_shot_on_the_exact_optimums_own_arcs_starts_from_its_final_time(monkeypatch):
    # the complete peak's timing after the exact maximum went without the mesh's early pause: the arcs and switch
    # times are the maximum's, so the mesh's final time (0.451 s against the maximum's 0.4294 s) would be the only
    # difference; that start spent its 250 simulations without converging (docs/decisions.md#arc-reduction)
    from dataclasses import replace

    import ocp.switching as switching

    problem, solution, shot = _coarse()
    own = (switching.BangBang("n", (1.0, 0.0, 1.0), (0.02, 0.05)),)
    optimum = replace(shot, inputs=own, t_final=0.07)
    starts = []

    def fake(solution, problem, structure, first, t_start):
        starts.append(([b.switches for b in first], t_start))
        return replace(shot, success=True, message="converged", simulations=10, seconds=0.5)

    monkeypatch.setattr(switching, "_shoot", fake)
    result = switching.shoot_switches(solution, problem, structure=own, fallback=optimum)
    assert starts == [([(0.02, 0.05)], 0.07)]
    assert result.message == "converged"
    mesh = switching.bang_bang_structure(solution)
    moved = tuple(replace(b, switches=tuple(t + 1e-3 for t in b.switches)) for b in mesh)  # the optimum's own times
    switching.shoot_switches(solution, problem, fallback=replace(optimum, inputs=moved))
    assert starts[1][1] == solution.t_final  # the mesh's own arcs: its final time first, as before


def _coarse():
    problem = min_time_extension("minimal")
    solution = solve(problem, CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    return problem, solution, shoot_switches(solution, problem)


@pytest.fixture(scope="module")
def extension_optima():
    """The max-force extension on 40 intervals: the reduced model from the default burst keeps n = 1 throughout;
    the minimal model from a burst that waits 0.05 s waits 38 ms at rest (free on the smoothed model)."""
    from dynamics import Burst
    from problems.max_force import max_tendon_force

    out = {}
    for model, start in (("minimal", Burst(0.05, 0.3)), ("reduced", Burst(0.0, 0.2))):
        problem = max_tendon_force(model, variant="extension")
        options = CollocationOptions(n_intervals=40, ipopt=IpoptSettings(print_level=0))
        out[model] = problem, solve(problem, options, start)
    return out


def test_a_constant_input_with_a_free_final_time_shoots_its_final_time(extension_optima):
    # the reduced model's extension optimum keeps n = 1 throughout: only T is shot; measured T 0.018221 s against the
    # mesh's 0.018216 s, Ft(T) 1574.574 N against 1574.547 N, phi_dot <= 0 held to 1.2e-7 rad/s
    problem, solution = extension_optima["reduced"]
    exact = shoot_switches(solution, problem)
    assert exact is not None and exact.success and exact.misses(problem.model) == []
    assert exact.switch_times == {"n": ()} and abs(exact.t_final - solution.t_final) < 1e-4
    assert exact.finals["Ft"] >= solution.output("Ft", np.array([solution.t_final]))[0] - 1e-3


def test_a_wait_at_rest_shrinks_under_the_exact_extension_bound(extension_optima):
    # the minimal model's mesh optimum switches on at 38 ms; on the exact model, phi_dot <= 0 (within 1e-5 rad/s)
    # lets it wait 1.7 ms at most, and the peak still comes 2.73 ms after the switch (the burst's own peak, 2190.7 N)
    problem, solution = extension_optima["minimal"]
    assert bang_bang_structure(solution)[0].switches[0] > 0.03
    exact = shoot_switches(solution, problem)
    assert exact is not None and exact.success and exact.misses(problem.model) == []
    (switch,) = exact.switch_times["n"]
    assert switch < 0.005 and exact.t_final - switch == pytest.approx(0.00273, abs=5e-5)
    assert exact.finals["Ft"] == pytest.approx(2190.71, abs=0.05)
