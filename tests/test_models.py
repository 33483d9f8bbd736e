"""The four models, the simulator and the neural inputs (spec, "The four models" and Chapter VII)."""

import math

import casadi as ca
import numpy as np
import pytest

from dynamics import (
    MODELS,
    Burst,
    KneeParameters,
    PiecewiseConstant,
    PiecewiseLinear,
    SimulationFailed,
    Smoothing,
    ode_function,
    outputs_function,
    simulate,
)
from dynamics.parameters import SymbolicParameters

STATE_NAMES = {
    "complete": ("phi", "phi_dot", "Ft", "lm", "lm_dot", "a"),
    "simplified_complete": ("phi", "phi_dot", "lm", "lm_dot", "a"),
    "reduced": ("phi", "phi_dot", "Ft", "a"),
    "minimal": ("phi", "phi_dot", "a"),
}
NAMES = list(STATE_NAMES)
"""The thesis' four models (the tables below hold their measured values; a new model brings its own tests)."""
SMOOTHINGS = pytest.mark.parametrize("smoothing", [None, Smoothing()], ids=["exact", "smoothed"])

AWAY = dict(phi=1.0, phi_dot=-5.0, Ft=800.0, lm=0.075, lm_dot=-0.2, a=0.5)
"""A state mid-extension, away from every breakpoint: Ft = 800 N (complete, reduced) and ~900 N (simplified
complete) are far above Ftc = 200 N, lm ≈ 0.075–0.077 m is 0.019 m below lms, lm_dot/Vmax ≈ −0.3 to −0.4,
Fl ≈ 0.89, n − a = 0.5, a = 0.5 > c."""


def burst_run(name: str, params: KneeParameters, **kw):
    """The thesis' active run shortened to 0.6 s (the extension peaks at ≈ 0.245 s): burst n = 1 on [0, 0.2] s."""
    return simulate(MODELS[name], params, Burst(0.0, 0.2), 0.6, **kw)


# --- structure ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_state_count_and_names_in_spec_order(name):
    model = MODELS[name]
    assert model.state_names == STATE_NAMES[name]
    assert model.n_states == {"complete": 6, "simplified_complete": 5, "reduced": 4, "minimal": 3}[name]


@pytest.mark.parametrize("name", NAMES)
@SMOOTHINGS
def test_functions_have_named_inputs(name, smoothing):
    model = MODELS[name]
    n_p = len(KneeParameters.names())
    for f in (ode_function(model, smoothing), outputs_function(model, smoothing)):
        assert isinstance(f, ca.Function)
        assert f.name_in() == ["x", "u", "p"]
        assert [f.size_in(i) for i in range(3)] == [(model.n_states, 1), (model.n_inputs, 1), (n_p, 1)]
    assert ode_function(model, smoothing).name_out() == ["xdot"]
    assert ode_function(model, smoothing).size_out(0) == (model.n_states, 1)
    assert outputs_function(model, smoothing).name_out() == list(model.output_names)


@pytest.mark.parametrize("name", NAMES)
def test_models_declare_only_the_outputs_they_have(name):
    # no dummy outputs: the reduced model has no parallel damping (spec 5.22), the minimal a rigid tendon (6.12)
    model = MODELS[name]
    missing = {"complete": set(), "simplified_complete": set(), "reduced": {"Fd"}, "minimal": {"lt"}}[name]
    full = {"Ft", "lm", "lt", "lm_dot", "Fact", "Fp", "Fd", "Fl", "Fv", "Kt", "Mt", "Mp", "Md", "G", "phi_ddot"}
    assert set(model.output_names) == full - missing
    assert model.input_names == ("n",)
    assert all(model.unit(q) for q in model.quantity_names)  # every quantity has a unit


# --- at rest hanging, n = 0 ------------------------------------------------------------------------

REST_BOUND = {
    # |phi_ddot| [rad/s²] measured: complete 0.0089, reduced 0.0089, minimal 0.0057 (G(π/2) = 0, what is left is
    # Mp(π/2) = 0.0016 N·m); simplified complete 0.206, because l0 + rp·π/2 − lms − lts = 3.6e-5 m leaves the
    # tendon past slack with Ft(lt) = 1.19 N (rp·Ft = 0.039 N·m).
    "phi_ddot": {"complete": 0.03, "simplified_complete": 0.3, "reduced": 0.03, "minimal": 0.03},
    # |lm_ddot| [m/s²] measured: complete 0 (Ft = Fp = 0), simplified complete 1.257 (the same 1.19 N / Mm).
    "lm_ddot": {"complete": 1e-12, "simplified_complete": 1.5},
}


@pytest.mark.parametrize("name", NAMES)
def test_rest_hanging_is_nearly_an_equilibrium(params, name):
    model = MODELS[name]
    xdot = np.asarray(ode_function(model)(model.rest_state(params), 0.0, params.vector())).ravel()
    d = dict(zip(model.state_names, xdot, strict=True))
    assert d["phi"] == 0.0 and d["a"] == 0.0  # velocities 0 and a = n = 0 exactly
    assert abs(d["phi_dot"]) < REST_BOUND["phi_ddot"][name]
    if "lm_dot" in d:
        assert abs(d["lm_dot"]) < REST_BOUND["lm_ddot"][name]
    if "Ft" in d:
        assert d["Ft"] == 0.0  # no tendon stretch rate at rest
    if name == "simplified_complete":
        assert abs(d["phi_dot"]) > 0.1  # the documented 0.206 rad/s², not an accident of a zero state


# --- one set of equations: symbols, numbers, smoothing -----------------------------------------------


@pytest.mark.parametrize("name", NAMES)
@SMOOTHINGS
def test_symbolic_and_numeric_evaluation_agree(params, name, smoothing):
    model = MODELS[name]
    x_num = model.state(**{k: v for k, v in AWAY.items() if k in model.state_names})
    x_sym, n_sym = ca.SX.sym("x", model.n_states), ca.SX.sym("u", 1)
    p_vec, p_sym = SymbolicParameters.symbol(ca.SX)
    xdot_sym, out_sym = model.evaluate(x_sym, n_sym, p_sym, smoothing)
    substituted = ca.evalf(
        ca.substitute(
            ca.vertcat(*xdot_sym, out_sym["Ft"]),
            ca.vertcat(x_sym, n_sym, p_vec),
            ca.DM([*x_num, 1.0, *params.vector()]),
        )
    )
    xdot_num, out_num = model.evaluate(x_num, [1.0], params, smoothing)
    numeric = np.array([float(v) for v in [*xdot_num, out_num["Ft"]]])
    called = np.asarray(ode_function(model, smoothing)(x_num, 1.0, params.vector())).ravel()
    np.testing.assert_allclose(np.asarray(substituted).ravel(), numeric, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(called, numeric[:-1], rtol=1e-12, atol=1e-12)
    assert numeric[-1] > 500.0  # an active state above Ftc: Ft = 800, 900, 800, 520 N (minimal: Fact + Fp + Fd)


@pytest.mark.parametrize("name", NAMES)
def test_smoothed_equals_exact_away_from_breakpoints(params, name):
    # Compact support: outside every smoothing window the two forms are the same expression.
    model = MODELS[name]
    x = model.state(**{k: v for k, v in AWAY.items() if k in model.state_names})
    exact = np.asarray(ode_function(model)(x, 1.0, params.vector())).ravel()
    smooth = np.asarray(ode_function(model, Smoothing())(x, 1.0, params.vector())).ravel()
    np.testing.assert_allclose(smooth, exact, rtol=1e-12, atol=1e-12)
    assert np.abs(exact[1]) > 10.0  # a genuinely active state (phi_ddot of −15 to −84 rad/s²)


SMOOTH_VS_EXACT_PHI = 6e-4
"""[rad] max |Δphi| on [0, 0.6] s between the smoothed and the exact model under the burst; measured
1.42e-4 (complete), 1.84e-4 (simplified complete), 1.31e-4 (reduced), 1.94e-4 (minimal) — bound ≈ 3× the largest."""


@pytest.mark.parametrize("name", NAMES)
def test_smoothed_and_exact_simulations_agree(params, name):
    exact = burst_run(name, params)
    smooth = burst_run(name, params, smoothing=Smoothing())
    t = np.linspace(0.0, 0.6, 1201)
    dphi = np.abs(exact.state_at(t)[0] - smooth.state_at(t)[0])
    assert dphi.max() < SMOOTH_VS_EXACT_PHI
    assert exact.extremum("phi", "min")[0] < 0.1  # the leg did extend (spec Table 7.2: 0.03 to 0.069 rad)


def test_minimal_model_rejects_rho(params):
    with pytest.raises(ValueError, match="rho has no effect on the minimal model"):
        simulate(MODELS["minimal"], params.replace(rho=1.0), Burst(), 0.1)
    with pytest.raises(ValueError, match="rho"):
        MODELS["minimal"].check_parameters(params.replace(rho=0.2))
    MODELS["complete"].check_parameters(params.replace(rho=0.2))  # the others accept it
    assert math.isinf(params.rho)


# --- model vs model and integrator vs integrator ------------------------------------------------------


def test_complete_and_simplified_complete_agree_on_the_active_burst(params):
    # Spec (Table 7.4 text): "the simplified complete model behaves like the complete model in active runs".
    # Tolerances are the spec's bar for reproducing a run: 2 mrad on the extension, 1 % on Max Ft.
    # Measured: min phi 0.068681 vs 0.068163 rad (Δ 5.2e-4), max Ft 1555.96 vs 1555.93 N (Δ 0.002 %).
    comp = burst_run("complete", params)
    simp = burst_run("simplified_complete", params)
    phi_c, phi_s = comp.extremum("phi", "min")[0], simp.extremum("phi", "min")[0]
    ft_c, ft_s = comp.extremum("Ft")[0], simp.extremum("Ft")[0]
    assert abs(phi_c - phi_s) < 2e-3
    assert abs(ft_c - ft_s) < 0.01 * ft_c
    assert phi_c == pytest.approx(0.069, abs=2e-3)  # Table 7.2, run 8
    assert ft_c == pytest.approx(1556, rel=0.01)


@pytest.mark.slow
def test_stiff_integrators_agree_on_run_8(params):
    # Run 8 (complete model, burst) shortened to 0.6 s. Measured min phi: Radau 0.06868131, BDF 0.06868130,
    # LSODA 0.06868130 (spread 1.4e-8 rad), at t = 0.24490 s.
    mins = [burst_run("complete", params, method=m).extremum("phi", "min") for m in ("Radau", "BDF", "LSODA")]
    phis = [m[0] for m in mins]
    assert max(phis) - min(phis) < 1e-5
    assert max(m[1] for m in mins) - min(m[1] for m in mins) < 1e-4
    assert phis[0] == pytest.approx(0.0687, abs=1e-3)


# --- simulate: bad input and failure -------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(t_final=0.0), "t_final must be a finite time > t0"),
        (dict(t_final=-1.0), "t_final must be a finite time > t0"),
        (dict(t_final=math.nan), "t_final must be a finite time > t0"),
        (dict(t_final=0.1, x0=np.zeros(5)), "x0 must be 6 finite values"),
        (dict(t_final=0.1, x0=np.zeros((6, 1))), "x0 must be 6 finite values"),
        (dict(t_final=0.1, x0=np.array([1.0, 0, 0, 0.09, 0, math.nan])), "x0 must be 6 finite values"),
        (dict(t_final=0.1, method="RK45"), "method must be one of BDF, Radau, LSODA"),
    ],
)
def test_simulate_rejects_bad_input(params, kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate(MODELS["complete"], params, Burst(), **kwargs)


@pytest.mark.parametrize("method", ["BDF", "Radau"])
def test_simulation_failed_carries_the_integrators_message(params, method):
    # An honest failure: at t0 = 1e12 s float64 times are 1.2e-4 s apart, coarser than the steps the stiff
    # muscle mode needs, so the integrator gives up on its first step.
    t0 = 1e12
    with pytest.raises(SimulationFailed, match=f"complete: {method} stopped at t = .*less than spacing between"):
        simulate(MODELS["complete"], params, Burst(t0, t0 + 0.2), t0 + 0.6, t0=t0, method=method)


# --- controls ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Burst(0.2, 0.1), "Burst: t_off must be >= t_on"),
        (lambda: Burst(0.0, 0.2, level=1.5), "must lie in \\[0, 1\\]"),
        (lambda: PiecewiseConstant(np.array([0.0, 0.1, 0.2]), np.array([0.5, 1.2])), "must lie in \\[0, 1\\], got 1.2"),
        (lambda: PiecewiseConstant(np.array([0.0, 0.1, 0.2]), np.array([-0.1, 0.5])), "got -0.1"),
        (lambda: PiecewiseConstant(np.array([0.0, 0.1]), np.array([0.5, 0.5])), "must have 1 entries"),
        (lambda: PiecewiseConstant(np.array([0.0, 0.0, 0.1]), np.array([0.5, 0.5])), "strictly increasing"),
        (lambda: PiecewiseLinear(np.array([0.0, 0.1]), np.array([0.0, 2.0])), "must lie in \\[0, 1\\]"),
    ],
)
def test_controls_reject_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_burst_values_and_breakpoints():
    b = Burst(0.05, 0.2, level=0.8)
    assert b.breakpoints() == (0.05, 0.2)
    assert [b(t) for t in (0.0, 0.05, 0.1, 0.1999, 0.2, 0.3)] == [0.0, 0.8, 0.8, 0.8, 0.0, 0.0]


def test_piecewise_constant_value_on_each_segment():
    pc = PiecewiseConstant(np.array([0.0, 0.1, 0.3, 0.5]), np.array([0.2, 1.0, 0.0]))
    assert pc.breakpoints() == (0.0, 0.1, 0.3, 0.5)
    times = [-0.1, 0.0, 0.05, 0.0999, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    # At a breakpoint, the segment that starts there; 0 outside [t0, t_end].
    assert [pc(t) for t in times] == [0.0, 0.2, 0.2, 0.2, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]


def test_piecewise_linear_interpolates_and_holds_the_ends():
    pl = PiecewiseLinear(np.array([0.0, 0.1, 0.3]), np.array([0.0, 1.0, 0.5]))
    got = [pl(t) for t in (-0.1, 0.0, 0.025, 0.1, 0.2, 0.25, 0.3, 0.4)]
    np.testing.assert_allclose(got, [0.0, 0.0, 0.25, 1.0, 0.75, 0.625, 0.5, 0.5], rtol=0, atol=1e-15)


def test_simulation_follows_a_piecewise_constant_input(params):
    pc = PiecewiseConstant(np.array([0.0, 0.1, 0.3]), np.array([0.2, 1.0]))
    tr = simulate(MODELS["minimal"], params, pc, 0.4)
    assert tr.t[0] == 0.0 and tr.t[-1] == 0.4 and 0.1 in tr.t and 0.3 in tr.t  # restarts at the breakpoints
    inside = (tr.t != 0.1) & (tr.t != 0.3)
    expected = np.where(tr.t < 0.1, 0.2, np.where(tr.t < 0.3, 1.0, 0.0))
    np.testing.assert_array_equal(tr.inputs["n"][inside], expected[inside])
    np.testing.assert_array_equal(tr.inputs["n"][inside], [pc(t) for t in tr.t[inside]])
    # Exactly at a breakpoint the recorded n is the value of the segment that ends there (0.2 at 0.1 s, 1 at
    # 0.3 s), while pc(t) gives the segment that starts there; only n is affected (the state is shared).
