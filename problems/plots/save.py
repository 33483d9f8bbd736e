"""The one figure saver: render a matplotlib ``Figure`` into memory in the format the file's extension names, then
write the file atomically."""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING

from ocp.atomic import write_atomic

from .style import DPI

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FIGURE_FORMATS: tuple[str, ...] = ("png", "pdf", "svg")
"""The figure formats a plot path may end in (``.png``, ``.pdf``, ``.svg``, any case); others are refused, never
written as PNG bytes under another name (issue 17)."""


def figure_format(path: str | os.PathLike[str]) -> str:
    """The format a figure path names by its extension (``fig.PDF`` -> ``pdf``); ``ValueError`` for any other."""
    suffix = Path(path).suffix.lower().removeprefix(".")
    if suffix not in FIGURE_FORMATS:
        known = ", ".join(f".{f}" for f in FIGURE_FORMATS)
        got = f"extension .{suffix}" if suffix else "no extension"
        raise ValueError(f"a figure file must end in {known}; got {got}")
    return suffix


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = DPI) -> Path:
    """Write ``fig`` at ``path`` in the format of its extension (PNG for ``.png``; never a half-written file)."""
    fmt = figure_format(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight")
    return write_atomic(path, lambda h: h.write(buf.getvalue()))
