"""Solution files: exact round trip, atomic writes, clear errors on corrupt or foreign files, format-1 files;
objectives through JSON and files, and a tracking objective solved."""

from __future__ import annotations

import json
import zipfile
from dataclasses import replace

import numpy as np
import pytest

from dynamics import Burst, KneeParameters, Minimal, simulate
from ocp import (
    CollocationOptions,
    IpoptSettings,
    Lagrange,
    MaximizeFinalOutput,
    MaximizeIntegral,
    MinimizeFinalTime,
    OcpProblem,
    Reference,
    Solution,
    SolutionFileError,
    WeightedSum,
    replay,
    solve,
)
from ocp.objectives import objective_from_json
from problems.min_time import min_time_extension

QUIET = IpoptSettings(print_level=0)


@pytest.fixture(scope="module")
def solution():
    return solve(min_time_extension("minimal"), CollocationOptions(n_intervals=20, ipopt=QUIET))


def test_round_trip_is_exact(solution, tmp_path):
    path = tmp_path / "sol.npz"
    solution.save(path)
    back = Solution.load(path)
    assert np.array_equal(back.x_points, solution.x_points)
    assert np.array_equal(back.u, solution.u) and back.u.shape == (1, 20)
    assert np.array_equal(back.inputs["n"], solution.inputs["n"])
    assert back.mesh == solution.mesh and back.stages == solution.stages and back.notes == solution.notes
    assert np.array_equal(back.t_points, solution.t_points)
    assert back.t_final == solution.t_final
    assert back.status == solution.status and back.iterations == solution.iterations
    assert back.problem.terminal == solution.problem.terminal
    assert back.problem.params == solution.problem.params
    assert back.options == solution.options
    t = np.linspace(0, solution.t_final, 37)
    assert np.array_equal(back.evaluate(t), solution.evaluate(t))
    # the loaded solution replays like the original
    assert replay(back).final_angle_error == pytest.approx(replay(solution).final_angle_error, abs=1e-12)
    assert [p.name for p in tmp_path.iterdir()] == ["sol.npz"], "no temporary files left behind"


def test_truncated_file_is_rejected(solution, tmp_path):
    path = tmp_path / "sol.npz"
    solution.save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(SolutionFileError, match="not a readable solution file"):
        Solution.load(path)


def test_foreign_npz_is_rejected(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, a=np.arange(3))
    with pytest.raises(SolutionFileError, match="not a kneeocp solution file"):
        Solution.load(path)


def test_text_file_is_rejected(tmp_path):
    path = tmp_path / "notes.npz"
    path.write_text("hello")
    with pytest.raises(SolutionFileError):
        Solution.load(path)


def _tampered(solution, tmp_path, change):
    """Save ``solution``, apply ``change(arrays)`` to the stored arrays, write them back; returns the path."""
    path = tmp_path / "sol.npz"
    solution.save(path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    change(arrays)
    np.savez(path, **arrays)
    return path


def test_inconsistent_shapes_are_rejected(solution, tmp_path):
    def drop_last_control(arrays):
        arrays["u"] = arrays["u"][:, :-1]

    path = _tampered(solution, tmp_path, drop_last_control)
    with pytest.raises(SolutionFileError, match="array shapes"):
        Solution.load(path)


def test_wrong_format_tag_is_rejected(solution, tmp_path):
    def retag(arrays):
        meta = json.loads(arrays["meta"].tobytes())
        meta["format"] = "something-else/9"
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)

    path = _tampered(solution, tmp_path, retag)
    with pytest.raises(
        SolutionFileError, match="format 'something-else/9'; it reads kneeocp-solution/1, kneeocp-solution/2"
    ):
        Solution.load(path)


def _as_format_1(arrays):
    """Rewrite a format-2 archive in the format-1 shapes (``ocp.solution._upgrade_format_1`` reads them back): one
    1-D input ``n``, the objective by class name, flat options with the IPOPT fields and the mesh at the top."""
    meta = json.loads(arrays["meta"].tobytes())
    u = arrays.pop("u")
    assert u.shape[0] == 1
    arrays["n"] = u[0]
    problem = meta["problem"]
    spec = problem.pop("objective_spec")
    assert spec == {"kind": "min_final_time"}
    problem["objective_type"], problem["objective_args"] = "MinimizeFinalTime", {}
    options, mesh = meta["options"], meta.pop("mesh")
    ipopt = dict(options["ipopt"])
    extra = ipopt.pop("extra")
    meta["options"] = {
        "n_intervals": options["n_intervals"],
        "scheme": options["scheme"]["name"],
        "degree": options["scheme"].get("degree", 3),
        **ipopt,
        "control_regularization": options["control_regularization"],
        "mesh_grading": 1.0,
        "mesh": mesh["fractions"],
        "adapt_mesh": True,
        "expand": options["expand"],
        "continuation": options["continuation"],
        "shared_inputs": None,
        "min_input_interval": 0.0,
        "input_scaling": mesh["input_scaling"],
        "guard_hyperextension": options["guard_hyperextension"],
        "ipopt_extra": extra,
    }
    meta.pop("input_names"), meta.pop("state_names")
    for key in ("stages", "notes"):
        meta["solver"].pop(key)
    meta["format"] = "kneeocp-solution/1"
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)


def test_a_format_1_file_loads_with_the_same_arrays(solution, tmp_path):
    path = _tampered(solution, tmp_path, _as_format_1)
    with np.load(path) as data:
        assert "u" not in data.files and data["n"].shape == (20,)
    back = Solution.load(path)
    assert np.array_equal(back.u, solution.u)
    assert np.array_equal(back.x_points, solution.x_points) and np.array_equal(back.t_points, solution.t_points)
    assert back.t_final == solution.t_final and back.iterations == solution.iterations
    assert back.problem.objective == MinimizeFinalTime()
    assert back.mesh.fractions == pytest.approx(solution.mesh.fractions, rel=1e-15)
    assert back.mesh.input_scaling == solution.mesh.input_scaling
    assert back.options.scheme == solution.options.scheme and back.options.ipopt == solution.options.ipopt
    assert back.stages == () and back.guess == solution.guess
    t = np.linspace(0, solution.t_final, 37)
    assert np.array_equal(back.evaluate(t), solution.evaluate(t))


REFERENCE = Reference((0.0, 0.1, 0.3), (1.5, 1.0, 0.5))
OBJECTIVES = [
    MinimizeFinalTime(),
    MaximizeFinalOutput("Ft"),
    MaximizeFinalOutput("Ft", time_weight=100.0),
    MaximizeIntegral("Ft"),
    Lagrange("n"),
    Lagrange("phi", REFERENCE),
    Lagrange("phi", REFERENCE, power=1),
    WeightedSum(((1.0, Lagrange("phi", REFERENCE)), (1e-4, Lagrange("n")))),
    WeightedSum(((1.0, MinimizeFinalTime()), (0.5, MaximizeIntegral("Ft")))),
]


@pytest.mark.parametrize("objective", OBJECTIVES, ids=lambda o: o.describe())
def test_every_objective_round_trips_through_json(objective):
    text = json.dumps(objective.to_json())
    back = objective_from_json(json.loads(text))
    assert back == objective and type(back) is type(objective)
    assert back.maximize == objective.maximize and back.describe() == objective.describe()


def test_an_unknown_objective_kind_is_an_error():
    with pytest.raises(ValueError, match="unknown objective kind 'tracking'; known: min_final_time"):
        objective_from_json({"kind": "tracking"})


def test_every_objective_round_trips_through_a_solution_file(solution, tmp_path):
    path = tmp_path / "sol.npz"
    for objective in OBJECTIVES:
        relabelled = replace(solution, problem=replace(solution.problem, objective=objective))
        relabelled.save(path)
        assert Solution.load(path).problem.objective == objective, objective.describe()


@pytest.fixture(scope="module")
def tracking():
    # the minimal model's angle under a 0.1 s burst, tracked over a fixed 0.3 s with a small effort penalty
    model, params = Minimal(), KneeParameters()
    burst = simulate(model, params, Burst(0.0, 0.1), 0.3)
    reference = Reference(tuple(burst.t), tuple(burst.states["phi"]))
    objective = WeightedSum(((1.0, Lagrange("phi", reference)), (1e-4, Lagrange("n"))))
    problem = OcpProblem("tracking", model, params, objective, 0.3)
    return burst, solve(problem, CollocationOptions(n_intervals=50, ipopt=QUIET))


@pytest.mark.slow
def test_a_tracking_objective_follows_its_reference(tracking, tmp_path):
    burst, sol = tracking
    assert [st.role for st in sol.stages] == ["solve"] and sol.notes == ()
    error = np.abs(sol.output("phi", burst.t) - burst.states["phi"])
    # measured (LGR-3, N = 50, adapted to the default 0.2 s burst guess): max 1.70e-3 rad, rms 5.5e-4 rad over a
    # swing from 1.571 to 0.464 rad; the effort term trades a little angle for less excitation: measured
    # ∫n² dt = 0.0962 s against the burst's 0.1 s
    assert error.max() < 3e-3 and np.sqrt(np.mean(error**2)) < 1e-3
    effort = float(np.sum(sol.inputs["n"] ** 2 * np.diff(sol.t)))
    assert 0.09 < effort < 0.1
    assert replay(sol).max_abs_error["phi"] < 5e-4  # measured 7.6e-5 rad: the exact model follows the optimum
    path = tmp_path / "tracking.npz"
    sol.save(path)
    assert Solution.load(path).problem.objective == sol.problem.objective


def test_failed_save_leaves_old_file(solution, tmp_path, monkeypatch):
    path = tmp_path / "sol.npz"
    solution.save(path)
    before = path.read_bytes()

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        solution.save(path)
    assert path.read_bytes() == before
    assert zipfile.is_zipfile(path)
    assert [p.name for p in tmp_path.iterdir()] == ["sol.npz"]


def test_atomic_write_keeps_the_old_file_on_error_and_gives_plain_permissions(tmp_path):
    import os

    from ocp.atomic import write_atomic, write_text_atomic

    target = tmp_path / "sub" / "out.txt"
    write_text_atomic(target, "first")
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask

    def broken(handle):
        handle.write(b"half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        write_atomic(target, broken)
    assert target.read_text() == "first"
    assert [p.name for p in target.parent.iterdir()] == ["out.txt"], "no temporary file left behind"
