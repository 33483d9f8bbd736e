"""The optimiser's smoothing where an optimum must switch a muscle on from below the reduced model's threshold.

The reduced model's fibre velocity changes branch at ``a = c`` (spec 5.22; ``c`` = 0.01): below it the active
branch is masked, so the constraint Jacobian shows no effect of activating the muscle, and across the default
window (``Smoothing.activation`` = 1e-3) the velocity jumps from the passive branch's to near ``−Vmax``. Two optima
need that switch: the free antagonist's brake (the silent hamstrings, ``a_h`` below ``c``, come on at the end of
a min-time extension) and the maximum-force countermovement (the quadriceps let go, then come on again while the
leg falls). A ten times wider window gives the optimiser the gradient below ``c``; the replay on the exact model
(no window at all) is what says whether the optimum holds (docs/decisions.md#reactivation-smoothing).
"""

from __future__ import annotations

from dataclasses import replace

from dynamics import Model
from dynamics.components import Smoothing

REACTIVATION_ACTIVATION_SMOOTHING = 1e-2
"""[-] ``Smoothing.activation`` of a problem whose optimum switches a threshold model's muscle on from below ``c``:
1e-3 (the default) fails or stops at the burst's peak, 5e-3 fails, 2e-2 lets the optimiser exploit the window
(the reduced model's free-antagonist "optimum" replays 2e-2 rad short), 1e-2 converges with replays within 5e-5 rad
of the optimiser (docs/decisions.md#reactivation-smoothing)."""


def reactivation_smoothing(model: Model, smoothing: Smoothing) -> Smoothing:
    """``smoothing`` with the activation window of :data:`REACTIVATION_ACTIVATION_SMOOTHING` on a model whose
    velocity switches branch at an activation threshold (``model.activation_threshold``), unchanged otherwise."""
    if not model.activation_threshold:
        return smoothing
    return replace(smoothing, activation=REACTIVATION_ACTIVATION_SMOOTHING)
