"""Hostile inputs of issue 17 (items 5, 6, 9, 10, 13, 14, 16, 17, 18, 22, 23 and three decisions): each is a one-line
error naming the option or the file (exit 2 for bad input, 1 for a runtime failure), a bounded run, or an optimum
reported as uncertified; none is a traceback, a hang or a success it is not."""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from dynamics import Burst, KneeParameters, SimulationFailed, get_model, simulate
from dynamics.simulate import MAX_T_FINAL
from ocp import CollocationOptions, IpoptSettings, Solution, SolutionFileError, solve
from ocp.collocation import _sparse
from ocp.options import MAX_INTERVALS
from ocp.schemes import LGR, HermiteSimpson, Trapezoidal
from ocp.switching import MAX_SHOT_SIMULATIONS
from problems.cli import main
from problems.min_time import min_time_extension

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def solution() -> Solution:
    return solve(min_time_extension("minimal"), CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _one_line_error(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("kneeocp: "), err
    assert "Traceback" not in err
    for word in words:
        assert word in lines[0], (word, lines[0])


def _rewrite(path: Path, change) -> Path:
    """Apply ``change(arrays, meta)`` to a saved solution's arrays and metadata and write them back."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(arrays["meta"].tobytes())
    meta = change(arrays, meta) or meta
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(path, **arrays)
    return path


@pytest.fixture
def saved(solution: Solution, tmp_path: Path) -> Path:
    path = tmp_path / "sol.npz"
    solution.save(path)
    return path


# --- item 5: an optimum whose replay misses the target is uncertified ------------------------------------------


@pytest.mark.slow
def test_item5_a_solve_whose_replay_misses_the_target_is_uncertified(capsys, tmp_path):
    # issue 17 item 5: Mm = 1e-9 "Solve_Succeeded", its replay ends 0.041 rad from extension at -0.57 rad/s. Slow: 723
    # iterations, then the exact-switching shooting of its 1 -> 0 -> 1 -> 0 input, which does not converge (SLSQP
    # stops on a singular subproblem; at the latest at its budget of ocp.switching.MAX_SHOT_SIMULATIONS, about 35 s;
    # docs/decisions.md#certification-report). On other CPUs (other rounding in the linear algebra) IPOPT does not
    # converge at all, 3000 iterations at a constraint violation of 2e3: that is the other honest outcome, a failed
    # solve, exit 1 and no result file (docs/decisions.md#cpu-dependence)
    js = tmp_path / "mm.json"
    code, out, err = _cli(
        capsys, "solve", "min-time", "--model", "complete", "--set", "Mm=1e-9", "--quiet", "--json", str(js)
    )
    assert code == 1
    if "solve failed" in err:
        _one_line_error(err, "solve failed", "Maximum_Iterations_Exceeded", "3000 iterations")
        assert not js.exists()
        return
    _one_line_error(err, "uncertified", "phi(T)", "tolerance 0.0001", "phi_dot(T)")
    summary = json.loads(js.read_text())
    assert summary["certified"] is False and "phi(T)" in summary["certification"]
    assert summary["replay"]["final_angle"] > 1e-2
    shot = summary["switching"]
    assert not shot["success"] and shot["message"]
    assert shot["simulations"] < MAX_SHOT_SIMULATIONS + 20  # the budget is checked once per SLSQP step


def test_item5_a_default_optimum_is_certified(capsys, tmp_path):
    js = tmp_path / "ok.json"
    code, _, err = _cli(capsys, "solve", "min-time", "--model", "minimal", "--quiet", "--json", str(js))
    assert code == 0 and "uncertified" not in err
    assert json.loads(js.read_text())["certified"] is True


# --- items 6, 17, 18, 23: the record must agree with the arrays; every message names the file -----------------


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda a, m: m["solver"].update(final_time=0.3), ["final_time"]),  # item 6: T contradicts t_points
        (lambda a, m: a.update(t_points=a["t_points"][::-1].copy()), ["t_points"]),  # item 23: reversed
        (lambda a, m: m["solver"].update(final_time=-1.0), ["final_time"]),  # item 23: negative
        (lambda a, m: m["solver"].update(iterations=math.inf), ["iterations"]),  # item 18: Infinity
        (lambda a, m: m["solver"].update(iterations=2.5), ["iterations"]),
        (lambda a, m: a.update(tau=np.array([0.0])), ["tau"]),  # item 23: "slice step cannot be zero"
        (lambda a, m: m.update(solver=[1, 2]), ["solver"]),  # item 17: a list where a record belongs
        (lambda a, m: [1, 2], ["not a kneeocp solution file"]),  # item 17: metadata that is a JSON list
    ],
)
def test_items_6_17_18_23_a_contradicting_record_is_refused_naming_the_file(saved, capsys, change, words):
    _rewrite(saved, change)
    with pytest.raises(SolutionFileError) as info:
        Solution.load(saved)
    message = str(info.value)
    assert message.startswith(f"{saved}: ") and "\n" not in message
    for word in words:
        assert word in message
    code, _, err = _cli(capsys, "replay", str(saved))
    assert code == 2
    _one_line_error(err, str(saved), *words)


def test_item6_a_consistent_file_still_loads(saved, solution):
    back = Solution.load(saved)
    assert back.t_final == solution.t_final and back.iterations == solution.iterations


# --- item 9: the horizon is bounded ------------------------------------------------------------------------------


def test_item9_the_horizon_is_bounded(capsys, saved):
    code, _, err = _cli(capsys, "simulate", "--model", "complete", "--t-final", "1e6")
    assert code == 2
    _one_line_error(err, "--t-final", f"{MAX_T_FINAL:g}")
    with pytest.raises(ValueError, match="MAX_T_FINAL"):
        simulate(get_model("complete"), None, Burst(0.0, 0.2), 1e4)

    def stretch(a, m):  # a consistent file whose final time is a million seconds
        scale = 1e6 / m["solver"]["final_time"]
        a["t_points"] = a["t_points"] * scale
        m["solver"]["final_time"] = 1e6

    _rewrite(saved, stretch)
    code, _, err = _cli(capsys, "replay", str(saved))
    assert code == 2
    _one_line_error(err, str(saved), "final_time")


def test_item9_the_cvodes_output_grid_is_bounded():
    # 30 000 segments of a few hundred samples each: 6e6 samples > MAX_OUTPUT_SAMPLES, refused before integrating
    from dynamics import PiecewiseConstant

    t = np.linspace(0.0, 3.0, 30_001)
    with pytest.raises(ValueError, match="MAX_OUTPUT_SAMPLES"):
        simulate(get_model("minimal"), None, PiecewiseConstant(t, np.zeros(30_000)), 3.0)


# --- item 10: every simulation has a work budget ---------------------------------------------------------------


def test_item10_a_simulation_that_would_run_without_end_spends_its_budget(capsys):
    # issue 17 item 10: Mm = 1e-9, Bm = 0 ran for 400 s; cvodes fails at once, its Radau fallback crawls
    p = KneeParameters().replace(Mm=1e-9, Bm=0.0)
    # the Adams retry is not tried: the model is stiff there (docs/decisions.md#cvodes-adams-retry). A budget of
    # 1000 evaluations: Radau reaches t = 0.217 s with it, and on some CPUs its own step-size failure (t = 0.241 s,
    # after about 5000 evaluations) came before a budget of 5000
    with pytest.raises(SimulationFailed, match=r"max_evaluations.*too stiff for Adams: spectral radius \S+ 1/s >"):
        simulate(get_model("complete"), p, Burst(0.0, 0.2), 3.0, max_evaluations=1_000)
    code, _, err = _cli(
        capsys, "simulate", "--model", "complete", "--set", "Mm=1e-9", "--set", "Bm=0", "--max-evaluations", "1000"
    )
    assert code == 1
    _one_line_error(err, "simulation failed", "--max-evaluations", "1000")


def test_item10_a_wall_time_budget_names_itself():
    p = KneeParameters().replace(Mm=1e-9, Bm=0.0)
    with pytest.raises(SimulationFailed, match="max_seconds"):
        simulate(get_model("complete"), p, Burst(0.0, 0.2), 3.0, method="Radau", max_seconds=0.5)


# --- item 13: a small file cannot make loading decompress gigabytes ----------------------------------------------

_BOMB = textwrap.dedent(
    """
    import resource, sys, time
    resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
    from ocp import Solution, SolutionFileError
    start = time.perf_counter()
    try:
        Solution.load(sys.argv[1])
    except SolutionFileError as exc:
        print(exc)
    print(round(time.perf_counter() - start, 3), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    """
)


def _add_zeros_member(path: Path, name: str, nbytes: int, header: bytes = b"") -> None:
    """Append a member of ``header`` and ``nbytes`` zero bytes, deflated (a few kB per GB), written in chunks."""
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as z:
        with z.open(name, "w", force_zip64=True) as fp:
            fp.write(header)
            chunk = bytes(1 << 24)
            for _ in range(nbytes // len(chunk)):
                fp.write(chunk)


@pytest.mark.parametrize("member", ["junk.npy", "x_points.npy"])
def test_item13_loading_reads_only_known_members_of_the_declared_size(saved, tmp_path, member):
    if member == "x_points.npy":  # a known member whose header declares a billion values
        with np.load(saved) as data:
            kept = {k: data[k] for k in data.files if k != "x_points"}
        np.savez(saved, **kept)
        buf = io.BytesIO()  # the .npy header of a (3, 2**27) float64 array
        np.lib.format.write_array_header_1_0(buf, {"descr": "<f8", "fortran_order": False, "shape": (3, 1 << 27)})
        header = buf.getvalue()
        _add_zeros_member(saved, member, 1 << 30, header)
    else:
        _add_zeros_member(saved, member, 1 << 30)
    assert saved.stat().st_size < 5 << 20
    run = subprocess.run(
        [sys.executable, "-c", _BOMB, str(saved)], capture_output=True, text=True, timeout=60, cwd=ROOT, check=True
    )
    message, stats = run.stdout.strip().splitlines()
    _, maxrss_kb = stats.split()
    assert message.startswith(f"{saved}: ")
    assert ("unknown member" in message) if member == "junk.npy" else ("x_points" in message)
    assert int(maxrss_kb) < 600_000, "nothing of the gigabyte was decompressed (peak memory, not wall time)"


# --- item 14: sparse defect matrices, a bound on --nodes ---------------------------------------------------------


def _dense_defects_before(scheme, N: int) -> tuple[np.ndarray, np.ndarray]:
    """The dense ``A`` and ``B`` that ``defect_matrices`` built before they were sparse (commit 1b141a6)."""
    if isinstance(scheme, LGR):
        m = scheme.m
        A = np.zeros((N * m + 1, N * m))
        for k in range(N):
            for j in range(1, m + 1):
                A[k * m : k * m + m + 1, k * m + j - 1] = scheme.derivative[:, j]
        return A, np.eye(N * m)
    if isinstance(scheme, HermiteSimpson):
        A, B = np.zeros((2 * N + 1, 2 * N)), np.zeros((3 * N, 2 * N))
        for k in range(N):
            c0 = 2 * k
            A[[c0, c0 + 1, c0 + 2], 2 * k] = [-0.5, 1.0, -0.5]
            B[[3 * k, 3 * k + 2], 2 * k] = [1.0 / 8.0, -1.0 / 8.0]
            A[[c0, c0 + 2], 2 * k + 1] = [-1.0, 1.0]
            B[[3 * k, 3 * k + 1, 3 * k + 2], 2 * k + 1] = [1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0]
        return A, B
    A, B = np.zeros((N + 1, N)), np.zeros((2 * N, N))
    for k in range(N):
        A[[k, k + 1], k] = [-1.0, 1.0]
        B[[2 * k, 2 * k + 1], k] = [0.5, 0.5]
    return A, B


def _dm_key(dm: ca.DM) -> tuple:
    sp = dm.sparsity()
    return sp.size1(), sp.size2(), tuple(sp.colind()), tuple(sp.row()), tuple(dm.nonzeros())


@pytest.mark.parametrize("scheme", [LGR(1), LGR(3), LGR(9), HermiteSimpson(), Trapezoidal()], ids=str)
def test_item14_sparse_defect_matrices_give_the_same_casadi_matrices(scheme):
    _, _, A, B, _ = scheme.defect_matrices(5)
    A0, B0 = _dense_defects_before(scheme, 5)
    assert _dm_key(_sparse(A)) == _dm_key(_sparse(A0))
    assert _dm_key(_sparse(B)) == _dm_key(_sparse(B0))


def test_item14_huge_meshes_are_sparse_or_refused(capsys):
    _, _, A, B, _ = LGR(3).defect_matrices(100_000)  # dense: 300001 x 300000 doubles, 670 GB
    assert A.nnz == 300_000 * 4 and B.nnz == 300_000
    with pytest.raises(ValueError, match=str(MAX_INTERVALS)):
        CollocationOptions(n_intervals=100_000)
    code, _, err = _cli(capsys, "solve", "min-time", "--nodes", "100000")
    assert code == 2
    _one_line_error(err, "--nodes", str(MAX_INTERVALS))


# --- item 16 and 23: --target inf/nan name the option ------------------------------------------------------------


@pytest.mark.parametrize("value", ["inf", "nan", "-inf"])
def test_items_16_23_a_non_finite_target_names_the_option(capsys, value):
    code, _, err = _cli(capsys, "solve", "min-time", "--target", value, "--quiet")
    assert code == 2
    _one_line_error(err, "--target-angle")


# --- item 22: random bytes or JSON are "not a kneeocp solution file", never an unsafe-load hint --------------------


@pytest.mark.parametrize("content", [os.urandom(4096), b'{"format": "kneeocp-solution/2"}', b"\x93NUMPY junk"])
def test_item22_a_foreign_file_is_not_a_solution_file(tmp_path, capsys, content):
    path = tmp_path / "foreign.npz"
    path.write_bytes(content)
    code, _, err = _cli(capsys, "replay", str(path))
    assert code == 2
    _one_line_error(err, str(path), "not a kneeocp solution file")
    assert "pickle" not in err and "allow_pickle" not in err and "unsafe" not in err


# --- decisions: a repeated --set, --initial phi alone, a burst after the end ------------------------------------


@pytest.mark.parametrize("command", [["simulate", "--model", "minimal"], ["solve", "min-time", "--model", "minimal"]])
def test_a_repeated_set_is_refused(capsys, command):
    code, _, err = _cli(capsys, *command, "--set", "Bm=1", "--set", "Bm=2")
    assert code == 2
    _one_line_error(err, "--set Bm", "given twice")


def test_a_repeated_initial_is_refused(capsys):
    code, _, err = _cli(capsys, "simulate", "--model", "minimal", "--initial", "phi=1", "--initial", "phi=0.5")
    assert code == 2
    _one_line_error(err, "--initial phi", "given twice")


def test_initial_phi_alone_warns_that_the_other_states_are_not_derived(capsys):
    code, out, err = _cli(capsys, "simulate", "--model", "complete", "--initial", "phi=0.5", "--t-final", "0.5")
    assert code == 0 and "final" in out
    _one_line_error(err, "warning", "--initial sets phi only", "lm", "rest hanging")


@pytest.mark.parametrize(
    "extra",
    [["--burst", "5", "6", "--t-final", "1"], ["--antagonist", "--antagonist-burst", "2", "3", "--t-final", "1"]],
)
def test_a_burst_wholly_after_the_end_is_refused(capsys, extra):
    code, _, err = _cli(capsys, "simulate", "--model", "minimal", *extra)
    assert code == 2
    _one_line_error(err, "burst", "T1 = ", "--t-final", "never act")
