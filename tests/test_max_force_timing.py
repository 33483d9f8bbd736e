"""The max-force peak's timing made unique (issue 13, item 4): an optimum's initial rest (:mod:`ocp.rest`), the timing
problem and the earliest peak (:func:`problems.max_force.earliest_peak`); numbers from
docs/decisions.md#max-force-timing."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ocp import CollocationOptions, IpoptSettings, MinimizeFinalTime, solve
from ocp.refine import Accuracy
from ocp.rest import WithoutRest, initial_rest
from problems.max_force import (
    EARLIEST_SHARE,
    earliest_peak,
    earliest_problem,
    guess_controls,
    max_tendon_force,
    solve_max_force,
    times_peak,
)
from problems.min_time import min_time_extension
from problems.registry import PROBLEMS

QUIET = CollocationOptions(ipopt=IpoptSettings(print_level=0))


def _waiting(rest_nodes: int, drift: float = 0.0) -> SimpleNamespace:
    """A stand-in solution of the minimal model (states phi, phi_dot, a) on 10 intervals of LGR-3 (3 points each):
    ``n = 0`` and at the hanging rest (``phi_dot`` off by ``drift``) through node ``rest_nodes``, then ``n = 1``."""
    problem = max_tendon_force("minimal")
    x0 = problem.initial_state()
    t = np.linspace(0.0, 1.0, 11)
    t_points = np.concatenate([np.linspace(a, b, 3, endpoint=False) for a, b in zip(t[:-1], t[1:], strict=True)])
    t_points = np.append(t_points, 1.0)
    x = np.repeat(x0[:, None], t_points.size, axis=1)
    x[1, 1 : 3 * rest_nodes] = drift
    moving = t_points > t[rest_nodes]
    x[2, moving] = t_points[moving] - t[rest_nodes]
    u = (np.arange(10) >= rest_nodes).astype(float)[None, :]
    return SimpleNamespace(problem=problem, x_points=x, t_points=t_points, t=t, t_final=1.0, u=u, m=3, n_intervals=10)


def test_initial_rest_is_the_last_node_at_rest_before_the_input_comes_on() -> None:
    tol = Accuracy().tolerances(max_tendon_force("minimal").model)  # phi_dot: 0.01 rad/s
    assert initial_rest(_waiting(3), tol) == pytest.approx(0.3)
    assert initial_rest(_waiting(3, drift=0.05), tol) == pytest.approx(0.3)  # moving between nodes: still a wait
    assert initial_rest(_waiting(0), tol) == 0.0
    assert initial_rest(_waiting(10), tol) == 1.0  # never on: the whole horizon
    off_rest = _waiting(3)
    off_rest.x_points[1, 3 * 1 :] = 0.05  # phi_dot off rest from node 1 on
    assert initial_rest(off_rest, tol) == 0.0


def test_an_input_blip_that_leaves_the_states_at_rest_is_part_of_the_wait() -> None:
    # docs/decisions.md#rest-blip: IPOPT leaves an off input at up to 2e-3 in the first interval (reduced model)
    tol = Accuracy().tolerances(max_tendon_force("minimal").model)
    blip = _waiting(3)
    blip.u[0, 0] = 0.0018
    assert initial_rest(blip, tol) == pytest.approx(0.3)
    on = _waiting(3)
    on.u[0, 0] = 0.02  # above INPUT_TOLERANCE (1e-2): the input may be on from t = 0
    assert initial_rest(on, tol) == 0.0


@pytest.fixture(scope="module")
def min_time_minimal():
    return solve(min_time_extension("minimal"), _nodes(20))


def _nodes(n: int) -> CollocationOptions:
    return CollocationOptions(n_intervals=n, ipopt=IpoptSettings(print_level=0))


def test_a_min_time_optimum_leaves_rest_at_once(min_time_minimal) -> None:
    sol = min_time_minimal
    assert initial_rest(sol, Accuracy().tolerances(sol.model)) == 0.0


def test_without_rest_moves_the_motion_to_the_start(min_time_minimal) -> None:
    sol = min_time_minimal
    cut = float(sol.t[3])
    start = WithoutRest(sol, cut)
    inputs = start.inputs()
    assert inputs(0.0)[0] == sol.control(cut)[0]
    run = start.run(sol.problem)
    assert run is not None and run.T == pytest.approx(sol.t_final - cut, rel=1e-12)
    with pytest.raises(ValueError, match="not a mesh node"):
        WithoutRest(sol, 0.5 * (sol.t[3] + sol.t[4]))
    with pytest.raises(ValueError, match="rest must lie in"):
        WithoutRest(sol, sol.t_final)


def test_the_timing_problem_is_the_earliest_time_of_the_peak() -> None:
    peak = max_tendon_force("minimal")
    timing = earliest_problem(peak, 5000.0)
    assert isinstance(timing.objective, MinimizeFinalTime)
    assert timing.terminal == {"Ft": pytest.approx((1 - EARLIEST_SHARE) * 5000.0)}
    assert timing.bounds == peak.bounds and timing.final_time == peak.final_time and timing.name == peak.name
    assert times_peak(peak)
    assert not times_peak(max_tendon_force("minimal", variant="extension"))
    assert not times_peak(max_tendon_force("minimal", variant="impulse"))
    assert not times_peak(min_time_extension("minimal"))


def test_only_max_force_settles() -> None:
    assert PROBLEMS["min-time"].settle is None  # min-time is solved exactly as before (bit-identical)
    assert PROBLEMS["max-force"].settle is earliest_peak


@pytest.mark.slow
def test_minimal_peak_timing_is_unique_and_certifies() -> None:
    # docs/decisions.md#max-force-timing: the two countermovement starts end at t_f = 0.5751 and 0.5147 s (waits of
    # 0.097 and 0.036 s at rest); their timed solutions at 0.46097 and 0.46057 s, Ft 5454.4 and 5454.5 N
    problem = max_tendon_force("minimal")
    timed = []
    for guess in guess_controls("peak")[1::2]:
        first = solve(problem, QUIET, guess)
        assert initial_rest(first, Accuracy().tolerances(problem.model)) > 0.03  # the mesh's wait
        timing, sol = earliest_peak(problem, first, QUIET)
        assert initial_rest(sol, Accuracy().tolerances(problem.model)) == 0.0
        timed.append(sol)
    t = [s.t_final for s in timed]
    assert t[0] == pytest.approx(0.4610, abs=1e-3) and abs(t[0] - t[1]) < 1e-3
    for sol in timed:
        ft = float(sol.output("Ft", np.array([sol.t_final]))[0])
        assert ft >= 0.99 * 5481.9  # within 1 % of the untimed maximum (docs/decisions.md#max-force-mesh)


@pytest.mark.slow
def test_the_reduced_peak_is_timed_past_a_first_interval_blip() -> None:
    # docs/decisions.md#rest-blip: from the rise-fall-rise guess (off on [0.1, 0.4) s) the reduced model's untimed
    # optimum waits 0.042 s with n = 0.0018 in its first interval; counted as on, the wait was kept and the timing
    # solve failed after 3000 iterations. Cut, the timed peak is 2611.5 N (0.995 of 2624.6 N) at 0.3950 s. On another
    # CPU (docs/decisions.md#cpu-dependence) the same start's L-BFGS path ends elsewhere on the free wait: 2626.7 N
    # after 0.081 s at rest, n = 0.0014 in the first interval, timed to 2613.6 N at 0.3857 s. Either way the timed
    # peak is 0.995 of its maximum, within 3 % after the exact timing (0.384331 s, shot on the exact model; asserted:
    # 4 %)
    problem = max_tendon_force("reduced")
    first = solve(problem, QUIET, guess_controls("peak")[1])
    assert first.u[0, 0] > 1e-3  # the blip
    rest = initial_rest(first, Accuracy().tolerances(problem.model))
    assert 0.03 < rest < 0.1  # measured 0.042 and 0.081 s: the blip did not end the wait
    _, timed = earliest_peak(problem, first, QUIET)
    assert timed.success and not any("failed" in note for note in timed.notes)
    peak = float(first.output("Ft", np.array([first.t_final]))[0])
    assert float(timed.output("Ft", np.array([timed.t_final]))[0]) == pytest.approx(0.995 * peak, rel=1e-6)
    assert 0.3843 < timed.t_final < 0.3843 * 1.04  # measured 0.3950 and 0.3857 s
    assert timed.t_final < first.t_final - rest


@pytest.mark.slow
def test_solve_max_force_reports_the_timed_peak() -> None:
    # measured: the multi-start's best 5481.9 N at 0.5147 s (0.036 s at rest); timed 5454.5 N at 0.46057 s
    result = solve_max_force(max_tendon_force("minimal"), QUIET)
    best = result.best
    assert isinstance(best.problem.objective, MinimizeFinalTime)
    assert best.t_final == pytest.approx(0.4606, abs=1e-3)
    assert float(best.output("Ft", np.array([best.t_final]))[0]) == pytest.approx(5454.5, abs=1.0)
    assert any(note.startswith("timing: the earliest t_f") for note in best.notes)
    assert len(result.attempts) == 4


def test_a_refinement_resolve_that_spends_its_iterations_is_tried_with_the_exact_hessian(
    min_time_minimal, monkeypatch
) -> None:
    import ocp.refine as refine_module
    from ocp.solution import SolveFailed

    sol = min_time_minimal
    calls: list[str] = []
    real = refine_module.solve_on_mesh

    def solve_on_mesh(problem, options, guess, layout, **kw):
        calls.append(options.ipopt.hessian)
        if options.ipopt.hessian == "limited-memory":
            raise SolveFailed("spent", "Maximum_Iterations_Exceeded", 500, {}, 1.5)
        return real(problem, options, guess, layout, **kw)

    monkeypatch.setattr(refine_module, "solve_on_mesh", solve_on_mesh)
    layout = refine_module.split_layout(sol.mesh, np.full(sol.n_intervals, 2))
    resolved = refine_module.resolve_on_layout(sol, layout, sol.problem)
    assert calls == ["limited-memory", refine_module.FALLBACK_HESSIAN]
    assert resolved.n_intervals == 40 and resolved.options.ipopt.hessian == "limited-memory"
    assert resolved.iterations >= 500 and resolved.wall_time_s >= 1.5  # both tries counted
    assert any("re-solved with the exact Hessian" in note for note in resolved.notes)
    assert resolved.t_final == pytest.approx(sol.t_final, rel=1e-3)


def test_a_refinement_resolve_that_fails_otherwise_is_not_retried(min_time_minimal, monkeypatch) -> None:
    import ocp.refine as refine_module
    from ocp.solution import SolveFailed

    def solve_on_mesh(problem, options, guess, layout, **kw):
        raise SolveFailed("infeasible", "Infeasible_Problem_Detected", 12, {}, 0.1)

    monkeypatch.setattr(refine_module, "solve_on_mesh", solve_on_mesh)
    sol = min_time_minimal
    with pytest.raises(SolveFailed, match="infeasible"):
        refine_module.resolve_on_layout(sol, sol.mesh, sol.problem)


def test_a_second_try_that_fails_too_raises_with_both_tries_work(min_time_minimal, monkeypatch) -> None:
    import ocp.refine as refine_module
    from ocp.solution import SolveFailed

    tries = iter([(500, 1.5), (300, 2.0)])

    def solve_on_mesh(problem, options, guess, layout, **kw):
        iterations, seconds = next(tries)
        raise SolveFailed("spent", "Maximum_Iterations_Exceeded", iterations, {}, seconds)

    monkeypatch.setattr(refine_module, "solve_on_mesh", solve_on_mesh)
    sol = min_time_minimal
    with pytest.raises(SolveFailed) as caught:
        refine_module.resolve_on_layout(sol, sol.mesh, sol.problem)
    assert caught.value.iterations == 800 and caught.value.wall_time_s == pytest.approx(3.5)


def test_a_failed_timing_solve_keeps_the_maximum_with_a_note(monkeypatch) -> None:
    import problems.max_force as max_force_module
    from ocp.solution import SolveFailed

    problem = max_tendon_force("minimal")
    first = solve(problem, _nodes(20), guess_controls("peak")[0])  # the burst peak, 15 iterations

    def failing(*args, **kwargs):
        raise SolveFailed("no", "Infeasible_Problem_Detected", 7, {}, 0.1)

    monkeypatch.setattr(max_force_module, "solve", failing)
    timing, kept = earliest_peak(problem, first, _nodes(20))
    assert timing is problem and kept.t_final == first.t_final and kept.objective == first.objective
    assert kept.notes[-1].startswith("timing: the earliest-t_f solve failed (Infeasible_Problem_Detected")
    assert kept.iterations == first.iterations + 7 and kept.wall_time_s == pytest.approx(first.wall_time_s + 0.1)
    assert (kept.stages[-1].status, kept.stages[-1].kept) == ("Infeasible_Problem_Detected", False)


def test_a_timed_peak_is_titled_by_its_force() -> None:
    from problems.plots.style import result_text

    problem = max_tendon_force("minimal")
    first = solve(problem, _nodes(20), guess_controls("peak")[0])  # the burst peak, 2188.9 N at 2.7 ms
    _, timed = earliest_peak(problem, first, _nodes(20))
    ft = float(timed.output("Ft", np.array([timed.t_final]))[0])
    assert ft == pytest.approx((1 - EARLIEST_SHARE) * float(first.output("Ft", np.array([first.t_final]))[0]))
    assert result_text(timed) == f"Ft(T) = {ft:.4g} N at T = {timed.t_final:.4f} s"
    assert result_text(solve(min_time_extension("minimal"), _nodes(20))).startswith("T = 0.25")


@pytest.mark.slow
def test_simplified_complete_timed_peak_certifies() -> None:
    # docs/decisions.md#max-force-timing: the best start's 2529.7 N at 0.4826 s (0.050 s at rest) times to 2517.0 N at
    # 0.41161 s; refinement certifies it at 0.415129 s (N 100 -> 114, smoothing 10x narrower, replay 0.43
    # tolerances). At a share of 1e-3 the narrowed re-solve spent its 500 iterations and stayed uncertified.
    from ocp.refine import refine

    # On another CPU (docs/decisions.md#cpu-dependence) the best start ends at 2529.2 N after 0.070 s at rest, timed to
    # 2516.55 N at 0.40617 s and certified at 0.40992 s. The exact timing is 0.405349 s (shot on the
    # exact model); the mesh's lies within 2.5 % above it on both (asserted: 4 %)
    problem = max_tendon_force("simplified_complete")
    first = solve(problem, QUIET, guess_controls("peak")[1])
    timing, timed = earliest_peak(problem, first, QUIET)
    peak = float(first.output("Ft", np.array([first.t_final]))[0])
    assert float(timed.output("Ft", np.array([timed.t_final]))[0]) == pytest.approx(0.995 * peak, rel=1e-6)
    assert 0.4053 < timed.t_final < 0.4053 * 1.04  # measured 0.41161 and 0.40617 s
    result = refine(timed, problem=timing)
    assert result.certified, result.reason
    assert 0.4053 < result.solution.t_final < 0.4053 * 1.04  # measured 0.41513 and 0.40992 s
    assert float(result.solution.output("Ft", np.array([result.solution.t_final]))[0]) >= 0.99 * 2529.0


@pytest.mark.slow
def test_the_cli_reports_the_exact_maximum_of_the_problem_as_posed(tmp_path, capsys):
    # the timed peak is 0.995 of the mesh's maximum (5454.5 N at N = 100); the exact model's maximum of
    # Ft(t_f) - 1 N/s * t_f, shot from its rise-fall-rise switching, is 5482.007 N at t_f = 0.4778 s from every
    # countermovement start, within 7e-4 N of each other (docs/decisions.md#exact-maximum), and above the mesh's
    # maximum (5481.9 N) because the mesh's smoothing and intervals lose a little force
    import json

    from problems.cli import main

    out = tmp_path / "mf.json"
    assert main(["solve", "max-force", "--model", "minimal", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    record = json.loads(out.read_text())
    optimum = record["exact_optimum"]
    assert optimum["objective_description"] == "maximise Ft(T) - 1*T"
    assert abs(optimum["finals"]["Ft"] - 5482.007) < 0.01
    assert abs(optimum["t_final"] - 0.4778) < 1e-3
    assert optimum["finals"]["Ft"] > record["peak_tendon_force"] / 0.995  # above the timed answer's maximum
    assert optimum["min_limit_state"] > -1e-7  # no hyperextension on the exact model
    assert "exact optimum of the problem as posed" in printed and "Ft = 5482.0" in printed
    # the answer's own shooting times the exact maximum, not the mesh's: the earliest T at which the exact model's Ft
    # reaches 0.995 of 5482.007 N, shot from the exact optimum's switching, so before its t_f
    timed = record["switching"]
    assert timed["success"] and timed["misses"] == [] and record["certified_by"] == "replay"
    # within the timing polish's stop, 1e-7 of Ft's scale (ocp.shot_polish.EARLIEST_MISS)
    assert timed["finals"]["Ft"] == pytest.approx(0.995 * optimum["finals"]["Ft"], abs=1.1e-4)
    assert timed["t_final"] < optimum["t_final"]
    assert printed.splitlines()[0].endswith(f"T = {timed['t_final']:.4f} s, Ft(T) = 5454.6 N.")
    assert "exact_optimum" not in json.loads(_min_time_record(tmp_path))  # settling did not replace min-time


def _min_time_record(tmp_path):
    from problems.cli import main

    out = tmp_path / "mt.json"
    main(["solve", "min-time", "--model", "minimal", "--quiet", "--json", str(out)])
    return out.read_text()


@pytest.fixture(scope="module")
def minimal_refined(tmp_path_factory) -> tuple[dict, str]:
    """``kneeocp solve max-force --model minimal --refine``: its JSON record and what it printed."""
    import contextlib
    import io
    import json

    from problems.cli import main

    out = tmp_path_factory.mktemp("minimal") / "mf.json"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert main(["solve", "max-force", "--model", "minimal", "--refine", "--quiet", "--json", str(out)]) == 0
    return json.loads(out.read_text()), printed.getvalue()


@pytest.mark.slow
def test_an_unconverged_maximisation_reports_the_best_point_it_simulated(minimal_refined):
    # from the refined minimal optimum the shooting spends its 250-simulation budget; where SLSQP stopped, Ft was
    # 56 N, while it had simulated the 5482.0 N maximum on the way (docs/decisions.md#exact-maximum)
    optimum = minimal_refined[0]["exact_optimum"]
    assert abs(optimum["finals"]["Ft"] - 5482.007) < 0.01
    assert optimum["success"] or "the best feasible point it simulated is reported" in optimum["message"]


@pytest.mark.slow
def test_the_minimal_peak_is_shot_before_refinement_and_refined_as_it_is(minimal_refined):
    # docs/decisions.md#refine-from-shot: the minimal model's mesh maximum (5481.4) is below the exact one (5481.5),
    # so its own answer is refined; the shots come first, and the timing is polished
    from ocp.exact_start import FROM_SHOT_NOTE

    record, printed = minimal_refined
    assert record["exact_optimum"]["objective"] > record["multistart"]["objective_max"]
    assert not any(note.startswith(FROM_SHOT_NOTE) for note in record["notes"]) and FROM_SHOT_NOTE not in printed
    assert record["certified"] and record["certified_by"] == "replay"
    assert "polished: the earliest T" in record["switching"]["message"]


def test_the_exact_timing_is_posed_at_the_exact_maximum():
    # problems.max_force.exact_timing: the earliest t_f at which Ft reaches 0.995 of the exact maximum (the complete
    # model's mesh target, 0.995 of 2547 N, lies above its exact maximum of 2520.4 N: no switching reaches it); an
    # unconverged exact maximum poses nothing
    from dataclasses import replace

    from exact_shots import exact_shot

    from problems.max_force import exact_timing

    posed = max_tendon_force("minimal")
    shot = exact_shot(terminal_miss={}, finals={"Ft": 5482.0})  # a converged exact maximum of 5482 N
    timing = exact_timing(posed, shot)
    assert timing.terminal == {"Ft": pytest.approx(0.995 * 5482.0, rel=1e-15)}
    assert timing.objective.describe() == "minimise T" and timing.bounds == posed.bounds
    assert exact_timing(posed, replace(shot, success=False)) is None
