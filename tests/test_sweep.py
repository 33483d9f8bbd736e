"""Sweeps: every grid point recorded with its status, kill-and-resume, Dask equals local, warm equals cold."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from dynamics import KneeParameters
from ocp import AdaptedMesh, UniformMesh, solve
from ocp.solve import SUCCESS
from problems.studies.grid import parse_vary
from problems.studies.spec import StudySpec, solve_spec
from problems.studies.sweep import run_sweep

SPEC = StudySpec("min-time", nodes=30)
VARY = [("Bm", [0.0, 250.0, 500.0, 750.0])]
ROOT = Path(__file__).resolve().parents[1]


def _objectives(rows):
    return [(r["Bm"], r["status"], r["objective"]) for r in rows]


@pytest.fixture(scope="module")
def local_rows(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    return out, run_sweep(SPEC, "minimal", VARY, out, workers=2, progress=False)


@pytest.mark.slow
def test_csv_holds_every_point_with_status(local_rows):
    out, rows = local_rows
    with open(out / "sweep.csv") as fh:
        table = list(csv.DictReader(fh))
    assert [float(r["Bm"]) for r in table] == VARY[0][1]
    assert all(r["status"] in SUCCESS for r in table)
    # more parallel damping, slower extension (measured: 0.2418, 0.256, 0.273, 0.29 s at N = 30)
    times = [float(r["final_time"]) for r in table]
    assert times == sorted(times) and times[-1] > times[0] + 0.03


@pytest.mark.slow
def test_failed_point_is_recorded_not_valued(tmp_path):
    # Fmax = 100 N cannot lift the leg: that point fails with a status, the others still solve
    rows = run_sweep(SPEC, "minimal", [("Fmax", [100.0, 3913.0])], tmp_path, workers=1, progress=False)
    assert rows[0]["success"] is False and rows[0]["objective"] is None and rows[0]["status"]
    assert rows[1]["success"] is True and rows[1]["objective"] == pytest.approx(0.256, abs=2e-3)
    with open(tmp_path / "sweep.csv") as fh:
        table = list(csv.DictReader(fh))
    assert table[0]["objective"] == "" and table[0]["success"] == "False"


@pytest.mark.slow
def test_killed_and_resumed_sweep_equals_uninterrupted(local_rows, tmp_path):
    _, reference = local_rows
    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "problems.cli",
        "sweep",
        "min-time",
        "--model",
        "minimal",
        "--nodes",
        "30",
        "--vary",
        "Bm=0:750:4",
        "--workers",
        "1",
        "--out",
        str(out),
        "--no-progress",
    ]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    journal = out / "points.jsonl"
    deadline = time.time() + 120
    while time.time() < deadline:
        if journal.exists() and len(journal.read_text().splitlines()) >= 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = len(journal.read_text().splitlines())
    assert 2 <= finished < 4, "killed mid-sweep"
    assert not (out / "sweep.csv").exists()
    rows = run_sweep(SPEC, "minimal", [parse_vary("Bm=0:750:4")], out, workers=1, resume=True, progress=False)
    assert len(journal.read_text().splitlines()) == 4, "resume solved only the missing points"
    for (b1, s1, o1), (b2, s2, o2) in zip(_objectives(rows), _objectives(reference), strict=True):
        assert (b1, s1) == (b2, s2)
        assert o1 == pytest.approx(o2, rel=1e-6)


@pytest.mark.slow
def test_dask_run_equals_local_run(local_rows, tmp_path):
    distributed = pytest.importorskip("distributed")
    _, reference = local_rows
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            rows = run_sweep(SPEC, "minimal", VARY, tmp_path, workers=2, scheduler=client, progress=False)
    for (b1, s1, o1), (b2, s2, o2) in zip(_objectives(rows), _objectives(reference), strict=True):
        assert (b1, s1) == (b2, s2)
        assert o1 == pytest.approx(o2, rel=1e-9)
    assert json.loads((tmp_path / "sweep.json").read_text())["rows"][0]["status"] in SUCCESS


@pytest.mark.slow
@pytest.mark.parametrize("adapt", [False, True])
def test_warm_and_cold_starts_agree(adapt):
    options = replace(SPEC.options(), mesh=AdaptedMesh() if adapt else UniformMesh())
    neighbour = solve(SPEC.build("minimal", KneeParameters(Bm=250.0)), options)
    problem = SPEC.build("minimal", KneeParameters(Bm=300.0))
    cold = solve(problem, options)
    warm = solve(problem, options, guess=neighbour)
    assert warm.guess.startswith("warm start") and cold.guess.startswith("simulation")
    if not adapt:  # the same mesh: the same optimum to IPOPT's tolerance
        assert warm.objective == pytest.approx(cold.objective, rel=1e-6)
    else:  # each mesh adapted to its own guess (measured 5.5e-5 apart at N = 30): the discretisation error
        assert warm.mesh != cold.mesh
        assert warm.objective == pytest.approx(cold.objective, rel=3e-4)


@pytest.mark.slow
def test_sweep_points_try_warm_and_cold(tmp_path):
    params = KneeParameters(Bm=300.0)
    neighbour, _ = solve_spec(SPEC, "minimal", KneeParameters(Bm=250.0))
    best, record = solve_spec(SPEC, "minimal", params, warm=neighbour)
    guesses = [a["guess"] for a in record["attempts"]]
    assert guesses[0].startswith("warm start") and guesses[1].startswith("simulation")
    assert best.objective == pytest.approx(min(a["objective"] for a in record["attempts"]))
