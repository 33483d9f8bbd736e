"""The figure of a parameter sweep: the objective against each varied parameter."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .save import save_figure
from .style import GRID_ALPHA


def plot_sweep(rows: Sequence[dict[str, Any]], names: Sequence[str], path: str | Path, y_label: str) -> Path:
    """The objective against each varied parameter (other parameters at their first value); failures as x.

    ``y_label`` is the problem's objective label (:attr:`problems.registry.ProblemEntry.objective_label`)."""
    fig = Figure(figsize=(5.5 * len(names), 4))
    axes = fig.subplots(1, len(names), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        others = [n for n in names if n != name]
        first = {n: rows[0][n] for n in others}
        sel = [r for r in rows if all(r[n] == v for n, v in first.items())]
        xs = np.array([r[name] for r in sel], dtype=float)
        finite = np.isfinite(xs)
        ok = [r.get("success") for r in sel]
        ys = np.array([r["objective"] if r.get("success") else np.nan for r in sel], dtype=float)
        ax.plot(xs[finite], ys[finite], "o-")
        bad = [x for x, good, fin in zip(xs, ok, finite, strict=True) if not good and fin]
        if bad:
            ax.plot(bad, np.full(len(bad), np.nanmin(ys) if np.isfinite(ys).any() else 0.0), "rx", label="failed")
            ax.legend(fontsize=8)
        ax.set_xlabel(name)
        ax.set_ylabel(y_label)
        ax.grid(alpha=GRID_ALPHA)
        if not finite.all():
            ax.set_title(f"{name} = inf (off): {ys[~finite][0]:.6g}" if np.isfinite(ys[~finite]).any() else name)
    return save_figure(fig, path)
