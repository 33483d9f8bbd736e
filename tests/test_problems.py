"""The user-facing problems on every model: convergence, constraints at every collocation point, replay bounds.

Bounds below were measured at the default mesh (LGR degree 3, N = 100 adapted to the guess, L-BFGS) and are
set at about 2-15x the measured value; the measured value is written beside each.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynamics import Burst, KneeParameters, get_model, simulate
from ocp import CollocationOptions, GradedMesh, IpoptSettings, replay, solve
from ocp.reach import Unreachable
from problems.max_force import guess_controls, max_tendon_force
from problems.min_time import min_time_extension

OPTIONS = CollocationOptions(n_intervals=100, ipopt=IpoptSettings(print_level=0))

# model -> (replay |phi(T)| bound [rad], measured; T range [s])
MIN_TIME = {
    "minimal": (1e-4, "8.4e-6", (0.2555, 0.2565)),  # other tools on the same smoothed model: T = 0.25593 s
    "simplified_complete": (1e-4, "6.5e-6", (0.2700, 0.2712)),
    "reduced": (1e-4, "5.3e-6", (0.2480, 0.2490)),
    "complete": (1e-4, "+6.0e-6 backed off, -6.0e-6 without", (0.2700, 0.2725)),  # uniform: 0.2642-0.2736 s
}


@pytest.fixture(scope="module", params=sorted(MIN_TIME))
def min_time_solution(request):
    sol = solve(min_time_extension(request.param), OPTIONS)
    return request.param, sol, replay(sol)


@pytest.mark.slow
def test_min_time_converges_within_constraints(min_time_solution):
    model, sol, _ = min_time_solution
    assert sol.max_constraint_violation < 1e-6  # measured 8.2e-9 to 1.0e-8
    # iterations, guard re-solve included: measured 39 (minimal), 92 (simplified complete), 94 (reduced),
    # 109 (complete)
    assert sol.iterations < 300
    phi = sol.x_points[sol.model.index("phi")]
    assert phi.min() >= -1e-6, "phi >= 0 at every collocation point"
    assert sol.u.min() >= 0.0 and sol.u.max() <= 1.0
    lo, hi = MIN_TIME[model][2]
    assert lo < sol.t_final < hi
    # phi(T) = 0, or the guard's back-off (complete model: 1.2e-5 rad, twice the unguarded replay's overshoot)
    assert 0.0 <= sol.phi_backoff < 5e-5
    assert abs(sol.states["phi"][-1] - sol.phi_backoff) < 1e-8 and abs(sol.states["phi_dot"][-1]) < 1e-6


@pytest.mark.slow
def test_min_time_replay_lands(min_time_solution):
    # issue 4's target at the default mesh: the exact model misses phi(T) = 0 by < 1e-4 rad, never past it
    model, sol, rep = min_time_solution
    bound = MIN_TIME[model][0]
    assert abs(rep.final_angle) < bound
    assert rep.min_phi >= 0.0, "the replay does not hyperextend"
    assert rep.max_abs_error["phi"] < 10 * bound


@pytest.mark.slow
def test_min_time_control_is_bang_bang(min_time_solution):
    # full activation first, then off to brake: the first 80 % of the intervals are on, the last 3 off
    _, sol, _ = min_time_solution
    assert np.mean(sol.inputs["n"][:80]) > 0.97
    assert np.all(sol.inputs["n"][-3:] < 0.05)


def test_unreachable_target_is_a_clear_error():
    # no burst lifts the leg with Fmax = 100 N; full excitation gets to 1.3427 rad on the exact model at T = 1 s, the
    # horizon's end (ocp.reach, measured), as close as the reachability optimum's replay
    weak = KneeParameters(Fmax=100.0)
    with pytest.raises(
        Unreachable, match=r"the closest any input found gets on the exact model is phi = 1\.3427\d rad"
    ):
        solve(min_time_extension("minimal", weak), OPTIONS)


@pytest.mark.slow
def test_barely_unreachable_target_is_not_solved():
    # complete model, Bm = 300: the best burst stops 0.58 mrad short of extension (within the guess' own 1e-3
    # rad stopping tolerance); solving anyway gave "optima" whose replays stopped 3-32 mrad short. The
    # reachability problem's optimum claims phi(T) = 0 on the smoothed model but replays to 0.012 rad; on the exact
    # model, full excitation gets closest, 0.573 mrad at 0.279 s (measured), and passes the first-order test there
    with pytest.raises(Unreachable) as caught:
        solve(min_time_extension("complete", KneeParameters(Bm=300.0)), OPTIONS)
    assert caught.value.best == pytest.approx(5.732e-4, abs=1e-6)
    text = str(caught.value)
    assert "gets on the exact model is phi = 0.00057 rad (n = 1 throughout, T = 0.279 s, simulated on the exact" in text
    assert "first-order optimal on the exact model" in text and "moving T by 0.0014 s either way raises it" in text


def _burst_reference(model: str, horizon: float = 0.3):
    problem = max_tendon_force(model)
    traj = simulate(get_model(model), KneeParameters(), Burst(0.0, 0.2), horizon, smoothing=problem.smoothing)
    return traj.extremum("Ft")[0], float(np.trapezoid(traj["Ft"], traj.t))


@pytest.mark.parametrize(
    "model",
    ["minimal", *(pytest.param(m, marks=pytest.mark.slow) for m in ("simplified_complete", "reduced", "complete"))],
)
def test_max_force_extension_at_least_the_burst(model):
    # the burst is feasible and only extends until it stops, so its peak bounds the optimum from below
    problem = max_tendon_force(model, variant="extension")
    sol = solve(problem, CollocationOptions(n_intervals=60, mesh=GradedMesh(10.0), ipopt=IpoptSettings(print_level=0)))
    burst_peak, _ = _burst_reference(model)
    assert sol.objective >= burst_peak - 2.0 - 1e-3 * burst_peak  # tie-break term <= 1 N, mesh 0.1 %
    assert sol.output("phi_dot", sol.dense_times()).max() < 1e-3
    assert sol.min_phi > -1e-4


@pytest.mark.parametrize(("model", "t_peak"), [("complete", 0.0185), ("minimal", 0.0035)])
def test_the_extension_has_one_start_because_longer_bursts_are_the_same_guess(model, t_peak):
    # a guess's t_f is where its Ft peaks: the burst's first peak (18.5 ms complete, 3.5 ms minimal), before a burst
    # of 0.05 s ends, so bursts of 0.05 and 0.2 s are the same start, bit for bit (docs/decisions.md#extension-start)
    from ocp.guess import SimulatedGuess

    problem = max_tendon_force(model, variant="extension")
    assert [repr(g) for g in guess_controls("extension")] == [repr(Burst(0.0, 0.2))]
    long, short = (SimulatedGuess(Burst(0.0, d)).run(problem) for d in (0.2, 0.05))
    assert long.T == short.T == pytest.approx(t_peak, abs=1e-4)
    t = np.linspace(0.0, long.T, 200)
    assert np.array_equal(long.trajectory.state_at(t), short.trajectory.state_at(t))


@pytest.mark.slow
def test_max_force_peak_uses_an_eccentric_contraction():
    # minimal model: the best optimum lets the leg fall back and activates while the muscle lengthens
    problem = max_tendon_force("minimal", variant="peak")
    opts = CollocationOptions(n_intervals=60, mesh=GradedMesh(10.0), ipopt=IpoptSettings(print_level=0))
    sol = solve(problem, opts, guess_controls("peak")[1])
    burst_peak, _ = _burst_reference("minimal")
    assert sol.objective > burst_peak + 2000.0  # measured 5440 N vs 2189 N
    assert sol.states["phi_dot"][-1] > 0.0, "at the peak the leg is flexing (muscle lengthening)"
    assert replay(sol).trajectory.extremum("Ft")[0] > burst_peak + 2000.0


@pytest.mark.slow
def test_max_force_impulse_at_least_the_burst():
    problem = max_tendon_force("minimal", variant="impulse")
    sol = solve(problem, CollocationOptions(n_intervals=60, ipopt=IpoptSettings(print_level=0)))
    _, burst_impulse = _burst_reference("minimal")
    assert sol.objective >= burst_impulse  # measured 204.7 N*s vs 149.0 N*s
    assert sol.t_final == pytest.approx(0.3)
