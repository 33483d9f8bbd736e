"""Adapted meshes (ocp.mesh): equidistribution, where the intervals go, and what they buy on the complete model."""

from __future__ import annotations

import importlib
from dataclasses import replace

import numpy as np
import pytest

from dynamics import Burst
from ocp import CollocationOptions, replay, solve
from ocp import mesh as M
from ocp.guess import guess_run
from ocp.mesh import shared_inputs
from ocp.solution import Solution
from problems.min_time import min_time_extension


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
    t_off = run.control.t_off
    k = int(np.searchsorted(nodes, t_off)) - 1
    assert h[k] < 0.5 * np.median(h)
    assert h.max() / h.min() <= M.MAX_RATIO * 1.05


def test_options_mesh_is_validated_and_normalised():
    with pytest.raises(ValueError, match="CollocationOptions.mesh must be 4 positive"):
        CollocationOptions(n_intervals=4, mesh=(0.5, 0.5))
    with pytest.raises(ValueError, match="CollocationOptions.mesh must be 3 positive"):
        CollocationOptions(n_intervals=3, mesh=(0.5, -0.1, 0.6))
    o = CollocationOptions(n_intervals=3, mesh=(1.0, 2.0, 1.0))
    assert o.mesh_fractions() == pytest.approx([0.25, 0.5, 0.25])


@pytest.fixture(scope="module")
def complete_schemes():
    problem = min_time_extension("complete")
    return {
        scheme: solve(problem, CollocationOptions(n_intervals=50, scheme=scheme, print_level=0))
        for scheme in ("lgr", "hermite-simpson", "trapezoidal")
    }


@pytest.mark.slow
def test_complete_model_schemes_agree_on_adapted_meshes(complete_schemes):
    # measured at N = 50: LGR 0.271428, HS 0.271493, trapezoidal 0.270275 s; LGR at N = 200: 0.271446 s.
    # On uniform meshes the same three gave 0.272595, 0.267802 and 0.264221 s (replays 2-9 mrad short).
    reference = 0.271446
    for scheme, sol in complete_schemes.items():
        assert sol.max_constraint_violation < 1e-6, scheme  # measured 9.7e-9 to 2.7e-8
        # adapted to the guess: the interval ratio reaches the cap (measured 50.0 for each scheme; uniform: 1)
        fr = np.asarray(sol.options.mesh)
        assert fr.max() / fr.min() > 0.5 * M.MAX_RATIO, scheme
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
    assert back.options.mesh == pytest.approx(sol.options.mesh, rel=1e-15)
    t = np.linspace(0.0, sol.t_final, 37)
    assert np.allclose(back.evaluate(t), sol.evaluate(t), rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def minimal_fine():
    problem = min_time_extension("minimal")
    options = CollocationOptions(n_intervals=200, print_level=0)
    return problem, options, solve(problem, options)


@pytest.mark.slow
def test_continuation_solves_fine_meshes_from_a_coarse_one(minimal_fine):
    problem, options, sol = minimal_fine
    assert options.coarse_intervals() == 50
    assert sol.guess.startswith("continuation: N=50")
    assert sol.n_intervals == 200
    direct = solve(problem, replace(options, continuation=False))
    # measured: 0.2560699 against 0.2560737 s, 69 against 251 iterations (both stages counted)
    assert sol.t_final == pytest.approx(direct.t_final, rel=1e-4)
    assert sol.iterations < 0.5 * direct.iterations, "what continuation is for"
    assert abs(replay(sol).final_angle_error) < 5e-5  # measured 8.7e-6


@pytest.mark.slow
def test_continuation_falls_back_when_the_coarse_stage_fails(minimal_fine, monkeypatch):
    # needs a public seam: a way to run the continuation with a given one-mesh solve (as guard_hyperextension takes
    # its re-solve), e.g. ocp.solve.solve_continued(problem, options, guess, solve_once). No public knob fails or
    # worsens one stage alone (max_iter and ipopt_extra reach every stage), so this patches ocp.solve._solve_once.
    problem, options, _ = minimal_fine
    S = importlib.import_module("ocp.solve")  # the module (the package exports the function as ocp.solve)

    real = S._solve_once

    def failing_coarse(problem, opts, guess):
        if opts.n_intervals == 40:  # the coarse stage of N = 160
            raise S.SolveFailed("coarse failed", "Maximum_Iterations_Exceeded", 3)
        return real(problem, opts, guess)

    monkeypatch.setattr(S, "_solve_once", failing_coarse)
    sol = S.solve(problem, replace(options, n_intervals=160))
    assert sol.guess.startswith("simulation")
    assert "coarse stage N=40 failed: Maximum_Iterations_Exceeded, 3 it" in sol.guess
    assert sol.max_constraint_violation < 1e-6
    assert sol.t_final == pytest.approx(0.25607, rel=2e-4)


@pytest.mark.slow
def test_failed_stages_count_in_the_reported_iterations_and_seconds(minimal_fine, monkeypatch):
    # needs a public seam: a way to run the continuation with a given one-mesh solve (as guard_hyperextension takes
    # its re-solve), e.g. ocp.solve.solve_continued(problem, options, guess, solve_once). No public knob fails or
    # worsens one stage alone (max_iter and ipopt_extra reach every stage), so this patches ocp.solve._solve_once.
    problem, options, _ = minimal_fine
    S = importlib.import_module("ocp.solve")
    real = S._solve_once
    returned = []

    def failing_fine_stage(problem, opts, guess):
        if isinstance(guess, S.Solution):  # the warm-started stage: 7 iterations, 0.25 s, then failure
            raise S.SolveFailed("fine failed", "Restoration_Failed", 7, wall_time_s=0.25)
        sol = real(problem, opts, guess)
        returned.append(sol)
        return sol

    monkeypatch.setattr(S, "_solve_once", failing_fine_stage)
    sol = S.solve(problem, replace(options, n_intervals=160))
    coarse, direct = returned
    assert coarse.n_intervals == 40 and direct.n_intervals == 160
    assert "warm-started stage failed: Restoration_Failed, 7 it" in sol.guess
    assert sol.iterations == coarse.iterations + 7 + direct.iterations
    assert sol.wall_time_s == pytest.approx(coarse.wall_time_s + 0.25 + direct.wall_time_s, rel=1e-12)
    assert sol.t_final == pytest.approx(0.25607, rel=2e-4)


def test_no_continuation_below_the_threshold_or_when_off():
    assert CollocationOptions(n_intervals=100).coarse_intervals() is None
    assert CollocationOptions(n_intervals=400, continuation=False).coarse_intervals() is None
    assert CollocationOptions(n_intervals=400).coarse_intervals() == 100
    assert CollocationOptions(n_intervals=400, hessian="exact").coarse_intervals() is None


@pytest.mark.slow
def test_continuation_solves_directly_when_the_fine_stage_is_worse(minimal_fine, monkeypatch):
    # needs a public seam: a way to run the continuation with a given one-mesh solve (as guard_hyperextension takes
    # its re-solve), e.g. ocp.solve.solve_continued(problem, options, guess, solve_once). No public knob fails or
    # worsens one stage alone (max_iter and ipopt_extra reach every stage), so this patches ocp.solve._solve_once.
    problem, options, reference = minimal_fine
    S = importlib.import_module("ocp.solve")
    real = S._solve_once

    def wandering_fine_stage(problem, opts, guess):
        sol = real(problem, opts, guess)
        if isinstance(guess, S.Solution):  # the warm-started stage: pretend it ended 2 % worse
            return replace(sol, objective=sol.objective * 1.02, t_final=sol.t_final * 1.02)
        return sol

    monkeypatch.setattr(S, "_solve_once", wandering_fine_stage)
    sol = S.solve(problem, replace(options, n_intervals=160))
    assert "2.0% worse than the coarse stage, so also solved directly" in sol.guess and sol.guess.endswith("kept)")
    assert sol.t_final == pytest.approx(reference.t_final, rel=2e-4)


@pytest.mark.slow
def test_shared_inputs_before_the_guess_first_changes():
    # min_input_interval = 0.5: the activation-onset cluster of short intervals shares inputs, nothing after it
    fr = np.array([0.01, 0.01, 0.01, 0.2, 0.02, 0.02, 0.3, 0.02, 0.41])
    # the input drops at t = 0.24 (interval 4 onwards): sharing stops there
    assert shared_inputs(fr, Burst(0.0, 0.24), 1.0, min_length=0.05) == (0, 0, 0, 0, 1, 2, 3, 4, 5)
    assert shared_inputs(fr, Burst(0.0, 2.0), 1.0, min_length=0.05) == (0, 0, 0, 0, 1, 1, 1, 2, 2)
    assert shared_inputs(fr, Burst(0.0, 0.012), 1.0, min_length=0.05) == tuple(range(9))
    problem = min_time_extension("complete")
    options = CollocationOptions(n_intervals=40, print_level=0, min_input_interval=0.5)
    sol = solve(problem, options)
    ids = np.asarray(sol.options.shared_inputs)
    assert ids[0] == ids[1] and ids.max() < 39, "the onset intervals share an input"
    assert np.all(np.diff(ids[ids.size // 2 :]) == 1), "after the onset every interval has its own input"
    for k in np.nonzero(np.diff(ids) == 0)[0]:
        assert sol.n[k] == sol.n[k + 1]
    own = solve(problem, replace(options, min_input_interval=0.0))
    assert own.options.shared_inputs is None
    assert sol.t_final == pytest.approx(own.t_final, rel=1e-4)  # measured 0.271645 s both (401 against 301 iterations)
    with pytest.raises(ValueError, match="shared_inputs must be 3 input numbers"):
        CollocationOptions(n_intervals=3, shared_inputs=(0, 2, 3))
