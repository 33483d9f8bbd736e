"""Solution files: exact round trip, atomic writes, clear errors on corrupt or foreign files."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

from ocp import CollocationOptions, Solution, SolutionFileError, replay, solve
from problems.min_time import min_time_extension


@pytest.fixture(scope="module")
def solution():
    return solve(min_time_extension("minimal"), CollocationOptions(n_intervals=20, print_level=0))


def test_round_trip_is_exact(solution, tmp_path):
    path = tmp_path / "sol.npz"
    solution.save(path)
    back = Solution.load(path)
    assert np.array_equal(back.x_points, solution.x_points)
    assert np.array_equal(back.n, solution.n)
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
        arrays["n"] = arrays["n"][:-1]

    path = _tampered(solution, tmp_path, drop_last_control)
    with pytest.raises(SolutionFileError, match="array shapes"):
        Solution.load(path)


def test_wrong_format_tag_is_rejected(solution, tmp_path):
    def retag(arrays):
        meta = json.loads(arrays["meta"].tobytes())
        meta["format"] = "something-else/9"
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)

    path = _tampered(solution, tmp_path, retag)
    with pytest.raises(SolutionFileError, match="format"):
        Solution.load(path)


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
