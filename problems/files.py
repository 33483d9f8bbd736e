"""The files the application writes, each atomically: one CSV table writer and one strict-JSON writer."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ocp.atomic import write_text_atomic

STUDY_LINE_END = "\r\n"
"""Line end of the study tables (compare, convergence, sweep): the ``csv`` module's default, as in ``docs/``."""


def write_table(
    path: str | os.PathLike[str],
    columns: Sequence[str],
    rows: Iterable[Mapping[str, Any]],
    line_end: str = STUDY_LINE_END,
) -> Path:
    """Write ``rows`` (dicts) as CSV with header ``columns``, one line per row, ``None`` as an empty cell."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator=line_end)
    writer.writerow(columns)
    for row in rows:
        writer.writerow(["" if row.get(c) is None else row.get(c) for c in columns])
    return write_text_atomic(path, buf.getvalue())


def write_columns(
    path: str | os.PathLike[str], columns: Mapping[str, tuple[str, Sequence[float] | np.ndarray]]
) -> Path:
    """Write columns ``name -> (unit, values)`` (a trajectory) through :func:`write_table`, header ``name [unit]``."""
    arrays = {name: np.asarray(values, dtype=float).ravel() for name, (_, values) in columns.items()}
    lengths = {a.size for a in arrays.values()}
    if len(lengths) > 1:
        raise ValueError(f"write_csv: columns differ in length: { {k: a.size for k, a in arrays.items()} }")
    header = [f"{name} [{unit}]" for name, (unit, _) in columns.items()]
    rows = (dict(zip(header, (float(v) for v in row), strict=True)) for row in zip(*arrays.values(), strict=True))
    return write_table(path, header, rows, line_end="\n")


def _jsonable(value: Any) -> Any:
    """Numpy scalars and arrays to Python; non-finite floats to ``null`` (strict JSON has no NaN/inf)."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> Path:
    """Write ``data`` as strict, indented JSON, atomically (non-finite numbers become ``null``)."""
    text = json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n"
    return write_text_atomic(path, text)


def write_study_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> Path:
    """Write a study's record (``compare.json``, ``convergence.json``, ``sweep.json``): indent 1, ``repr`` for
    anything JSON does not know, ``Infinity`` kept (a swept ``rho = inf``)."""
    return write_text_atomic(path, json.dumps(data, indent=1, default=repr))
