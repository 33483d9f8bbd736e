"""``kneeocp simulate`` and ``kneeocp reproduce``, run in-process through ``problems.cli.main`` (one subprocess).

Numbers are checked against thesis Table 7.2, run 8 (complete model, burst 0–0.2 s from rest hanging): extension
0.069 rad at 0.2449 s, Max V 8.81 rad/s, Max Ft 1556 N, within the spec's bar (1 %, 2 mrad).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dynamics import SimulationFailed, Trajectory
from problems.cli import main
from problems.cli.arguments import parse_initial, parse_model, parse_sets
from problems.cli.errors import CliError
from problems.cli.reproduce import exit_status
from problems.files import write_columns, write_json
from problems.plots.thesis_figures import FIGURES
from problems.thesis import RUNS, ThesisRun, run_thesis
from problems.thesis import reproduction as rep

ROOT = Path(__file__).resolve().parents[1]
SUMMARY_KEYS = [
    "model",
    "success",
    "peak_angular_speed",
    "t_peak_angular_speed",
    "peak_tendon_force",
    "t_peak_tendon_force",
    "min_angle",
    "t_min_angle",
    "max_angle",
    "t_max_angle",
    "final_angle",
]


def _json(path: Path) -> dict:
    return json.loads(path.read_text())


def test_json_summary_of_run_8(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run8.json"
    assert main(["simulate", "--run", "8", "--json", str(out)]) == 0
    data = _json(out)
    assert list(data) == SUMMARY_KEYS
    assert data["model"] == "complete"
    assert data["peak_angular_speed"] == pytest.approx(8.81, rel=0.01)
    assert data["peak_tendon_force"] == pytest.approx(1556, rel=0.01)
    assert abs(data["min_angle"] - 0.069) <= 0.002
    assert abs(data["t_min_angle"] - 0.2449) <= 0.002
    assert 0.05 < data["t_peak_angular_speed"] < 0.12  # while the leg extends
    assert abs(data["final_angle"] - math.pi / 2) < 0.01  # back to hanging after 3 s
    printed = capsys.readouterr().out
    assert "thesis Table 7.2, run 8" in printed and "OUTSIDE" not in printed


def test_default_simulation_is_run_8(tmp_path: Path) -> None:
    """Without --run: burst 0-0.2 s from rest hanging for 3 s with the thesis defaults, i.e. run 8 for complete.

    The default integrator is Radau, run 8's is LSODA; both at rtol 1e-8 agree to about 1e-7 (dynamics.simulate)."""
    a, b = tmp_path / "default.json", tmp_path / "run8.json"
    assert main(["simulate", "--model", "complete", "--json", str(a)]) == 0
    assert main(["simulate", "--run", "8", "--model", "complete", "--json", str(b)]) == 0
    da, db = _json(a), _json(b)
    assert da.pop("model") == db.pop("model") == "complete" and da.pop("success") and db.pop("success")
    assert da == pytest.approx(db, rel=1e-5)


def test_csv_has_units_and_every_step(tmp_path: Path) -> None:
    out = tmp_path / "traj.csv"
    assert main(["simulate", "--model", "minimal", "--t-final", "0.5", "--csv", str(out)]) == 0
    rows = list(csv.reader(out.read_text().splitlines()))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert header[:5] == ["t [s]", "phi [rad]", "phi_dot [rad/s]", "a [-]", "n [-]"]
    assert "Ft [N]" in header and "lm [m]" in header
    assert all(h.endswith("]") and " [" in h for h in header)
    assert body.shape[0] > 100 and body.shape[1] == len(header)
    t, phi = body[:, 0], body[:, 1]
    assert t[0] == 0.0 and t[-1] == pytest.approx(0.5) and np.all(np.diff(t) > 0)
    assert phi[0] == pytest.approx(math.pi / 2)
    assert phi.min() == pytest.approx(0.0546, abs=0.002)  # run 10's extension (minimal): table 0.055


def test_passive_with_initial_override_is_run_28(tmp_path: Path) -> None:
    """--passive starts at full extension; --initial lm=0.0959 makes the tendon slack: the SC model ends hanging."""
    out = tmp_path / "sc.json"
    argv = ["simulate", "--model", "simplified-complete", "--passive", "--initial", "lm=0.0959", "--set", "Ep=0.7"]
    assert main([*argv, "--json", str(out)]) == 0
    data = _json(out)
    assert data["model"] == "simplified_complete"
    assert abs(data["final_angle"] - math.pi / 2) < 0.02
    assert data["peak_tendon_force"] == pytest.approx(170.26, rel=1e-3)  # run 28 (measured), not run 25's 71.9 N


def test_burst_and_set_change_the_result(tmp_path: Path) -> None:
    """--burst 0 0.1 (half the thesis' burst) and --set Bm=1500 each extend the leg less than run 8 (0.0687 rad)."""
    short, damped = tmp_path / "short.json", tmp_path / "damped.json"
    assert main(["simulate", "--model", "complete", "--burst", "0", "0.1", "--json", str(short)]) == 0
    assert main(["simulate", "--model", "complete", "--set", "Bm=1500", "--json", str(damped)]) == 0
    assert _json(short)["min_angle"] > 0.3
    assert _json(damped)["min_angle"] == pytest.approx(0.238, abs=0.002)  # run 16


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["--model", "foo"], ["--model", "foo"]),
        (["--model", "complete", "--set", "foo=1"], ["--set", "foo"]),
        (["--model", "complete", "--set", "Mm=-1"], ["Mm", "> 0"]),
        (["--model", "complete", "--set", "Bm=abc"], ["Bm", "abc", "not a number"]),
        (["--model", "complete", "--burst", "0.3", "0.1"], ["--burst", "T2"]),
        (["--model", "complete", "--t-final", "-1"], ["--t-final", "-1"]),
        (["--model", "complete", "--initial", "foo=1"], ["--initial", "foo"]),
        (["--model", "complete", "--burst", "0", "x"], ["--burst", "'x'"]),
        (["--model", "complete", "--passive", "--burst", "0", "1"], ["--passive", "--burst"]),
        (["--model", "minimal", "--set", "rho=1"], ["rho", "minimal"]),
        (["--run", "8", "--model", "reduced"], ["--model", "run 8"]),
        (["--run", "27"], ["--run", "27"]),
        ([], ["--model", "--run"]),
    ],
)
def test_bad_input_exits_2_with_one_line(argv: list[str], names: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("kneeocp: error: ") and err.endswith("\n") and err.count("\n") == 1, err
    for name in names:
        assert name in err


def test_unknown_command_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "frobnicate" in err


def test_cli_common_helpers(tmp_path: Path) -> None:
    assert parse_model("simplified-complete").name == "simplified_complete"
    assert math.isinf(parse_sets(["rho=none"]).rho) and math.isinf(parse_sets(["rho=inf"]).rho)
    p = parse_sets(["rho=0.2", "Ep=0.7"])
    assert (p.rho, p.Ep) == (0.2, 0.7)
    assert parse_sets(["Bm=10"], base=p).as_dict() == {**p.as_dict(), "Bm": 10.0}
    with pytest.raises(CliError, match="rho: 'x' is not a number"):
        parse_sets(["rho=x"])
    assert parse_initial(parse_model("reduced"), ["Ft=5", "phi=0.1"]) == {"Ft": 5.0, "phi": 0.1}
    with pytest.raises(CliError, match="no state 'lm'"):
        parse_initial(parse_model("reduced"), ["lm=0.1"])
    write_json(tmp_path / "a.json", {"x": np.float64(1.5), "y": math.inf, "z": np.arange(2)})
    assert _json(tmp_path / "a.json") == {"x": 1.5, "y": None, "z": [0, 1]}
    write_columns(tmp_path / "a.csv", {"t": ("s", [0.0, 0.1]), "Ft": ("N", np.array([1.0, 2.0]))})
    assert (tmp_path / "a.csv").read_text() == "t [s],Ft [N]\n0.0,1.0\n0.1,2.0\n"
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary files


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}


@pytest.mark.slow
def test_module_entry_point_in_subprocess(tmp_path: Path) -> None:
    out = tmp_path / "m.json"
    cmd = [sys.executable, "-m", "problems.cli", "simulate", "--model", "minimal", "--t-final", "0.5"]
    ok = subprocess.run([*cmd, "--json", str(out)], env=_env(), capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert list(_json(out)) == SUMMARY_KEYS
    bad = subprocess.run([*cmd, "--set", "Mm=-1"], env=_env(), capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "Mm" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("kneeocp") is None, reason="console script not installed (pip install -e .)")
def test_console_script_in_subprocess() -> None:
    bad = subprocess.run(["kneeocp", "simulate", "--model", "foo"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("kneeocp: error: --model")


@pytest.mark.slow
def test_reproduce_writes_figures_and_comparison(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The whole Chapter VII (30 runs, about 15 s): every target run within the bar, PNGs and JSON written."""
    assert main(["reproduce", "--out", str(tmp_path)]) == 0
    for name in FIGURES:
        data = (tmp_path / name).read_bytes()
        assert data.startswith(b"\x89PNG") and len(data) > 10_000
    runs = {r["run"]: r for r in _json(tmp_path / "comparison.json")["runs"]}
    assert sorted(runs) == [*range(1, 27), 28, 29, 30, 31]
    for n in range(1, 25):
        assert all(row["passes"] is not False for row in runs[n]["rows"]), n
        assert len(runs[n]["rows"]) == 4
    assert runs[4]["target"] is False and all(row["passes"] is None for row in runs[4]["rows"])
    assert abs(runs[29]["final_angle"] - 1.24) < 0.05 and abs(runs[28]["final_angle"] - math.pi / 2) < 0.02
    printed = capsys.readouterr().out
    assert "23 of 23 target runs within the bar" in printed
    assert "not a target (erratic, see spec)" in printed


@pytest.mark.slow
def test_reproduce_reports_a_failed_run_and_goes_on(tmp_path: Path) -> None:
    """A run whose simulation fails is reported with its message; the others are still compared and drawn."""

    def flaky(number: int, **options: Any) -> tuple[ThesisRun, Trajectory]:
        if number == 8:
            raise SimulationFailed("complete: LSODA stopped at t = 0.1 s: test")
        return run_thesis(number, **options)

    printed = io.StringIO()
    results = rep.reproduce(tmp_path, stream=printed, runs={n: RUNS[n] for n in (3, 8, 10)}, simulate_run=flaky)
    by_run = {r["run"]: r for r in results}
    assert by_run[8]["error"] == "complete: LSODA stopped at t = 0.1 s: test" and by_run[8]["rows"] == []
    assert by_run[10]["error"] is None and all(row["passes"] for row in by_run[10]["rows"] if row["tolerance"])
    assert "SIMULATION FAILED: complete: LSODA stopped" in printed.getvalue()
    assert "2 of 3 target runs within the bar" in printed.getvalue()
    assert all((tmp_path / name).exists() for name in FIGURES)
    assert exit_status(results) == 1  # a failed run: kneeocp reproduce exits 1
