"""The complete model (spec 4.19): six states, muscle mass, tendon force as a state."""

from __future__ import annotations

from typing import Any

from . import components as C
from ._outputs import muscle_outputs
from .base import KneeModel
from .components import Expr, Smoothing


class Complete(KneeModel):
    """Complete model, ``x = (φ, φ̇, Ft, lm, l̇m, a)`` (spec 4.19).

    ``J·φ̈ = G − rp·Ft + Mp + Md``; ``Ḟt = exp(a/ρ)·Kt(Ft)·(rp·φ̇ − l̇m)``;
    ``Mm·l̈m = Ft − Fact − Fp − Fd``; ``ȧ = (n − a)/τ``.
    """

    base_name = "complete"
    base_title = "complete"
    muscle_states = ("Ft", "lm", "lm_dot", "a")
    muscle_outputs = ("Ft", "lm", "lt", "lm_dot", "Fact", "Fp", "Fd", "Fl", "Fv", "Kt")
    smooth_note = (
        "smoothed: cube root and saturation of Fv, Fl floor, Fp kinks at lms/lmc, Kt switches at 0/Ftc, "
        "tau switch, clip of a in exp(a/rho)"
    )

    def muscle(self, xm: list[Any], phi: Expr, phi_dot: Expr, n: Expr, p: Any, s: Smoothing | None) -> tuple:
        Ft, lm, lm_dot, a = xm
        out = muscle_outputs(lm, lm_dot, a, Ft, p, s)
        Ft_dot = C.tendon_force_rate(C.series_stiffness(a, Ft, p, s), p.rp * phi_dot - lm_dot)
        lm_ddot = C.fibre_acceleration(Ft, out["Fact"], out["Fp"], out["Fd"], p)
        out.update(Ft=Ft, lt=C.path_length(phi, p) - lm)
        return [Ft_dot, lm_dot, lm_ddot, C.activation_rate(n, a, p, s)], Ft, out
