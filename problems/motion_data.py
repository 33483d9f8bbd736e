"""Reading a measured knee angle: CSV with a header row, or OpenSim motion/storage files (``.mot``, ``.sto``).

Every problem with a file is a :class:`MotionDataError` (a ``ValueError``) with a one-line message naming the file,
never a silent change of the data. The treatments (docs/tracking.md#data) are:

- rows with a missing value (empty cell, ``nan``) in the time or angle column are dropped and counted in
  :attr:`Motion.notes`; the gap they leave is bridged linearly if it is at most :data:`MAX_GAP` long, an error
  otherwise;
- irregular sampling is kept as it is (the tracking reference is linear between samples);
- times that go backwards are an error (a file that is not a time series, or two files pasted together);
  an exact duplicate row is dropped, a repeated time with a different angle is an error;
- the time axis is shifted to start at 0 (:attr:`Motion.t0` keeps the original start);
- an angle below :data:`HYPEREXTENSION_TOLERANCE` (hyperextension) or above π is an error that suggests the sign
  (``flexion_negative``) or the unit (``degrees``); angles in ``[−tolerance, 0)`` are kept (the fit stays at
  ``φ ≥ 0``, the model's bound);
- fewer than :data:`MIN_SAMPLES` samples, a missing or empty file, an unknown column: an error.
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

MIN_SAMPLES = 3
"""The fewest samples a motion may have (a reference needs two; a fit needs a few more to mean anything)."""

MAX_GAP = 0.05
"""[s] The longest gap (left by missing rows or sparse sampling) bridged by linear interpolation; a longer one is an
error, because a fit across it would follow a straight line nobody measured (10 samples at 200 Hz)."""

HYPEREXTENSION_TOLERANCE = 0.05
"""[rad] Angles down to −0.05 rad (about 3°, ten times the noise of a goniometer) are kept as measurement noise
around full extension; below, the file is refused (wrong sign convention or a hyperextending knee the models forbid)."""

OPENSIM_SUFFIXES = (".mot", ".sto")
DEFAULT_COLUMNS = ("t", "phi")
"""Time and angle columns of a CSV file unless told otherwise."""
OPENSIM_COLUMNS = ("time", "knee_angle_r")
"""Time and angle columns of an OpenSim file unless told otherwise."""


class MotionDataError(ValueError):
    """A motion file that cannot be tracked as it is; the message is one line starting with the file's name."""


@dataclass(frozen=True, eq=False)
class Motion:
    """A knee angle ``phi`` [rad, flexion positive, 0 = full extension] at times ``t`` [s] from 0, strictly
    increasing; ``t0`` the file's first time, ``notes`` what the reader did to the data (dropped rows, ...)."""

    t: np.ndarray
    phi: np.ndarray
    source: str = ""
    t0: float = 0.0
    notes: tuple[str, ...] = field(default=())

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def n_samples(self) -> int:
        return int(self.t.size)

    def describe(self) -> dict[str, object]:
        """A JSON-ready record of where the data came from and what was done to it."""
        steps = np.diff(self.t)
        return {
            "source": self.source,
            "samples": self.n_samples,
            "duration_s": self.duration,
            "t0_s": self.t0,
            "median_step_s": float(np.median(steps)),
            "max_step_s": float(steps.max()),
            "notes": list(self.notes),
        }


def _fail(path: str | os.PathLike[str], message: str) -> MotionDataError:
    return MotionDataError(f"{path}: {message}")


def _base_name(header: str) -> tuple[str, str | None]:
    """A column header without a trailing unit in brackets: ``phi [rad]`` -> ``("phi", "rad")``."""
    match = re.fullmatch(r"\s*(.*?)\s*\[([^\]]*)\]\s*", header)
    if match:
        return match.group(1), match.group(2).strip()
    return header.strip(), None


def _column(path: str | os.PathLike[str], headers: list[str], wanted: str, what: str) -> tuple[int, str | None]:
    """The index and unit of the column called ``wanted`` (its unit in brackets ignored); an error naming the
    columns the file has otherwise."""
    names = [_base_name(h) for h in headers]
    hits = [i for i, (name, _) in enumerate(names) if name == wanted or headers[i].strip() == wanted]
    if not hits:
        shown = ", ".join(repr(h.strip()) for h in headers)
        raise _fail(path, f"no {what} column {wanted!r}; the file's columns are {shown}")
    if len(hits) > 1:
        raise _fail(path, f"{len(hits)} columns are called {wanted!r}; name one with a unique header")
    return hits[0], names[hits[0]][1]


def _numbers(path: str | os.PathLike[str], rows: list[list[str]], col: int, first_line: int) -> np.ndarray:
    """One column as floats (an empty cell or ``nan`` is NaN; anything else not a number is an error)."""
    out = np.empty(len(rows))
    for i, row in enumerate(rows):
        text = row[col].strip() if col < len(row) else ""
        if text == "" or text.lower() in ("nan", "na", "n/a", "null"):
            out[i] = math.nan
            continue
        try:
            out[i] = float(text)
        except ValueError:
            raise _fail(path, f"line {first_line + i}: {text!r} is not a number") from None
    return out


def _read_text(path: str | os.PathLike[str]) -> str:
    p = Path(path)
    if not p.exists():
        raise _fail(path, "no such file")
    if not p.is_file():
        raise _fail(path, "not a file")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise _fail(path, "not a text file") from None
    if not text.strip():
        raise _fail(path, "the file is empty")
    return text


def _split(line: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return line.split()
    return next(csv.reader(io.StringIO(line), delimiter=delimiter))


def _is_degrees(unit: str | None) -> bool | None:
    if unit is None:
        return None
    u = unit.lower()
    if u in ("deg", "degree", "degrees", "°"):
        return True
    if u in ("rad", "radian", "radians"):
        return False
    return None


def read_motion(
    path: str | os.PathLike[str],
    time_column: str | None = None,
    angle_column: str | None = None,
    degrees: bool | None = None,
    flexion_negative: bool = False,
) -> Motion:
    """The knee angle in ``path``: OpenSim when it ends in ``.mot``/``.sto``, CSV otherwise (module docstring).

    ``degrees``: ``None`` reads the unit from the file (an OpenSim header's ``inDegrees``, a CSV header's
    ``phi [deg]``; radians when it says nothing); ``True``/``False`` say it, and contradicting the file is an error.
    ``flexion_negative``: the file's angle grows toward extension (gait2392's ``knee_angle_r``), so it is negated.
    """
    text = _read_text(path)
    lines = text.splitlines()
    if Path(path).suffix.lower() in OPENSIM_SUFFIXES:
        header_degrees, start = _opensim_header(path, lines)
        delimiter: str | None = "\t" if "\t" in lines[start] else None
        default_t, default_phi = OPENSIM_COLUMNS
    else:
        header_degrees, start = None, 0
        delimiter = "," if "," in lines[0] else ("\t" if "\t" in lines[0] else None)
        default_t, default_phi = DEFAULT_COLUMNS
    body = [ln for ln in lines[start + 1 :]]
    headers = _split(lines[start], delimiter)
    rows = [_split(ln, delimiter) for ln in body if ln.strip()]
    if not rows:
        raise _fail(path, "the file has a header but no data rows")
    it, _ = _column(path, headers, time_column or default_t, "time")
    ia, unit = _column(path, headers, angle_column or default_phi, "angle")
    file_degrees = header_degrees if header_degrees is not None else _is_degrees(unit)
    if degrees is not None and file_degrees is not None and degrees != file_degrees:
        said = "degrees" if file_degrees else "radians"
        raise _fail(path, f"the file says its angles are in {said}; drop --degrees or fix the file's header")
    in_degrees = bool(degrees if degrees is not None else file_degrees)
    t = _numbers(path, rows, it, start + 2)
    phi = _numbers(path, rows, ia, start + 2)
    if in_degrees:
        phi = np.radians(phi)
    if flexion_negative:
        phi = -phi
    return clean_motion(path, t, phi)


def _opensim_header(path: str | os.PathLike[str], lines: list[str]) -> tuple[bool | None, int]:
    """``inDegrees`` of an OpenSim header (``None`` when absent) and the index of the column-label line."""
    degrees: bool | None = None
    for i, line in enumerate(lines):
        key, sep, value = line.strip().partition("=")
        if sep and key.strip().lower() == "indegrees":
            v = value.strip().lower()
            if v not in ("yes", "no"):
                raise _fail(path, f"line {i + 1}: inDegrees must be yes or no, got {value.strip()!r}")
            degrees = v == "yes"
        if line.strip().lower() == "endheader":
            if i + 1 >= len(lines) or not lines[i + 1].strip():
                raise _fail(path, "no column labels after endheader")
            return degrees, i + 1
    raise _fail(path, "an OpenSim file needs a header block ending in a line 'endheader'; none found")


def clean_motion(path: str | os.PathLike[str], t: np.ndarray, phi: np.ndarray) -> Motion:
    """Samples as read, checked and treated as the module docstring says."""
    notes: list[str] = []
    keep = np.isfinite(t) & np.isfinite(phi)
    dropped = int(keep.size - keep.sum())
    if dropped:
        notes.append(f"dropped {dropped} row(s) with a missing time or angle")
    t, phi = t[keep], phi[keep]
    if t.size == 0:
        raise _fail(path, "no row has both a time and an angle")
    steps = np.diff(t)
    if np.any(steps < 0):
        i = int(np.argmax(steps < 0))
        raise _fail(path, f"times go backwards ({t[i]:g} s then {t[i + 1]:g} s); sort the file or fix its time column")
    same = np.concatenate([[False], steps == 0])
    if np.any(same):
        i = int(np.argmax(same))
        if np.any(phi[same] != phi[np.flatnonzero(same) - 1]):
            raise _fail(path, f"time {t[i]:g} s appears twice with different angles")
        notes.append(f"dropped {int(same.sum())} duplicated row(s)")
        t, phi = t[~same], phi[~same]
    if t.size < MIN_SAMPLES:
        raise _fail(path, f"{t.size} sample(s); tracking needs at least {MIN_SAMPLES}")
    gaps = np.diff(t)
    if gaps.max() > MAX_GAP:
        i = int(np.argmax(gaps))
        raise _fail(
            path,
            f"a gap of {gaps[i]:.4g} s without samples after t = {t[i]:g} s (at most {MAX_GAP:g} s is bridged); "
            "track the parts on either side separately",
        )
    if gaps.max() > 1.5 * gaps.min():
        notes.append(f"irregular sampling (steps {gaps.min():.4g} to {gaps.max():.4g} s), kept as it is")
    lo, hi = float(phi.min()), float(phi.max())
    if lo < -HYPEREXTENSION_TOLERANCE:
        hint = (
            "is flexion negative in this file (--flexion-negative)?"
            if hi <= HYPEREXTENSION_TOLERANCE
            else "the models forbid hyperextension (phi >= 0)"
        )
        raise _fail(path, f"angles down to {lo:.4g} rad (hyperextension); {hint}")
    if hi > math.pi:
        raise _fail(path, f"angles up to {hi:.4g} rad, beyond pi; are they in degrees (--degrees)?")
    return Motion(t=t - t[0], phi=phi, source=str(path), t0=float(t[0]), notes=tuple(notes))
