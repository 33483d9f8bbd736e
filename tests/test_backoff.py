"""The hyperextension guard (ocp.backoff): a control whose exact-model replay goes past full extension is
re-solved with ``φ ≥ 0`` backed off, until the replay keeps ``φ ≥ 0``."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ocp import CollocationOptions, IpoptSettings, Solution, replay, solve
from ocp.backoff import backed_off, guard_hyperextension
from ocp.solution import SolveFailed
from ocp.solve import warm_resolve
from problems.max_force import max_tendon_force
from problems.min_time import min_time_extension

# Trapezoidal collocation on 20 adapted intervals: its transcription error carries the exact minimal model
# 5.6e-4 rad past extension (measured), far above any solver or integrator noise, so the guard must act.
COARSE = CollocationOptions(n_intervals=20, scheme="trapezoidal", ipopt=IpoptSettings(print_level=0))


@pytest.fixture(scope="module")
def coarse_pair():
    problem = min_time_extension("minimal")
    unguarded = solve(problem, replace(COARSE, guard_hyperextension=False))
    return problem, unguarded, solve(problem, COARSE)


@pytest.mark.slow
def test_the_unguarded_coarse_control_hyperextends(coarse_pair):
    _, unguarded, _ = coarse_pair
    assert unguarded.phi_backoff == 0.0 and unguarded.replay_report is None
    assert replay(unguarded).min_phi < -2e-4  # measured -5.6e-4 rad


@pytest.mark.slow
def test_guarded_control_keeps_phi_nonnegative_on_the_exact_model(coarse_pair):
    problem, unguarded, guarded = coarse_pair
    rep = replay(guarded)
    assert rep is guarded.replay_report, "the guard's replay is reused, not integrated again"
    assert rep.min_phi >= 0.0
    assert rep.max_abs_error["phi"] < 0.02  # trapezoidal N = 20 against the exact model: measured 5.3e-3 rad
    overshoot = -replay(unguarded).min_phi
    # one re-solve: δ = 2·overshoot, and the replay error is near-linear in δ, so it lands ~overshoot short
    assert guarded.phi_backoff == pytest.approx(2.0 * overshoot, rel=1e-9)
    assert rep.final_angle == pytest.approx(overshoot, rel=0.2)
    assert abs(rep.final_angle) < 1e-3
    # the solved problem says what it solved: φ(T) = δ, φ ≥ δ; the options stay the caller's
    assert guarded.problem.terminal["phi"] == guarded.phi_backoff
    assert guarded.problem.bounds["phi"] == (guarded.phi_backoff, None)
    assert guarded.states["phi"][-1] == pytest.approx(guarded.phi_backoff, abs=1e-9)
    assert guarded.options == COARSE and guarded.mesh == unguarded.mesh, "re-solved on the same mesh"
    assert problem.terminal["phi"] == 0.0, "the caller's problem is untouched"
    assert guarded.max_constraint_violation < 1e-6  # measured 9.7e-9
    # stopping δ = 1.1 mrad short of extension takes less time: measured 0.256391 against 0.256746 s
    assert guarded.t_final == pytest.approx(unguarded.t_final, rel=3e-3)
    # the same first solve, then the re-solve's iterations (measured 25 + 21)
    assert 0 < guarded.iterations - unguarded.iterations <= 60 and guarded.guard_time_s > 0.0
    first, guard = guarded.stages
    assert (first.role, guard.role, guard.status) == ("solve", "guard", "Solve_Succeeded")
    assert first.iterations == unguarded.iterations and guarded.iterations == first.iterations + guard.iterations
    assert guard.n_intervals == 20 and guard.started_from.startswith("warm start")
    assert "re-solved with phi >= 1.1" in guard.note
    assert guarded.notes == (), "the guard mended the overshoot"
    assert guarded.guess == unguarded.guess, "what the first stage started from"


@pytest.mark.slow
def test_backoff_survives_save_and_load(coarse_pair, tmp_path):
    _, _, guarded = coarse_pair
    path = tmp_path / "guarded.npz"
    guarded.save(str(path))
    back = Solution.load(str(path))
    assert back.phi_backoff == guarded.phi_backoff and back.problem.terminal["phi"] == guarded.phi_backoff
    assert back.replay_report is None
    assert replay(back).min_phi == pytest.approx(guarded.replay_report.min_phi, abs=1e-9)


@pytest.mark.slow
def test_a_failed_resolve_keeps_the_solution_and_counts_its_cost(coarse_pair):
    _, unguarded, _ = coarse_pair

    def failing(problem, previous):
        raise SolveFailed("forced", "Restoration_Failed", 7, {}, 0.25)

    out = guard_hyperextension(unguarded, failing)
    assert out.phi_backoff == 0.0 and out.problem is unguarded.problem
    assert np.array_equal(out.u, unguarded.u)
    assert out.iterations == unguarded.iterations + 7
    assert out.wall_time_s == pytest.approx(unguarded.wall_time_s + 0.25, abs=1e-12)
    failed = out.stages[-1]
    assert (failed.role, failed.status, failed.iterations, failed.solve_seconds) == (
        "guard",
        "Restoration_Failed",
        7,
        0.25,
    )
    assert failed.objective is None and len(out.stages) == len(unguarded.stages) + 1
    assert len(out.notes) == 2 and "failed: Restoration_Failed" in out.notes[0]
    assert "still goes" in out.notes[1] and out.replay_report.min_phi < 0.0


@pytest.mark.slow
def test_a_control_that_keeps_phi_is_not_resolved():
    # minimal model, LGR, N = 60: the replay ends 6.9e-6 rad short of extension (measured)
    sol = solve(min_time_extension("minimal"), CollocationOptions(n_intervals=60, ipopt=IpoptSettings(print_level=0)))
    assert sol.phi_backoff == 0.0 and [st.role for st in sol.stages] == ["solve"] and sol.notes == ()
    # the guard's replay is kept; it lands short of extension by the measured 6.9e-6 rad
    assert sol.replay_report is not None and sol.replay_report.min_phi >= 0.0
    assert sol.replay_report.final_angle == pytest.approx(6.9e-6, abs=2e-6)


def test_backed_off_problem():
    base = min_time_extension("minimal", target_phi=0.0)
    p = backed_off(base, 2e-5)
    assert p.terminal == {"phi": 2e-5, "phi_dot": 0.0} and p.bounds["phi"] == (2e-5, None)
    assert "phi >= 0 backed off by 2e-05 rad" in p.description
    high = backed_off(min_time_extension("minimal", target_phi=0.3), 2e-5)
    assert high.terminal["phi"] == 0.3, "a target above the back-off stays"
    user = backed_off(replace(base, bounds={"phi": (1e-3, 2.0)}), 2e-5)
    assert user.bounds["phi"] == (1e-3, 2.0), "a stricter user bound stays"
    free_end = backed_off(max_tendon_force("minimal"), 2e-5)
    assert "phi" not in free_end.terminal and free_end.bounds["phi"] == (2e-5, None)
    with pytest.raises(ValueError, match="delta must be > 0"):
        backed_off(base, 0.0)
    with pytest.raises(ValueError, match="upper bound is 1e-06 rad"):
        backed_off(replace(base, bounds={"phi": (None, 1e-6)}, terminal={"phi_dot": 0.0}), 2e-5)


@pytest.mark.slow
def test_no_room_to_back_off_keeps_the_solution(coarse_pair):
    # an upper bound on phi below the back-off: the guard says so and returns the solution it has
    _, unguarded, _ = coarse_pair
    capped = replace(unguarded, problem=replace(unguarded.problem, bounds={"phi": (None, 1e-6)}, terminal={}))

    def never(problem, previous):
        raise AssertionError("no re-solve expected")

    out = guard_hyperextension(capped, never)
    assert out.phi_backoff == 0.0 and out.iterations == unguarded.iterations
    assert len(out.notes) == 2 and out.notes[0].startswith("no back-off possible: cannot back phi off")
    assert "still goes" in out.notes[1] and out.stages == unguarded.stages


@pytest.mark.slow
def test_the_resolve_starts_from_the_solution_multipliers(coarse_pair, tmp_path):
    # the guard's re-solve is primal-dual warm-started from the multipliers of the solution it guards; started
    # primal only (as from a solution file, which keeps none) it must land on the same backed-off optimum.
    problem, unguarded, guarded = coarse_pair
    lam_x, lam_g = unguarded.multipliers
    n_w = unguarded.x_points.size + unguarded.u.size + unguarded.n_intervals  # states, inputs, steps
    assert lam_x.shape == (n_w,) and lam_g.ndim == 1 and np.all(np.isfinite(lam_g))
    path = tmp_path / "unguarded.npz"
    unguarded.save(str(path))
    assert Solution.load(str(path)).multipliers is None
    primal = guard_hyperextension(replace(unguarded, multipliers=None), warm_resolve)
    assert primal.phi_backoff == guarded.phi_backoff
    assert primal.t_final == pytest.approx(guarded.t_final, rel=1e-6)
    assert primal.replay_report.min_phi >= 0.0 and guarded.replay_report.min_phi >= 0.0
    with pytest.raises(ValueError, match=f"multipliers of {n_w - 1} variables"):
        warm_resolve(backed_off(problem, 1e-3), replace(unguarded, multipliers=(lam_x[1:], lam_g)))
