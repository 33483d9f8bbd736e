"""Minimum-time knee extension: from rest hanging to full extension, arriving at rest, never hyperextending."""

from __future__ import annotations

from dynamics import KneeParameters, get_model
from dynamics.components import Smoothing
from ocp import FreeTime, MinimizeFinalTime, OcpProblem

MIN_TIME_SMOOTHING = {"complete": Smoothing(force=0.1)}
"""The optimiser's smoothing for minimum-time extension where it is not :class:`Smoothing`'s default.

The complete model gets 0.1 N (not 0.5 N) on force switches, chosen by the replay of its optimum (N = 100,
adapted mesh): the tendon starts slack at ``Ft = 0``, on the jump of ``Kt`` from ``kc = 5`` to ``kti = 31140``
N/m, and width 0.5 N left the replay 4.0e-5 rad past extension (hyperextended), 0.1 N 6e-6 rad, 0.02 N 5e-6 rad
at 3.5× the iterations at N = 200. The other models' replays did not improve (minimal 9.0e-6 either way, reduced
6.3e-6 against 1.1e-5, simplified complete 6.5e-6 either way) and the minimal model's solves got slower (N = 200:
131 against 73 iterations), so they keep the default. The maximum-force problems keep it too: at 0.1 N the
complete model's ``extension`` variant fell into a worse optimum (1514 N against the burst's 1556 N)."""


def min_time_smoothing(model: str) -> Smoothing:
    """The smoothing :func:`min_time_extension` uses for ``model`` (see :data:`MIN_TIME_SMOOTHING`)."""
    return MIN_TIME_SMOOTHING.get(get_model(model).name, Smoothing())


def min_time_extension(
    model: str = "minimal",
    params: KneeParameters | None = None,
    target_phi: float = 0.0,
    final_time: FreeTime | None = None,
    smoothing: Smoothing | None = None,
) -> OcpProblem:
    """Minimise ``T`` subject to ``φ(0) = π/2`` at rest, ``φ(T) = target_phi``, ``φ̇(T) = 0``, ``φ ≥ 0``.

    The thesis' first open question (Chapter VIII): the neural input that extends the leg in the shortest
    time without hyperextension. ``φ̇(T) = 0`` makes the leg arrive and stop, so braking is part of the task.
    """
    m = get_model(model)
    p = params or KneeParameters()
    return OcpProblem(
        name="min-time",
        model=m,
        params=p,
        objective=MinimizeFinalTime(),
        final_time=final_time or FreeTime(0.05, 1.0, 0.3),
        terminal={"phi": target_phi, "phi_dot": 0.0},
        smoothing=smoothing or min_time_smoothing(model),
        description="minimum-time knee extension from rest hanging to phi(T) = target, phi_dot(T) = 0",
    )
