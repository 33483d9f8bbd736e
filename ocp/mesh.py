"""Mesh kinds (where a transcription's intervals go) and meshes adapted to a trajectory.

The kinds, chosen in ``CollocationOptions.mesh``: :class:`AdaptedMesh` (the default), :class:`UniformMesh`,
:class:`GradedMesh` (geometric) and :class:`ExplicitMesh` (given fractions). A solve turns the kind into a
:class:`MeshLayout`, the interval fractions it actually used, which its solution records.

A uniform mesh wastes intervals on the slow swing of the leg and cannot resolve the fast transients: the
activation onset (``τact = 1.2 ms``) and, in the models with muscle mass, the tendon–mass mode (about 818 rad/s,
damping ratio 0.17) that rings after activation onset and after switch-off. On the complete model the
optimiser exploits those unresolved transients (the non-L-stable schemes most), and ``T`` and the replay then
depend on the mesh (see docs/decisions.md#adapted-meshes).

:func:`adapted_mesh` equidistributes a local-error monitor along a trajectory (the forward-simulated guess, or
the replay of a previous solution): on a fine grid of ``M`` cells it takes the trapezoidal defect of the
trajectory itself, ``e_j = max_i |x_i(t_{j+1}) − x_i(t_j) − h/2·(f_i(t_j) + f_i(t_{j+1}))| / scale_i``, which
is ``h³/12·|x'''|`` (scaled), and turns it into the density ``e_j^{1/3}/h`` of intervals per second. A floor
mixes in a uniform share so the slow arcs keep intervals, and the ratio of longest to shortest interval is
capped. The mesh is then the equal-mass partition of the density's integral.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from dynamics import Inputs, Trajectory, ode_function

from .problem import OcpProblem


class MeshKind(abc.ABC):
    """Where the intervals go (a frozen dataclass in each subclass)."""

    kind: ClassVar[str]
    adapts: ClassVar[bool] = False
    """Whether the fractions come from a trajectory (:func:`adapted_mesh`) rather than from the kind alone."""

    def fractions(self, n_intervals: int) -> np.ndarray:
        """Relative interval lengths without a trajectory (uniform unless the kind says); :class:`MeshLayout`
        normalises them to fractions of ``T`` (once, so that each kind's fractions are the same to the last bit
        as before the mesh kinds existed)."""
        return np.ones(n_intervals)

    def check(self, n_intervals: int) -> None:  # noqa: B027 (a no-op unless the kind has a fixed size)
        """Raise ``ValueError`` if the kind cannot make ``n_intervals`` intervals."""

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind}


@dataclass(frozen=True)
class AdaptedMesh(MeshKind):
    """Intervals placed by the local error of the guess' trajectory (module docstring); uniform when the guess has
    no trajectory (a linear or explicit guess)."""

    kind: ClassVar[str] = "adapted"
    adapts: ClassVar[bool] = True


@dataclass(frozen=True)
class UniformMesh(MeshKind):
    """Equal intervals."""

    kind: ClassVar[str] = "uniform"


@dataclass(frozen=True)
class GradedMesh(MeshKind):
    """Geometric intervals: ``ratio`` of the first interval's length to the last's; > 1 refines toward the final
    time (where a peak-force problem needs resolution), < 1 toward the start."""

    ratio: float
    kind: ClassVar[str] = "graded"

    def __post_init__(self) -> None:
        if not (isinstance(self.ratio, int | float) and math.isfinite(self.ratio) and 1e-3 <= self.ratio <= 1e3):
            raise ValueError(f"GradedMesh.ratio must lie in [0.001, 1000], got {self.ratio!r}")

    def fractions(self, n_intervals: int) -> np.ndarray:
        return self.ratio ** (-np.arange(n_intervals) / max(n_intervals - 1, 1))

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "ratio": self.ratio}


@dataclass(frozen=True)
class ExplicitMesh(MeshKind):
    """Given relative interval lengths (positive; the layout normalises them to fractions of ``T``)."""

    given: tuple[float, ...]
    kind: ClassVar[str] = "explicit"

    def __post_init__(self) -> None:
        fr = np.asarray(self.given, dtype=float)
        if fr.ndim != 1 or fr.size < 2 or not np.all(np.isfinite(fr)) or not np.all(fr > 0):
            raise ValueError(f"ExplicitMesh needs >= 2 positive, finite interval lengths, got {fr.size} values")
        object.__setattr__(self, "given", tuple(float(v) for v in fr))

    def check(self, n_intervals: int) -> None:
        if len(self.given) != n_intervals:
            raise ValueError(f"ExplicitMesh has {len(self.given)} intervals, the options ask for {n_intervals}")

    def fractions(self, n_intervals: int) -> np.ndarray:
        return np.array(self.given)

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "given": list(self.given)}


MESH_KINDS = (AdaptedMesh, UniformMesh, GradedMesh, ExplicitMesh)


def mesh_from_description(d: dict[str, Any]) -> MeshKind:
    """The mesh kind :meth:`MeshKind.describe` described."""
    kinds = {k.kind: k for k in MESH_KINDS}
    if d.get("kind") not in kinds:
        raise ValueError(f"unknown mesh kind {d.get('kind')!r}; known: {', '.join(kinds)}")
    return kinds[d["kind"]](**{k: v for k, v in d.items() if k != "kind"})


@dataclass(frozen=True)
class MeshLayout:
    """The mesh a transcription used: interval ``fractions`` of ``T`` (sum 1) and ``input_scaling``, the exponent
    ``p`` of the input variables' scaling ``u_k = ũ_k·(T/(N·h_k))^p`` (0 for cold solves; the continuation's fine
    stage scales, see docs/decisions.md#fine-stage-input-scaling)."""

    fractions: tuple[float, ...]
    input_scaling: float = 0.0

    def __post_init__(self) -> None:
        fr = np.asarray(self.fractions, dtype=float)
        if fr.ndim != 1 or fr.size < 2 or not np.all(np.isfinite(fr)) or not np.all(fr > 0):
            raise ValueError(f"MeshLayout needs >= 2 positive interval fractions, got {fr.size}")
        if not 0 <= self.input_scaling <= 2:
            raise ValueError(f"MeshLayout.input_scaling must lie in [0, 2], got {self.input_scaling!r}")
        object.__setattr__(self, "fractions", tuple(float(v) for v in fr / fr.sum()))

    @property
    def n_intervals(self) -> int:
        return len(self.fractions)

    def array(self) -> np.ndarray:
        return np.array(self.fractions)

    def describe(self) -> dict[str, Any]:
        return {"fractions": list(self.fractions), "input_scaling": self.input_scaling}


UNIFORM_SHARE = 0.3
"""Share of the density that is uniform (the floor that keeps slow arcs resolved)."""
MAX_RATIO = 50.0
"""Cap on the ratio of the longest interval to the shortest."""
CELLS_PER_INTERVAL = 16


def error_density(
    problem: OcpProblem, trajectory: Trajectory, control: Inputs, t_final: float, cells: int
) -> tuple[np.ndarray, np.ndarray]:
    """Fine grid ``t`` (``cells + 1``) and the monitor density ``e_j^{1/3}/h`` on each of its cells.

    ``f`` is the problem's own (smoothed) model, the one the transcription collocates.
    """
    model = problem.model
    t = np.linspace(0.0, t_final, cells + 1)
    h = t[1] - t[0]
    X = trajectory.state_at(np.clip(t, trajectory.t[0], trajectory.t[-1]))
    mid = 0.5 * (t[:-1] + t[1:])
    u = np.array([control(float(tm)) for tm in mid]).T
    f = ode_function(model, problem.smoothing).map(cells, "serial")
    p = np.repeat(np.asarray(problem.params.vector())[:, None], cells, axis=1)
    f0 = np.asarray(f(X[:, :-1], u, p))
    f1 = np.asarray(f(X[:, 1:], u, p))
    scale = model.state_scale[:, None]
    e = np.abs(X[:, 1:] - X[:, :-1] - 0.5 * h * (f0 + f1)) / scale
    return t, np.cbrt(e.max(axis=0)) / h


def equidistribute(t: np.ndarray, density: np.ndarray, n_intervals: int) -> np.ndarray:
    """Interval fractions (sum 1) that split ``∫ density`` (piecewise constant on ``t``'s cells) equally.

    ``density`` is first mixed with :data:`UNIFORM_SHARE` of its mean and clipped from below so that no
    interval is longer than :data:`MAX_RATIO` times the shortest (approximately).
    """
    d = np.where(np.isfinite(density), density, 0.0)
    mean = float(np.mean(d))
    if not mean > 0:
        return np.full(n_intervals, 1.0 / n_intervals)
    d = (1.0 - UNIFORM_SHARE) * d / mean + UNIFORM_SHARE
    d = np.maximum(d, d.max() / MAX_RATIO)
    mass = np.concatenate([[0.0], np.cumsum(d * np.diff(t))])
    targets = np.linspace(0.0, mass[-1], n_intervals + 1)
    nodes = np.interp(targets, mass, t)
    nodes[0], nodes[-1] = t[0], t[-1]
    fr = np.diff(nodes) / (t[-1] - t[0])
    return fr / fr.sum()


def adapted_mesh(
    problem: OcpProblem, trajectory: Trajectory, control: Inputs, t_final: float, n_intervals: int
) -> tuple[float, ...]:
    """Interval fractions of ``t_final`` that equidistribute the local-error monitor of ``trajectory``."""
    cells = CELLS_PER_INTERVAL * n_intervals
    t, dens = error_density(problem, trajectory, control, t_final, cells)
    return tuple(float(v) for v in equidistribute(t, dens, n_intervals))
