"""The grid of a parameter sweep: the ``--vary`` values, their Cartesian product, point keys and the chains."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np

from dynamics import KneeParameters


def parse_vary(text: str) -> tuple[str, list[float]]:
    """``NAME=START:STOP:COUNT`` (linear) or ``NAME=v1,v2,...``; ``inf`` is allowed (e.g. ``rho``)."""
    if "=" not in text:
        raise ValueError(f"--vary takes NAME=START:STOP:COUNT or NAME=v1,v2,..., got {text!r}")
    name, spec = text.split("=", 1)
    name = name.strip()
    if name not in KneeParameters.names():
        raise ValueError(f"--vary: unknown parameter {name!r}; known: {', '.join(KneeParameters.names())}")
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1:
                raise ValueError
            values = list(np.linspace(start, stop, count))
        else:
            values = [float(v) for v in spec.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"--vary {name}: expected START:STOP:COUNT (COUNT >= 1) or v1,v2,..., got {spec!r}") from None
    if not values:
        raise ValueError(f"--vary {name}: no values")
    for v in values:
        KneeParameters().replace(**{name: v})  # validates the range, naming the field
    return name, [float(v) for v in values]


def grid(varies: list[tuple[str, list[float]]]) -> list[dict[str, float]]:
    """Every combination of the varied values, in product order (the last parameter varies fastest)."""
    names = [n for n, _ in varies]
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*[v for _, v in varies])]


def point_key(point: dict[str, float]) -> str:
    """The point as sorted JSON (``inf`` as its repr): the key of the journal ``points.jsonl``."""
    return json.dumps({k: (repr(v) if math.isinf(v) else v) for k, v in sorted(point.items())})


def chains(points: list[dict[str, float]], workers: int) -> list[list[dict[str, float]]]:
    """Cut the grid (in its product order, neighbours adjacent) into ``workers`` contiguous chains."""
    k = max(1, min(workers, len(points)))
    bounds = np.linspace(0, len(points), k + 1).round().astype(int)
    return [points[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]
