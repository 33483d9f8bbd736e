"""Meshes adapted to a trajectory: intervals placed where the dynamics are fast.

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

import numpy as np

from dynamics import Control, Trajectory, ode_function
from dynamics.simulate import STATE_SCALE

from .problem import OcpProblem

UNIFORM_SHARE = 0.3
"""Share of the density that is uniform (the floor that keeps slow arcs resolved)."""
MAX_RATIO = 50.0
"""Cap on the ratio of the longest interval to the shortest."""
CELLS_PER_INTERVAL = 16


def error_density(
    problem: OcpProblem, trajectory: Trajectory, control: Control, t_final: float, cells: int
) -> tuple[np.ndarray, np.ndarray]:
    """Fine grid ``t`` (``cells + 1``) and the monitor density ``e_j^{1/3}/h`` on each of its cells.

    ``f`` is the problem's own (smoothed) model, the one the transcription collocates.
    """
    model = problem.model
    t = np.linspace(0.0, t_final, cells + 1)
    h = t[1] - t[0]
    X = trajectory.state_at(np.clip(t, trajectory.t[0], trajectory.t[-1]))
    mid = 0.5 * (t[:-1] + t[1:])
    u = np.array([control(float(tm)) for tm in mid])
    f = ode_function(model, problem.smoothing).map(cells, "serial")
    p = np.repeat(np.asarray(problem.params.vector())[:, None], cells, axis=1)
    f0 = np.asarray(f(X[:, :-1], u[None, :], p))
    f1 = np.asarray(f(X[:, 1:], u[None, :], p))
    scale = np.array([STATE_SCALE[s] for s in model.state_names])[:, None]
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
    problem: OcpProblem, trajectory: Trajectory, control: Control, t_final: float, n_intervals: int
) -> tuple[float, ...]:
    """Interval fractions of ``t_final`` that equidistribute the local-error monitor of ``trajectory``."""
    cells = CELLS_PER_INTERVAL * n_intervals
    t, dens = error_density(problem, trajectory, control, t_final, cells)
    return tuple(float(v) for v in equidistribute(t, dens, n_intervals))


INPUT_CHANGE = 1e-3
"""A guess' input that moves by more than this from its initial value has "changed" (:func:`shared_inputs`)."""


def shared_inputs(fractions: np.ndarray, control: Control, t_final: float, min_length: float) -> tuple[int, ...]:
    """Input number of each interval (``CollocationOptions.shared_inputs``): the intervals before the first one on
    which ``control`` (the guess' input, at the interval's midpoint) differs from its initial value share one input
    until together they span ``min_length`` (a fraction of ``T``); every later interval has its own."""
    fractions = np.asarray(fractions, dtype=float)
    starts = np.concatenate([[0.0], np.cumsum(fractions)[:-1]])
    u = np.array([control(t_final * (s + 0.5 * f)) for s, f in zip(starts, fractions, strict=True)])
    changed = np.nonzero(np.abs(u - u[0]) > INPUT_CHANGE)[0]
    first_changed = int(changed[0]) if changed.size else fractions.size
    ids = np.zeros(fractions.size, dtype=int)
    span = 0.0
    for k in range(fractions.size):
        if k > 0:
            shared = k < first_changed and span < min_length
            ids[k] = ids[k - 1] if shared else ids[k - 1] + 1
            span = span if shared else 0.0
        span += fractions[k]
    return tuple(int(v) for v in ids)
