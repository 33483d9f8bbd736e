"""The thesis tables' quantities measured on a simulated run, each compared with the table against the spec's bar."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from dynamics import Trajectory

from .runs import ThesisRun

EXTENSION_TOLERANCE = 0.002
"""Bar on the extension ``φmin`` [rad] (spec: 2 mrad)."""

RELATIVE_TOLERANCE = 0.01
"""Bar on Max V and Max Ft [-] (spec: 1 %)."""


def measure(traj: Trajectory) -> dict[str, float]:
    """The tables' quantities from a trajectory, extrema from dense output.

    ``max_speed`` is ``max |φ̇|`` (spec: reached while the leg extends in the active runs, falls in the passive),
    ``extension`` the smallest ``φ``.
    """
    s = traj.summary()
    return {
        "max_speed": s["peak_angular_speed"],
        "t_max_speed": s["t_peak_angular_speed"],
        "max_Ft": s["peak_tendon_force"],
        "t_max_Ft": s["t_peak_tendon_force"],
        "extension": s["min_angle"],
        "t_extension": s["t_min_angle"],
        "final_angle": s["final_angle"],
    }


@dataclass(frozen=True)
class Row:
    """One quantity of a run: thesis value, ours, and the difference that the bar applies to.

    ``kind`` is ``"rel"`` (``ours/thesis − 1``: Max V, Max Ft) or ``"abs"`` (``ours − thesis``: the extension in
    rad, times in s). ``tolerance`` is the spec's bar, or ``None`` for the times, which are not a target (flat
    maxima sampled by ``ode45`` may be up to about 10 ms off).
    """

    quantity: str
    thesis: float
    ours: float
    diff: float
    kind: Literal["rel", "abs"]
    tolerance: float | None

    @property
    def passes(self) -> bool | None:
        return None if self.tolerance is None else abs(self.diff) <= self.tolerance


_TOLERANCE: dict[str, tuple[Literal["rel", "abs"], float | None]] = {
    "max_speed": ("rel", RELATIVE_TOLERANCE),
    "max_Ft": ("rel", RELATIVE_TOLERANCE),
    "extension": ("abs", EXTENSION_TOLERANCE),
    "t_max_speed": ("abs", None),
    "t_max_Ft": ("abs", None),
    "t_extension": ("abs", None),
}


def compare(run: ThesisRun, trajectory: Trajectory) -> list[Row]:
    """Rows ``(quantity, thesis, ours, diff)`` in the table's column order; empty for runs without values."""
    ours = measure(trajectory)
    rows = []
    for quantity, thesis in run.values.items():
        kind, tol = _TOLERANCE[quantity]
        value = ours[quantity]
        diff = value / thesis - 1.0 if kind == "rel" else value - thesis
        rows.append(Row(quantity, float(thesis), value, diff, kind, tol if run.target else None))
    return rows
