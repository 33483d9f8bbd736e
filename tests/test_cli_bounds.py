"""``--bound``, ``--target-angle`` and ``--effort`` (issue 14, item 3): the settings every registered problem takes,
their one-line usage errors, and what they do to the optima (numbers measured on the minimal and reduced
models at N = 100 unless said, with ``kneeocp solve ... --quiet --json``)."""

from __future__ import annotations

import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from dynamics import KneeParameters
from ocp import Lagrange, MaximizeFinalOutput, MinimizeFinalTime, Solution, WeightedSum
from problems.cli import main
from problems.max_force import TIE_WEIGHT
from problems.registry import PROBLEMS
from problems.settings import BoundError, ProblemSettings, effort_weight, with_effort

MIN_TIME_T = 0.25606911669277016
"""[s] min-time on the minimal model, default options (39 iterations): unchanged by the new options' defaults. Bit
for bit on one CPU; another CPU's linear algebra rounds differently (0.2560691167417997 s on an AMD EPYC, 2e-10
relative; docs/decisions.md#cpu-dependence), so the bits are compared within one run."""

CPU_SPREAD = 1e-8
"""Relative: how far a stored mesh optimum may move on another CPU (measured 2e-10 on the minimal model)."""


def _solve(tmp_path: Path, *flags: str, problem: str = "min-time", model: str = "minimal") -> tuple[dict, Solution]:
    out, npz = tmp_path / "sol.json", tmp_path / "sol.npz"
    assert main(["solve", problem, "--model", model, "--quiet", "--json", str(out), "--save", str(npz), *flags]) == 0
    return json.loads(out.read_text()), Solution.load(str(npz))


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["solve", "min-time", "--bound", "zz=0:1"], ["--bound zz", "complete model", "phi, phi_dot, Ft, lm"]),
        (["solve", "min-time", "--bound", "n=0.8:0.1"], ["--bound n", "LO 0.8 > HI 0.1"]),
        (["solve", "min-time", "--bound", "n=0:x"], ["--bound n", "'x' is not a number"]),
        (["solve", "min-time", "--bound", "n=nan:1"], ["--bound n", "finite"]),
        (["solve", "min-time", "--bound", "n=0.5"], ["--bound expects NAME=LO:HI"]),
        (["solve", "min-time", "--bound", "n=:"], ["--bound n", "LO, HI or both"]),
        (["solve", "min-time", "--bound", "n=0:1", "--bound", "n=0:0.5"], ["--bound n", "given twice"]),
        (["solve", "min-time", "--bound", "n=2:3"], ["--bound n=2:3", "[0, 1]"]),
        (["solve", "max-force", "--variant", "extension", "--bound", "phi_dot=1:2"], ["--bound phi_dot=1:2", "0]"]),
        (["solve", "min-time", "--target-angle", "1.6"], ["--target-angle", "[0, pi/2)"]),
        (["solve", "min-time", "--target-angle", str(math.pi / 2)], ["--target-angle", "[0, pi/2)"]),
        (["solve", "min-time", "--target-angle", "-0.1"], ["--target-angle", "[0, pi/2)"]),
        (["solve", "min-time", "--target-angle", "nan"], ["--target-angle", "[0, pi/2)"]),
        (["solve", "max-force", "--target-angle", "0.2"], ["--target-angle"]),
        (["compare", "max-force", "--target-angle", "0.2"], ["--target-angle", "min-time"]),
        (["solve", "min-time", "--effort", "-1"], ["--effort", ">= 0"]),
        (["solve", "min-time", "--effort", "nan"], ["--effort", ">= 0"]),
        (["solve", "min-time", "--effort", "x"], ["--effort", "invalid float"]),
        (["sweep", "min-time", "--vary", "Fmax=1000:2000:2", "--bound", "zz=0:1"], ["--bound zz"]),
        (["compare", "min-time", "--models", "complete", "minimal", "--bound", "lt=0:1"], ["--bound lt", "minimal"]),
    ],
)
def test_bad_input_is_one_line_naming_the_option(
    argv: list[str], names: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("kneeocp: error: ")
    for name in names:
        assert name in err


def test_default_settings_leave_the_problems_as_they_were() -> None:
    p = KneeParameters()
    mt = PROBLEMS["min-time"].build("minimal", p, "", None)
    assert mt.objective == MinimizeFinalTime() and mt.bounds == {} and mt.terminal == {"phi": 0.0, "phi_dot": 0.0}
    ext = PROBLEMS["max-force"].build("minimal", p, "extension", None, ProblemSettings())
    assert ext.objective == MaximizeFinalOutput("Ft", time_weight=TIE_WEIGHT) and ext.bounds == {"phi_dot": (None, 0)}


def test_settings_reach_the_problem() -> None:
    settings = ProblemSettings(target_angle=0.4, bounds={"Ft": (None, 3000.0), "phi_dot": (-5.0, None)}, effort=2.0)
    mt = PROBLEMS["min-time"].build("reduced", KneeParameters(), "", None, settings)
    assert mt.terminal["phi"] == 0.4 and mt.bounds == settings.bounds
    n_terms = (1.0, MinimizeFinalTime()), (2.0, Lagrange("n"))
    assert mt.objective == WeightedSum(n_terms) and effort_weight(mt.objective, ("n",)) == 2.0
    # a bound on a quantity the problem already bounds is the intersection (extension: phi_dot <= 0)
    ext = PROBLEMS["max-force"].build(
        "minimal", KneeParameters(), "extension", None, ProblemSettings(bounds={"phi_dot": (-3.0, 1.0)})
    )
    assert ext.bounds == {"phi_dot": (-3.0, 0.0)}
    with pytest.raises(BoundError, match="bound n=2:3"):
        PROBLEMS["min-time"].build("minimal", KneeParameters(), "", None, ProblemSettings(bounds={"n": (2.0, 3.0)}))
    with pytest.raises(ValueError, match="target angle is a min-time setting"):
        PROBLEMS["max-force"].build("minimal", KneeParameters(), "peak", None, ProblemSettings(target_angle=0.1))


def test_effort_enters_every_input_and_a_maximum_negated() -> None:
    two = with_effort(MaximizeFinalOutput("Ft"), ("n", "n_h"), 0.5)
    assert isinstance(two, WeightedSum) and [o for _, o in two.terms[1:]] == [Lagrange("n"), Lagrange("n_h")]
    assert effort_weight(two, ("n", "n_h")) == 0.5 and effort_weight(MinimizeFinalTime(), ("n",)) == 0.0
    assert with_effort(MinimizeFinalTime(), ("n",), 0.0) == MinimizeFinalTime()


@pytest.mark.slow
def test_defaults_are_bit_identical(tmp_path: Path) -> None:
    from ocp import CollocationOptions, IpoptSettings
    from ocp.solve import solve
    from problems.min_time import min_time_extension

    data, _ = _solve(tmp_path)
    # the options' defaults change nothing: the same bits as the library's solve without them, in this run
    plain = solve(min_time_extension("minimal"), CollocationOptions(ipopt=IpoptSettings(print_level=0)))
    assert data["final_time"] == plain.t_final and data["iterations"] == plain.iterations  # 39 on two CPUs
    assert data["final_time"] == pytest.approx(MIN_TIME_T, rel=CPU_SPREAD)
    assert data["bounds"] == {} and data["effort"] == 0.0
    assert data["effort_integral"] == pytest.approx(0.233055, rel=1e-5)  # measured 0.23305472596


@pytest.mark.slow
@pytest.mark.parametrize(
    ("limit", "target", "t_free", "t_bounded"),
    [
        # a constant n = 0.8 holds the minimal model's leg at >= 0.016 rad, so n <= 0.8 cannot reach phi = 0
        # (IPOPT: Infeasible_Problem_Detected): n <= 0.8 is tested with a 0.1 rad target, n <= 0.9 to full extension
        (0.8, 0.1, 0.234477, 0.261411),
        (0.9, 0.0, MIN_TIME_T, 0.286371),
    ],
)
def test_input_bound_slows_the_extension(
    tmp_path: Path, limit: float, target: float, t_free: float, t_bounded: float
) -> None:
    data, sol = _solve(tmp_path, "--bound", f"n=0:{limit}", "--target-angle", str(target))
    assert data["success"] and data["bounds"] == {"n": [0.0, limit]}
    assert data["final_time"] == pytest.approx(t_bounded, rel=1e-4)
    assert data["final_time"] > t_free * 1.1
    # IPOPT relaxes bounds by its bound_relax_factor (1e-8, measured 0.8 + 9.3e-9); ocp/solve.py clips the
    # returned inputs to the problem's bounds, so none is above the limit
    assert sol.inputs["n"].max() <= limit + 1e-12


@pytest.mark.slow
def test_tendon_force_bound_holds_at_the_mesh_points(tmp_path: Path) -> None:
    # the unbounded reduced optimum peaks at 1574.5 N (T = 0.248425 s); Ft <= 1500 N costs 0.6 ms
    data, sol = _solve(tmp_path, "--bound", "Ft=:1500", model="reduced")
    assert data["success"] and data["bounds"] == {"Ft": [None, 1500.0]}
    assert data["final_time"] == pytest.approx(0.249022, rel=1e-4)
    assert sol.output("Ft").max() <= 1500.0 + 1e-3  # measured 1500.0000059 N at the nodes
    assert sol.outputs_at(sol.t_points)["Ft"].max() <= 1500.0 + 1e-3  # 1500.000014 N at the collocation points


@pytest.mark.slow
def test_effort_lowers_the_input_integral_and_adds_to_min_time(tmp_path: Path) -> None:
    free, _ = _solve(tmp_path)
    data, _ = _solve(tmp_path, "--effort", "1")
    # measured: integral of n^2 dt 0.233 s -> 0.144 s, T 0.25607 s -> 0.28608 s
    assert data["effort"] == 1.0 and data["effort_integral"] < 0.7 * free["effort_integral"]
    assert data["final_time"] > free["final_time"]
    # the objective is the NLP's, on IPOPT's inputs; effort_integral is on the inputs clipped to [0, 1] (up to 1e-8
    # outside): measured relative difference 4e-9
    assert data["objective"] == pytest.approx(data["final_time"] + 1.0 * data["effort_integral"], rel=1e-7)


@pytest.mark.slow
def test_effort_is_subtracted_from_a_maximum(tmp_path: Path) -> None:
    data, sol = _solve(tmp_path, "--effort", "1000", "--starts", "1", "--nodes", "40", problem="max-force")
    peak = float(sol.output("Ft", np.array([sol.t_final]))[0]) - TIE_WEIGHT * sol.t_final
    # the weighted sum is minimised: -(Ft(T) - T) + W * integral; measured -2186.12 = -2188.85 + 2.73
    assert data["objective"] == pytest.approx(-peak + 1000.0 * data["effort_integral"], rel=1e-7)  # measured 2e-11
    assert data["objective"] < 0


@pytest.mark.slow
def test_target_angle_is_reached_at_rest(tmp_path: Path) -> None:
    data, sol = _solve(tmp_path, "--target-angle", "0.3")
    assert data["success"] and data["terminal"] == {"phi": 0.3, "phi_dot": 0.0}
    assert data["final_time"] == pytest.approx(0.213796, rel=1e-4)  # faster than the full extension's 0.25607 s
    assert sol.states["phi"][-1] == pytest.approx(0.3, abs=1e-8)
    assert data["replay"]["final_angle"] == pytest.approx(0.3, abs=1e-4)  # measured error 3.45e-5 rad
    assert data["replay"]["min_angle"] >= 0.3 - 1e-4


def test_settings_cross_process_boundaries() -> None:
    settings = ProblemSettings(bounds={"Ft": (None, 1500.0)}, effort=0.5)
    assert pickle.loads(pickle.dumps(settings)) == settings  # a sweep ships its StudySpec to worker processes


@pytest.mark.slow
def test_compare_takes_and_records_the_settings(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    argv = ["compare", "min-time", "--models", "minimal", "--nodes", "20", "--bound", "n=0:0.9", "--out", str(out)]
    assert main([*argv, "--target-angle", "0.2", "--effort", "0.1"]) == 0
    spec = json.loads((out / "compare.json").read_text())["spec"]
    assert spec["settings"] == {"target_angle": 0.2, "bounds": {"n": [0.0, 0.9]}, "effort": 0.1}
