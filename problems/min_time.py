"""Minimum-time knee extension: from rest hanging to full extension, arriving at rest, never hyperextending."""

from __future__ import annotations

from dynamics import KneeParameters, get_model
from dynamics.components import Smoothing
from ocp import FreeTime, MinimizeFinalTime, OcpProblem

MIN_TIME_SMOOTHING = Smoothing(force=0.1)
"""The optimiser's smoothing for minimum-time extension: the default widths but 0.1 N (not 0.5 N) on force switches.

Chosen by the replay of the complete model's optimum (N = 100, adapted mesh): the tendon starts slack at
``Ft = 0``, on the jump of ``Kt`` from ``kc = 5`` to ``kti = 31140`` N/m. Width 0.5 N left the replay 4.0e-5 rad
past extension (hyperextended), 0.1 N 6e-6 rad, 0.02 N 5e-6 rad at 3.5× the iterations at N = 200; the other
models' replays were unchanged (within 5e-6 rad). The maximum-force problems keep 0.5 N: at 0.1 N the complete
model's ``extension`` variant fell into a worse optimum (1514 N against the burst's 1556 N)."""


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
        smoothing=smoothing or MIN_TIME_SMOOTHING,
        description="minimum-time knee extension from rest hanging to phi(T) = target, phi_dot(T) = 0",
    )
