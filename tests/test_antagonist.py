"""The hamstrings antagonist (spec antagonist.md, issue 14): off it changes nothing, on it is the quadriceps' unit
with the hamstrings' numbers, flexing the knee through the path ``l0_h − r_h·φ``."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from dynamics import MODELS, Burst, Hamstrings, KneeParameters, get_model, ode_function, outputs_function, simulate
from dynamics import components as C
from problems.thesis import RUNS, run_thesis
from problems.thesis.measure import measure

REFERENCE = json.loads((Path(__file__).parent / "data" / "thesis_runs_before_antagonist.json").read_text())
"""The thesis runs' table quantities measured by ``kneeocp reproduce`` before the antagonist existed (commit
57315da): the same integrator on the same expression graph must give them to rounding."""


@pytest.mark.slow
@pytest.mark.parametrize("number", sorted(int(k) for k in REFERENCE["runs"]))
def test_off_the_thesis_runs_are_unchanged(number):
    ref = REFERENCE["runs"][str(number)]
    _, traj = run_thesis(number)
    got = measure(traj)
    for key in ("max_speed", "max_Ft", "extension", "final_angle"):
        assert got[key] == pytest.approx(ref[key], rel=1e-12, abs=1e-12), (number, key)
    assert RUNS[number].model_name == ref["model"]


def test_the_parameters_are_settable_by_name_and_validated():
    p = KneeParameters().replace(Fmax_h=1548.0, r_h=0.03)
    assert (p.Fmax_h, p.r_h) == (1548.0, 0.03)
    with pytest.raises(KeyError, match="unknown parameter 'Fmaxx_h'"):
        KneeParameters().replace(Fmaxx_h=1.0)
    with pytest.raises(ValueError, match="KneeParameters.Fmax_h must be > 0 N"):
        KneeParameters(Fmax_h=0.0)
    with pytest.raises(ValueError, match="KneeParameters.lmc_h must be > lms_h"):
        KneeParameters(lmc_h=0.1)


def test_the_derived_constants_come_out_at_the_spec_values():
    # spec antagonist.md: Ftc_h 119.25 N, ltc_h 0.274761 m (continuity of Kt_h and of the tendon curve); Fmc_h
    # 41.42 N in the spec's table, 41.38 N from its rounded kmi_h, kme_h (0.1 %), by the quadriceps' same rules
    h = Hamstrings(KneeParameters())
    assert h.Ftc == pytest.approx(119.25, abs=0.005)
    assert h.ltc == pytest.approx(0.274761, abs=5e-7)
    assert h.Fmc == pytest.approx(41.42, rel=2e-3)
    # hanging, the hamstrings sit at optimal length with a slack tendon: l0_h − r_h·π/2 = lmopt_h + lts_h (to the
    # 4 digits of the spec's l0_h)
    p = KneeParameters()
    assert p.l0_h - p.r_h * math.pi / 2 == pytest.approx(p.lmopt_h + p.lts_h, abs=5e-5)


@pytest.mark.parametrize("name", list(MODELS))
def test_the_model_gains_the_hamstrings_states_input_and_outputs(name):
    base, model = MODELS[name], get_model(name, antagonist=True)
    assert model.name == f"{name}+hamstrings" and get_model(model.name) == model and model != base
    assert model.state_names == (*base.state_names, *(f"{s}_h" for s in base.state_names[2:]))
    assert len(model.state_names) == {"complete": 10, "simplified_complete": 8, "reduced": 6, "minimal": 4}[name]
    assert model.input_names == ("n", "n_h")
    assert {"Ft_h", "Fact_h", "Fp_h", "Mt_h"} <= set(model.output_names)
    assert all(model.unit(q) for q in model.quantity_names)
    x0 = model.rest_state(KneeParameters())
    assert x0[model.index("phi")] == pytest.approx(math.pi / 2)
    if "lm_h" in model.state_names:
        assert x0[model.index("lm_h")] == KneeParameters().lms_h  # at optimal length, lms_h = lmopt_h


def test_the_hamstrings_flex_the_knee_with_moment_arm_r_h():
    # reduced model, Ft_h a state: adding a tendon force F to the hamstrings adds r_h·F/J to φ̈ (flexing, φ grows)
    p = KneeParameters()
    model = get_model("reduced", antagonist=True)
    f = ode_function(model)
    x = model.rest_state(p)
    x[model.index("phi")] = 1.0
    base = float(f(x, [0.0, 0.0], p.vector())[1])
    x[model.index("Ft_h")] = 50.0
    with_force = float(f(x, [0.0, 0.0], p.vector())[1])
    assert with_force - base == pytest.approx(p.r_h * 50.0 / p.J, rel=1e-12)


def test_the_hamstrings_path_shortens_as_the_knee_flexes():
    # minimal model: lm_h = l0_h − r_h·φ − lts_h and l̇m_h = −r_h·φ̇ (rigid tendon)
    p = KneeParameters()
    model = get_model("minimal", antagonist=True)
    fo = outputs_function(model)
    names = model.output_names
    x = model.state(phi=0.4, phi_dot=-3.0)
    out = dict(zip(names, (float(v) for v in fo(x, [0.0, 0.0], p.vector())), strict=True))
    assert out["lm_h"] == pytest.approx(p.l0_h - p.r_h * 0.4 - p.lts_h, rel=1e-14)
    assert out["lm_dot_h"] == pytest.approx(-p.r_h * -3.0, rel=1e-14)  # extending: the hamstrings lengthen
    assert out["lm"] == pytest.approx(p.l0 + p.rp * 0.4 - p.lts, rel=1e-14)  # the quadriceps' path grows


def test_a_silent_antagonist_costs_extension_on_the_minimal_model():
    # spec antagonist.md: with the thesis' 0.2 s burst the extension reached is about 0.099 rad instead of 0.055
    p = KneeParameters()
    without = simulate(MODELS["minimal"], p, Burst(0.0, 0.2), 3.0).summary()["min_angle"]
    silent = simulate(get_model("minimal", antagonist=True), p, {"n": Burst(0.0, 0.2)}, 3.0)
    assert without == pytest.approx(0.055, abs=0.001)
    assert silent.summary()["min_angle"] == pytest.approx(0.099, abs=0.001)  # measured 0.09875 rad
    assert np.all(silent.inputs["n_h"] == 0.0) and np.max(silent["Ft_h"]) > 50.0  # passive tension, no input


def test_complete_and_simplified_complete_agree_with_the_antagonist_as_without():
    # thesis: the two models with muscle mass agree (run 8 vs its simplified twin); with the silent hamstrings the
    # extensions reached differ by 5.7e-4 rad (measured), without them by 5.2e-4 rad
    p, burst = KneeParameters(), {"n": Burst(0.0, 0.2)}
    gaps = []
    for antagonist in (False, True):
        a = simulate(get_model("complete", antagonist), p, burst, 1.0).summary()["min_angle"]
        b = simulate(get_model("simplified_complete", antagonist), p, burst, 1.0).summary()["min_angle"]
        gaps.append(abs(a - b))
    assert gaps[0] < 1e-3 and gaps[1] < 1e-3


def test_an_active_antagonist_brakes_the_extension():
    # both muscles: a hamstrings burst after the quadriceps' stops the leg earlier (larger smallest angle)
    p = KneeParameters()
    model = get_model("minimal", antagonist=True)
    silent = simulate(model, p, {"n": Burst(0.0, 0.2)}, 1.0).summary()["min_angle"]
    braked = simulate(model, p, {"n": Burst(0.0, 0.2), "n_h": Burst(0.15, 0.3)}, 1.0).summary()["min_angle"]
    assert braked > silent + 0.05


@pytest.mark.parametrize("name", ["complete", "simplified_complete", "reduced"])
def test_the_passive_initial_state_is_the_hamstrings_static_balance(name):
    # spec antagonist.md: from phi = 0 the hamstrings are stretched; Ft_h = Fp_h(lm_h), lm_h + lt_h(Ft_h) = l0_h
    p = KneeParameters()
    model = get_model(name, antagonist=True)
    x0 = model.passive_state(p)
    h = Hamstrings(p)
    lm_h = x0[model.index("lm_h")] if "lm_h" in model.state_names else None
    Ft_h = x0[model.index("Ft_h")] if "Ft_h" in model.state_names else None
    if lm_h is None:  # reduced: lm_h follows from Ft_h
        lm_h = p.l0_h - float(C.tendon_length(Ft_h, h))
    Fp = float(C.parallel_force(lm_h, h))
    assert lm_h + float(C.tendon_length(Fp, h)) == pytest.approx(p.l0_h, abs=1e-12)
    assert lm_h > p.lmc_h  # stretched past the linear region of the parallel spring
    if Ft_h is not None:
        assert Ft_h == pytest.approx(Fp, rel=1e-12)


# --- the command line and the two-input optimum --------------------------------------------------------------


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["simulate", "--model", "minimal", "--antagonist-burst", "0.1", "0.2"],
            "--antagonist-burst needs --antagonist",
        ),
        (["solve", "min-time", "--model", "minimal", "--bound", "n_h=0:0"], "has no quantity 'n_h'"),
        (["solve", "min-time", "--model", "minimal", "--antagonist", "--set", "Fmax_hh=1"], "unknown parameter"),
        (["solve", "min-time", "--model", "minimal", "--antagonist", "--bound", "n_h=1:0"], "LO 1 > HI 0"),
        (["solve", "min-time", "--model", "minimal", "--antagonist", "--target-angle", "1.6"], "must lie in [0, pi/2)"),
    ],
)
def test_bad_antagonist_input_is_a_one_line_error(argv, message, capsys):
    from problems.cli import main

    assert main([*argv, "--quiet"] if argv[0] == "solve" else argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_simulate_reports_the_antagonist_force(tmp_path):
    from problems.cli import main

    out = tmp_path / "s.json"
    assert main(["simulate", "--model", "minimal", "--antagonist", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["model"] == "minimal+hamstrings" and data["min_angle"] == pytest.approx(0.0987, abs=5e-4)
    assert data["peak_antagonist_force"] == pytest.approx(82.1, abs=0.5)  # passive: Fp_h + Fd_h, n_h = 0
    assert data["peak_tendon_force"] == pytest.approx(2191.0, abs=1.0)  # the quadriceps' key keeps its meaning


@pytest.mark.slow
def test_the_free_antagonist_is_no_slower_than_the_silent_one():
    # minimal model, full extension: with the hamstrings free the optimum contains the silent one, so T can only
    # be shorter (measured 0.381178 against 0.381712 s at N = 100); the replay lands on the optimiser's angle
    from ocp import CollocationOptions, IpoptSettings, replay, solve
    from problems.min_time import min_time_extension

    options = CollocationOptions(n_intervals=100, ipopt=IpoptSettings(print_level=0))
    problem = min_time_extension("minimal+hamstrings")
    free = solve(problem, options)
    silent = solve(dataclasses.replace(problem, bounds={"n_h": (0.0, 0.0)}), options)
    assert free.t_final <= silent.t_final * (1 + 1e-6)
    assert free.t_final == pytest.approx(0.3812, abs=5e-4)
    assert np.all(silent.inputs["n_h"] == 0.0)
    for sol in (free, silent):
        rep = replay(sol)
        assert abs(rep.final_angle_error) < 1e-4 and rep.min_phi >= 0.0
