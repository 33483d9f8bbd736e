"""The figure of a parameter sweep: the objective against each varied parameter, failed points drawn as failures."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from dynamics import KneeParameters

from .save import save_figure
from .style import GRID_ALPHA, cli_name, mesh_text, problem_title, spans_decades

if TYPE_CHECKING:
    from ..studies.spec import StudySpec

OBJECTIVE_LABELS = {
    "min-time": "T [s]",
    "max-force-peak": "Ft(t_f) − 1 N/s·t_f [N]",
    "max-force-extension": "Ft(t_f) − 1 N/s·t_f [N]",
    "max-force-impulse": "∫Ft dt [N·s]",
}
"""The objective's axis label with its unit, by problem (the max-force tie-break is
:data:`problems.max_force.TIE_WEIGHT`)."""

FAILED_STYLE = {"marker": "X", "color": "C3", "ms": 9, "ls": "none", "clip_on": False, "zorder": 5}
"""How a failed point is drawn: a red cross on the bottom edge of the axes, at its parameter value."""


def parameter_label(name: str) -> str:
    """A swept parameter's axis label with its unit from :class:`~dynamics.KneeParameters`' field metadata (the
    unit ``kneeocp params`` prints): ``Mm [kg]``."""
    try:
        unit = KneeParameters.unit(name)
    except KeyError:
        return name
    return f"{name} [{unit}]"


def _unit(name: str) -> str:
    """A parameter's unit after its value in a panel title; empty when dimensionless or unknown."""
    unit = KneeParameters.unit(name) if name in KneeParameters.names() else "-"
    return "" if unit == "-" else unit


def sweep_title(spec: StudySpec, model: str, rows: Sequence[dict[str, Any]], names: Sequence[str]) -> str:
    """``Minimum time, minimal model, N = 100 LGR-3: sweep of Mm, 11/12 points converged``."""
    problem = spec.build(model, spec.params()).name
    converged = sum(bool(r.get("success")) for r in rows)
    return (
        f"{problem_title(problem)}, {cli_name(model)} model, {mesh_text(spec.nodes, str(spec.options().scheme))}: "
        f"sweep of {', '.join(names)}, {converged}/{len(rows)} points converged"
    )


def _draw_parameter(ax: Axes, rows: Sequence[dict[str, Any]], name: str, others: Sequence[str], y_label: str) -> None:
    """One panel: the converged points joined, the failed ones as crosses on the bottom edge, labelled."""
    first = {n: rows[0][n] for n in others}
    sel = [r for r in rows if all(r[n] == v for n, v in first.items())]
    xs = np.array([r[name] for r in sel], dtype=float)
    finite = np.isfinite(xs)
    ok = np.array([bool(r.get("success")) for r in sel])
    ys = np.array([r["objective"] if r.get("success") else np.nan for r in sel], dtype=float)
    good = finite & ok
    ax.plot(xs[good], ys[good], "o-", label="converged")
    bad = xs[finite & ~ok]
    if bad.size:  # on the axes' bottom edge (x in data, y in axes units): a failure has no value to draw
        ax.plot(bad, np.zeros(bad.size), transform=ax.get_xaxis_transform(), label="failed", **FAILED_STYLE)
    if spans_decades(xs[finite]):
        ax.set_xscale("log")
    ax.set_xlabel(parameter_label(name))
    ax.set_ylabel(y_label)
    ax.grid(alpha=GRID_ALPHA, which="both")
    notes = [f"{n} = {v:g} {_unit(n)}".rstrip() for n, v in first.items()]
    if not finite.all():
        off = ys[~finite]
        notes.append(f"{name} = inf (off): {off[0]:.6g}" if np.isfinite(off).any() else f"{name} = inf (off): failed")
    if notes:
        ax.set_title("; ".join(notes), fontsize=9)
    ax.legend(fontsize=8)


def sweep_figure(
    rows: Sequence[dict[str, Any]],
    names: Sequence[str],
    y_label: str,
    spec: StudySpec | None = None,
    model: str | None = None,
) -> Figure:
    """The objective against each varied parameter (other parameters at their first value), on a log axis when
    the values span more than a decade; failed points as labelled crosses on the axis, never as values.

    ``y_label`` is the problem's objective label (:attr:`problems.registry.ProblemEntry.objective_label`), replaced
    by one with a unit (:data:`OBJECTIVE_LABELS`) when ``spec`` names the problem; with ``spec`` and ``model`` the
    figure's title names the problem, model, mesh and how many points converged."""
    fig = Figure(figsize=(5.5 * len(names), 4.4), layout="constrained")
    axes = fig.subplots(1, len(names), squeeze=False)
    if spec is not None and model is not None:
        problem = spec.build(model, spec.params()).name
        if spec.settings.effort == 0.0:  # with an effort term the objective is no longer the bare quantity
            y_label = OBJECTIVE_LABELS.get(problem, y_label)
        fig.suptitle(sweep_title(spec, model, rows, names), fontsize=10)
    for ax, name in zip(axes[0], names, strict=True):
        _draw_parameter(ax, rows, name, [n for n in names if n != name], y_label)
    return fig


def plot_sweep(
    rows: Sequence[dict[str, Any]],
    names: Sequence[str],
    path: str | Path,
    y_label: str,
    spec: StudySpec | None = None,
    model: str | None = None,
) -> Path:
    """:func:`sweep_figure` written at ``path`` (its extension names the format)."""
    return save_figure(sweep_figure(rows, names, y_label, spec, model), path)
