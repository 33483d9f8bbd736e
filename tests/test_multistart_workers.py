"""A multi-start solved in worker processes (``solve_multistart(..., workers)``, ``kneeocp solve --workers``): the same
best optimum, to the last bit, as one after the other; failures come back whole."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from dynamics import KneeParameters
from ocp import CollocationOptions, IpoptSettings, SolveFailed
from ocp.multistart import solve_multistart
from ocp.reach import Unreachable
from problems.cli import main
from problems.max_force import guess_controls
from problems.registry import get_problem
from problems.settings import ProblemSettings


def test_a_failure_survives_the_trip_from_a_worker_process():
    failed = SolveFailed("IPOPT stopped", "Maximum_Iterations_Exceeded", 3000, {"x": [1.0]}, 12.5)
    back = pickle.loads(pickle.dumps(failed))
    assert type(back) is SolveFailed and str(back) == "IPOPT stopped"
    assert (back.status, back.iterations, back.iterate, back.wall_time_s) == (
        "Maximum_Iterations_Exceeded",
        3000,
        {"x": [1.0]},
        12.5,
    )
    unreachable = Unreachable("no input reaches it", 40, {}, 1.5, 0.00719)
    back = pickle.loads(pickle.dumps(unreachable))
    assert type(back) is Unreachable and back.best == 0.00719 and back.status == unreachable.status


def test_workers_below_one_is_a_one_line_error(capsys):
    assert main(["solve", "max-force", "--model", "minimal", "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--workers must be >= 1, got 0" in err
    with pytest.raises(ValueError, match="workers must be >= 1"):
        solve_multistart(None, None, [], workers=0)  # type: ignore[arg-type]


@pytest.mark.slow
def test_two_workers_find_the_same_best_optimum_as_one():
    # the minimal model's four max-force starts (15, 284, 312 and 386 iterations): in two processes the same best
    # optimum, bit for bit, and the same attempts in the guesses' order (docs/decisions.md#parallel-starts)
    problem = get_problem("max-force").build("minimal", KneeParameters(), "peak", None, ProblemSettings())
    options = CollocationOptions(ipopt=IpoptSettings(print_level=0))
    guesses = list(guess_controls("peak"))
    serial = solve_multistart(problem, options, guesses, workers=1)
    parallel = solve_multistart(problem, options, guesses, workers=2)
    assert parallel.best.objective == serial.best.objective
    assert np.array_equal(parallel.best.x_points, serial.best.x_points)
    assert np.array_equal(parallel.best.u, serial.best.u)
    fields = ("guess", "status", "iterations", "objective")
    assert [[getattr(a, f) for f in fields] for a in parallel.attempts] == [
        [getattr(a, f) for f in fields] for a in serial.attempts
    ]


@pytest.mark.slow
def test_verbose_worker_logs_go_to_stderr_and_the_answer_leads_stdout():
    # the workers inherit the command's stdout: with --verbose their IPOPT logs went there, ahead of the answer;
    # they now go to stderr, as the single-process log does (docs/decisions.md#cli-output)
    import subprocess
    import sys

    run = subprocess.run(
        [sys.executable, "-m", "problems", "solve", "max-force", "--model", "minimal", "--verbose"]
        + ["--no-exact-switching", "--workers", "2"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.startswith("Peak quadriceps tendon force ")
    assert "This is Ipopt" not in run.stdout
    assert run.stderr.count("This is Ipopt") >= 4  # the four starts' logs, then the timing solve's


@pytest.mark.slow
def test_compare_with_two_workers_writes_the_same_row_as_with_one():
    # compare and convergence pass --workers to each model's multi-start (docs/decisions.md#parallel-starts)
    from problems.studies.compare import compare
    from problems.studies.spec import StudySpec

    spec = StudySpec(problem="max-force", nodes=60)
    one, _ = compare(spec, ["minimal"], workers=1)
    two, _ = compare(spec, ["minimal"], workers=2)
    timing = {"solve_seconds", "wall_seconds"}
    assert {k: v for k, v in two[0].items() if k not in timing} == {k: v for k, v in one[0].items() if k not in timing}
    assert two[0]["success"] and two[0]["exact_peak_tendon_force"] == pytest.approx(5482.0, abs=0.05)  # docs/README.md


@pytest.mark.parametrize("study", ["compare", "convergence"])
def test_study_workers_below_one_is_a_one_line_error(capsys, study):
    assert main([study, "min-time", "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--workers must be >= 1, got 0" in err
