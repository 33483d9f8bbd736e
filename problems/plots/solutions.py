"""Figures of optimal solutions and their replays: one solution in detail, several overlaid (nothing here solves)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from dynamics import Trajectory
from ocp.replay import CERTIFY_TOLERANCE, ReplayReport
from ocp.solution import Solution

from .save import save_figure
from .style import (
    GRID_ALPHA,
    SWITCH_LEVEL,
    cli_name,
    curve_style,
    error_floor,
    label,
    mesh_text,
    problem_title,
    result_text,
    shown,
    solution_title,
    solve_record,
    switch_times,
)

MAX_SWITCH_LABELS = 6
"""At most this many switch times are written beside their lines (a chattering input would cover the panel)."""


def draw_inputs(
    ax: Axes, solution: Solution, t: np.ndarray, what: str, lw: float, report: ReplayReport | None = None
) -> None:
    """Every input as the steps the transcription assumed, the activations over ``t`` and, with a ``report``,
    the activations of the exact-model replay (dashed), on one [0, 1] axis."""
    for name, values in solution.inputs.items():
        ax.step(solution.t, np.append(values, values[-1]), where="post", lw=lw, label=f"{name} ({what})")
    rep = report.trajectory if report is not None else None
    for name in ("a", "a_h"):
        if name in solution.model.state_names:
            (line,) = ax.plot(t, solution.output(name, t), lw=1.5, label=f"{name} (activation, optimum)")
            if rep is not None:
                ax.plot(rep.t, rep[name], "--", lw=1.2, color="k", alpha=0.7, label=f"{name} (replay, exact model)")
    ax.set_ylabel("n, a [-]")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=GRID_ALPHA)


def solution_switches(solution: Solution) -> list[tuple[str, float]]:
    """Every input's switch times (crossings of :data:`~.style.SWITCH_LEVEL`) as ``(input, t)``, in time order."""
    found = [(name, t) for name, v in solution.inputs.items() for t in switch_times(solution.t, v)]
    return sorted(found, key=lambda item: item[1])


def mark_switches(axes: Sequence[Axes], switches: Sequence[tuple[str, float]], labelled: Axes) -> None:
    """A vertical dotted line at each switch on every one of ``axes``; the time written beside it on ``labelled``."""
    for ax in axes:
        for _, ts in switches:
            ax.axvline(ts, color="0.35", ls=":", lw=1.0)
    several_inputs = len({name for name, _ in switches}) > 1
    lo, hi = labelled.get_xlim()
    for k, (name, ts) in enumerate(switches[:MAX_SWITCH_LABELS]):
        text = f"{name} {ts:.4g} s" if several_inputs else f"{ts:.4g} s"
        left = ts > lo + 0.6 * (hi - lo)  # near the right edge the label goes left of its line
        labelled.annotate(
            text,
            (ts, 0.5 - 0.12 * (k % 3)),
            xycoords=("data", "axes fraction"),
            xytext=(-4 if left else 4, 0),
            textcoords="offset points",
            ha="right" if left else "left",
            va="center",
            fontsize=8,
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.6", "alpha": 0.9},
        )


def _replay_error(ax: Axes, solution: Solution, report: ReplayReport, degrees: bool) -> None:
    """``|φ_replay − φ_opt|`` on a log axis from a decade under its smallest meaningful value, with the
    certification tolerance of ``φ(T)`` (:data:`ocp.replay.CERTIFY_TOLERANCE`) as a dotted line."""
    i = report.state_names.index("phi")
    err = shown("phi", np.abs(report.replay_states[i] - report.optimum_states[i]), degrees)
    floor = error_floor(err)
    ax.semilogy(report.t, np.where(err > 0, err, np.nan), lw=1.2, label="|φ replay − φ optimum|")
    tol = float(shown("phi", np.array([CERTIFY_TOLERANCE["phi"]]), degrees)[0])
    unit = label("phi", degrees).split("[")[1].rstrip("]")
    ax.axhline(tol, color="C3", ls="--", lw=0.9, label=f"certification tolerance of φ(T): {tol:.3g} {unit}")
    top = max(float(np.nanmax(err)) if np.isfinite(err).any() else floor, tol)
    ax.set_ylim(floor, top * 3)
    ax.set_ylabel(label("phi", degrees).replace("φ", "|Δφ|"))
    ax.legend(fontsize=8, loc="lower right")


def solution_figure(
    solution: Solution,
    report: ReplayReport | None,
    degrees: bool = False,
    exact: tuple[str, Trajectory] | None = None,
) -> Figure:
    """φ, φ̇, n and a, Ft and the replay error over time; the replay (exact model) drawn over the optimum; the
    inputs' switch times marked; angles in degrees with ``degrees``. ``exact`` (its label and trajectory) adds the
    exact model under the exact switch times, dotted, when the exact shooting certifies the answer
    (docs/decisions.md#shot-certificate)."""
    t = solution.dense_times()
    fig = Figure(figsize=(8, 11), layout="constrained")
    axes = fig.subplots(5, 1, sharex=True)
    fig.suptitle(f"{solution_title(solution)}\n{solve_record(solution)}", fontsize=10)
    rep = report.trajectory if report is not None else None
    for ax, name in ((axes[0], "phi"), (axes[1], "phi_dot"), (axes[3], "Ft")):
        ax.plot(t, shown(name, solution.output(name, t), degrees), lw=2, label="optimum (smoothed model)")
        if rep is not None:
            ax.plot(rep.t, shown(name, rep[name], degrees), "--", lw=1.2, label="replay (exact model)")
        if exact is not None:
            what, traj = exact
            ax.plot(traj.t, shown(name, traj[name], degrees), ":", lw=1.8, color="C3", label=f"{what} (exact model)")
        ax.set_ylabel(label(name, degrees))
        ax.grid(alpha=GRID_ALPHA)
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[0].legend(fontsize=8)
    if exact is not None:
        axes[3].legend(fontsize=8)
    if "Ft_h" in solution.model.quantity_names:  # the antagonist's tendon force beside the quadriceps'
        axes[3].plot(t, solution.output("Ft_h", t), ":", lw=2, label="Ft_h, hamstrings (optimum)")
        axes[3].set_ylabel("Ft, Ft_h [N]")
        axes[3].legend(fontsize=8)
    draw_inputs(axes[2], solution, t, "neural input", lw=2, report=report)
    switches = solution_switches(solution)
    mark_switches(axes, switches, axes[2])
    ax = axes[4]
    if report is not None and "phi" in report.state_names:
        _replay_error(ax, solution, report, degrees)
    else:
        ax.set_ylabel(label("phi", degrees).replace("φ", "|Δφ|") + " (no replay)")
    # the mesh: one tick per interval boundary along the bottom edge (adapted meshes crowd where the dynamics are fast)
    ax.plot(solution.t, np.zeros_like(solution.t), "|", color="0.4", ms=8, transform=ax.get_xaxis_transform())
    switched = f"; dotted: n crosses {SWITCH_LEVEL:g}" if switches else ""
    ax.set_xlabel(f"t [s]   (ticks: the {solution.n_intervals} mesh intervals{switched})")
    ax.grid(alpha=GRID_ALPHA)
    return fig


def plot_solution(
    solution: Solution,
    report: ReplayReport | None,
    path: str | Path,
    degrees: bool = False,
    exact: tuple[str, Trajectory] | None = None,
) -> Path:
    """:func:`solution_figure` written at ``path`` (its extension names the format)."""
    return save_figure(solution_figure(solution, report, degrees, exact), path)


def _display_label(label_: str, sol: Solution) -> str:
    """A curve's legend label in the command line's spelling when it is the model's name."""
    return cli_name(label_) if label_ in (sol.model.name, sol.model.base_name) else label_


def comparison_title(solutions: Sequence[tuple[str, Solution]]) -> str:
    """``Minimum time on 4 models, N = 100 LGR-3`` (the mesh of the first solution when they differ)."""
    first = solutions[0][1]
    names = {sol.problem.name for _, sol in solutions}
    problem = problem_title(first.problem.name) if len(names) == 1 else ", ".join(sorted(names))
    meshes = {(sol.n_intervals, str(sol.options.scheme)) for _, sol in solutions}
    mesh = mesh_text(*meshes.pop()) if len(meshes) == 1 else "meshes differ"
    count = f"{len(solutions)} models" if len(solutions) > 1 else f"the {cli_name(first.model.name)} model"
    return f"{problem} on {count}, {mesh}"


def comparison_figure(
    solutions: Sequence[tuple[str, Solution]], degrees: bool = False, title: str | None = None
) -> Figure:
    """Several optimal trajectories overlaid, each model in its own style (:data:`~.style.MODEL_STYLES`): φ, n (and
    the antagonist's n_h, thin), Ft over time and the phase portrait φ̇ vs φ; one legend with each model's result."""
    fig = Figure(figsize=(11, 8.5), layout="constrained")
    axes = fig.subplots(2, 2)
    handles, labels = [], []
    for k, (name, sol) in enumerate(solutions):
        t = sol.dense_times()
        style = curve_style(sol.model.name, k).kwargs(k)
        node_style = style
        (line,) = axes[0, 0].plot(t, shown("phi", sol.output("phi", t), degrees), **style)
        n = sol.inputs["n"]
        axes[0, 1].step(sol.t, np.append(n, n[-1]), where="post", **node_style)
        if "n_h" in sol.inputs:  # the antagonist's input, thin in the model's colour and style
            n_h = sol.inputs["n_h"]
            thin = {**node_style, "linewidth": 0.8, "alpha": 0.6}
            axes[0, 1].step(sol.t, np.append(n_h, n_h[-1]), where="post", **thin)
        axes[1, 0].plot(t, sol.output("Ft", t), **style)
        phi, phi_dot = (shown(q, sol.output(q, t), degrees) for q in ("phi", "phi_dot"))
        axes[1, 1].plot(phi, phi_dot, **style)
        handles.append(line)
        labels.append(f"{_display_label(name, sol)}: {result_text(sol)}")
    two_inputs = any("n_h" in sol.inputs for _, sol in solutions)
    input_label = "n (thick), n_h (thin) [-]" if two_inputs else "n [-]"
    for ax, (xl, yl) in zip(
        axes.ravel(),
        (
            ("t [s]", label("phi", degrees)),
            ("t [s]", input_label),
            ("t [s]", label("Ft")),
            (label("phi", degrees), label("phi_dot", degrees)),
        ),
        strict=True,
    ):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=GRID_ALPHA)
    fig.suptitle(comparison_title(solutions) if title is None else title, fontsize=11)
    fig.legend(handles, labels, loc="outside lower center", ncols=min(4, len(labels)), fontsize=9)
    return fig


def plot_comparison(
    solutions: Sequence[tuple[str, Solution]], path: str | Path, degrees: bool = False, title: str | None = None
) -> Path:
    """:func:`comparison_figure` written at ``path`` (its extension names the format)."""
    return save_figure(comparison_figure(solutions, degrees, title), path)


def states_and_inputs_figure(solution: Solution, report: ReplayReport | None) -> Figure:
    """Any model's solution: one panel per state (the optimum, and its replay on the exact model drawn over it)
    and one panel of every input, with units from the model."""
    model = solution.model
    t = solution.dense_times()
    fig = Figure(figsize=(8, 2.2 * (model.n_states + 1) + 0.8), layout="constrained")
    axes = fig.subplots(model.n_states + 1, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(f"{solution_title(solution)}\n{solve_record(solution)}", fontsize=10)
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
    return fig


def plot_states_and_inputs(solution: Solution, report: ReplayReport | None, path: str | Path) -> Path:
    """:func:`states_and_inputs_figure` written at ``path`` (its extension names the format)."""
    return save_figure(states_and_inputs_figure(solution, report), path)
