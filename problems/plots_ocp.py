"""Plots of optimal solutions and their replays (functions over results; nothing here solves)."""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ocp.atomic import write_atomic  # noqa: E402
from ocp.replay import ReplayReport  # noqa: E402
from ocp.solution import Solution  # noqa: E402


def save_figure(fig: plt.Figure, path: str | Path) -> Path:
    """Render to memory, then write atomically (never a half-written PNG)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return write_atomic(path, lambda h: h.write(buf.getvalue()))


def plot_solution(solution: Solution, report: ReplayReport | None, path: str | Path) -> Path:
    """φ, φ̇, n and a, Ft and the replay error over time; the replay (exact model) drawn over the optimum."""
    t = solution.dense_times()
    fig, axes = plt.subplots(5, 1, figsize=(8, 11), sharex=True)
    title = (
        f"{solution.problem.name} · {solution.model.label} · {solution.options.scheme} N={solution.n_intervals}\n"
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
        ax.grid(alpha=0.3)
    axes[0].axhline(0.0, color="k", lw=0.8)
    axes[0].legend(fontsize=8)
    ax = axes[2]
    ax.step(solution.t, np.append(solution.n, solution.n[-1]), where="post", lw=2, label="n (neural input)")
    if "a" in solution.model.state_names:
        ax.plot(t, solution.output("a", t), lw=1.5, label="a (activation)")
    ax.set_ylabel("n, a [-]")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = axes[4]
    if report is not None:
        ax.semilogy(report.t, np.abs(report.replay_states[0] - report.optimum_states[0]) + 1e-16, lw=1.2)
        ax.set_ylabel("|φ replay − φ opt| [rad]")
    # the mesh: one tick per interval boundary along the bottom edge (adapted meshes crowd where the dynamics are fast)
    ax.plot(solution.t, np.zeros_like(solution.t), "|", color="0.4", ms=8, transform=ax.get_xaxis_transform())
    ax.set_xlabel(f"t [s]   (ticks: the {solution.n_intervals} mesh intervals)")
    ax.grid(alpha=0.3)
    return save_figure(fig, path)


def plot_comparison(solutions: Sequence[tuple[str, Solution]], path: str | Path) -> Path:
    """Several optimal trajectories overlaid: φ, n, Ft over time and the phase portrait φ̇ vs φ."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    for label, sol in solutions:
        t = sol.dense_times()
        axes[0, 0].plot(t, sol.output("phi", t), label=label)
        axes[0, 1].step(sol.t, np.append(sol.n, sol.n[-1]), where="post", label=label)
        axes[1, 0].plot(t, sol.output("Ft", t), label=label)
        axes[1, 1].plot(sol.output("phi", t), sol.output("phi_dot", t), label=label)
    for ax, (xl, yl) in zip(
        axes.ravel(),
        (("t [s]", "φ [rad]"), ("t [s]", "n [-]"), ("t [s]", "Ft [N]"), ("φ [rad]", "φ̇ [rad/s]")),
        strict=True,
    ):
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    return save_figure(fig, path)


def plot_sweep(rows: Sequence[dict], names: Sequence[str], path: str | Path, problem: str) -> Path:
    """The objective against each varied parameter (other parameters at their first value); failures as x."""
    fig, axes = plt.subplots(1, len(names), figsize=(5.5 * len(names), 4), squeeze=False)
    label = "T [s]" if problem == "min-time" else "objective"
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
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if not finite.all():
            ax.set_title(f"{name} = inf (off): {ys[~finite][0]:.6g}" if np.isfinite(ys[~finite]).any() else name)
    return save_figure(fig, path)
