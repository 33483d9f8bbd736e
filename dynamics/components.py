"""Model components, one function per spec equation.

Equations: active force 2.1, force–length 2.4, force–velocity 2.7 and its inverse 5.8, activation 2.9–2.10,
tendon stiffness 3.2, parallel elastic force 3.3 and its stiffness 5.13, parallel damping 3.4, passive joint
moment 3.5, joint damping 3.6, gravity 4.8, path length 4.11, the equation of motion and the muscle-mass
equation 4.19, tendon dynamics 3.1, tendon force–length 4.23 and length–force 5.16, series modulation 7.1.

Every function uses CasADi operations only, so it evaluates on ``SX``/``MX`` symbols (optimiser) and on floats
(simulator, tests). ``p`` is a :class:`~dynamics.parameters.KneeParameters` or a
:class:`~dynamics.parameters.SymbolicParameters`.

Each piecewise form is written with four primitives — :func:`ramp` (``max(0, x)``), :func:`clip`,
:func:`step` (Heaviside) and :func:`cbrt` (real cube root) — that are exact when ``s is None`` and smoothed
when a :class:`Smoothing` is given. So the exact and the smoothed model are the same equations. The smoothing
has compact support: each primitive is replaced by a polynomial only inside ``|x| < ε`` around its breakpoint
and is exact outside it, and it is C² (what IPOPT's exact Hessian wants):

* ``step``: the quintic smoothstep ``6u⁵ − 15u⁴ + 10u³``, ``u = (x/ε + 1)/2``;
* ``ramp``: its integral, ``2ε·u⁴(2.5 − 3u + u²)`` (C³, value 5ε/32 at the kink);
* ``clip(x, lo, hi) = lo + ramp(x − lo) − ramp(x − hi)``;
* ``cbrt``: the odd quintic ``ε^(1/3)·(14t − 7t³ + 2t⁵)/9``, ``t = x/ε``, matching value, slope and
  curvature at ``±ε``.

A trajectory that never enters a window is therefore simulated identically by both forms.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from typing import Any

import casadi as ca

Expr = Any
"""A CasADi expression (SX, MX, DM) or a float."""

_CBRT_CHORD = 1e-12
"""Below this |x| the exact cube root is replaced by its chord, so its Jacobian stays finite (value error
< 1e-4 inside a window of width 2e-12; outside it the cube root is exact)."""


@dataclass(frozen=True)
class Smoothing:
    """Smoothing widths of the optimiser's model (compact-support, C²; see the module docstring).

    Widths are in the unit of the quantity that crosses the breakpoint.
    """

    length: float = 2e-5
    """[m] kinks in muscle and tendon length: ``lms``, ``lmc`` (Fp, f) and ``lts`` (Ft(lt))."""
    force: float = 0.5
    """[N] switches in force: Kt at 0 and ``Ftc``, lt(Ft) at 0 and ``Ftc``, the minimal model's max(0, ·)."""
    velocity: float = 1e-2
    """[-] cube root near zero and saturation at ±1, both in normalised fibre velocity ``lm_dot/Vmax``."""
    activation: float = 1e-3
    """[-] the τact/τdeact switch in ``n − a``, the reduced model's switch at ``a = c``, clips of ``a``."""

    def __post_init__(self) -> None:
        for name in ("length", "force", "velocity", "activation"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and value > 0 and math.isfinite(value)):
                raise ValueError(f"Smoothing.{name} must be a finite number > 0, got {value!r}")


# --- primitives -------------------------------------------------------------------------------------

_RECORDED: ContextVar[list[tuple[Expr, float]] | None] = ContextVar("recorded_breakpoints", default=None)


@contextmanager
def recording_breakpoints() -> Iterator[list[tuple[Expr, float]]]:
    """Inside this context every primitive appends its argument and smoothing width (0 when exact) to the list it
    yields: where an argument changes sign, the exact model has a kink (the breakpoint of a ``ramp``, ``step`` or
    ``cbrt``; see ``dynamics.base.breakpoints_function``)."""
    found: list[tuple[Expr, float]] = []
    token = _RECORDED.set(found)
    try:
        yield found
    finally:
        _RECORDED.reset(token)


def _record(x: Expr, eps: float | None) -> None:
    found = _RECORDED.get()
    if found is not None:
        found.append((x, 0.0 if eps is None else float(eps)))


def _unit_step(t: Expr) -> Expr:
    """Quintic smoothstep on ``u = (t + 1)/2``: 0 for ``t ≤ −1``, 1 for ``t ≥ 1``, C² in between."""
    u = ca.fmin(ca.fmax(0.5 * (t + 1.0), 0.0), 1.0)
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


def ramp(x: Expr, eps: float | None) -> Expr:
    """``max(0, x)``; smoothed (``eps`` given): the integral of :func:`step`, exact for ``|x| ≥ eps``."""
    _record(x, eps)
    if eps is None:
        return ca.fmax(x, 0.0)
    u = ca.fmin(ca.fmax(0.5 * (x / eps + 1.0), 0.0), 1.0)
    inner = 2.0 * eps * u**4 * (2.5 + u * (-3.0 + u))
    return ca.if_else(x >= eps, x, inner)


def step(x: Expr, eps: float | None) -> Expr:
    """Heaviside ``1 if x >= 0 else 0``; smoothed: a quintic (C²) ramp from 0 at ``−eps`` to 1 at ``+eps``."""
    _record(x, eps)
    if eps is None:
        return ca.if_else(x >= 0, 1.0, 0.0)
    return _unit_step(x / eps)


def clip(x: Expr, lo: Expr, hi: Expr, eps: float | None) -> Expr:
    """``min(max(x, lo), hi)`` as ``lo + ramp(x − lo) − ramp(x − hi)`` (needs ``hi − lo ≥ 2·eps``)."""
    return lo + ramp(x - lo, eps) - ramp(x - hi, eps)


def cbrt(x: Expr, eps: float | None) -> Expr:
    """Real cube root; smoothed: the odd quintic matching value, slope and curvature at ``±eps`` (C²)."""
    _record(x, eps)
    exact = ca.sign(x) * ca.fabs(x) ** (1.0 / 3.0)
    if eps is None:
        return ca.if_else(ca.fabs(x) < _CBRT_CHORD, x * _CBRT_CHORD ** (-2.0 / 3.0), exact)
    t = x / eps
    inner = eps ** (1.0 / 3.0) * t * (14.0 + t * t * (-7.0 + 2.0 * t * t)) / 9.0
    return ca.if_else(ca.fabs(x) < eps, inner, exact)


def _w(s: Smoothing | None, name: str) -> float | None:
    return None if s is None else getattr(s, name)


# --- muscle -------------------------------------------------------------------------------------------


def force_length(lm: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Force–length ``Fl = 1 − ((lm/lmopt − 1)/w)²``, not below 0 [-] (spec 2.4)."""
    return ramp(1.0 - ((lm / p.lmopt - 1.0) / p.w) ** 2, _w(s, "velocity"))


def force_velocity(lm_dot: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Force–velocity ``Fv = 1 + (lm_dot/Vmax)^(1/3)`` [-], held at 0 and 2 beyond ∓Vmax (spec 2.7)."""
    eps = _w(s, "velocity")
    v = clip(lm_dot / p.Vmax, -1.0, 1.0, eps)
    return 1.0 + cbrt(v, eps)


def force_velocity_inverse(Fv: Expr, p: Any) -> Expr:
    """Fibre velocity from the force–velocity factor, ``lm_dot = Vmax·(Fv − 1)³`` [m/s] (spec 5.8).

    The exact inverse of :func:`force_velocity` on ``0 ≤ Fv ≤ 2``; a polynomial, so it needs no smoothing.
    """
    return p.Vmax * (Fv - 1.0) ** 3


def active_force(a: Expr, lm: Expr, lm_dot: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Active (contractile) force ``Fact = Fmax·a·Fl(lm)·Fv(lm_dot)`` [N] (spec 2.1)."""
    return p.Fmax * a * force_length(lm, p, s) * force_velocity(lm_dot, p, s)


def activation_rate(n: Expr, a: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Activation dynamics ``ȧ = (n − a)/τ`` [1/s], ``τ = τact`` if ``n ≥ a`` else ``τdeact`` (spec 2.9–2.10).

    On a burst input this is the thesis' "τact while the input is on, τdeact after"; the ``n ≥ a`` rule is
    the spec's choice for a general input. Smoothed, ``1/τ`` blends the two rates over ``n − a``.
    """
    on = step(n - a, _w(s, "activation"))
    return (n - a) * (on / p.tau_act + (1.0 - on) / p.tau_deact)


def parallel_force(lm: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Parallel elastic force ``Fp(lm)`` [N] (spec 3.3): 0 below ``lms``, exponential, linear from ``lmc``.

    Written ``E(clip(lm − lms, 0, lmc − lms)) + km·max(0, lm − lmc)`` with
    ``E(u) = (kmi/kme)(exp(kme·u) − 1)``; continuous at ``lmc`` because ``Fmc = E(lmc − lms)``.
    """
    eps = _w(s, "length")
    u = clip(lm - p.lms, 0.0, p.lmc - p.lms, eps)
    return parallel_exponential(u, p) + p.km * ramp(lm - p.lmc, eps)


def parallel_exponential(u: Expr, p: Any) -> Expr:
    """The exponential part of the parallel elastic force, ``E(u) = (kmi/kme)(exp(kme·u) − 1)`` [N] at a stretch
    ``u = lm − lms`` [m] (spec 3.3); ``Fmc = E(lmc − lms)``."""
    return p.kmi / p.kme * (ca.exp(p.kme * u) - 1.0)


def fibre_length_range(p: Any) -> tuple[Any, Any]:
    """Fibre lengths where the model is meaningful [m]: ``|lm/lmopt − 1| < 0.95·w``, inside the support of the
    force–length curve (spec 2.4), with a margin so that ``Fl`` stays positive."""
    return p.lmopt * (1.0 - 0.95 * p.w), p.lmopt * (1.0 + 0.95 * p.w)


def fibre_acceleration(Ft: Expr, Fact: Expr, Fp: Expr, Fd: Expr, p: Any) -> Expr:
    """Muscle-mass equation ``l̈m = (Ft − Fact − Fp − Fd)/Mm`` [m/s²] (spec 4.19, fifth row)."""
    return (Ft - Fact - Fp - Fd) / p.Mm


def parallel_stiffness(lm: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Parallel elastic stiffness ``f(lm) = dFp/dlm`` [N/m] (spec 5.13): 0, ``kmi·exp(kme(lm − lms))``, ``km``."""
    eps = _w(s, "length")
    u = clip(lm - p.lms, 0.0, p.lmc - p.lms, eps)
    above = step(lm - p.lmc, eps)
    return step(lm - p.lms, eps) * ((1.0 - above) * p.kmi * ca.exp(p.kme * u) + above * p.km)


def damping_force(lm_dot: Expr, p: Any) -> Expr:
    """Parallel damping ``Fd = Bm·lm_dot`` [N] (spec 3.4)."""
    return p.Bm * lm_dot


# --- tendon -------------------------------------------------------------------------------------------


def tendon_stiffness(Ft: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Tendon stiffness ``Kt(Ft)`` [N/m] (spec 3.2): ``kc`` in compression, ``kte·Ft + kti`` below ``Ftc``, ``kt``."""
    eps = _w(s, "force")
    stretched = p.kti + p.kte * clip(Ft, 0.0, p.Ftc, eps)
    return p.kc + step(Ft, eps) * (stretched - p.kc)


def tendon_force(lt: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Tendon force–length ``Ft(lt)`` [N] (spec 4.23): 0 below ``lts``, exponential toe, linear from ``ltc``.

    Continuous and C¹ at ``ltc`` by construction of the derived ``Ftc`` and ``ltc``.
    """
    eps = _w(s, "length")
    v = clip(lt - p.lts, 0.0, p.ltc - p.lts, eps)
    return p.kti / p.kte * (ca.exp(p.kte * v) - 1.0) + p.kt * ramp(lt - p.ltc, eps)


def tendon_toe_stretch(Ft: Expr, p: Any) -> Expr:
    """Stretch ``lt − lts`` of the exponential toe at a force ``0 ≤ Ft ≤ Ftc`` [m] (spec 5.16, the inverse of the
    toe of 4.23); ``ltc = lts + tendon_toe_stretch(Ftc)``."""
    return ca.log(p.kte * Ft / p.kti + 1.0) / p.kte


def tendon_length(Ft: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Tendon length–force ``lt(Ft)`` [m] (spec 5.16), the inverse of :func:`tendon_force` for ``Ft ≥ 0``.

    ``lts + ln(kte·Ft/kti + 1)/kte`` below ``Ftc``, ``lts + Ft/kt + kadj`` above. The spec is silent for
    ``Ft < 0``; we continue with the toe slope, ``lts + Ft/kti`` (C¹ at 0), so that a slightly negative
    integrator trial value stays finite.
    """
    eps = _w(s, "force")
    toe = tendon_toe_stretch(clip(Ft, 0.0, p.Ftc, eps), p)
    return p.lts + toe + ramp(Ft - p.Ftc, eps) / p.kt - ramp(-Ft, eps) / p.kti


def series_modulation(a: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Activation-modulated series stiffness factor ``exp(a/ρ)`` [-] (spec 7.1), ``a`` clipped to [0, 1].

    ``ρ = inf`` gives 1 (modulation off). The clip keeps integrator trial stages from overflowing.
    """
    return ca.exp(clip(a, 0.0, 1.0, _w(s, "activation")) / p.rho)


def series_stiffness(a: Expr, Ft: Expr, p: Any, s: Smoothing | None = None) -> Expr:
    """Activation-modulated series stiffness ``K = exp(a/ρ)·Kt(Ft)`` [N/m] (spec 3.2 with 7.1)."""
    return series_modulation(a, p, s) * tendon_stiffness(Ft, p, s)


def tendon_force_rate(K: Expr, lt_dot: Expr) -> Expr:
    """Tendon dynamics ``Ḟt = K·l̇t`` [N/s] with the series stiffness ``K`` (spec 3.1, modulated by 7.1)."""
    return K * lt_dot


# --- joint --------------------------------------------------------------------------------------------


def passive_joint_moment(phi: Expr, p: Any) -> Expr:
    """Passive joint moment ``Mp = k1·exp(−k2(φ − φ1)) − k3·exp(−k4(φ2 − φ))`` [N·m] (spec 3.5)."""
    return p.k1 * ca.exp(-p.k2 * (phi - p.phi1)) - p.k3 * ca.exp(-p.k4 * (p.phi2 - phi))


def joint_damping_moment(phi_dot: Expr, p: Any) -> Expr:
    """Joint damping ``Md = −Ep·φ̇`` [N·m] (spec 3.6)."""
    return -p.Ep * phi_dot


def gravity_moment(phi: Expr, p: Any) -> Expr:
    """Gravity moment of the lower leg ``G = m·g·rcm·sin(π/2 − φ)`` [N·m] (spec 4.8)."""
    return p.m * p.g * p.rcm * ca.sin(math.pi / 2 - phi)


def path_length(phi: Expr, p: Any) -> Expr:
    """Musculotendon path length ``lp = l0 + rp·φ`` [m] (spec 4.11)."""
    return p.l0 + p.rp * phi


def joint_acceleration(phi: Expr, phi_dot: Expr, Ft: Expr, p: Any, flexor: Expr | None = None) -> Expr:
    """Lower-leg equation of motion ``φ̈ = (G − rp·Ft + Mp + Md)/J`` [rad/s²] (spec 4.19, first row), with the
    antagonist's flexing moment ``r_h·Ft_h`` added when given (spec antagonist.md)."""
    moments = gravity_moment(phi, p) - p.rp * Ft + passive_joint_moment(phi, p)
    if flexor is not None:
        moments = moments + flexor
    return (moments + joint_damping_moment(phi_dot, p)) / p.J
