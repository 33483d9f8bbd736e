"""The simplified complete model (spec 4.28): five states, tendon force from tendon length."""

from __future__ import annotations

from typing import Any

from . import components as C
from ._outputs import muscle_outputs
from .base import KneeModel
from .components import Expr, Smoothing


class SimplifiedComplete(KneeModel):
    """Simplified complete model, ``x = (φ, φ̇, lm, l̇m, a)`` (spec 4.28).

    As :class:`~dynamics.complete.Complete`, with ``Ft = exp(a/ρ)·Ft(l0 + rp·φ − lm)`` (4.23, 7.1) instead of
    a state. ``Kt`` is reported as ``Kt(Ft)`` (3.2) for comparison; the model itself does not use it.
    """

    base_name = "simplified_complete"
    base_title = "simplified complete"
    muscle_states = ("lm", "lm_dot", "a")
    muscle_outputs = ("Ft", "lm", "lt", "lm_dot", "Fact", "Fp", "Fd", "Fl", "Fv", "Kt")
    smooth_note = (
        "smoothed: cube root and saturation of Fv, Fl floor, Fp kinks at lms/lmc, Ft(lt) kink at lts, "
        "tau switch, clip of a in exp(a/rho)"
    )

    def muscle(self, xm: list[Any], phi: Expr, phi_dot: Expr, n: Expr, p: Any, s: Smoothing | None) -> tuple:
        lm, lm_dot, a = xm
        lt = C.path_length(phi, p) - lm
        Ft = C.series_modulation(a, p, s) * C.tendon_force(lt, p, s)
        out = muscle_outputs(lm, lm_dot, a, Ft, p, s)
        lm_ddot = C.fibre_acceleration(Ft, out["Fact"], out["Fp"], out["Fd"], p)
        out.update(Ft=Ft, lt=lt)
        return [lm_dot, lm_ddot, C.activation_rate(n, a, p, s)], Ft, out
