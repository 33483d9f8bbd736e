"""A reader that leaves early (``kneeocp ... | head -1``): the command still writes its files and ends with its own
status (problems.cli.pipe)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from problems.cli.pipe import _Deliverable, reader_may_leave

ROOT = Path(__file__).resolve().parents[1]


class _ClosedPipe(io.StringIO):
    """A stream whose reader has gone: every write and flush raises, as a pipe's does."""

    def __init__(self) -> None:
        super().__init__()
        self.attempts = 0

    def write(self, text: str) -> int:
        self.attempts += 1
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self) -> None:
        raise BrokenPipeError(32, "Broken pipe")


def test_a_closed_pipe_drops_the_output_and_is_not_written_to_again():
    pipe = _ClosedPipe()
    stream = _Deliverable(pipe)
    assert stream.write("the answer\n") == len("the answer\n")  # as if written
    assert stream.reader_gone
    stream.write("the record\n")
    stream.flush()
    assert pipe.attempts == 1  # the first write found the reader gone; nothing was tried after it


def test_the_streams_are_restored_after_the_command():
    out, err = sys.stdout, sys.stderr
    with reader_may_leave():
        assert isinstance(sys.stdout, _Deliverable) and isinstance(sys.stderr, _Deliverable)
        print("through the wrapper")
    assert (sys.stdout, sys.stderr) == (out, err)


@pytest.mark.slow
def test_a_solve_piped_into_head_writes_every_file_and_succeeds(tmp_path):
    # before: the --save file was written, the --json and --plot files were not, and the command ended with
    # "kneeocp: error: : Broken pipe", exit status 1
    saved, summary, figure = tmp_path / "mt.npz", tmp_path / "mt.json", tmp_path / "mt.png"
    cmd = [sys.executable, "-m", "problems", "solve", "min-time", "--model", "minimal", "--nodes", "40"]
    cmd += ["--save", str(saved), "--json", str(summary), "--plot", str(figure)]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()
    proc.stdout.close()  # the reader leaves after the first line, as `head -1` does
    errors = proc.stderr.read()
    assert proc.wait(timeout=300) == 0, errors
    assert first.startswith("The leg reaches full extension (phi = 0) in 0.2561 s")
    assert "Broken pipe" not in errors and "BrokenPipeError" not in errors
    assert saved.stat().st_size > 0 and summary.stat().st_size > 0 and figure.stat().st_size > 0
