"""The outputs every muscle–tendon unit reports (no physics of its own)."""

from __future__ import annotations

from typing import Any

from . import components as C
from .components import Expr, Smoothing


def muscle_outputs(lm: Expr, lm_dot: Expr, a: Expr, Ft: Expr, p: Any, s: Smoothing | None) -> dict[str, Expr]:
    """Muscle forces and curves at a fibre state, plus the tendon's stiffness at ``Ft``."""
    return {
        "lm": lm,
        "lm_dot": lm_dot,
        "Fl": C.force_length(lm, p, s),
        "Fv": C.force_velocity(lm_dot, p, s),
        "Fact": C.active_force(a, lm, lm_dot, p, s),
        "Fp": C.parallel_force(lm, p, s),
        "Fd": C.damping_force(lm_dot, p),
        "Kt": C.tendon_stiffness(Ft, p, s),
    }
