"""The figure of a tracking solution: the data, the fit and its replay; the estimated excitation and activation;
the residuals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ocp.replay import ReplayReport
from ocp.solution import Solution

from .save import save_figure
from .solutions import draw_inputs
from .style import GRID_ALPHA


def plot_tracking(
    solution: Solution, report: ReplayReport | None, t_data: np.ndarray, phi_data: np.ndarray, path: str | Path
) -> Path:
    """φ: data points, fit (optimum) and replay (exact model); n(t) and a(t) (and the hamstrings'); the residuals
    fit − data and replay − data at the samples."""
    t = solution.dense_times()
    fig = Figure(figsize=(8, 9))
    axes = fig.subplots(3, 1, sharex=True)
    fig.suptitle(
        f"track · {solution.model.label} · N={solution.n_intervals}, {solution.status}, "
        f"{solution.iterations} iterations, {solution.wall_time_s:.2f} s",
        fontsize=10,
    )
    ax = axes[0]
    ax.plot(t_data, phi_data, ".", ms=3, color="0.4", label="data")
    ax.plot(t, solution.output("phi", t), lw=2, label="fit (optimum)")
    rep = report.trajectory if report is not None else None
    if rep is not None:
        ax.plot(rep.t, rep["phi"], "--", lw=1.2, label="replay (exact model)")
    ax.set_ylabel("φ [rad]")
    ax.legend(fontsize=8)
    ax.grid(alpha=GRID_ALPHA)
    draw_inputs(axes[1], solution, t, "estimated", lw=1.5)
    ax = axes[2]
    ax.plot(t_data, solution.output("phi", t_data) - phi_data, ".", ms=3, label="fit − data")
    if rep is not None:
        ax.plot(t_data, rep.state_at(t_data)[0] - phi_data, ".", ms=2, label="replay − data")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("residual [rad]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=GRID_ALPHA)
    return save_figure(fig, path)
