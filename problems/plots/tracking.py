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
from .style import GRID_ALPHA, label, shown, solution_title, solve_record


def tracking_title(solution: Solution, t_data: np.ndarray, phi_data: np.ndarray, degrees: bool = False) -> str:
    """``Tracking, minimal model, N = 60 LGR-3: rms fit error 1.2e-03 rad over 300 samples`` and IPOPT's verdict."""
    residual = shown("phi", solution.output("phi", t_data) - phi_data, degrees)
    rms = float(np.sqrt(np.mean(residual**2)))
    unit = "deg" if degrees else "rad"
    result = f"rms fit error {rms:.2e} {unit} over {t_data.size} samples"
    return f"{solution_title(solution, result)}\n{solve_record(solution)}"


def tracking_figure(
    solution: Solution,
    report: ReplayReport | None,
    t_data: np.ndarray,
    phi_data: np.ndarray,
    degrees: bool = False,
) -> Figure:
    """φ: data points, fit (optimum) and replay (exact model); n(t) and a(t) (and the hamstrings'), the replayed
    activations dashed; the residuals fit − data and replay − data at the samples; angles in degrees with
    ``degrees``."""
    t = solution.dense_times()
    fig = Figure(figsize=(8, 9), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    fig.suptitle(tracking_title(solution, t_data, phi_data, degrees), fontsize=10)
    ax = axes[0]
    ax.plot(t_data, shown("phi", phi_data, degrees), ".", ms=3, color="0.4", label="data")
    ax.plot(t, shown("phi", solution.output("phi", t), degrees), lw=2, label="fit (optimum)")
    rep = report.trajectory if report is not None else None
    if rep is not None:
        ax.plot(rep.t, shown("phi", rep["phi"], degrees), "--", lw=1.2, label="replay (exact model)")
    ax.set_ylabel(label("phi", degrees))
    ax.legend(fontsize=8)
    ax.grid(alpha=GRID_ALPHA)
    draw_inputs(axes[1], solution, t, "estimated", lw=1.5, report=report)
    ax = axes[2]
    ax.plot(t_data, shown("phi", solution.output("phi", t_data) - phi_data, degrees), ".", ms=3, label="fit − data")
    if rep is not None:
        residual = shown("phi", rep.state_at(t_data)[0] - phi_data, degrees)
        ax.plot(t_data, residual, ".", ms=2, label="replay − data")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel(label("phi", degrees).replace("φ", "residual of φ"))
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=GRID_ALPHA)
    return fig


def plot_tracking(
    solution: Solution,
    report: ReplayReport | None,
    t_data: np.ndarray,
    phi_data: np.ndarray,
    path: str | Path,
    degrees: bool = False,
) -> Path:
    """:func:`tracking_figure` written at ``path`` (its extension names the format)."""
    return save_figure(tracking_figure(solution, report, t_data, phi_data, degrees), path)
