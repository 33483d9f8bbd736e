"""Minimum-time knee extension: from rest hanging to full extension, arriving at rest, never hyperextending."""

from __future__ import annotations

from dataclasses import replace

from dynamics import KneeParameters, get_model
from dynamics.components import Smoothing
from ocp import FreeTime, MinimizeFinalTime, OcpProblem

MIN_TIME_SMOOTHING = {"complete": Smoothing(force=0.1)}
"""The optimiser's smoothing for minimum-time extension where it is not :class:`Smoothing`'s default.

The complete model gets 0.1 N (not 0.5 N) on force switches: its tendon starts slack at ``Ft = 0``, on the jump of
``Kt``, and the wider switch let the exact model's replay of the optimum hyperextend. The other models and the
maximum-force problems keep the default (measurements: docs/decisions.md#min-time-smoothing)."""


ANTAGONIST_VELOCITY_SMOOTHING = 1e-4
"""``Smoothing.velocity`` of minimum-time extension with the antagonist: near extension the leg creeps (a few
hundredths of a rad/s) where the quadriceps barely beat the passive hamstrings, inside the default window (1e-2 of
``Vmax``) of the force–velocity cube root, and the optimiser exploited the smoothed curve there: the minimal model's
"optimum" was 0.3458 s with a replay 1.25 mrad short, against 0.3812 s and 5e-8 rad at 1e-4
(docs/decisions.md#antagonist-smoothing)."""


def min_time_smoothing(model: str) -> Smoothing:
    """The smoothing :func:`min_time_extension` uses for ``model`` (see :data:`MIN_TIME_SMOOTHING` and
    :data:`ANTAGONIST_VELOCITY_SMOOTHING`)."""
    m = get_model(model)
    base = MIN_TIME_SMOOTHING.get(m.base_name, Smoothing())
    return replace(base, velocity=ANTAGONIST_VELOCITY_SMOOTHING) if m.antagonist else base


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
