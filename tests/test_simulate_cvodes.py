"""The cvodes backend of ``dynamics.simulate`` against the scipy integrators, its dense output and its failures.

Agreement bar on the thesis' table quantities (issue "Performance", item 3): 0.1 % on Max V and Max Ft, 0.2 mrad on
the extension ``min φ`` — a tenth of the spec's bar against the thesis. Run 22 is compared with Radau because LSODA
stalls on it (docs/decisions.md).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from dynamics import Burst, FunctionControl, PiecewiseLinear, SimulationFailed, Trajectory, get_model, simulate
from dynamics.integrators import CVODES_OUTPUT_STEP
from dynamics.simulate import DEFAULT_METHOD
from problems.thesis import measure, run_thesis

LSODA_STALLS = (4, 6, 22)
"""Runs on which LSODA stalls (docs/decisions.md): compared with Radau instead."""
RELATIVE = 1e-3
EXTENSION = 2e-4


@functools.cache
def simulated(number: int, method: str) -> Trajectory:
    return run_thesis(number, method=method)[1]


@pytest.mark.parametrize("number", [8, 2, 10, pytest.param(22, marks=pytest.mark.slow)])
def test_cvodes_agrees_with_scipy_on_thesis_runs(number: int) -> None:
    reference = "Radau" if number in LSODA_STALLS else "LSODA"
    cv, ref = measure(simulated(number, "cvodes")), measure(simulated(number, reference))
    for q in ("max_speed", "max_Ft"):
        assert abs(cv[q] / ref[q] - 1.0) < RELATIVE, f"run {number} {q}: cvodes {cv[q]}, {reference} {ref[q]}"
    assert abs(cv["extension"] - ref["extension"]) < EXTENSION
    assert abs(cv["final_angle"] - ref["final_angle"]) < EXTENSION


def test_cvodes_is_the_default_and_reports_its_statistics() -> None:
    assert DEFAULT_METHOD == "cvodes"
    traj = simulated(8, "cvodes")
    assert traj.method == "cvodes" and traj.message == "reached the final time"  # no fallback, no restart
    assert traj.n_steps > 100 and traj.nfev >= traj.n_steps and traj.njev > 0 and traj.nlu > 0
    assert {"netfails", "nniters", "nncfails"} <= set(traj.stats)
    # samples: the output grid, at most CVODES_OUTPUT_STEP apart, and restarting at the burst's end
    assert np.all(np.diff(traj.t) > 0) and np.max(np.diff(traj.t)) <= CVODES_OUTPUT_STEP * (1 + 1e-9)
    assert traj.t[0] == 0.0 and traj.t[-1] == 3.0 and 0.2 in traj.t


def test_hermite_dense_output_follows_the_samples_and_the_model() -> None:
    traj = simulated(8, "cvodes")
    picks = traj.t[::97]
    np.testing.assert_allclose(traj.state_at(picks), np.vstack(list(traj.states.values()))[:, ::97], rtol=1e-12)
    # between samples, against LSODA's own dense output (smooth part of the motion)
    lsoda = simulated(8, "LSODA")
    tt = np.linspace(0.05, 2.9, 157)
    scale = np.array([1.0, 10.0, 1000.0, 0.1, 0.5, 1.0])[:, None]
    assert np.max(np.abs(traj.state_at(tt) - lsoda.state_at(tt)) / scale) < 1e-5
    # value_at by name: at a sample it is the stored state and output; between samples LSODA's (another integrator)
    k = int(np.searchsorted(traj.t, 1.0))
    assert traj.value_at("phi", traj.t[k]) == pytest.approx(traj.states["phi"][k], rel=1e-12)
    assert traj.value_at("Fact", traj.t[k]) == pytest.approx(traj.outputs["Fact"][k], rel=1e-9)
    assert traj.value_at("phi", 1.0) == pytest.approx(lsoda.value_at("phi", 1.0), abs=1e-5)
    assert traj.value_at("Mt", 0.1) == pytest.approx(traj.params.rp * traj.value_at("Ft", 0.1), rel=1e-12)
    # outputs (evaluated on first access) agree with the scipy path's at the sample both have: the burst's end
    i, j = int(np.flatnonzero(traj.t == 0.2)[0]), int(np.flatnonzero(lsoda.t == 0.2)[0])
    for name in ("Kt", "Fact", "phi_ddot"):
        assert traj.outputs[name][i] == pytest.approx(lsoda.outputs[name][j], rel=1e-6)
    assert set(traj.columns()) >= {"t", "phi", "n", "Kt", "phi_ddot"}


def test_piecewise_linear_input_is_integrated_by_cvodes() -> None:
    model = get_model("minimal")
    ramp = PiecewiseLinear(np.array([0.0, 0.1, 0.3]), np.array([0.0, 1.0, 0.0]))
    cv = simulate(model, control=ramp, t_final=0.6)
    ref = simulate(model, control=ramp, t_final=0.6, method="LSODA")
    assert cv.method == "cvodes"
    np.testing.assert_allclose(
        cv.inputs["n"][cv.t <= 0.3], np.interp(cv.t[cv.t <= 0.3], ramp.t, ramp.values), atol=1e-12
    )
    assert cv.extremum("phi", "min")[0] == pytest.approx(ref.extremum("phi", "min")[0], abs=1e-6)


def test_a_callable_input_goes_to_the_fallback() -> None:
    model = get_model("minimal")
    fn = FunctionControl(lambda t: 0.5 * (1.0 + math.sin(20.0 * t)))
    traj = simulate(model, control=fn, t_final=0.1, fallback="LSODA")
    assert traj.method == "LSODA" and "affine" in traj.message
    with pytest.raises(ValueError, match="affine between breakpoints"):
        simulate(model, control=fn, t_final=0.1, fallback=None)
    with pytest.raises(ValueError, match="fallback must be"):
        simulate(model, control=fn, t_final=0.1, fallback="cvodes")


def test_a_failing_cvodes_integration_raises_simulation_failed() -> None:
    """Sustained full activation of the complete model: at full extension the fibre velocity comes to rest where
    the force-velocity cube root's slope is infinite, Newton's method on the cube root diverges and CVODES runs out
    of steps; without a fallback that is a SimulationFailed with CasADi's message."""
    model = get_model("complete")
    with pytest.raises(SimulationFailed, match=r'cvodes failed on \[0, 0.4\] s: .*CVode returned "CV_TOO_MUCH_WORK"'):
        simulate(model, control=Burst(0.0, 1.0), t_final=0.4, method="cvodes", fallback=None)


def test_cvodes_adams_method_finishes_the_segment_bdf_fails_on() -> None:
    """The retry before the scipy fallback (docs/decisions.md#cvodes-adams-retry): on [0, 0.4] s of full activation
    BDF runs out of steps and CVODES' Adams method at a thousandth of the tolerances finishes; its deepest extension
    is pure Radau's to 1e-9 rad (measured 5.8e-11 rad)."""
    model = get_model("complete")
    traj = simulate(model, control=Burst(0.0, 1.0), t_final=0.4)
    assert traj.method == "cvodes+Adams"
    assert "[0, 0.4] s with cvodes' Adams method after complete: cvodes failed" in traj.message
    assert "CV_TOO_MUCH_WORK" in traj.message
    ref = simulate(model, control=Burst(0.0, 1.0), t_final=0.4, method="Radau")
    assert ref.method == "Radau"
    assert traj.extremum("phi", "min")[0] == pytest.approx(ref.extremum("phi", "min")[0], abs=1e-9)


@pytest.mark.slow
def test_the_fallback_reintegrates_the_segment_adams_fails_on_too() -> None:
    """Held at full extension for 1 s, Adams runs out of steps too and Radau re-integrates the segment; its deepest
    extension (at 0.277 s) is the Adams run's of the first 0.4 s to 1e-9 rad (measured 5.8e-11 rad)."""
    model = get_model("complete")
    traj = simulate(model, control=Burst(0.0, 1.0), t_final=1.0)
    assert traj.method == "cvodes+Radau"
    assert "[0, 1] s with Radau after complete: cvodes failed" in traj.message
    assert "then complete: cvodes (Adams) failed on [0, 1] s" in traj.message
    short = simulate(model, control=Burst(0.0, 1.0), t_final=0.4)
    assert short.method == "cvodes+Adams"
    (phi, t), (phi_short, _) = traj.extremum("phi", "min"), short.extremum("phi", "min")
    assert t == pytest.approx(0.2766, abs=1e-4)
    assert phi == pytest.approx(phi_short, abs=1e-9)
