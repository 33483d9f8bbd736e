"""A saved solution as a table for the ecosystem: an OpenSim storage file (``.sto``/``.mot``) or CSV.

Rows are the mesh nodes: ``time``, every state, every input (constant on each interval, so a node carries the value
of the interval it starts; the last node repeats the last interval's). In an OpenSim file the knee angle and its
velocity are named as OpenSim names the right knee's coordinate (``knee_angle_r``, ``knee_angle_r_u``) and every
angle is in degrees with ``inDegrees=yes``, so OpenSim's plotter (and :func:`problems.motion_data.read_motion`)
opens it as a motion; CSV keeps the model's names and SI units in its header (``phi [rad]``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ocp.atomic import write_text_atomic
from ocp.solution import Solution

from .files import write_columns

OPENSIM_NAMES = {"phi": "knee_angle_r", "phi_dot": "knee_angle_r_u"}
"""Model names written under OpenSim's names (its right knee coordinate and its speed)."""

DEGREE_UNITS = {"rad": "deg", "rad/s": "deg/s", "rad/s^2": "deg/s^2"}
"""Units an OpenSim file writes in degrees."""

FORMATS = ("sto", "csv")


def solution_columns(solution: Solution) -> dict[str, tuple[str, np.ndarray]]:
    """``name -> (unit, values at the mesh nodes)``: ``t``, the states, the inputs."""
    model = solution.model
    cols: dict[str, tuple[str, np.ndarray]] = {"t": ("s", np.asarray(solution.t))}
    for name, values in solution.states.items():
        cols[name] = (model.unit(name), np.asarray(values))
    for name, values in solution.inputs.items():
        cols[name] = (model.unit(name), np.append(values, values[-1]))
    return cols


def storage_text(solution: Solution, name: str = "kneeocp") -> str:
    """The OpenSim storage text of :func:`solution_columns` (tab-separated, header ending in ``endheader``)."""
    cols = solution_columns(solution)
    labels, data = ["time"], [cols.pop("t")[1]]
    for col, (unit, values) in cols.items():
        labels.append(OPENSIM_NAMES.get(col, col))
        data.append(np.degrees(values) if unit in DEGREE_UNITS else values)
    table = np.column_stack(data)
    header = [
        name,
        "version=1",
        f"nRows={table.shape[0]}",
        f"nColumns={table.shape[1]}",
        "inDegrees=yes",
        f"# {solution.problem.name} on the {solution.model.name} model, {solution.status}",
        "endheader",
        "\t".join(labels),
    ]
    rows = ["\t".join(repr(float(v)) for v in row) for row in table]
    return "\n".join(header + rows) + "\n"


def export_solution(solution: Solution, path: str | os.PathLike[str], fmt: str) -> Path:
    """Write ``solution`` as ``fmt`` (``sto``: OpenSim storage, ``csv``) at ``path``, atomically."""
    if fmt not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    if fmt == "csv":
        return write_columns(path, solution_columns(solution))
    stem = Path(path).stem or "kneeocp"
    return write_text_atomic(path, storage_text(solution, stem))
