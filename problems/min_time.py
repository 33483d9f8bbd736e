"""Minimum-time knee extension: from rest hanging to full extension, arriving at rest, never hyperextending."""

from __future__ import annotations

from dynamics import KneeParameters, get_model
from ocp import FreeTime, MinimizeFinalTime, OcpProblem


def min_time_extension(
    model: str = "minimal",
    params: KneeParameters | None = None,
    target_phi: float = 0.0,
    final_time: FreeTime | None = None,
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
        description="minimum-time knee extension from rest hanging to phi(T) = target, phi_dot(T) = 0",
    )
