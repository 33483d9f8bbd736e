"""Panels of simulated trajectories: phase portraits and states or outputs over time (nothing here simulates)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from dynamics import Trajectory

from .save import save_figure
from .style import GRID_ALPHA, LINE_STYLES, PANEL_DPI, label

Curves = Sequence[tuple[str, Trajectory]]
"""Labelled trajectories drawn over each other."""


@dataclass(frozen=True)
class Panel:
    """One axes: ``what`` is ``"phase"`` (φ̇ over φ) or a state/output name over time, up to ``t_max`` seconds."""

    title: str
    curves: Curves
    what: str = "phase"
    t_max: float | None = None


def draw(ax: Axes, panel: Panel) -> None:
    """Draw one panel's curves onto ``ax``."""
    for k, (name, traj) in enumerate(panel.curves):
        style = LINE_STYLES[k % len(LINE_STYLES)]
        if panel.what == "phase":
            ax.plot(traj["phi"], traj["phi_dot"], style, lw=1.3, label=name)
        else:
            mask = slice(None) if panel.t_max is None else traj.t <= panel.t_max
            ax.plot(traj.t[mask], traj[panel.what][mask], style, lw=1.3, label=name)
    ax.set_xlabel(label("phi") if panel.what == "phase" else "t [s]")
    ax.set_ylabel(label("phi_dot") if panel.what == "phase" else label(panel.what))
    ax.set_title(panel.title, fontsize=9)
    ax.grid(alpha=GRID_ALPHA)
    if len(panel.curves) > 1:
        ax.legend(fontsize=7)


def plot_panels(panels: Sequence[Panel], path: str | os.PathLike[str], title: str = "", columns: int = 2) -> Path:
    """A grid of panels, ``columns`` wide."""
    rows = -(-len(panels) // columns)
    cols = min(columns, len(panels))
    fig = Figure(figsize=(5.0 * cols, 3.6 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, panel in zip(axes, panels, strict=False):
        draw(ax, panel)
    for ax in axes[len(panels) :]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi=PANEL_DPI)


def plot_trajectory(
    traj: Trajectory,
    path: str | os.PathLike[str],
    names: Sequence[str] | None = None,
    title: str = "",
    t_max: float | None = None,
) -> Path:
    """Each state (default; plus the tendon forces that are outputs and, with two inputs, the inputs) over time up
    to ``t_max``, one panel each."""
    model = traj.model
    if names is None:
        forces = [f for f in ("Ft", "Ft_h") if f in model.output_names and f not in traj.states]
        inputs = list(model.input_names) if model.n_inputs > 1 else []
        names = [*model.state_names, *forces, *inputs]
    curves = [(model.name, traj)]
    panels = [Panel(label(name), curves, name, t_max) for name in names]
    controls = ", ".join(type(traj.control[n]).__name__ for n in model.input_names)
    return plot_panels(panels, path, title or f"{model.label}, {controls}")
