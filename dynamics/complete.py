"""The complete model (spec 4.19): six states, muscle mass, tendon force as a state."""

from __future__ import annotations

from typing import Any

from . import components as C
from ._outputs import OUTPUT_NAMES, joint_outputs, muscle_outputs
from .base import KneeModel
from .components import Expr, Smoothing


class Complete(KneeModel):
    """Complete model, ``x = (φ, φ̇, Ft, lm, l̇m, a)`` (spec 4.19).

    ``J·φ̈ = G − rp·Ft + Mp + Md``; ``Ḟt = exp(a/ρ)·Kt(Ft)·(rp·φ̇ − l̇m)``;
    ``Mm·l̈m = Ft − Fact − Fp − Fd``; ``ȧ = (n − a)/τ``.
    """

    name = "complete"
    label = "complete (6 states)"
    state_names = ("phi", "phi_dot", "Ft", "lm", "lm_dot", "a")
    output_names = OUTPUT_NAMES
    smooth_note = (
        "smoothed: cube root and saturation of Fv, Fl floor, Fp kinks at lms/lmc, Kt switches at 0/Ftc, "
        "tau switch, clip of a in exp(a/rho)"
    )

    def evaluate(self, x: Any, u: Any, p: Any, s: Smoothing | None) -> tuple[list[Expr], dict[str, Expr]]:
        phi, phi_dot, Ft, lm, lm_dot, a = (x[i] for i in range(6))
        n = u[0]
        out = muscle_outputs(lm, lm_dot, a, Ft, p, s)
        Ft_dot = C.tendon_force_rate(C.series_stiffness(a, Ft, p, s), p.rp * phi_dot - lm_dot)
        lm_ddot = C.fibre_acceleration(Ft, out["Fact"], out["Fp"], out["Fd"], p)
        out.update(joint_outputs(phi, phi_dot, Ft, p))
        out.update(Ft=Ft, lt=C.path_length(phi, p) - lm)
        xdot = [phi_dot, out["phi_ddot"], Ft_dot, lm_dot, lm_ddot, C.activation_rate(n, a, p, s)]
        return xdot, out
