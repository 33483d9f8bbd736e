"""The one matplotlib style of every figure: line styles, axis labels with units, angles in radians or degrees,
titles that name the problem, model, mesh and result, grid, resolution."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dynamics import UNITS

if TYPE_CHECKING:
    from ocp.solution import Solution

LINE_STYLES = ("-", "--", ":", "-.")
"""Line styles of overlaid curves, in order."""

MARKERS = ("o", "s", "^", "v", "D", "P", "X", "*")
"""Markers of overlaid curves, in order (drawn sparsely, so curves that coincide stay told apart)."""

SYMBOLS = {"phi": "φ", "phi_dot": "φ̇", "lm_dot": "l̇m", "phi_ddot": "φ̈"}
"""Greek and dotted symbols of state and output names on axes."""

GRID_ALPHA = 0.3
"""Opacity of every axes' grid."""

DPI = 120
"""Resolution [dots per inch] of the solution and study figures."""

PANEL_DPI = 110
"""Resolution of the simulation panel figures (``simulate --plot``, ``reproduce``), kept so they stay as they were."""

DEGREE_UNITS = {"rad": "deg", "rad/s": "deg/s", "rad/s^2": "deg/s^2"}
"""The unit an angular unit is drawn in with ``--degrees``; every value is multiplied by 180/π."""

DEGREES_HELP = "draw the --plot figure's angles in degrees (default: radians)"
"""The help of the commands' ``--degrees``/``--plot-degrees`` (the one wording for solve, replay, simulate, track)."""

SWITCH_LEVEL = 0.5
"""An input switches where it crosses this level (inputs lie in [0, 1]): the switch times marked on the figures."""


@dataclass(frozen=True)
class CurveStyle:
    """How one model's curves are drawn wherever models are overlaid: colour, line style, width and marker."""

    color: str
    linestyle: str
    linewidth: float
    marker: str

    def kwargs(self, k: int = 0, spacing: float = 0.1) -> dict[str, Any]:
        """``Axes.plot`` keyword arguments with a marker every ``spacing`` of the axes' diagonal along the line,
        the ``k``-th curve's markers shifted along it so markers of coinciding curves do not hide each other."""
        return {
            "color": self.color,
            "linestyle": self.linestyle,
            "linewidth": self.linewidth,
            "marker": self.marker,
            "markevery": ((0.025 * k) % spacing, spacing),
            "markersize": 5,
            "markerfacecolor": "none",
        }


MODEL_STYLES: dict[str, CurveStyle] = {
    "complete": CurveStyle("C0", "-", 2.6, "o"),
    "simplified_complete": CurveStyle("C1", "--", 1.6, "s"),
    "reduced": CurveStyle("C2", ":", 1.8, "^"),
    "minimal": CurveStyle("C3", "-.", 1.4, "v"),
}
"""Each knee model's style (by base name: the ``+hamstrings`` variants share it): the complete model wide and solid
under the simplified complete one dashed, so two models that nearly coincide both stay visible."""


def curve_style(model_name: str, k: int) -> CurveStyle:
    """The style of the ``k``-th overlaid curve of model ``model_name``: its own, or the ``k``-th of a cycle."""
    base = model_name.partition("+")[0]
    if base in MODEL_STYLES:
        return MODEL_STYLES[base]
    return CurveStyle(f"C{(k + 4) % 10}", LINE_STYLES[k % len(LINE_STYLES)], 1.5, MARKERS[k % len(MARKERS)])


def cli_name(name: str) -> str:
    """A model's name in the command line's spelling: ``simplified_complete`` -> ``simplified-complete``."""
    return name.replace("_", "-")


def angle_factor(unit: str, degrees: bool) -> float:
    """The factor a quantity in ``unit`` is drawn with: 180/π for an angular unit with ``degrees``, else 1."""
    return 180.0 / math.pi if degrees and unit in DEGREE_UNITS else 1.0


def shown_unit(unit: str, degrees: bool) -> str:
    """The unit drawn on the axis: ``deg/s`` for ``rad/s`` with ``degrees``, the unit itself otherwise."""
    return DEGREE_UNITS.get(unit, unit) if degrees else unit


def label(name: str, degrees: bool = False, unit: str | None = None) -> str:
    """Axis label with unit, e.g. ``"φ̇ [rad/s]"`` (``"φ̇ [deg/s]"`` with ``degrees``)."""
    u = UNITS.get(name, "-") if unit is None else unit
    return f"{SYMBOLS.get(name, name)} [{shown_unit(u, degrees)}]"


def shown(name: str, values: np.ndarray, degrees: bool = False, unit: str | None = None) -> np.ndarray:
    """``values`` of quantity ``name`` in the unit :func:`label` names (degrees = radians · 180/π)."""
    u = UNITS.get(name, "-") if unit is None else unit
    return np.asarray(values, dtype=float) * angle_factor(u, degrees)


PROBLEM_TITLES = {
    "min-time": "Minimum time",
    "max-force-peak": "Maximum force (peak)",
    "max-force-extension": "Maximum force (extension only)",
    "max-force-impulse": "Maximum impulse",
    "track": "Tracking",
}
"""Each problem's name in a figure title."""


def problem_title(name: str) -> str:
    """The problem in words for a title (``min-time`` -> ``Minimum time``); an unknown name as it is."""
    return PROBLEM_TITLES.get(name, name)


def mesh_text(nodes: int, scheme: str) -> str:
    """The mesh in a title: ``N = 100 LGR-3``."""
    return f"N = {nodes} {scheme}"


def result_text(solution: Solution) -> str:
    """The answer of ``solution`` in words and units: ``T = 0.2714 s`` (min-time), ``Ft(T) = 1556 N at T = 0.31 s``
    (a final value, or the earliest ``T`` an output reaches: the max-force peak's timing), ``∫Ft dt = 123.4 N·s`` (an
    integral), else the objective's value."""
    from ocp.objectives import Lagrange, MaximizeFinalOutput, MinimizeFinalTime

    objective = solution.problem.objective
    model = solution.model
    reached = [name for name in solution.problem.terminal if name in model.output_names]
    if isinstance(objective, MinimizeFinalTime) and reached:
        value = float(solution.output(reached[0], np.array([solution.t_final]))[0])
        return f"{reached[0]}(T) = {value:.4g} {model.unit(reached[0])} at T = {solution.t_final:.4f} s"
    if isinstance(objective, MinimizeFinalTime):
        return f"T = {solution.t_final:.4f} s"
    if isinstance(objective, MaximizeFinalOutput):
        value = float(solution.output(objective.name, np.array([solution.t_final]))[0])
        unit = model.unit(objective.name)
        return f"{objective.name}(T) = {value:.4g} {unit} at T = {solution.t_final:.4f} s"
    if isinstance(objective, Lagrange) and objective.reference is None and objective.power == 1:
        unit = model.unit(objective.name)
        return f"∫{objective.name} dt = {solution.objective:.4g} {unit}·s over T = {solution.t_final:.4g} s"
    return f"objective {solution.objective:.6g}, T = {solution.t_final:.4g} s"


def solution_title(solution: Solution, result: str | None = None) -> str:
    """``Minimum time, complete model, N = 100 LGR-3: T = 0.2714 s`` (``result`` replaces :func:`result_text`)."""
    return (
        f"{problem_title(solution.problem.name)}, {cli_name(solution.model.name)} model, "
        f"{mesh_text(solution.n_intervals, str(solution.options.scheme))}: "
        f"{result_text(solution) if result is None else result}"
    )


def solve_record(solution: Solution) -> str:
    """IPOPT's verdict in a subtitle: ``Solve_Succeeded, 45 iterations, 0.52 s``."""
    return f"{solution.status}, {solution.iterations} iterations, {solution.wall_time_s:.2f} s"


def switch_times(t: np.ndarray, values: np.ndarray, level: float = SWITCH_LEVEL) -> list[float]:
    """The mesh nodes where a piecewise-constant input (``values[k]`` on ``[t[k], t[k+1])``) crosses ``level``:
    where one interval's value is below it and the next one's at or above, or the other way round."""
    v = np.asarray(values, dtype=float)
    above = v >= level
    return [float(t[k]) for k in range(1, len(v)) if above[k] != above[k - 1]]


def error_floor(errors: np.ndarray, span: float = 1e-5, lowest: float = 1e-12) -> float:
    """The lower limit of a log axis of errors: a decade under the smallest *meaningful* error, the errors within
    ``span`` of the largest (the zero error at ``t = 0`` is not meaningful), and never under ``lowest``."""
    e = np.abs(np.asarray(errors, dtype=float))
    e = e[np.isfinite(e)]
    top = float(e.max()) if e.size else 0.0
    if top <= 0.0:
        return lowest
    meaningful = e[e >= top * span]
    return max(lowest, 10.0 ** (math.floor(math.log10(float(meaningful.min()))) - 1))


def spans_decades(values: Sequence[float], decades: float = 1.0) -> bool:
    """Whether positive ``values`` span more than ``decades`` decades (then a log axis shows them evenly)."""
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    if v.size < 2 or (v <= 0).any():
        return False
    return bool(math.log10(v.max() / v.min()) > decades)
