"""What ``kneeocp`` prints (issue 15, items 3, 5, 6, 9, 10): the answer first and the verdict last, IPOPT's log
compact by default, labelled with ``--verbose``, absent with ``--quiet``; statuses explained; help with every
default, unit and choice; study tables with units and a ``wrote`` line per file; failed sweep points in words.

In-process through ``problems.cli.main`` on small meshes (N = 20 to 40, a few seconds each)."""

from __future__ import annotations

import argparse
import csv
import json
import re
from collections.abc import Iterator
from types import SimpleNamespace

import numpy as np
import pytest

from dynamics import Burst, PiecewiseConstant
from ocp import CollocationOptions, IpoptSettings, solve
from ocp.solve import plain_guess
from problems.cli import build_parser, main
from problems.cli.answer import REPLAY_WARN_RAD, replay_warning, switch_times
from problems.min_time import min_time_extension
from problems.studies import sweep as sweep_module
from problems.studies.spec import StudySpec
from problems.studies.sweep import ERROR_STATUS, solve_point, status_words, write_sweep_table


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, list[str], str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out.strip().splitlines(), err


MIN_TIME = ("solve", "min-time", "--model", "minimal", "--nodes", "20")


# --- item 3: the answer first, the verdict last, IPOPT's log by verbosity --------------------------------------


def test_min_time_leads_with_the_answer_and_ends_with_the_verdict(capsys, tmp_path):
    js = tmp_path / "s.json"
    code, lines, _ = _run(capsys, *MIN_TIME, "--json", str(js))
    data = json.loads(js.read_text())
    assert code == 0
    # the optimiser's T, in words and units: 0.2561 s at N = 20 (test_cli_solve.test_default_mesh_is_adapted)
    assert lines[0].startswith(f"The leg reaches full extension (phi = 0) in {data['final_time']:.4f} s; ")
    assert "the excitation switches off" in lines[0] and lines[0].endswith(" s.")
    assert lines[-1] == "certified: the exact-model replay meets the terminal conditions"
    assert "iter    objective" not in "\n".join(lines)  # no IPOPT log by default
    assert sum(line.strip().startswith("IPOPT stage 1/") for line in lines) == 1
    # every number the summary printed before stays: the record line, objective, replay
    assert any(line.startswith("min-time on minimal: ") and " iterations in " in line for line in lines)
    assert any(f"T = {data['final_time']:.6f} s" in line for line in lines)
    replay_line = next(line for line in lines if line.strip().startswith("replay (exact model): "))
    assert f"(error {data['replay']['final_angle_error']:.2e})" in replay_line


def test_target_angle_is_named_in_the_answer(capsys):
    code, lines, _ = _run(capsys, *MIN_TIME, "--target-angle", "0.3")
    assert code in (0, 1)
    assert lines[0].startswith("The leg reaches the target angle phi = 0.3 rad (17.2 deg) in ")


def test_quiet_prints_the_answer_and_the_verdict_only(capsys):
    code, lines, _ = _run(capsys, *MIN_TIME, "--quiet")
    assert code == 0 and len(lines) == 2
    assert lines[0].startswith("The leg reaches full extension") and lines[1].startswith("certified: ")


def test_verbose_labels_every_ipopt_log_on_stderr(capsys):
    # trapezoidal on N = 20: the replay of the first optimum hyperextends, so the guard re-solves (test_cli_solve)
    code, lines, err = _run(capsys, *MIN_TIME, "--scheme", "trapezoidal", "--verbose")
    assert code in (0, 1)
    headers = [line for line in err.splitlines() if line.startswith("--- IPOPT: ")]
    assert re.fullmatch(r"--- IPOPT: solve, N=20, from simulation: burst 0-0\.\d+ s ---", headers[0]), headers[0]
    assert "--- IPOPT: guard re-solve with phi >= 0 backed off, N=20 ---" in headers
    assert err.count("EXIT:") == len(headers)  # one header per IPOPT log
    assert lines[0].startswith("The leg reaches full extension")  # stdout still leads with the answer
    stages = [line.strip() for line in lines if line.strip().startswith("IPOPT stage ")]
    assert len(stages) == len(headers) and stages[-1].endswith(", kept")


def test_statuses_backoff_and_replay_error_are_explained_once(capsys):
    _, lines, _ = _run(capsys, *MIN_TIME, "--scheme", "trapezoidal")
    text = "\n".join(lines)
    assert text.count("error = the replay's final angle minus the optimiser's") == 1
    assert text.count("backed off (the guard): ") == 1 and "phi >= 0 backed off by " in text
    if "Solved_To_Acceptable_Level" in text:
        assert text.count("note: Solved_To_Acceptable_Level: IPOPT stopped at its looser 'acceptable'") == 1


def test_library_solve_prints_a_header_per_stage_and_print_level_0_silences_it(capsys):
    problem = min_time_extension("minimal")
    solve(problem, CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    assert capsys.readouterr().out == ""
    solve(problem, CollocationOptions(n_intervals=20))  # the library's default: IPOPT's log, labelled
    out = capsys.readouterr().out
    assert re.match(r"--- IPOPT: solve, N=20, from simulation: burst 0-0\.\d+ s ---\n", out) and "EXIT:" in out


def test_simulate_leads_with_what_the_leg_did(capsys):
    code, lines, _ = _run(capsys, "simulate", "--model", "minimal", "--t-final", "0.5")
    assert code == 0
    assert lines[0].startswith("Burst 0-0.2 s from rest hanging: the minimal model's leg extends to its smallest angle")
    assert lines[-1].startswith("simulated 0.5 s with cvodes (")


def test_replay_leads_with_the_answer(capsys, tmp_path):
    saved = tmp_path / "s.npz"
    assert main([*MIN_TIME, "--quiet", "--save", str(saved)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    code, lines, _ = _run(capsys, "replay", str(saved))
    # the same answer, less the exact switching that only solve shoots
    assert first.split("; exactly (bang-bang")[0] + "." == lines[0]
    assert code == 0 and lines[-1].startswith("certified: ")


def test_track_leads_with_the_fit_and_ends_with_the_replay(capsys, tmp_path):
    saved, mot = tmp_path / "mt.npz", tmp_path / "mt.mot"
    assert main([*MIN_TIME, "--quiet", "--save", str(saved)]) == 0
    assert main(["export", str(saved), "--out", str(mot)]) == 0
    capsys.readouterr()
    code, lines, _ = _run(capsys, "track", "--model", "minimal", "--data", str(mot))
    assert code == 0
    assert lines[0].startswith("The minimal model follows the measured knee angle of ") and " to rms " in lines[0]
    assert lines[-1].startswith("replayed on the exact model, the excitation reproduces the data to rms ")
    assert any(line.strip().startswith("IPOPT stage 1/1, solve, N=") for line in lines)


# --- item 6: max-force ------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def max_force_output() -> Iterator[tuple[int, list[str]]]:
    """``solve max-force`` on the minimal model, N = 40, its 4 guesses, on the mesh graded 10:1 (the default before
    2026-12-16; measured: the maximum 5457 N at 0.5525 s, timed to 5430 N at 0.481 s, a replay 2.4e-2 rad from the
    optimiser; docs/decisions.md#max-force-timing), so that the notes and warnings of a coarse max-force optimum
    show."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["solve", "max-force", "--model", "minimal", "--nodes", "40", "--grading", "10"])
    yield code, buf.getvalue().strip().splitlines()


def test_max_force_answer_explains_ft_above_fmax_and_warns_of_a_far_replay(max_force_output):
    code, lines = max_force_output
    text = "\n".join(lines)
    # the coarse timed peak's replay reaches Ft(T) 11 N above its target: beyond the verdict's 10 N
    # (docs/decisions.md#certify-any-terminal), so it is uncertified, exit 1
    assert code == 1
    assert lines[-1].startswith("uncertified: the exact-model replay Ft(T) = "), lines[-1]
    assert re.match(r"Peak quadriceps tendon force \d+ N at [0-9.]+ s, from rest hanging", lines[0]), lines[0]
    peak = float(lines[0].split()[4])
    assert peak > 3913  # above Fmax: explained
    assert "exceeds Fmax = 3913 N, the isometric maximum: a lengthening (eccentric) fibre" in text
    assert "warning: the exact-model replay strays up to" in text
    assert "multi-start: 4/4 starts converged" in text


def test_max_force_explains_graded_levels_and_warns_of_a_dip(max_force_output):
    # N = 40 (measured): n graded on 4 intervals. Before the peak's timing (docs/decisions.md#max-force-timing) its
    # interpolant dipped to -5.7e-4 rad between points; the timed optimum stops short of full extension (min phi
    # 3.5e-4 rad), so the dip warning is checked on that measured value
    from problems.cli.answer import dip_warning

    text = "\n".join(max_force_output[1])
    assert re.search(
        r"note: n takes intermediate levels on [4-9] of 40 intervals \(between [0-9.]+ and [0-9.]+ s\)", text
    )
    assert "dips to phi" not in text
    warning = dip_warning(-5.7e-4)
    assert warning is not None
    assert "the optimiser's trajectory dips to phi = -5.70e-04" in warning
    assert "--refine splits those intervals" in warning
    assert dip_warning(3.5e-4) is None


def test_the_report_says_where_the_time_went(max_force_output):
    # the phases of a max-force peak solve without --refine, in the order they ran: the multi-start, the timing
    # of its best optimum, then the exact shots (no solve from the shot, no refinement)
    (line,) = [ln.strip() for ln in max_force_output[1] if ln.strip().startswith("time spent (wall): ")]
    phases = re.findall(r"([a-z -]+) ([0-9.]+) s", line.removeprefix("time spent (wall): "))
    assert [name.strip(", ") for name, _ in phases] == ["multi-start", "timing solve", "exact shots"]
    assert float(phases[0][1]) > 0.0 and all(float(seconds) >= 0.0 for _, seconds in phases)
    assert line.endswith("; then the replay and this report")


def test_phase_clock_adds_up_a_phase_run_twice_and_forgets_one_that_did_nothing():
    from problems.cli.solve import PhaseClock

    clock = PhaseClock()
    for name in ("solve", "exact shots", "solve", "refinement"):
        with clock.phase(name):
            pass
    clock.forget("refinement")
    assert [p["phase"] for p in clock.describe()] == ["solve", "exact shots"]
    assert all(p["seconds"] >= 0.0 for p in clock.describe())


def test_idle_note_only_for_a_wait_at_rest():
    from types import SimpleNamespace

    from problems.cli.answer import idle_note

    t = np.linspace(0.0, 1.0, 11)
    u = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0]])
    rest = SimpleNamespace(u=u, t=t, t_final=1.0, states={"phi_dot": np.zeros(11)})
    assert idle_note(rest).startswith("every input is off for the first 0.300 s, while the leg hangs at rest")
    moving = SimpleNamespace(u=u, t=t, t_final=1.0, states={"phi_dot": np.full(11, -0.1)})
    assert idle_note(moving) is None  # not at rest: the wait is not idle
    on = SimpleNamespace(u=1.0 - u, t=t, t_final=1.0, states={"phi_dot": np.zeros(11)})
    assert idle_note(on) is None


def test_no_python_repr_of_a_guess_in_the_output(max_force_output):
    text = "\n".join(max_force_output[1])
    assert not any(s in text for s in ("array(", "Burst(", "PiecewiseConstant(", "np.float64"))
    assert "best from simulation: n = 1 on [0, 0.05) s, 0 on [0.05, 0.3) s, 1 on [0.3, 10) s" in text


def test_one_start_says_so(capsys):
    code, lines, _ = _run(capsys, "solve", "max-force", "--model", "minimal", "--nodes", "20", "--starts", "1")
    text = "\n".join(lines)
    assert "one start (no multi-start), from simulation: burst n = 1 on [0, 0.2] s" in text
    assert "multi-start:" not in text


def test_plain_guess_formats_the_controls():
    assert plain_guess(f"simulation: {Burst(0.0, 0.15)!r}") == "simulation: burst n = 1 on [0, 0.15] s"
    pc = PiecewiseConstant(np.array([0.0, 0.1, 0.4, 10.0]), np.array([1.0, 0.0, 1.0]))
    assert plain_guess(repr({"n": pc})) == "n = 1 on [0, 0.1) s, 0 on [0.1, 0.4) s, 1 on [0.4, 10) s"
    pull = PiecewiseConstant(np.array([0.0, 0.1, 0.4, 10.0]), np.array([0.0, 1.0, 0.0]))
    assert plain_guess(f"simulation: { ({'n': pc, 'n_h': pull})!r}") == (
        "simulation: n = 1 on [0, 0.1) s, 0 on [0.1, 0.4) s, 1 on [0.4, 10) s; "
        "n_h = 0 on [0, 0.1) s, 1 on [0.1, 0.4) s, 0 on [0.4, 10) s"
    )


def test_switches_inside_one_run_of_graded_intervals_each_get_their_own_span():
    # a free antagonist's max-force optimum grades its input over many intervals in a row; each crossing of the
    # switch level got the whole run as its span ("off between 0.000 and 0.295 s, then on between 0.000 and ...")
    sol = SimpleNamespace(t=np.arange(9) * 0.1, inputs={"n": np.array([1.0, 0.8, 0.3, 0.2, 0.7, 0.9, 0.1, 0.0])})
    expected = [(0.1, 0.3, False), (0.2, 0.5, True), (0.4, 0.7, False)]  # each bounded by its neighbours' crossings
    assert switch_times(sol, "n") == [(pytest.approx(a), pytest.approx(b), up) for a, b, up in expected]


def test_replay_warning_threshold():
    assert replay_warning({"max_angle_error": REPLAY_WARN_RAD / 2}) is None
    assert "strays up to 2.00e-03 rad" in replay_warning({"max_angle_error": 2e-3})


def test_switch_spans_the_intervals_at_intermediate_levels():
    sol = solve(min_time_extension("minimal"), CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))
    (t_from, t_to, on), *_ = switch_times(sol, "n")
    assert not on and t_from <= t_to < sol.t_final
    n = sol.inputs["n"]
    k = int(np.searchsorted(sol.t, t_from))
    assert n[k - 1] > 0.99  # full on until the switch starts


# --- item 5: help with defaults, units and every choice ---------------------------------------------------------


def _parsers(parser: argparse.ArgumentParser, name: str = "kneeocp") -> Iterator[tuple[str, argparse.ArgumentParser]]:
    yield name, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, p in action.choices.items():
                yield from _parsers(p, f"{name} {sub}")


def _options(parser: argparse.ArgumentParser) -> Iterator[tuple[argparse.Action, str]]:
    formatter = parser._get_formatter()
    for action in parser._actions:
        if action.option_strings and action.help not in (None, argparse.SUPPRESS):
            if not isinstance(action, argparse._HelpAction):
                yield action, " ".join(formatter._expand_help(action).split())


OUTPUT_FILES = {"--json", "--csv", "--plot", "--save", "--sto"}
"""Options naming a file to write: the default is 'not written', said in words where the option is solve's."""

UNITS = {
    "--nodes": "mesh intervals",
    "--meshes": "mesh intervals",
    "--tol": "dimensionless",
    "--degree": "dimensionless",
    "--grading": "dimensionless",
    "--t-final": "[s]",
    "--target-angle": "[rad]",
    "--replay-tol": "[rad]",
    "--scheduler-timeout": "[s]",
    "--effort": "unit",
    "--smoothness": "[rad^2 s^2]",
    "--max-iter": "iterations",
    "--workers": "processes",
    "--max-points": "points",
    "--max-evaluations": "evaluations",
    "--burst": " s",
    "--antagonist-burst": " s",
    "--set": "SI unit",
    "--bound": "in its unit",
    "--initial": "SI unit",
}
"""The unit (or 'dimensionless') each option's help must name, wherever the option appears."""

CHOICES_EXPLAINED = ("--variant", "--scheme", "--hessian", "--start", "--method", "--format", "--model")


def test_every_option_shows_its_default_and_unit():
    missing, unitless, unexplained = [], [], []
    for name, parser in _parsers(build_parser()):
        for action, text in _options(parser):
            option = action.option_strings[0]
            flag = action.nargs == 0
            if not flag and not action.required and option not in OUTPUT_FILES and "default" not in text.lower():
                missing.append(f"{name} {option}")
            if option in UNITS and UNITS[option] not in text:
                unitless.append(f"{name} {option}: {text}")
            if option in CHOICES_EXPLAINED and action.choices and option != "--model":
                unexplained += [f"{name} {option} {c}" for c in action.choices if not re.search(rf"\b{c}\b", text)]
    assert not missing, missing
    assert not unitless, unitless
    assert not unexplained, unexplained


def test_every_model_choice_is_described():
    for name, parser in _parsers(build_parser()):
        for action, text in _options(parser):
            if action.option_strings[0] == "--model" and action.choices and action.default is not None:
                for model in ("complete (6 states", "simplified-complete (5", "reduced (4", "minimal (3"):
                    assert model in text, (name, text)


def test_study_commands_and_replay_say_what_they_do_and_write():
    parsers = dict(_parsers(build_parser()))
    for name in ("compare", "convergence", "sweep", "replay"):
        description = parsers[f"kneeocp {name}"].description or ""
        assert len(description) > 100 and "rite" in description, name  # Writes / write
    assert "v1,v2,..." in " ".join(parsers["kneeocp sweep"].format_help().split())


# --- item 9: convergence writes and says so; tables print units -------------------------------------------------


def test_convergence_says_what_it_wrote_and_its_table_has_units(capsys, tmp_path):
    args = ["convergence", "min-time", "--schemes", "trapezoidal", "--meshes", "10", "20", "--out", str(tmp_path)]
    code, lines, _ = _run(capsys, *args)
    assert code == 0
    assert f"wrote {tmp_path / 'convergence.csv'}" in lines and f"wrote {tmp_path / 'convergence.json'}" in lines
    assert lines[0].startswith("The extension time T (exact model) on the minimal model: ")  # the answer leads
    header = lines[1].split()
    for cell in ("nodes", "final_time", "objective", "solve_seconds", "replay_final_angle_error"):
        assert cell in header
    assert "[intervals]" in header and "[s]" in header and "[rad]" in header


# --- item 10: a failed sweep point in words ---------------------------------------------------------------------


WORDS = "no single burst of the guess search reaches extension"


def test_failed_sweep_point_has_a_status_and_a_message_in_words(monkeypatch, tmp_path):
    def refuse(*args, **kwargs):
        raise ValueError(WORDS)

    monkeypatch.setattr(sweep_module, "solve_spec", refuse)
    row, sol = solve_point(StudySpec(nodes=20), "minimal", {"Bm": 0.0}, None)
    assert sol is None and row["success"] is False
    assert row["status"] == ERROR_STATUS and row["error_type"] == "ValueError" and row["message"] == WORDS
    assert status_words(row) == f"failed: {WORDS}"
    write_sweep_table(tmp_path, ["Bm"], [row], {})
    with open(tmp_path / "sweep.csv") as fh:
        table = list(csv.DictReader(fh))
    assert table[0]["status"] == ERROR_STATUS and table[0]["message"] == WORDS  # machine status plus words
    assert json.loads((tmp_path / "sweep.json").read_text())["rows"][0]["message"] == WORDS


def test_sweep_table_prints_failed_points_in_words(monkeypatch, capsys, tmp_path):
    failed_row = {"Bm": 0.0, "success": False, "status": ERROR_STATUS, "message": WORDS, "point_error": True}
    monkeypatch.setattr("problems.cli.studies.run_sweep", lambda *a, **k: [failed_row])
    monkeypatch.setattr("problems.plots.sweeps.plot_sweep", lambda *a: None)
    code, lines, err = _run(capsys, "sweep", "min-time", "--vary", "Bm=0,1", "--out", str(tmp_path))
    assert code == 1
    assert lines[0] == "No point of the sweep converged (0/1 points converged)."
    assert lines[1].split()[:2] == ["Bm", "[N*s/m]"] and "final_time [s]" in lines[1]
    assert lines[2].split()[1] == "failed"
    assert f"Bm=0: failed: {WORDS}" in "\n".join(lines)
    assert f"wrote {tmp_path / 'sweep.csv'}" in lines
    assert f"first at Bm=0: failed: {WORDS} (error)" in err


# --- the studies lead with their answer too ------------------------------------------------------------------------


def test_study_answers_name_the_best_and_worst_with_units():
    from problems.cli.answer import compare_answer, convergence_answer, sweep_answer
    from problems.registry import PROBLEMS

    t, f = PROBLEMS["min-time"].headline, PROBLEMS["max-force"].headline
    rows = [
        {"model": "complete", "success": True, "final_time": 0.2714, "peak_tendon_force": 1556.0},
        {"model": "reduced", "success": True, "final_time": 0.2484, "peak_tendon_force": 1575.0},
        {"model": "minimal", "success": False, "final_time": None, "peak_tendon_force": None},
    ]
    assert compare_answer(rows, t, 30) == (
        "The extension time T: shortest on the reduced model (0.2484 s), longest on the complete model (0.2714 s); "
        "2/3 models solved at N = 30."
    )
    assert compare_answer(rows, f, 30).startswith("The peak tendon force: largest on the reduced model (1575 N)")
    # a model in words, not its key: "simplified complete", "complete with hamstrings"
    named = [{**rows[0], "model": "simplified_complete"}, {**rows[1], "model": "complete+hamstrings"}]
    assert compare_answer(named, t, 30) == (
        "The extension time T: shortest on the complete with hamstrings model (0.2484 s), longest on the simplified "
        "complete model (0.2714 s); 2/2 models solved at N = 30."
    )
    grid = [{"Bm": 0.0, **rows[1]}, {"Bm": 257.1, **rows[0]}]
    assert sweep_answer(grid, t, ["Bm"], {"Bm": "N*s/m"}) == (
        "The extension time T ranges from 0.2484 s (at Bm = 0 N*s/m) to 0.2714 s (at Bm = 257.1 N*s/m) over the "
        "grid; 2/2 points converged."
    )
    conv = {
        "rows": [
            {"scheme": "lgr", "nodes": n, "success": True, "final_time": v} for n, v in ((25, 0.2561), (50, 0.25607))
        ],
        "schemes": {"lgr": {"smallest_mesh_meeting_replay_tol": 25}},
    }
    assert convergence_answer(conv, t, "minimal", 1e-4) == (
        "The extension time T on the minimal model: 0.25607 s on the finest mesh (lgr, N = 50); lgr: adequate from "
        "N = 25 (the replay's phi(T) within 0.0001 rad)."
    )
