"""Panels of simulated trajectories: phase portraits and states or outputs over time (nothing here simulates)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from dynamics import Burst, Control, Passive, Trajectory

from .save import save_figure
from .style import GRID_ALPHA, LINE_STYLES, PANEL_DPI, cli_name, label, shown

Curves = Sequence[tuple[str, Trajectory]]
"""Labelled trajectories drawn over each other."""


@dataclass(frozen=True)
class Panel:
    """One axes: ``what`` is ``"phase"`` (φ̇ over φ) or a state/output name over time, up to ``t_max`` seconds."""

    title: str
    curves: Curves
    what: str = "phase"
    t_max: float | None = None
    degrees: bool = False
    """Angles (rad, rad/s) drawn in degrees."""


def draw(ax: Axes, panel: Panel) -> None:
    """Draw one panel's curves onto ``ax``."""
    deg = panel.degrees
    for k, (name, traj) in enumerate(panel.curves):
        style = LINE_STYLES[k % len(LINE_STYLES)]
        if panel.what == "phase":
            ax.plot(shown("phi", traj["phi"], deg), shown("phi_dot", traj["phi_dot"], deg), style, lw=1.3, label=name)
        else:
            mask = slice(None) if panel.t_max is None else traj.t <= panel.t_max
            unit = traj.model.unit(panel.what)
            values = shown(panel.what, traj[panel.what][mask], deg, unit)
            ax.plot(traj.t[mask], values, style, lw=1.3, label=name)
    what = panel.what
    ax.set_xlabel(label("phi", deg) if what == "phase" else "t [s]")
    unit = None if what == "phase" or not panel.curves else panel.curves[0][1].model.unit(what)
    ax.set_ylabel(label("phi_dot", deg) if what == "phase" else label(what, deg, unit))
    ax.set_title(panel.title, fontsize=9)
    ax.grid(alpha=GRID_ALPHA)
    if len(panel.curves) > 1:
        ax.legend(fontsize=7)


def panels_figure(
    panels: Sequence[Panel],
    title: str = "",
    columns: int = 2,
    inputs: Trajectory | None = None,
) -> Figure:
    """A grid of panels, ``columns`` wide, and with ``inputs`` a last panel of that trajectory's inputs."""
    count = len(panels) + (inputs is not None)
    rows = -(-count // columns)
    cols = min(columns, count)
    fig = Figure(figsize=(5.0 * cols, 3.6 * rows), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    for ax, panel in zip(axes, panels, strict=False):
        draw(ax, panel)
    if inputs is not None:
        draw_inputs(axes[len(panels)], inputs)
    for ax in axes[count:]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def plot_panels(
    panels: Sequence[Panel],
    path: str | os.PathLike[str],
    title: str = "",
    columns: int = 2,
    inputs: Trajectory | None = None,
) -> Path:
    """:func:`panels_figure` written at ``path`` (its extension names the format)."""
    return save_figure(panels_figure(panels, title, columns, inputs), path, dpi=PANEL_DPI)


def draw_inputs(ax: Axes, traj: Trajectory) -> None:
    """Every input of ``traj`` over time as the control gives it (steps drawn exactly at the breakpoints)."""
    t_end = float(traj.t[-1])
    inner = [b for b in traj.control.breakpoints() if 0.0 < b < t_end]
    tt = np.unique(np.concatenate([traj.t, inner]))
    for k, name in enumerate(traj.model.input_names):
        control = traj.control[name]
        values = np.array([control(float(x)) for x in tt])
        ax.step(tt, values, where="post", ls=LINE_STYLES[k % len(LINE_STYLES)], lw=1.5, label=name)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"{', '.join(traj.model.input_names)} [-]")
    ax.set_title("neural input" + ("s" if traj.model.n_inputs > 1 else ""), fontsize=9)
    ax.grid(alpha=GRID_ALPHA)
    if traj.model.n_inputs > 1:
        ax.legend(fontsize=7)


def describe_control(control: Control, name: str) -> str:
    """One input in words: ``n = 1 on [0, 0.2] s``, ``n = 0`` (passive), or the control's kind."""
    if isinstance(control, Burst):
        return f"{name} = {control.level:g} on [{control.t_on:g}, {control.t_off:g}] s"
    if isinstance(control, Passive):
        return f"{name} = 0"
    return f"{name}: {type(control).__name__}"


def simulation_title(traj: Trajectory, how: str = "", run: int | None = None) -> str:
    """``Simulation, complete model (thesis run 8): n = 1 on [0, 0.2] s, from rest hanging`` and the result, the
    peak tendon force and the smallest angle (``how`` says the initial state, as ``kneeocp simulate`` prints it)."""
    model = traj.model
    inputs = ", ".join(describe_control(traj.control[n], n) for n in model.input_names)
    start = how.partition(" from ")[2]
    head = f"Simulation, {cli_name(model.name)} model" + (f" (thesis run {run})" if run is not None else "")
    changes = ", ".join(f"{k}={v:g}" for k, v in traj.params.changes().items())
    setup = inputs + (f", from {start}" if start else "") + (f"; {changes}" if changes else "")
    peak, t_peak = traj.extremum("Ft", "max")
    low, t_low = traj.extremum("phi", "min")
    result = f"peak Ft = {peak:.4g} N at {t_peak:.4f} s, min φ = {low:.4f} rad at {t_low:.4f} s"
    return f"{head}: {setup}\n{result}"


def trajectory_figure(
    traj: Trajectory,
    names: Sequence[str] | None = None,
    title: str = "",
    t_max: float | None = None,
    degrees: bool = False,
) -> Figure:
    """Each state (default; plus the tendon forces that are outputs) over time up to ``t_max``, one panel each,
    and a panel of every input; angles in degrees with ``degrees``; ``title`` default :func:`simulation_title`."""
    model = traj.model
    if names is None:
        forces = [f for f in ("Ft", "Ft_h") if f in model.output_names and f not in traj.states]
        names = [*model.state_names, *forces]
    curves = [(model.name, traj)]
    panels = [Panel(label(name, degrees, model.unit(name)), curves, name, t_max, degrees) for name in names]
    return panels_figure(panels, title or simulation_title(traj), inputs=traj)


def plot_trajectory(
    traj: Trajectory,
    path: str | os.PathLike[str],
    names: Sequence[str] | None = None,
    title: str = "",
    t_max: float | None = None,
    degrees: bool = False,
) -> Path:
    """:func:`trajectory_figure` written at ``path`` (its extension names the format)."""
    return save_figure(trajectory_figure(traj, names, title, t_max, degrees), path, dpi=PANEL_DPI)
