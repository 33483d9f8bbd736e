"""Assembling the named outputs shared by every model (no physics of its own)."""

from __future__ import annotations

from typing import Any

from . import components as C
from .components import Expr, Smoothing

OUTPUT_NAMES = ("Ft", "lm", "lt", "lm_dot", "Fact", "Fp", "Fd", "Fl", "Fv", "Kt", "Mt", "Mp", "Md", "G", "phi_ddot")
"""The knee models' outputs, in the order the models with muscle mass declare them (the others drop what they lack)."""


def joint_outputs(phi: Expr, phi_dot: Expr, Ft: Expr, p: Any) -> dict[str, Expr]:
    """Joint moments and the angular acceleration for a given tendon force."""
    return {
        "G": C.gravity_moment(phi, p),
        "Mp": C.passive_joint_moment(phi, p),
        "Md": C.joint_damping_moment(phi_dot, p),
        "Mt": p.rp * Ft,
        "phi_ddot": C.joint_acceleration(phi, phi_dot, Ft, p),
    }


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
