"""``solve --refine`` (replay-driven refinement) and the exact switching times of a bang-bang optimum, as the
command line reports them."""

from __future__ import annotations

import argparse
import json

import pytest

from ocp import CollocationOptions, IpoptSettings, solve
from ocp.refine import Accuracy, Refinement, RefinementRound
from problems.cli import main
from problems.cli.solution_report import finish
from problems.min_time import min_time_extension

# trapezoidal on 20 intervals: the replay misses the default accuracy by 52 tolerances (tests/test_refine.py)
COARSE = ("solve", "min-time", "--model", "minimal", "--nodes", "20", "--scheme", "trapezoidal")
# LGR-3 on 20 intervals: certified as it is (the replay meets the terminal conditions)
FINE = ("solve", "min-time", "--model", "minimal", "--nodes", "20")


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, list[str], str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out.strip().splitlines(), err


@pytest.mark.slow
def test_refine_reports_its_rounds_and_certifies(capsys, tmp_path):
    js = tmp_path / "r.json"
    code, lines, _ = _run(capsys, *COARSE, "--refine", "--json", str(js))
    data = json.loads(js.read_text())
    assert code == 0 and data["certified"] is True
    ref = data["refinement"]
    assert ref["certified"] and ref["accuracy"] == {"limit_state": 1e-4, "relative": 1e-3}
    assert ref["rounds"][0]["n_intervals"] == 20 and ref["rounds"][0]["replay_error"] > 10  # measured 52.6
    assert ref["rounds"][-1]["replay_error"] <= 1.0 and data["nodes"] == ref["rounds"][-1]["n_intervals"]
    head = next(line for line in lines if line.strip().startswith("refinement (accuracy: phi within 0.0001 rad"))
    assert "; met: the replay stays within" in head
    assert sum(line.strip().startswith("round ") for line in lines) == len(ref["rounds"])
    assert any("refinement re-solve, warm-started from the previous mesh" in line for line in lines)


@pytest.mark.slow
def test_exact_switching_in_the_answer_and_the_json(capsys, tmp_path):
    js = tmp_path / "s.json"
    code, lines, _ = _run(capsys, "solve", "min-time", "--model", "minimal", "--nodes", "40", "--json", str(js))
    sw = json.loads(js.read_text())["switching"]
    assert code == 0 and sw["success"]
    (t_switch,) = sw["switch_times"]["n"]
    assert sw["arc_values"] == {"n": [1.0, 0.0]}
    assert all(abs(v) < 1e-9 for v in sw["terminal_miss"].values())
    # the exact bang-bang optimum of the minimal model (docs/decisions.md#refinement): switch 0.233069 s, T 0.2560707 s
    assert t_switch == pytest.approx(0.233069, abs=2e-6) and sw["t_final"] == pytest.approx(0.2560707, abs=2e-7)
    assert lines[0].endswith(f"; exactly (bang-bang, shot on the exact model) at {t_switch:.4f} s, T = 0.2561 s.")
    assert any(
        line.strip().startswith("exact switching (bang-bang; shooting on the exact model): n 1 -> 0 at")
        for line in lines
    )


def test_no_exact_switching_skips_the_shooting(capsys, tmp_path):
    js = tmp_path / "s.json"
    code, lines, _ = _run(capsys, *FINE, "--no-exact-switching", "--json", str(js))
    assert code == 0 and "switching" not in json.loads(js.read_text())
    assert "exactly" not in lines[0]


@pytest.mark.parametrize("option", ["--accuracy", "--state-accuracy"])
@pytest.mark.parametrize("value", ["0", "-1e-4", "nan", "inf", "x"])
def test_accuracy_must_be_a_positive_number(capsys, option, value):
    assert main([*COARSE, "--refine", f"{option}={value}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith(f"kneeocp: error: solve min-time: argument {option}: must be a ")


def test_an_unmet_accuracy_is_uncertified_with_exit_1(capsys, tmp_path):
    problem = min_time_extension("minimal")
    solution = solve(problem, CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    missed = RefinementRound(20, 3, 48.4, 52.6, "phi", 0.0, 1e-3, solution.iterations, solution.wall_time_s)
    refinement = Refinement(solution, (missed,), Accuracy(), False, "the replay's phi deviates by 5.26e-03 rad")
    js = tmp_path / "u.json"
    args = argparse.Namespace(quiet=False, save=None, json=str(js), plot=None)
    assert finish(args, solution, refinement=refinement) == 1
    out, err = capsys.readouterr()
    assert out.strip().splitlines()[-1] == (
        "uncertified: the exact-model replay misses the accuracy asked for: the replay's phi deviates by 5.26e-03 rad"
    )
    assert "NOT met: the replay's phi deviates by 5.26e-03 rad" in out
    assert err.startswith("kneeocp: uncertified: ")
    data = json.loads(js.read_text())
    assert data["certified"] is False and data["refinement"]["certified"] is False


def _unmet(solution):
    missed = RefinementRound(20, 3, 48.4, 52.6, "phi", 0.0, 1e-3, solution.iterations, solution.wall_time_s)
    return Refinement(solution, (missed,), Accuracy(), False, "the replay's phi deviates by 5.26e-03 rad")


def test_an_unmet_accuracy_with_a_converged_exact_shot_is_certified_by_the_shooting(capsys, tmp_path):
    # the bang-bang answer shot on the exact model is the exact model's trajectory by construction: when it converges
    # and meets the terminal conditions, it certifies the answer (exit 0) although the mesh's own trajectory misses
    from ocp.switching import shoot_switches

    problem = min_time_extension("minimal")
    solution = solve(problem, CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    shot = shoot_switches(solution, problem)
    js = tmp_path / "s.json"
    args = argparse.Namespace(quiet=False, save=None, json=str(js), plot=None)
    assert finish(args, solution, refinement=_unmet(solution), switching=shot) == 0
    out, err = capsys.readouterr()
    lines = out.strip().splitlines()
    assert lines[0].endswith(
        f"exactly (bang-bang, shot on the exact model) at {shot.switch_times['n'][0]:.4f} s, T = 0.2561 s."
    )
    assert lines[-1].startswith("certified by the exact shooting: the bang-bang excitation at the exact switch times")
    assert lines[-1].endswith("whose replay misses the accuracy asked for: the replay's phi deviates by 5.26e-03 rad")
    assert "uncertified" not in err
    data = json.loads(js.read_text())
    assert data["certified"] is True and data["certified_by"] == "exact shooting"
    assert data["trajectory_misses"] == ["misses the accuracy asked for: the replay's phi deviates by 5.26e-03 rad"]
    assert data["switching"]["misses"] == [] and data["refinement"]["certified"] is False


def test_an_unconverged_exact_shot_certifies_nothing(capsys, tmp_path):
    from dataclasses import replace

    from ocp.switching import shoot_switches

    problem = min_time_extension("minimal")
    solution = solve(problem, CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    shot = replace(shoot_switches(solution, problem), success=False, message="Iteration limit reached")
    js = tmp_path / "u.json"
    args = argparse.Namespace(quiet=False, save=None, json=str(js), plot=None)
    assert finish(args, solution, refinement=_unmet(solution), switching=shot) == 1
    out, err = capsys.readouterr()
    lines = out.strip().splitlines()
    assert "exactly" not in lines[0]  # an unconverged shot is not the answer
    assert lines[-1] == (
        "uncertified: the exact-model replay misses the accuracy asked for: the replay's phi deviates by 5.26e-03 "
        "rad; the exact shooting did not converge (Iteration limit reached)"
    )
    assert err.startswith("kneeocp: uncertified: ") and "the exact shooting did not converge" in err
    data = json.loads(js.read_text())
    assert data["certified"] is False and data["certified_by"] is None


def test_an_answer_without_some_of_the_meshs_arcs_says_so_in_its_first_line_and_json(capsys, tmp_path):
    # the complete model's max-force peak goes without the mesh's early n = 0 arc (ocp.switching.shoot_reduced): the
    # answer's first line, the switching line and the JSON name the arc, beside the mesh's own switch times
    from dataclasses import replace

    from ocp.switching import shoot_switches

    problem = min_time_extension("minimal")
    solution = solve(problem, CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    shot = replace(shoot_switches(solution, problem), removed=("n = 0 on [0.01, 0.02] s",))
    js = tmp_path / "s.json"
    args = argparse.Namespace(quiet=False, save=None, json=str(js), plot=None)
    assert finish(args, solution, refinement=_unmet(solution), switching=shot) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert "; exactly (bang-bang, shot on the exact model, without the mesh's n = 0 on [0.01, 0.02] s) at " in lines[0]
    (switching,) = [ln for ln in lines if ln.strip().startswith("exact switching")]
    assert "(mesh estimate " in switching and "; without the mesh's n = 0 on [0.01, 0.02] s; T = " in switching
    assert json.loads(js.read_text())["switching"]["removed_arcs"] == ["n = 0 on [0.01, 0.02] s"]
