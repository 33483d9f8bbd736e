"""The one matplotlib style of every figure: line styles, axis labels with units, grid, resolution."""

from __future__ import annotations

from dynamics import UNITS

LINE_STYLES = ("-", "--", ":", "-.")
"""Line styles of overlaid curves, in order."""

SYMBOLS = {"phi": "φ", "phi_dot": "φ̇", "lm_dot": "l̇m", "phi_ddot": "φ̈"}
"""Greek and dotted symbols of state and output names on axes."""

GRID_ALPHA = 0.3
"""Opacity of every axes' grid."""

DPI = 120
"""Resolution [dots per inch] of the solution and study figures."""

PANEL_DPI = 110
"""Resolution of the simulation panel figures (``simulate --plot``, ``reproduce``), kept so they stay as they were."""


def label(name: str) -> str:
    """Axis label with unit, e.g. ``"φ̇ [rad/s]"``."""
    unit = UNITS.get(name, "-")
    return f"{SYMBOLS.get(name, name)} [{unit}]"
