"""Figures of optimal solutions and their replays: one solution in detail, several overlaid (nothing here solves)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ocp.replay import ReplayReport
from ocp.solution import Solution

from .save import save_figure
from .style import GRID_ALPHA


def draw_inputs(ax: Axes, solution: Solution, t: np.ndarray, what: str, lw: float) -> None:
    """Every input as the steps the transcription assumed, and the activations over ``t``, on one [0, 1] axis."""
    for name, values in solution.inputs.items():
        ax.step(solution.t, np.append(values, values[-1]), where="post", lw=lw, label=f"{name} ({what})")
    for name in ("a", "a_h"):
        if name in solution.model.state_names:
            ax.plot(t, solution.output(name, t), lw=1.5, label=f"{name} (activation)")
    ax.set_ylabel("n, a [-]")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=8)
    ax.grid(alpha=GRID_ALPHA)


def plot_solution(solution: Solution, report: ReplayReport | None, path: str | Path) -> Path:
    """φ, φ̇, n and a, Ft and the replay error over time; the replay (exact model) drawn over the optimum."""
    t = solution.dense_times()
    fig = Figure(figsize=(8, 11))
    axes = fig.subplots(5, 1, sharex=True)
    title = (
        f"{solution.problem.name} · {solution.model.label} · {solution.options.scheme.name} N={solution.n_intervals}\n"
        f"T = {solution.t_final:.5f} s, objective {solution.objective:.6g}, {solution.status}, "
        f"{solution.iterations} iterations, {solution.wall_time_s:.2f} s"
    )
    fig.suptitle(title, fontsize=10)
    rep = report.trajectory if report is not None else None
    for ax, name, label in (
        (axes[0], "phi", "φ [rad]"),
        (axes[1], "phi_dot", "φ̇ [rad/s]"),
        (axes[3], "Ft", "Ft [N]"),
    ):
        ax.plot(t, solution.output(name, t), lw=2, label="optimum (smoothed model)")
        if rep is not None:
            ax.plot(rep.t, rep[name], "--", lw=1.2, label="replay (exact model)")
        ax.set_ylabel(label)
        ax.grid(alpha=GRID_ALPHA)
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[0].legend(fontsize=8)
    if "Ft_h" in solution.model.quantity_names:  # the antagonist's tendon force beside the quadriceps'
        axes[3].plot(t, solution.output("Ft_h", t), ":", lw=2, label="Ft_h, hamstrings (optimum)")
        axes[3].set_ylabel("Ft, Ft_h [N]")
        axes[3].legend(fontsize=8)
    draw_inputs(axes[2], solution, t, "neural input", lw=2)
    ax = axes[4]
    if report is not None:
        ax.semilogy(report.t, np.abs(report.replay_states[0] - report.optimum_states[0]) + 1e-16, lw=1.2)
        ax.set_ylabel("|φ replay − φ opt| [rad]")
    # the mesh: one tick per interval boundary along the bottom edge (adapted meshes crowd where the dynamics are fast)
    ax.plot(solution.t, np.zeros_like(solution.t), "|", color="0.4", ms=8, transform=ax.get_xaxis_transform())
    ax.set_xlabel(f"t [s]   (ticks: the {solution.n_intervals} mesh intervals)")
    ax.grid(alpha=GRID_ALPHA)
    return save_figure(fig, path)


def plot_comparison(solutions: Sequence[tuple[str, Solution]], path: str | Path) -> Path:
    """Several optimal trajectories overlaid: φ, n (and the antagonist's n_h, dashed), Ft over time and the phase
    portrait φ̇ vs φ."""
    fig = Figure(figsize=(11, 8))
    axes = fig.subplots(2, 2)
    for label, sol in solutions:
        t = sol.dense_times()
        axes[0, 0].plot(t, sol.output("phi", t), label=label)
        n = sol.inputs["n"]
        (line,) = axes[0, 1].step(sol.t, np.append(n, n[-1]), where="post", label=label)
        if "n_h" in sol.inputs:  # the antagonist's input, dashed in the model's colour
            n_h = sol.inputs["n_h"]
            axes[0, 1].step(sol.t, np.append(n_h, n_h[-1]), "--", where="post", color=line.get_color())
        axes[1, 0].plot(t, sol.output("Ft", t), label=label)
        axes[1, 1].plot(sol.output("phi", t), sol.output("phi_dot", t), label=label)
    two_inputs = any("n_h" in sol.inputs for _, sol in solutions)
    input_label = "n (solid), n_h (dashed) [-]" if two_inputs else "n [-]"
    for ax, (xl, yl) in zip(
        axes.ravel(),
        (("t [s]", "φ [rad]"), ("t [s]", input_label), ("t [s]", "Ft [N]"), ("φ [rad]", "φ̇ [rad/s]")),
        strict=True,
    ):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=GRID_ALPHA)
    axes[0, 0].legend(fontsize=8)
    return save_figure(fig, path)


def plot_states_and_inputs(solution: Solution, report: ReplayReport | None, path: str | Path) -> Path:
    """Any model's solution: one panel per state (the optimum, and its replay on the exact model drawn over it)
    and one panel of every input, with units from the model."""
    model = solution.model
    t = solution.dense_times()
    fig = Figure(figsize=(8, 2.2 * (model.n_states + 1) + 0.8))
    axes = fig.subplots(model.n_states + 1, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(
        f"{solution.problem.name} · {model.label} · {solution.options.scheme.name} N={solution.n_intervals}: "
        f"T = {solution.t_final:.5g} s, objective {solution.objective:.6g} ({solution.status})",
        fontsize=10,
    )
    rep = report.trajectory if report is not None else None
    for ax, name in zip(axes[:-1], model.state_names, strict=True):
        ax.plot(t, solution.output(name, t), lw=2, label="optimum")
        if rep is not None:
            ax.plot(rep.t, rep[name], "--", lw=1.2, label="replay (exact model)")
        ax.set_ylabel(f"{name} [{model.unit(name)}]")
        ax.grid(alpha=GRID_ALPHA)
    axes[0].legend(fontsize=8)
    ax = axes[-1]
    for style, (name, values) in zip(("-", "--", ":", "-."), solution.inputs.items(), strict=False):
        ax.step(solution.t, np.append(values, values[-1]), style, where="post", lw=2, label=name)
    units = sorted({model.unit(n) for n in model.input_names})
    ax.set_ylabel(f"inputs [{', '.join(units)}]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)
    ax.grid(alpha=GRID_ALPHA)
    return save_figure(fig, path)
