"""Adapted meshes (ocp.mesh): equidistribution, where the intervals go, and what they buy on the complete model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ocp import (
    AdaptedMesh,
    CollocationOptions,
    ExplicitMesh,
    GradedMesh,
    IpoptSettings,
    MeshLayout,
    SimulatedGuess,
    replay,
    solve,
)
from ocp import mesh as M
from ocp.guess import guess_run
from ocp.solution import Solution, SolveFailed
from ocp.solve import CONTINUATION_TOLERANCE, SUCCESS, solve_by_continuation, solve_on_mesh
from problems.min_time import min_time_extension

QUIET = IpoptSettings(print_level=0)


def test_uniform_density_gives_a_uniform_mesh():
    t = np.linspace(0.0, 2.0, 801)
    fr = M.equidistribute(t, np.full(800, 3.0), 40)
    assert fr.sum() == pytest.approx(1.0, abs=1e-14)
    assert np.allclose(fr, 1.0 / 40, rtol=1e-12)


def test_step_density_is_split_in_proportion():
    # density 1 on [0, 1), 9 on [1, 2): after the uniform share u the densities are (1-u)·d/mean + u
    t = np.linspace(0.0, 2.0, 2001)
    d = np.where(t[:-1] < 1.0, 1.0, 9.0)
    fr = M.equidistribute(t, d, 100)
    u = M.UNIFORM_SHARE
    lo, hi = (1 - u) * 1 / 5 + u, (1 - u) * 9 / 5 + u
    n_lo = 100 * lo / (lo + hi)  # intervals on the first half
    nodes = np.concatenate([[0.0], np.cumsum(fr)]) * 2.0
    assert np.sum(nodes < 1.0 - 1e-9) - 1 == pytest.approx(n_lo, abs=1.0)
    assert fr[0] / fr[-1] == pytest.approx(hi / lo, rel=1e-6)


def test_interval_ratio_is_capped():
    t = np.linspace(0.0, 1.0, 4001)
    d = np.full(4000, 1e-6)
    d[:10] = 1e6  # a spike
    fr = M.equidistribute(t, d, 50)
    assert fr.max() / fr.min() <= M.MAX_RATIO * 1.05


def test_zero_density_falls_back_to_uniform():
    t = np.linspace(0.0, 1.0, 101)
    assert np.allclose(M.equidistribute(t, np.zeros(100), 10), 0.1)


def test_complete_model_mesh_resolves_the_onset_and_the_switch_off():
    problem = min_time_extension("complete")
    run = guess_run(problem)
    fr = np.array(M.adapted_mesh(problem, run.trajectory, run.control, run.T, 100))
    h = fr * run.T
    nodes = np.concatenate([[0.0], np.cumsum(h)])
    # activation onset (tau_act = 1.2 ms) and the tendon-mass ringing: the first intervals are the shortest
    assert h[:5].max() < 0.25 * np.median(h)
    # the burst's switch-off (t_off of the guess): short intervals around it as well
    t_off = run.control["n"].t_off
    k = int(np.searchsorted(nodes, t_off)) - 1
    assert h[k] < 0.5 * np.median(h)
    assert h.max() / h.min() <= M.MAX_RATIO * 1.05


def test_options_mesh_is_validated_and_normalised():
    with pytest.raises(ValueError, match="ExplicitMesh has 2 intervals, the options ask for 4"):
        CollocationOptions(n_intervals=4, mesh=ExplicitMesh((0.5, 0.5)))
    with pytest.raises(ValueError, match="ExplicitMesh needs >= 2 positive, finite interval lengths"):
        ExplicitMesh((0.5, -0.1, 0.6))
    with pytest.raises(TypeError, match="CollocationOptions.mesh must be a mesh kind"):
        CollocationOptions(n_intervals=3, mesh=(1.0, 2.0, 1.0))
    with pytest.raises(ValueError, match="GradedMesh.ratio must lie in"):
        GradedMesh(0.0)
    o = CollocationOptions(n_intervals=3, mesh=ExplicitMesh((1.0, 2.0, 1.0)))
    assert MeshLayout(tuple(o.mesh.fractions(3))).fractions == pytest.approx([0.25, 0.5, 0.25])
    graded = MeshLayout(tuple(GradedMesh(4.0).fractions(5))).array()
    assert graded.sum() == pytest.approx(1.0, abs=1e-15) and graded[0] / graded[-1] == pytest.approx(4.0, rel=1e-12)


@pytest.fixture(scope="module")
def complete_schemes():
    problem = min_time_extension("complete")
    return {
        scheme: solve(problem, CollocationOptions(n_intervals=50, scheme=scheme, ipopt=QUIET))
        for scheme in ("lgr", "hermite-simpson", "trapezoidal")
    }


@pytest.mark.slow
def test_complete_model_schemes_agree_on_adapted_meshes(complete_schemes):
    # measured at N = 50: LGR 0.271428, HS 0.271493, trapezoidal 0.270275 s; LGR at N = 200: 0.271446 s.
    # On uniform meshes the same three gave 0.272595, 0.267802 and 0.264221 s (replays 2-9 mrad short).
    reference = 0.271446
    for scheme, sol in complete_schemes.items():
        assert sol.max_constraint_violation < 1e-6, scheme  # measured 9.7e-9 to 2.7e-8
        # adapted to the guess: the interval ratio reaches the cap (measured 50.0 for each scheme; uniform: 1); the
        # solution records the layout, the caller's options keep the kind
        fr = sol.mesh.array()
        assert fr.max() / fr.min() > 0.5 * M.MAX_RATIO, scheme
        assert sol.options.mesh == AdaptedMesh(), scheme
        assert sol.t_final == pytest.approx(reference, rel=5e-3), scheme


@pytest.mark.slow
def test_complete_model_replays_land_on_adapted_meshes(complete_schemes):
    # measured: LGR -5.8e-6, HS 9.1e-5, trapezoidal 8.6e-4 rad (uniform: 2.0e-3, 8.8e-3, 8.6e-3)
    bounds = {"lgr": 1e-4, "hermite-simpson": 3e-4, "trapezoidal": 2e-3}
    for scheme, sol in complete_schemes.items():
        assert abs(replay(sol).final_angle_error) < bounds[scheme], scheme


@pytest.mark.slow
def test_adapted_mesh_survives_save_and_load(complete_schemes, tmp_path):
    sol = complete_schemes["lgr"]
    path = tmp_path / "sol.npz"
    sol.save(str(path))
    back = Solution.load(str(path))
    assert back.mesh.fractions == pytest.approx(sol.mesh.fractions, rel=1e-15)
    assert back.mesh.input_scaling == sol.mesh.input_scaling
    t = np.linspace(0.0, sol.t_final, 37)
    assert np.allclose(back.evaluate(t), sol.evaluate(t), rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def minimal_fine():
    problem = min_time_extension("minimal")
    options = CollocationOptions(n_intervals=200, ipopt=QUIET)
    return problem, options, solve(problem, options)


@pytest.mark.slow
def test_continuation_solves_fine_meshes_from_a_coarse_one(minimal_fine):
    problem, options, sol = minimal_fine
    assert options.coarse_intervals() == 50
    assert [(st.role, st.n_intervals, st.status) for st in sol.stages] == [
        ("coarse", 50, "Solve_Succeeded"),
        ("fine", 200, "Solve_Succeeded"),
    ]
    assert sol.stages[1].started_from.startswith("warm start") and sol.guess.startswith("simulation")
    assert sol.iterations == sum(st.iterations for st in sol.stages)
    assert sol.n_intervals == 200 and sol.mesh.input_scaling == 1.0
    direct = solve(problem, replace(options, continuation=False))
    # measured: 0.2560699 against 0.2560737 s, 69 against 251 iterations (both stages counted)
    assert sol.t_final == pytest.approx(direct.t_final, rel=1e-4)
    assert sol.iterations < 0.5 * direct.iterations, "what continuation is for"
    assert abs(replay(sol).final_angle_error) < 5e-5  # measured 8.7e-6


@pytest.mark.slow
def test_continuation_falls_back_when_the_coarse_stage_fails(minimal_fine):
    problem, options, _ = minimal_fine

    def failing_coarse(problem, opts, guess, **kw):
        if kw.get("role") == "coarse":  # the coarse stage of N = 160: 40 intervals
            assert opts.n_intervals == 40
            raise SolveFailed("coarse failed", "Maximum_Iterations_Exceeded", 3)
        return solve_on_mesh(problem, opts, guess, **kw)

    sol = solve_by_continuation(problem, replace(options, n_intervals=160), SimulatedGuess(), failing_coarse)
    coarse, direct = sol.stages
    assert (coarse.role, coarse.n_intervals, coarse.status, coarse.iterations) == (
        "coarse",
        40,
        "Maximum_Iterations_Exceeded",
        3,
    )
    assert coarse.objective is None, "a failed stage has no objective"
    # converged: Solve_Succeeded on one CPU, Solved_To_Acceptable_Level on another (docs/decisions.md#cpu-dependence)
    assert (direct.role, direct.n_intervals) == ("direct", 160) and direct.status in SUCCESS
    assert direct.started_from.startswith("simulation") and sol.guess.startswith("simulation")
    assert sol.max_constraint_violation < 1e-6
    assert sol.t_final == pytest.approx(0.25607, rel=2e-4)


@pytest.mark.slow
def test_failed_stages_count_in_the_reported_iterations_and_seconds(minimal_fine):
    problem, options, _ = minimal_fine
    returned = []

    def failing_fine_stage(problem, opts, guess, **kw):
        if kw.get("role") == "fine":  # the warm-started stage: 7 iterations, 0.25 s, then failure
            raise SolveFailed("fine failed", "Restoration_Failed", 7, wall_time_s=0.25)
        sol = solve_on_mesh(problem, opts, guess, **kw)
        returned.append(sol)
        return sol

    sol = solve_by_continuation(problem, replace(options, n_intervals=160), SimulatedGuess(), failing_fine_stage)
    coarse, direct = returned
    assert coarse.n_intervals == 40 and direct.n_intervals == 160
    assert [(st.role, st.status, st.iterations) for st in sol.stages] == [
        ("coarse", coarse.status, coarse.iterations),
        ("fine", "Restoration_Failed", 7),
        ("direct", direct.status, direct.iterations),
    ]
    assert sol.stages[1].solve_seconds == 0.25
    assert sol.iterations == coarse.iterations + 7 + direct.iterations
    assert sol.wall_time_s == pytest.approx(coarse.wall_time_s + 0.25 + direct.wall_time_s, rel=1e-12)
    assert sol.t_final == pytest.approx(0.25607, rel=2e-4)


def test_no_continuation_below_the_threshold_or_when_off():
    assert CollocationOptions(n_intervals=100).coarse_intervals() is None
    assert CollocationOptions(n_intervals=400, continuation=False).coarse_intervals() is None
    assert CollocationOptions(n_intervals=400).coarse_intervals() == 100
    assert CollocationOptions(n_intervals=400, ipopt=IpoptSettings(hessian="exact")).coarse_intervals() is None


@pytest.mark.slow
def test_continuation_solves_directly_when_the_fine_stage_is_worse(minimal_fine):
    problem, options, reference = minimal_fine

    def wandering_fine_stage(problem, opts, guess, **kw):
        sol = solve_on_mesh(problem, opts, guess, **kw)
        if kw.get("role") == "fine":  # the warm-started stage: pretend it ended 2 % worse
            worse = tuple(replace(st, objective=st.objective * 1.02) for st in sol.stages)
            return replace(sol, objective=sol.objective * 1.02, t_final=sol.t_final * 1.02, stages=worse)
        return sol

    sol = solve_by_continuation(problem, replace(options, n_intervals=160), SimulatedGuess(), wandering_fine_stage)
    coarse, fine, direct = sol.stages
    assert [st.role for st in sol.stages] == ["coarse", "fine", "direct"]
    loss = fine.objective / coarse.objective - 1.0
    assert loss == pytest.approx(0.02, abs=2e-3) and loss > CONTINUATION_TOLERANCE, "2% worse: also solved directly"
    assert sol.objective == direct.objective, "the direct solve is better and kept"
    assert sol.t_final == pytest.approx(reference.t_final, rel=2e-4)
