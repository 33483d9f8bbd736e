"""A settled max-force peak is refined from its exact shot (docs/decisions.md#refine-from-shot): the mesh re-solved
from the exact bang-bang answer follows the exact model, where the mesh's own optimum did not."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import pytest

from ocp import CollocationOptions, IpoptSettings, SolveFailed, exact_start, solve
from ocp.exact_start import FROM_SHOT_NOTE, ExactStart, solve_from_shot
from ocp.refine import Accuracy, replay_error
from ocp.replay import replay
from ocp.switching import BangBang, ExactSwitching
from problems.cli import solve as cli_solve
from problems.max_force import earliest_problem, guess_controls, max_tendon_force

QUIET = CollocationOptions(ipopt=IpoptSettings(print_level=0))

COMPLETE_MAXIMUM = 2524.1638
"""[N] The complete model's exact max-force peak (docs/certified/, the exact optimum's Ft(T))."""


def _shot(switches: tuple[float, ...], t_final: float) -> ExactSwitching:
    """An exact shot of the rise-fall-rise answer (n = 1, 0, 1) with these switch times and final time."""
    arcs = (BangBang("n", (1.0, 0.0, 1.0), switches),)
    return ExactSwitching(arcs, t_final, t_final, {}, 0.0, True, "", 0, 0.0, (switches,), t_final)


@pytest.mark.slow
def test_the_complete_peak_solved_from_its_exact_shot_follows_the_exact_model() -> None:
    # the exact timing shot: n off at 0.246933 s, on at 0.383040 s, T = 0.405583 s, Ft(T) = 0.995 of 2524.16 N.
    # The mesh's own timed optimum (N = 100) is 562 tolerances off on its replay; from the shot, 87 iterations and
    # 8.0 tolerances (docs/decisions.md#refine-from-shot)
    timing = earliest_problem(max_tendon_force("complete"), COMPLETE_MAXIMUM)
    sol = solve_from_shot(timing, QUIET, _shot((0.24693302, 0.38304003), 0.40558275))
    assert sol.success and sol.iterations < 200
    assert sol.t_final == pytest.approx(0.4017, abs=1e-3)  # the mesh's T, within 4 ms of the exact one
    error, _ = replay_error(replay(sol), sol.model, Accuracy())
    assert error < 12.0  # tolerances; the mesh's own optimum: 562
    assert sol.min_phi > 0.0


def test_a_shot_the_smoothed_model_cannot_simulate_fails_as_a_solve(monkeypatch) -> None:
    monkeypatch.setattr(exact_start, "simulated_run", lambda *_args: None)
    trans = SimpleNamespace(problem=max_tendon_force("minimal"))
    with pytest.raises(SolveFailed, match="could not be simulated") as caught:
        ExactStart(_shot((0.2, 0.4), 0.45)).make(trans, None)
    assert caught.value.status == "Simulation_Failed"


def test_a_failed_solve_from_the_shot_refines_the_mesh_answer_with_a_note(monkeypatch) -> None:
    settled = max_tendon_force("minimal")
    solution = solve(settled, replace(QUIET, n_intervals=20), guess_controls("peak")[0])  # the burst peak, 2189 N

    def fails(*_args, **_kwargs):
        raise SolveFailed("did not converge", "Maximum_Iterations_Exceeded", 500)

    monkeypatch.setattr(cli_solve, "solve_from_shot", fails)
    answer = _shot((0.2, 0.4), 0.45)
    below = replace(answer, objective=2000.0)  # an exact maximum below the mesh's: the mesh's is partly the mesh's
    problem, kept = cli_solve._from_shot(settled, solution, (below, answer, settled), QUIET, settled, solution)
    assert problem is settled and kept.t_final == solution.t_final
    assert kept.notes[-1].startswith("the solve from the exact shot's bang-bang input failed")
    assert "Maximum_Iterations_Exceeded after 500 iterations" in kept.notes[-1]
    assert kept.iterations == solution.iterations + 500  # the failed solve's iterations counted, as its stage
    last = kept.stages[-1]
    assert (last.status, last.iterations, last.kept, last.note) == (
        "Maximum_Iterations_Exceeded",
        500,
        False,
        "the solve from the exact shot",
    )
    # nothing to do: an exact maximum above the mesh's, or a shot that did not converge
    above = replace(answer, objective=3000.0)
    assert cli_solve._from_shot(settled, solution, (above, answer, settled), QUIET, settled, solution) == (
        settled,
        solution,
    )
    unconverged = (below, replace(answer, success=False), settled)
    assert cli_solve._from_shot(settled, solution, unconverged, QUIET, settled, solution) == (settled, solution)


def test_a_mesh_optimum_above_the_exact_one_is_solved_again_from_the_shot() -> None:
    # the minimal model's exact answer (docs/certified/): n off at 0.2244 s, on at 0.4551 s, T = 0.4587 s at 0.995
    # of the exact maximum 5482.0 N; told that the exact maximum is below the mesh's, _from_shot solves the shot's
    # problem from it (N = 20 here) and says so
    posed = max_tendon_force("minimal")
    options = replace(QUIET, n_intervals=20)
    solution = solve(posed, options, guess_controls("peak")[0])  # the burst peak, 2189 N
    answer = _shot((0.22440431, 0.45507663), 0.45867177)
    exact = earliest_problem(posed, 5482.0076)
    below = replace(answer, objective=2000.0)
    problem, started = cli_solve._from_shot(posed, solution, (below, answer, exact), options, posed, solution)
    assert problem is exact and started.problem.terminal == exact.terminal
    assert started.t_final == pytest.approx(0.4587, abs=5e-3)
    assert started.notes[-1].startswith(FROM_SHOT_NOTE) and "(2000.0, maximise Ft(T) - 1*T)" in started.notes[-1]
    assert started.iterations > solution.iterations  # both solves counted
