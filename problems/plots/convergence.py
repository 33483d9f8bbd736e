"""The figure of a mesh convergence study: per scheme, the objective's error and the replay's miss of φ(T)
against the number of mesh intervals N, log-log."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter

from ocp import scheme_from_name

from ..studies.convergence import objective_errors
from .save import save_figure
from .style import GRID_ALPHA, LINE_STYLES, MARKERS, cli_name, problem_title
from .sweeps import FAILED_STYLE

if TYPE_CHECKING:
    from ..studies.spec import StudySpec

OBJECTIVE_UNITS = {"min-time": "s", "max-force-peak": "N", "max-force-extension": "N", "max-force-impulse": "N·s"}
"""The objective's unit by problem (min-time: T; max-force: the tendon force; impulse: ∫Ft dt)."""


def _scheme_label(scheme: str, degree: int) -> str:
    """``LGR-3``, ``Hermite-Simpson``: the scheme as the solve's output names it."""
    return str(scheme_from_name(scheme, degree))


def _failed(ax: Axes, nodes: list[int], label: str | None) -> None:
    """Meshes whose solve failed: crosses on the bottom edge of ``ax`` (a failure has no value)."""
    if nodes:
        ax.plot(nodes, np.zeros(len(nodes)), transform=ax.get_xaxis_transform(), label=label, **FAILED_STYLE)


def convergence_title(result: dict[str, Any], problem: str, degree: int) -> str:
    """``Minimum time, minimal model, N = 25–200: mesh convergence; T = 0.25609 s at N = 200 LGR-3``."""
    rows = [r for r in result["rows"] if r["success"]]
    nodes = [r["nodes"] for r in result["rows"]]
    head = f"{problem_title(problem)}, {cli_name(result['model'])} model, N = {min(nodes)}–{max(nodes)}"
    if not rows:
        return f"{head}: mesh convergence, no mesh converged"
    best = max(rows, key=lambda r: (r["nodes"], r["scheme"] == "lgr"))
    unit = OBJECTIVE_UNITS.get(problem, "")
    what = "T =" if problem == "min-time" else "objective"
    return (
        f"{head}: mesh convergence\n{what} {best['objective']:.6g} {unit} at N = {best['nodes']} "
        f"{_scheme_label(best['scheme'], degree)}"
    )


def convergence_figure(result: dict[str, Any], spec: StudySpec | None = None) -> Figure:
    """Left: ``|objective(N) − objective(N_finest)|`` per scheme (:func:`~problems.studies.convergence.
    objective_errors`), with its observed orders in the legend; right: the replay's ``|φ_replay(T) − φ_opt(T)|``
    with the replay tolerance; failed meshes as crosses on the axis. ``spec`` names the problem and LGR degree."""
    degree = spec.degree if spec is not None else 3
    problem = spec.build(result["model"], spec.params()).name if spec is not None else "min-time"
    unit = OBJECTIVE_UNITS.get(problem, "-")
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    ax_obj, ax_rep = fig.subplots(1, 2)
    failed_labelled = False
    for k, (scheme, summary) in enumerate(result["schemes"].items()):
        rows = sorted((r for r in result["rows"] if r["scheme"] == scheme), key=lambda r: r["nodes"])
        ok = [r for r in rows if r["success"]]
        style = {"ls": LINE_STYLES[k % len(LINE_STYLES)], "marker": MARKERS[k % len(MARKERS)], "color": f"C{k}"}
        orders = [o for o in summary["observed_orders"] if o is not None]
        order_text = f" (observed order {', '.join(f'{o:.2g}' for o in orders)})" if orders else ""
        name = _scheme_label(scheme, degree)
        errs = np.array(objective_errors(ok), dtype=float)
        nodes = np.array([r["nodes"] for r in ok[:-1]], dtype=float)
        positive = errs > 0
        ax_obj.loglog(nodes[positive], errs[positive], label=f"{name}{order_text}", **style)
        miss = np.array([abs(r["replay_final_angle_error"]) for r in ok], dtype=float)
        shown = miss > 0
        ax_rep.loglog(np.array([r["nodes"] for r in ok], dtype=float)[shown], miss[shown], label=name, **style)
        bad = [r["nodes"] for r in rows if not r["success"]]
        for ax in (ax_obj, ax_rep):
            _failed(ax, bad, None if failed_labelled or not bad else "failed")
        failed_labelled = failed_labelled or bool(bad)
    tol = result["replay_tolerance"]
    ax_rep.axhline(tol, color="k", ls=":", lw=1.0, label=f"replay tolerance {tol:g} rad")
    ax_obj.set_ylabel(f"|objective − objective at the finest N| [{unit}]")
    ax_obj.set_title("objective error against each scheme's finest converged mesh", fontsize=9)
    ax_rep.set_ylabel("|φ replay(T) − φ optimum(T)| [rad]")
    ax_rep.set_title("exact-model replay's miss of the final angle", fontsize=9)
    meshes = sorted({r["nodes"] for r in result["rows"]})
    for ax in (ax_obj, ax_rep):
        ax.set_xscale("log")
        ax.set_xticks(meshes, [str(n) for n in meshes])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("N, mesh intervals [-]")
        ax.grid(alpha=GRID_ALPHA, which="both")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle(convergence_title(result, problem, degree), fontsize=10)
    return fig


def plot_convergence(result: dict[str, Any], path: str | Path, spec: StudySpec | None = None) -> Path:
    """:func:`convergence_figure` written at ``path`` (its extension names the format)."""
    return save_figure(convergence_figure(result, spec), path)
