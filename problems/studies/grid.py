"""The grid of a parameter sweep: the ``--vary`` values, their Cartesian product, point keys and the chains."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np

from dynamics import KneeParameters

from ..numbers import NotANumber, NotFinite, finite_number

MAX_GRID_POINTS = 10_000
"""Largest sweep grid (points, all ``--vary`` together) run without ``--max-points``: at about a second a point
on the minimal model, a grid this size is a night on two cores; beyond it a typo (``Bm=0:500:100000000``) would
otherwise build a grid that cannot finish."""


def _number(name: str, text: str, what: str) -> float:
    """A range end as written: a finite number (``1e400`` overflows to inf and is refused as written)."""
    try:
        return finite_number(text)
    except NotANumber:
        raise ValueError(f"--vary {name}: {what} {text.strip()!r} is not a number") from None
    except NotFinite:
        raise ValueError(f"--vary {name}: {what} {text.strip()!r} is not a finite number") from None


def _linear(name: str, spec: str, max_count: int) -> list[float]:
    """``START:STOP:COUNT`` as ``COUNT`` evenly spaced values; the count is checked before any value is made."""
    parts = spec.split(":")
    if len(parts) != 3:
        raise ValueError(f"--vary {name}: expected START:STOP:COUNT (COUNT >= 1) or v1,v2,..., got {spec!r}")
    try:
        count = int(parts[2])
    except ValueError:
        raise ValueError(f"--vary {name}: COUNT {parts[2].strip()!r} is not a whole number") from None
    if count < 1:
        raise ValueError(f"--vary {name}: COUNT must be >= 1, got {count}")
    if count > max_count:
        raise ValueError(f"--vary {name}: COUNT {count} is more than {max_count} points (--max-points allows more)")
    start, stop = _number(name, parts[0], "START"), _number(name, parts[1], "STOP")
    return [float(v) for v in np.linspace(start, stop, count)]


def parse_vary(text: str, max_count: int = MAX_GRID_POINTS) -> tuple[str, list[float]]:
    """``NAME=START:STOP:COUNT`` (linear) or ``NAME=v1,v2,...``; ``inf`` is allowed in a list (e.g. ``rho``).

    ``COUNT`` above ``max_count`` is refused before any value is made (the bound of :data:`MAX_GRID_POINTS`)."""
    if "=" not in text:
        raise ValueError(f"--vary takes NAME=START:STOP:COUNT or NAME=v1,v2,..., got {text!r}")
    name, spec = text.split("=", 1)
    name = name.strip()
    if name not in KneeParameters.names():
        raise ValueError(f"--vary: unknown parameter {name!r}; known: {', '.join(KneeParameters.names())}")
    if ":" in spec:
        values = _linear(name, spec, max_count)
    else:
        try:
            values = [float(v) for v in spec.split(",") if v.strip()]
        except ValueError:
            raise ValueError(
                f"--vary {name}: expected START:STOP:COUNT (COUNT >= 1) or v1,v2,..., got {spec!r}"
            ) from None
        if len(values) > max_count:
            raise ValueError(f"--vary {name}: {len(values)} values, more than {max_count} (--max-points allows more)")
    if not values:
        raise ValueError(f"--vary {name}: no values")
    for v in values:
        KneeParameters().replace(**{name: v})  # validates the range, naming the field
    return name, [float(v) for v in values]


def grid_size(varies: list[tuple[str, list[float]]]) -> int:
    """How many points the Cartesian product of ``varies`` has (without building it)."""
    return math.prod(len(v) for _, v in varies)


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
