"""The one figure saver: render a matplotlib ``Figure`` as PNG into memory, then write the file atomically."""

from __future__ import annotations

import io
import os
from pathlib import Path

from matplotlib.figure import Figure

from ocp.atomic import write_atomic

from .style import DPI


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = DPI) -> Path:
    """Write ``fig`` as a PNG at ``path`` (never a half-written file) and return the path."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return write_atomic(path, lambda h: h.write(buf.getvalue()))
