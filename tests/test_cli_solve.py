"""``kneeocp solve``, in-process through ``problems.cli.main``: the mesh flags and what the JSON says of them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from problems.cli import main


def _solve(tmp_path: Path, *flags: str, certified: bool | None = True, quiet: bool = True) -> dict:
    """Solve on N = 20; the exit status is 0 for a certified optimum, 1 for an uncertified one (its replay misses
    the terminal conditions, docs/decisions.md#hostile-inputs); ``certified=None``: either, as the JSON says;
    ``quiet=False``: the whole report, not only the answer and verdict lines."""
    out = tmp_path / "sol.json"
    verbosity = ["--quiet"] if quiet else []
    code = main(["solve", "min-time", "--model", "minimal", "--nodes", "20", *verbosity, "--json", str(out), *flags])
    data = json.loads(out.read_text())
    assert code == (0 if data["certified"] else 1)
    assert certified is None or data["certified"] is certified
    return data


def test_default_mesh_is_adapted(tmp_path: Path) -> None:
    data = _solve(tmp_path)
    assert data["mesh"] == "adapted"
    assert data["max_constraint_violation"] < 1e-6 and data["iterations"] <= 60  # measured 1.0e-8, 18 iterations
    # the onset of activation (tau_act = 1.2 ms) gets the shortest intervals: measured 0.9 ms against 30 ms
    assert data["shortest_interval_s"] < 0.2 * data["longest_interval_s"]
    assert data["final_time"] == pytest.approx(0.2561, rel=3e-3)  # measured 0.25625 at N = 20


def test_uniform_mesh_flag(tmp_path: Path) -> None:
    # measured: the replay ends 1.4e-3 rad short; the switch is graded over 13 ms, not bang-bang, so no exact shot
    # certifies it either
    data = _solve(tmp_path, "--uniform-mesh", certified=False)
    assert "switching" not in data and data["certified_by"] is None
    assert data["mesh"] == "uniform"
    assert data["shortest_interval_s"] == pytest.approx(data["longest_interval_s"], rel=1e-9)
    assert data["shortest_interval_s"] == pytest.approx(data["final_time"] / 20, rel=1e-9)


def test_too_few_nodes_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solve", "min-time", "--nodes", "1"]) == 2
    assert "must be >= 2" in capsys.readouterr().err


@pytest.mark.slow
def test_guard_backs_off_and_no_guard_keeps_the_overshoot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # trapezoidal, N = 20: the unguarded replay goes 5.6e-4 rad past extension (measured)
    # the guarded replay ends about phi_backoff / 2 = 5.6e-4 rad short of extension: the mesh's trajectory is not
    # certified at N = 20, the exact shooting of its bang-bang answer is
    guarded = _solve(tmp_path, "--scheme", "trapezoidal", certified=True, quiet=False)
    assert guarded["certified_by"] == "exact shooting" and guarded["trajectory_misses"][0].startswith("phi(T) = ")
    printed = capsys.readouterr().out
    assert "backed off by 1.1" in printed
    # one line per IPOPT stage (issue 15): the first solve, then the guard's re-solve, whose optimum is kept
    assert "IPOPT stage 1/2, solve, N=20: " in printed
    assert "IPOPT stage 2/2, guard re-solve with phi >= 0 backed off, N=20: " in printed
    assert printed.count(", kept") == 1
    roles = [(st["role"], st["kept"]) for st in guarded["stages"]]
    assert roles[0] == ("solve", False) and roles[-1] == ("guard", True)
    assert guarded["phi_backoff"] == pytest.approx(1.13e-3, rel=0.1)
    assert guarded["replay"]["min_angle"] >= 0.0
    assert guarded["replay"]["final_angle"] == pytest.approx(guarded["phi_backoff"] / 2, rel=0.2)
    plain = _solve(tmp_path, "--scheme", "trapezoidal", "--no-guard", certified=None)
    assert plain["phi_backoff"] == 0.0 and plain["guard_seconds"] == 0.0
    assert plain["replay"]["min_angle"] < -2e-4
