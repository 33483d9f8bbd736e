"""The reduced model (spec 5.22): four states, no muscle mass, no parallel damping."""

from __future__ import annotations

import math
from typing import Any

import casadi as ca

from . import components as C
from ._outputs import muscle_outputs
from .base import KneeModel
from .components import Expr, Smoothing


class Reduced(KneeModel):
    """Reduced model, ``x = (φ, φ̇, Ft, a)`` (spec 5.22); ``Ft ≥ 0``.

    ``lm = l0 + rp·φ − lt(Ft)``; ``Ḟt = K·(rp·φ̇ − l̇m)`` with ``K = exp(a/ρ)·Kt(Ft)`` and
    ``l̇m = Vmax·((Ft − Fp)/(a·Fl·Fmax) − 1)³`` when ``a > c``, ``l̇m = K·rp·φ̇/(f(lm) + K)`` when ``a ≤ c``.

    Decisions where the spec is silent: the modulated stiffness ``K`` is used in both branches (the passive
    branch is the time derivative of ``Ft = Fp(lm)``; under modulation the thesis itself calls this model
    invalid, run 23); the active branch divides by ``max(a, c)`` so that the unused branch stays finite;
    the model has no ``Fd`` output (no parallel damping). Smoothed, the branch switch at ``a = c`` is a blend over
    ``Smoothing.activation``.
    """

    base_name = "reduced"
    base_title = "reduced"
    activation_threshold = True
    muscle_states = ("Ft", "a")
    muscle_outputs = ("Ft", "lm", "lt", "lm_dot", "Fact", "Fp", "Fl", "Fv", "Kt")
    smooth_note = (
        "smoothed: Fl floor, Fp and f kinks at lms/lmc, Kt and lt(Ft) switches at 0/Ftc, branch switch at "
        "a = c, tau switch, clip of a in exp(a/rho)"
    )

    def node_bounds(self, p: Any) -> dict[str, tuple[float, float]]:
        """``Ft ≥ 0`` (and ``Ft_h ≥ 0``) at the mesh nodes (between them the model stays defined: compression
        stiffness ``kc``)."""
        return {name: (0.0, math.inf) for name in ("Ft", "Ft_h") if name in self.state_names}

    def muscle(self, xm: list[Any], phi: Expr, phi_dot: Expr, n: Expr, p: Any, s: Smoothing | None) -> tuple:
        Ft, a = xm
        eps_a = None if s is None else s.activation
        lt = C.tendon_length(Ft, p, s)
        lm = C.path_length(phi, p) - lt
        K = C.series_stiffness(a, Ft, p, s)
        Fp = C.parallel_force(lm, p, s)
        Fl = C.force_length(lm, p, s)
        a_safe = p.c + C.ramp(a - p.c, eps_a)
        lm_dot_active = C.force_velocity_inverse((Ft - Fp) / (a_safe * Fl * p.Fmax), p)
        lm_dot_passive = K * p.rp * phi_dot / (C.parallel_stiffness(lm, p, s) + K)
        if s is None:
            lm_dot = ca.if_else(a > p.c, lm_dot_active, lm_dot_passive)
        else:
            on = C.step(a - p.c, eps_a)
            lm_dot = on * lm_dot_active + (1.0 - on) * lm_dot_passive
        Ft_dot = C.tendon_force_rate(K, p.rp * phi_dot - lm_dot)
        out = muscle_outputs(lm, lm_dot, a, Ft, p, s)
        del out["Fd"]  # no parallel damping in this model
        out.update(Ft=Ft, lt=lt)
        return [Ft_dot, C.activation_rate(n, a, p, s)], Ft, out
