"""Every script in examples/ runs at a small mesh and writes its figure (the examples stay true)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from matplotlib.image import imread

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.py"))


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(f"example_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_there_are_examples():
    assert {p.stem for p in EXAMPLES} >= {"min_time", "max_force", "compare_models", "sweep_damping", "replay_saved"}


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_draws(path, tmp_path, capsys):
    figure = _load(path).main(nodes=30, out=str(tmp_path))
    assert figure.exists() and imread(figure).shape[0] > 300  # a real figure, not an empty file
    assert capsys.readouterr().out.strip()  # it says its answer in words
