"""The minimal model (spec 6.12): three states, rigid tendon, no muscle mass."""

from __future__ import annotations

from typing import Any

from . import components as C
from ._outputs import muscle_outputs
from .base import KneeModel
from .components import Expr, Smoothing


class Minimal(KneeModel):
    """Minimal model, ``x = (φ, φ̇, a)`` (spec 6.12), rigid tendon at ``lts``.

    ``lm = l0 + rp·φ − lts``, ``l̇m = rp·φ̇``, ``Ft = max(0, Fact + Fp + Fd)``, ``J·φ̈ = G − rp·Ft + Mp + Md``.
    Series modulation does not exist here (``rho`` must stay off). ``Kt`` is reported as ``Kt(Ft)`` for
    comparison only; the tendon length is the constant ``lts`` (no ``lt`` output).
    Smoothed, ``max(0, ·)`` becomes a smooth ramp of width ``Smoothing.force``.
    """

    base_name = "minimal"
    base_title = "minimal"
    muscle_states = ("a",)
    muscle_outputs = ("Ft", "lm", "lm_dot", "Fact", "Fp", "Fd", "Fl", "Fv", "Kt")
    uses_rho = False
    smooth_note = "smoothed: cube root and saturation of Fv, Fl floor, Fp kinks, max(0, .) of Ft, tau switch"

    def muscle(self, xm: list[Any], phi: Expr, phi_dot: Expr, n: Expr, p: Any, s: Smoothing | None) -> tuple:
        (a,) = xm
        lm = C.path_length(phi, p) - p.lts
        lm_dot = p.rp * phi_dot
        out = muscle_outputs(lm, lm_dot, a, 0.0, p, s)
        Ft = C.ramp(out["Fact"] + out["Fp"] + out["Fd"], None if s is None else s.force)
        out["Kt"] = C.tendon_stiffness(Ft, p, s)
        out["Ft"] = Ft
        return [C.activation_rate(n, a, p, s)], Ft, out
