"""A new user's first session: every command of the README's quick start, run as the README gives it (as
``python -m problems``, so without installing), in order in a fresh folder; each must exit 0 and lead with its
answer in words (issue 15)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def quick_start_commands() -> list[str]:
    """The ``kneeocp ...`` commands of the README's quick-start table, in order."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text[text.index("## Quick start") :]
    section = section[: section.index("\n## ", 1)]
    return re.findall(r"^\| `(kneeocp [^`]*)`", section, flags=re.M)


def test_the_quick_start_lists_every_command():
    commands = {c.split()[1] for c in quick_start_commands()}
    assert commands == {
        "solve",
        "simulate",
        "replay",
        "reproduce",
        "compare",
        "convergence",
        "sweep",
        "export",
        "track",
        "params",
    }


def _is_answer(line: str) -> bool:
    """A sentence with a number in it, not a table header (whose columns are padded with runs of spaces)."""
    return bool(line) and bool(re.search(r"\d", line)) and "   " not in line and line[0].isupper() | line[0].isdigit()


@pytest.mark.slow
def test_a_newcomers_first_session(tmp_path: Path) -> None:
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    for command in quick_start_commands():
        argv = [sys.executable, "-m", "problems", *command.split()[1:]]
        done = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
        lines = done.stdout.strip().splitlines()
        assert done.returncode == 0, f"{command}: exit {done.returncode}\n{done.stderr}"
        assert lines and _is_answer(lines[0]), f"{command}: first line is not an answer: {lines[:1]}"
        assert lines[-1].strip(), command
    # what the session wrote, as the quick start says
    for path in ("out/mt.npz", "out/mt.png", "out/mf.png", "out/run8.png", "out/mt.mot", "out/track.png"):
        assert (tmp_path / path).stat().st_size > 0, path
    for name in ("compare.csv", "compare.png"):
        assert (tmp_path / "out/compare" / name).stat().st_size > 0
    assert (tmp_path / "out/convergence/convergence.png").stat().st_size > 0
    assert (tmp_path / "out/sweep/sweep.csv").stat().st_size > 0


def test_answer_lines_are_told_from_tables():
    assert _is_answer("The leg reaches full extension (phi = 0) in 0.2561 s; the excitation switches off at 0.233 s.")
    assert _is_answer("53 parameters; the minimal (3 states) model ignores 23 of them")
    assert not _is_answer("model                states  success  status           final_time [s]")
    assert not _is_answer("")
