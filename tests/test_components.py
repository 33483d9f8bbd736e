"""Model components against their analytic values (spec, Components table) and the smoothing primitives."""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.optimize import brentq

from dynamics import KneeParameters, Smoothing
from dynamics import components as C


def values(fn, xs, *args):
    """``fn`` evaluated at each of ``xs`` as floats."""
    return np.array([float(fn(float(x), *args)) for x in xs])


def slope(fn, x0, *args):
    """d fn / dx at ``x0`` from CasADi's exact derivative on an SX symbol."""
    x = ca.SX.sym("x")
    return float(ca.Function("d", [x], [ca.jacobian(fn(x, *args), x)])(x0))


# --- muscle ---------------------------------------------------------------------------------------


def test_force_length_peak_zeros_and_floor(params):
    lo, w = params.lmopt, params.w
    assert float(C.force_length(lo, params)) == 1.0
    assert abs(float(C.force_length(lo * (1 + w), params))) < 1e-12
    assert abs(float(C.force_length(lo * (1 - w), params))) < 1e-12
    beyond = [lo * (1 + 1.01 * w), lo * (1 + 3 * w), lo * (1 - 1.01 * w), 0.0]
    assert np.all(values(C.force_length, beyond, params) == 0.0)
    # Half way to the zero: 1 - 0.5² = 0.75.
    assert float(C.force_length(lo * (1 + 0.5 * w), params)) == pytest.approx(0.75, rel=1e-14)


@pytest.mark.parametrize("s", [None, Smoothing()], ids=["exact", "smoothed"])
def test_force_velocity_values_and_saturation(params, s):
    V = params.Vmax
    assert float(C.force_velocity(0.0, params, s)) == 1.0
    assert float(C.force_velocity(V, params, s)) == pytest.approx(2.0, abs=1e-3 if s else 1e-15)
    assert float(C.force_velocity(-V, params, s)) == pytest.approx(0.0, abs=1e-3 if s else 1e-15)
    # Saturated (outside the smoothing window of width 1e-3 in lm_dot/Vmax): exactly 2 and 0.
    assert np.all(values(C.force_velocity, [1.01 * V, 2 * V, 50 * V], params, s) == 2.0)
    assert np.all(values(C.force_velocity, [-1.01 * V, -2 * V, -50 * V], params, s) == 0.0)
    # Cube root: lm_dot = Vmax/8 gives 1 + 1/2, lm_dot = -Vmax/27 gives 1 - 1/3.
    assert float(C.force_velocity(V / 8, params, s)) == pytest.approx(1.5, rel=1e-14)
    assert float(C.force_velocity(-V / 27, params, s)) == pytest.approx(2 / 3, rel=1e-14)


def test_force_velocity_inverse_round_trip(params):
    v = np.linspace(-0.999, 0.999, 81) * params.Vmax
    fv = values(C.force_velocity, v, params)
    back = values(C.force_velocity_inverse, fv, params)
    np.testing.assert_allclose(back, v, rtol=1e-12, atol=1e-15)


def test_active_force_is_the_product(params):
    lm, lm_dot, a = 0.08, -0.1, 0.7
    expected = params.Fmax * a * float(C.force_length(lm, params)) * float(C.force_velocity(lm_dot, params))
    assert float(C.active_force(a, lm, lm_dot, params)) == pytest.approx(expected, rel=1e-14)
    assert float(C.active_force(1.0, params.lmopt, 0.0, params)) == pytest.approx(3913.0, rel=1e-14)


def test_activation_rate_switches_time_constant(params):
    # n >= a: tau_act = 0.0012 s; n < a: tau_deact = 0.012 s.
    assert float(C.activation_rate(1.0, 0.3, params)) == pytest.approx(0.7 / 0.0012, rel=1e-14)
    assert float(C.activation_rate(0.0, 0.3, params)) == pytest.approx(-0.3 / 0.012, rel=1e-14)
    assert float(C.activation_rate(0.4, 0.5, params)) == pytest.approx(-0.1 / 0.012, rel=1e-14)
    assert float(C.activation_rate(0.5, 0.5, params)) == 0.0


def test_parallel_force_continuous_at_lms_and_lmc(params):
    d = 1e-10
    assert float(C.parallel_force(params.lms - d, params)) == 0.0
    assert abs(float(C.parallel_force(params.lms + d, params))) < params.kmi * 2 * d
    below, at, above = values(C.parallel_force, [params.lmc - d, params.lmc, params.lmc + d], params)
    assert at == pytest.approx(params.Fmc, rel=1e-14)
    assert abs(above - below) < 2 * d * 7000.0  # both one-sided slopes (6768 and 5000 N/m) are below 7000 N/m
    # Linear branch: km (lm - lmc) + Fmc.
    assert float(C.parallel_force(params.lmc + 0.01, params)) == pytest.approx(5000 * 0.01 + 69.4723, abs=1e-4)


@pytest.mark.parametrize("lm", [0.05, 0.0959 + 1e-3, 0.105, 0.12, 0.125 - 1e-3, 0.125 + 1e-3, 0.14])
def test_parallel_stiffness_is_the_derivative_of_parallel_force(params, lm):
    h = 1e-7
    fd = (float(C.parallel_force(lm + h, params)) - float(C.parallel_force(lm - h, params))) / (2 * h)
    f = float(C.parallel_stiffness(lm, params))
    assert f == pytest.approx(fd, rel=1e-6, abs=1e-6)
    expected = (
        0.0 if lm < params.lms else (params.km if lm >= params.lmc else params.kmi * math.exp(90.4 * (lm - 0.0959)))
    )
    assert f == pytest.approx(expected, rel=1e-14)


def test_damping_force(params):
    assert float(C.damping_force(-0.1, params)) == pytest.approx(-25.71, rel=1e-14)


# --- tendon ---------------------------------------------------------------------------------------


def test_tendon_stiffness_branches_and_continuity_at_ftc(params):
    assert float(C.tendon_stiffness(-10.0, params)) == 5.0  # kc in compression
    assert float(C.tendon_stiffness(0.0, params)) == 31140.0
    assert float(C.tendon_stiffness(100.0, params)) == pytest.approx(3022 * 100 + 31140, rel=1e-14)
    below = float(C.tendon_stiffness(params.Ftc - 1e-9, params))
    assert below == pytest.approx(params.kt, abs=1e-5)
    assert float(C.tendon_stiffness(params.Ftc, params)) == params.kt
    assert float(C.tendon_stiffness(1500.0, params)) == params.kt


def test_tendon_force_is_c1_at_ltc(params):
    d = 1e-10
    below, above = values(C.tendon_force, [params.ltc - d, params.ltc + d], params)
    assert below == pytest.approx(params.Ftc - params.kt * d, abs=1e-6)  # kt·d = 6.4e-5 N
    assert above == pytest.approx(params.Ftc + params.kt * d, abs=1e-6)
    assert float(C.tendon_force(params.ltc, params)) == pytest.approx(200.0, rel=1e-12)
    # Slope: the exponential branch reaches kte·Ftc + kti = kt at ltc, so Ft is C¹ there.
    assert slope(C.tendon_force, params.ltc - d, params) == pytest.approx(params.kt, rel=1e-6)
    assert slope(C.tendon_force, params.ltc + d, params) == pytest.approx(params.kt, rel=1e-12)
    assert float(C.tendon_force(params.lts - 1e-3, params)) == 0.0  # slack


def test_tendon_length_continuous_at_ftc(params):
    d = 1e-9
    below, above = values(C.tendon_length, [params.Ftc - d, params.Ftc + d], params)
    assert below == pytest.approx(params.ltc, abs=1e-12)
    assert above == pytest.approx(params.ltc, abs=1e-12)
    assert float(C.tendon_length(0.0, params)) == params.lts
    assert float(C.tendon_length(1000.0, params)) == pytest.approx(0.3175 + 1000 / 635540 + 0.000683, abs=5e-7)


def test_tendon_force_length_round_trips(params):
    F = np.linspace(0.0, 3000.0, 121)
    np.testing.assert_allclose(values(C.tendon_force, values(C.tendon_length, F, params), params), F, atol=1e-8)
    lt = np.linspace(params.lts, params.lts + 0.005, 101)
    np.testing.assert_allclose(values(C.tendon_length, values(C.tendon_force, lt, params), params), lt, atol=1e-13)


def test_series_modulation():
    assert float(C.series_modulation(1.0, KneeParameters(rho=1.0))) == pytest.approx(math.e, rel=1e-14)
    p02 = KneeParameters(rho=0.2)
    assert float(C.series_modulation(1.0, p02)) == pytest.approx(148.4, rel=1e-3)
    assert float(C.series_modulation(1.0, KneeParameters())) == 1.0  # rho = inf: off
    # a is clipped to [0, 1] (an integrator's trial stage must not overflow exp(a/rho)).
    assert float(C.series_modulation(5.0, p02)) == float(C.series_modulation(1.0, p02))
    assert float(C.series_modulation(-3.0, p02)) == 1.0
    assert float(C.series_modulation(5.0, p02, Smoothing())) == float(C.series_modulation(1.0, p02))


# --- joint ----------------------------------------------------------------------------------------


def test_joint_moments_by_hand(params):
    assert float(C.gravity_moment(0.0, params)) == pytest.approx(4.88 * 9.8 * 0.264, rel=1e-14)  # 12.6255 N·m
    assert abs(float(C.gravity_moment(math.pi / 2, params))) < 1e-14
    assert float(C.gravity_moment(math.pi / 3, params)) == pytest.approx(12.625536 * 0.5, rel=1e-12)
    mp = 10.5 * math.exp(-5.9 * (0.5 - 0.09)) - 3.1 * math.exp(-11.8 * (2.5 - 0.5))
    assert float(C.passive_joint_moment(0.5, params)) == pytest.approx(mp, rel=1e-14)  # 0.934 N·m
    assert float(C.passive_joint_moment(0.09, params)) == pytest.approx(10.5, abs=1e-11)
    assert float(C.passive_joint_moment(2.5, params)) == pytest.approx(-3.1, abs=1e-5)
    assert float(C.joint_damping_moment(2.0, params)) == -3.0
    assert float(C.path_length(math.pi / 2, params)) == pytest.approx(params.lms + params.lts, abs=5e-5)
    # J·phi_ddot = G - rp·Ft + Mp + Md
    acc = (12.625536 * 0.5 - 0.033 * 300.0 + float(C.passive_joint_moment(math.pi / 3, params)) + 1.5) / 0.1832
    assert float(C.joint_acceleration(math.pi / 3, -1.0, 300.0, params)) == pytest.approx(acc, rel=1e-12)


def test_appendix_recovers_w_from_equilibrium_at_full_extension(params):
    """Appendix: at full extension, the maximally activated, static muscle balances gravity and Mp."""
    x3 = (float(C.gravity_moment(0.0, params)) + float(C.passive_joint_moment(0.0, params))) / params.rp
    x4 = params.l0 - float(C.tendon_length(x3, params))

    def residual(w: float) -> float:
        return float(C.force_length(x4, params.replace(w=w))) - x3 / params.Fmax

    w = brentq(residual, 0.3, 1.5, xtol=1e-12)
    assert abs(w - 0.643) < 1e-3


# --- smoothing primitives -------------------------------------------------------------------------

EXACT = {
    "ramp": lambda x: max(x, 0.0),
    "step": lambda x: 1.0 if x >= 0 else 0.0,
    "clip": lambda x: min(max(x, -1.0), 2.0),
    "cbrt": lambda x: math.copysign(abs(x) ** (1 / 3), x),
}
PRIMITIVE = {
    "ramp": C.ramp,
    "step": C.step,
    "clip": lambda x, eps: C.clip(x, -1.0, 2.0, eps),
    "cbrt": C.cbrt,
}
BREAKS = {"ramp": [0.0], "step": [0.0], "clip": [-1.0, 2.0], "cbrt": [0.0]}
EPS = [1e-3, 0.1]


@pytest.mark.parametrize("eps", EPS)
@pytest.mark.parametrize("name", list(PRIMITIVE))
def test_primitive_exact_outside_window(name, eps):
    fn = PRIMITIVE[name]
    for b in BREAKS[name]:
        xs = b + np.concatenate([np.geomspace(eps, 10.0, 25), -np.geomspace(eps, 10.0, 25)])
        exact = np.array([EXACT[name](x) for x in xs])
        np.testing.assert_allclose(values(fn, xs, eps), exact, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(values(fn, xs, None), exact, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("eps", EPS)
@pytest.mark.parametrize("name", list(PRIMITIVE))
def test_primitive_value_and_slope_continuous_at_window_edges(name, eps):
    fn = PRIMITIVE[name]
    h = 1e-9 * eps
    for b in BREAKS[name]:
        for edge in (b - eps, b + eps):
            lo, hi = float(fn(edge - h, eps)), float(fn(edge + h, eps))
            scale = max(abs(EXACT[name](edge)), eps ** (1 / 3) if name == "cbrt" else eps)
            assert abs(hi - lo) < 1e-7 * scale
            s_lo, s_hi = slope(fn, edge - h, eps), slope(fn, edge + h, eps)
            exact_slope = (EXACT[name](edge + 1e-6 * eps) - EXACT[name](edge - 1e-6 * eps)) / (2e-6 * eps)
            assert s_lo == pytest.approx(exact_slope, rel=1e-5, abs=1e-7)
            assert s_hi == pytest.approx(exact_slope, rel=1e-5, abs=1e-7)


@pytest.mark.parametrize("eps", EPS)
def test_smoothed_primitives_at_the_breakpoint(eps):
    assert float(C.ramp(0.0, eps)) == pytest.approx(5 * eps / 32, rel=1e-14)
    assert float(C.step(0.0, eps)) == pytest.approx(0.5, rel=1e-14)
    assert float(C.cbrt(0.0, eps)) == 0.0
    assert slope(C.cbrt, 0.0, eps) == pytest.approx(14 / 9 * eps ** (-2 / 3), rel=1e-12)


@pytest.mark.parametrize("eps", EPS)
def test_smoothed_cbrt_is_monotone_and_odd(eps):
    xs = np.linspace(-2 * eps, 2 * eps, 401)
    ys = values(C.cbrt, xs, eps)
    assert np.all(np.diff(ys) > 0)
    np.testing.assert_allclose(ys, -ys[::-1], rtol=0, atol=1e-15)
    assert min(slope(C.cbrt, x, eps) for x in xs) > 0


def test_exact_cbrt_values():
    assert float(C.cbrt(27.0, None)) == pytest.approx(3.0, rel=1e-15)
    assert float(C.cbrt(-8.0, None)) == pytest.approx(-2.0, rel=1e-15)
    assert float(C.cbrt(0.0, None)) == 0.0
    assert math.isfinite(slope(C.cbrt, 0.0, None))  # chord below 1e-12 keeps the Jacobian finite


def test_smoothing_rejects_bad_widths():
    with pytest.raises(ValueError, match="Smoothing.length must be a finite number > 0"):
        Smoothing(length=0.0)
    with pytest.raises(ValueError, match="Smoothing.force"):
        Smoothing(force=math.nan)
