"""The simplified complete model (spec 4.28): five states, tendon force from tendon length."""

from __future__ import annotations

from typing import Any

from . import components as C
from ._outputs import OUTPUT_NAMES, joint_outputs, muscle_outputs
from .base import KneeModel
from .components import Expr, Smoothing


class SimplifiedComplete(KneeModel):
    """Simplified complete model, ``x = (φ, φ̇, lm, l̇m, a)`` (spec 4.28).

    As :class:`~dynamics.complete.Complete`, with ``Ft = exp(a/ρ)·Ft(l0 + rp·φ − lm)`` (4.23, 7.1) instead of
    a state. ``Kt`` is reported as ``Kt(Ft)`` (3.2) for comparison; the model itself does not use it.
    """

    name = "simplified_complete"
    label = "simplified complete (5 states)"
    state_names = ("phi", "phi_dot", "lm", "lm_dot", "a")
    output_names = OUTPUT_NAMES
    smooth_note = (
        "smoothed: cube root and saturation of Fv, Fl floor, Fp kinks at lms/lmc, Ft(lt) kink at lts, "
        "tau switch, clip of a in exp(a/rho)"
    )

    def evaluate(self, x: Any, u: Any, p: Any, s: Smoothing | None) -> tuple[list[Expr], dict[str, Expr]]:
        phi, phi_dot, lm, lm_dot, a = (x[i] for i in range(5))
        n = u[0]
        lt = C.path_length(phi, p) - lm
        Ft = C.series_modulation(a, p, s) * C.tendon_force(lt, p, s)
        out = muscle_outputs(lm, lm_dot, a, Ft, p, s)
        lm_ddot = C.fibre_acceleration(Ft, out["Fact"], out["Fp"], out["Fd"], p)
        out.update(joint_outputs(phi, phi_dot, Ft, p))
        out.update(Ft=Ft, lt=lt)
        xdot = [phi_dot, out["phi_ddot"], lm_dot, lm_ddot, C.activation_rate(n, a, p, s)]
        return xdot, out
