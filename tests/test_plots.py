"""Figures ready for a paper (issue 15, item 7 and the plot half of item 9): titles that name the problem, model,
mesh and result; units on every axis; one legend entry per model in its own style; failed sweep points drawn as
failures; log axes across decades; angles in degrees on request; the switch times and the replayed activation;
the convergence plot. Small meshes (N = 20) and synthetic study rows keep it fast."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine

from dynamics import MODELS, KneeParameters, simulate
from ocp import CollocationOptions, IpoptSettings, Solution, replay, solve
from ocp.replay import ReplayReport
from problems.cli import main
from problems.plots.convergence import convergence_figure
from problems.plots.solutions import comparison_figure, solution_figure
from problems.plots.style import MODEL_STYLES, error_floor, spans_decades, switch_times
from problems.plots.sweeps import sweep_figure
from problems.plots.tracking import tracking_figure
from problems.plots.trajectories import simulation_title, trajectory_figure
from problems.registry import PROBLEMS
from problems.studies.spec import StudySpec
from problems.thesis import get_run

UNIT = re.compile(r"\[[^\]]+\]|\([^)]*\)")
"""An axis label's unit: ``[rad]``, ``[-]`` or ``(s)``."""

DEG = 180.0 / math.pi


def _solve(model: str, problem: str = "min-time", variant: str = "") -> Solution:
    built = PROBLEMS[problem].build(model, KneeParameters(), variant, None)
    return solve(built, CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0)))


@pytest.fixture(scope="module")
def solutions() -> dict[str, Solution]:
    """Min-time on every model at N = 20 (about 0.3 s each)."""
    return {name: _solve(name) for name in MODELS}


@pytest.fixture(scope="module")
def complete(solutions: dict[str, Solution]) -> tuple[Solution, ReplayReport]:
    sol = solutions["complete"]
    return sol, replay(sol)


@pytest.fixture(scope="module")
def run8() -> Any:
    run = get_run(8)
    return run, simulate(run.model, run.params, run.control, run.duration, run.x0())


def _visible_axes(fig: Figure) -> list[Axes]:
    return [ax for ax in fig.axes if ax.get_visible()]


def _assert_units(fig: Figure) -> None:
    """Every visible axes has a y label with a unit; every x label shown has one; at least one x label."""
    xlabels = []
    for ax in _visible_axes(fig):
        assert UNIT.search(ax.get_ylabel()), f"y label without unit: {ax.get_ylabel()!r}"
        if ax.get_xlabel():
            assert UNIT.search(ax.get_xlabel()), f"x label without unit: {ax.get_xlabel()!r}"
            xlabels.append(ax.get_xlabel())
    assert xlabels


def _title(fig: Figure) -> str:
    return fig.get_suptitle()


# ------------------------------------------------------------------------------------------------ solve / replay


def test_solution_title_names_problem_model_mesh_and_result(complete: tuple[Solution, ReplayReport]) -> None:
    sol, rep = complete
    title = _title(solution_figure(sol, rep))
    for words in ("Minimum time", "complete model", "N = 20 LGR-3", f"T = {sol.t_final:.4f} s", sol.status):
        assert words in title


def test_max_force_title_gives_the_force_with_its_unit() -> None:
    sol = _solve("minimal", "max-force", "peak")
    title = _title(solution_figure(sol, None))
    ft = float(sol.output("Ft", np.array([sol.t_final]))[0])
    assert "Maximum force (peak), minimal model, N = 20 LGR-3" in title
    assert f"Ft(T) = {ft:.4g} N at T = {sol.t_final:.4f} s" in title


def test_solution_figure_has_units_and_no_band_under_the_title(complete: tuple[Solution, ReplayReport]) -> None:
    sol, rep = complete
    fig = solution_figure(sol, rep)
    _assert_units(fig)
    assert isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    title_bottom = fig._suptitle.get_window_extent(renderer).y0
    top_axes = fig.axes[0].get_tightbbox(renderer).y1
    assert 0 <= title_bottom - top_axes < 0.03 * fig.bbox.height  # the old layout left 5 % empty


def test_replay_error_axis_stops_a_decade_under_the_smallest_meaningful_error(
    complete: tuple[Solution, ReplayReport],
) -> None:
    sol, rep = complete
    ax = solution_figure(sol, rep).axes[4]
    i = rep.state_names.index("phi")
    err = np.abs(rep.replay_states[i] - rep.optimum_states[i])
    low, high = ax.get_ylim()
    assert ax.get_yscale() == "log"
    assert low == error_floor(err) and 1e-12 <= low < 1e-6  # never down to the 1e-16 of t = 0
    assert high > err.max()


def test_switch_times_are_marked_and_labelled(complete: tuple[Solution, ReplayReport]) -> None:
    sol, rep = complete
    fig = solution_figure(sol, rep)
    switches = switch_times(sol.t, sol.inputs["n"])
    assert switches  # the min-time optimum switches off before T
    for ax in fig.axes:
        vertical = [ln.get_xdata()[0] for ln in ax.lines if ln.get_linestyle() == ":" and len(ln.get_xdata()) == 2]
        assert all(any(abs(x - ts) < 1e-12 for x in vertical) for ts in switches)
    texts = [t.get_text() for t in fig.axes[2].texts]
    assert all(f"{ts:.4g} s" in texts for ts in switches)


def test_replayed_activation_is_drawn_next_to_the_optimisers(complete: tuple[Solution, ReplayReport]) -> None:
    sol, rep = complete
    lines = {ln.get_label(): ln for ln in solution_figure(sol, rep).axes[2].lines}
    replayed = lines["a (replay, exact model)"]
    assert "a (activation, optimum)" in lines
    np.testing.assert_array_equal(replayed.get_ydata(), rep.trajectory["a"])


def test_degrees_multiply_the_angle_data_by_180_over_pi(complete: tuple[Solution, ReplayReport]) -> None:
    sol, rep = complete
    rad, deg = solution_figure(sol, rep), solution_figure(sol, rep, degrees=True)
    for k, unit in ((0, "φ [deg]"), (1, "φ̇ [deg/s]")):
        np.testing.assert_allclose(deg.axes[k].lines[0].get_ydata(), rad.axes[k].lines[0].get_ydata() * DEG)
        assert deg.axes[k].get_ylabel() == unit
    np.testing.assert_array_equal(deg.axes[3].lines[0].get_ydata(), rad.axes[3].lines[0].get_ydata())  # Ft [N]
    assert deg.axes[4].get_ylabel() == "|Δφ| [deg]"


def test_switch_times_and_error_floor_on_known_data() -> None:
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    assert switch_times(t, np.array([1.0, 0.6, 0.4, 0.5])) == [2.0, 3.0]  # 0.6 -> 0.4 down, 0.4 -> 0.5 up
    assert switch_times(t, np.array([1.0, 1.0, 1.0, 1.0])) == []
    # largest 2e-4: errors under 2e-9 (span 1e-5) are not meaningful; smallest meaningful 3e-9 -> floor 1e-10
    assert error_floor(np.array([0.0, 1e-16, 3e-9, 2e-4])) == pytest.approx(1e-10)
    assert error_floor(np.zeros(3)) == 1e-12


# ------------------------------------------------------------------------------------------------ compare


def test_compare_legend_has_one_entry_per_model_in_cli_spelling_and_distinct_styles(
    solutions: dict[str, Solution],
) -> None:
    fig = comparison_figure(list(solutions.items()))
    assert len(fig.legends) == 1 and not any(ax.get_legend() for ax in fig.axes)  # one figure legend
    legend = fig.legends[0]
    texts = [t.get_text() for t in legend.get_texts()]
    assert [t.split(":")[0] for t in texts] == [name.replace("_", "-") for name in MODELS]
    assert all(f"T = {sol.t_final:.4f} s" in text for sol, text in zip(solutions.values(), texts, strict=True))
    handles = legend.legend_handles
    styles = {(h.get_color(), h.get_linestyle(), h.get_marker()) for h in handles}
    assert len(styles) == len(MODELS)
    # the complete model is drawn wider than the simplified complete one on top of it, so both stay visible
    assert MODEL_STYLES["complete"].linewidth > MODEL_STYLES["simplified_complete"].linewidth
    assert "Minimum time on 4 models, N = 20 LGR-3" in _title(fig)
    _assert_units(fig)


# ------------------------------------------------------------------------------------------------ sweep


def _rows(name: str, values: list[float], failed: set[float]) -> list[dict[str, Any]]:
    return [
        {name: v, "success": v not in failed, "objective": None if v in failed else 0.25 + 1e-3 * i}
        for i, v in enumerate(values)
    ]


MM = [0.05, 0.1, 0.5, 1.0, 5.0, 10.0, 50.0, 100.0]
"""The Mm sweep of the issue [kg]: 0.05 to 100 kg, more than three decades."""


def test_mm_sweep_has_a_log_axis_with_the_parameters_unit() -> None:
    fig = sweep_figure(_rows("Mm", MM, set()), ["Mm"], "T [s]")
    ax = fig.axes[0]
    assert ax.get_xscale() == "log" and ax.get_xlabel() == "Mm [kg]"
    lin = sweep_figure(_rows("Bm", [0.0, 250.0, 500.0, 750.0], set()), ["Bm"], "T [s]").axes[0]
    assert lin.get_xscale() == "linear" and lin.get_xlabel() == "Bm [N*s/m]"  # KneeParameters' metadata
    assert spans_decades(MM) and not spans_decades([1.0, 9.0])


def test_failed_sweep_point_is_a_labelled_cross_on_the_axis_not_a_value() -> None:
    fig = sweep_figure(_rows("Mm", MM, {50.0}), ["Mm"], "T [s]")
    ax = fig.axes[0]
    lines = {ln.get_label(): ln for ln in ax.lines}
    failed, converged = lines["failed"], lines["converged"]
    assert list(failed.get_xdata()) == [50.0] and list(failed.get_ydata()) == [0.0]
    assert failed.get_transform() == ax.get_xaxis_transform()  # y in axes units: the bottom edge, not a value
    assert 50.0 not in converged.get_xdata() and np.isfinite(converged.get_ydata()).all()
    assert "failed" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_sweep_title_and_objective_unit_from_the_spec() -> None:
    spec = StudySpec("min-time", nodes=30)
    fig = sweep_figure(_rows("Fmax", [100.0, 3913.0], {100.0}), ["Fmax"], "objective", spec, "minimal")
    assert "Minimum time, minimal model, N = 30 LGR-3: sweep of Fmax, 1/2 points converged" in _title(fig)
    assert fig.axes[0].get_ylabel() == "T [s]"
    force = sweep_figure(_rows("Bm", [0.0, 500.0], set()), ["Bm"], "objective", StudySpec("max-force"), "minimal")
    assert force.axes[0].get_ylabel().endswith("[N]")
    _assert_units(fig)


# ------------------------------------------------------------------------------------------------ convergence


def _convergence_result() -> dict[str, Any]:
    """A study result shaped as :func:`problems.studies.convergence.convergence` returns it (numbers made up)."""
    rows = []
    for scheme, c in (("lgr", 1e-2), ("hermite-simpson", 3e-2)):
        for n in (10, 20, 40, 80):
            ok = not (scheme == "hermite-simpson" and n == 10)
            rows.append(
                {
                    "scheme": scheme,
                    "nodes": n,
                    "success": ok,
                    "objective": 0.256 + c / n**3 if ok else None,
                    "replay_final_angle_error": c / n**2 if ok else None,
                }
            )
    schemes = {"lgr": {"observed_orders": [3.1, 3.2]}, "hermite-simpson": {"observed_orders": [3.5]}}
    return {"model": "minimal", "replay_tolerance": 1e-4, "rows": rows, "schemes": schemes}


def test_convergence_figure_is_log_log_with_a_legend_units_and_failures() -> None:
    fig = convergence_figure(_convergence_result(), StudySpec("min-time"))
    obj, rep = fig.axes
    assert obj.get_xscale() == obj.get_yscale() == rep.get_yscale() == "log"
    assert obj.get_ylabel().endswith("[s]") and rep.get_ylabel().endswith("[rad]")
    labels = [t.get_text() for t in obj.get_legend().get_texts()]
    assert labels[0] == "LGR-3 (observed order 3.1, 3.2)" and labels[1].startswith("hermite-simpson")
    assert "failed" in labels
    # lgr: errors against N = 80 at N = 10, 20, 40
    lgr = next(ln for ln in obj.lines if ln.get_label().startswith("LGR-3"))
    np.testing.assert_allclose(lgr.get_ydata(), [1e-2 / n**3 - 1e-2 / 80**3 for n in (10, 20, 40)])
    assert "Minimum time, minimal model, N = 10–80: mesh convergence" in _title(fig)
    _assert_units(fig)


def test_convergence_command_writes_its_plot_and_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "conv"
    assert main(["convergence", "min-time", "--meshes", "10", "20", "--schemes", "lgr", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert all(f"wrote {out}/convergence.{ext}\n" in printed for ext in ("csv", "json", "png"))
    assert (out / "convergence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------------------------------------------ simulate


def test_simulate_figure_has_the_input_panel_and_a_title_with_burst_and_run(run8: Any) -> None:
    run, traj = run8
    how = f"{run.input_label} {run.initial_label}"
    fig = trajectory_figure(traj, title=simulation_title(traj, how, run.number))
    title = _title(fig)
    for words in ("Simulation, complete model (thesis run 8)", "n = 1 on [0, 0.2] s", "from rest hanging", "peak Ft"):
        assert words in title
    inputs = [ax for ax in _visible_axes(fig) if ax.get_ylabel() == "n [-]"]
    assert len(inputs) == 1
    line = inputs[0].lines[0]
    t, n = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    assert n[t < 0.2].min() == 1.0 and n[t > 0.2].max() == 0.0 and line.get_drawstyle() == "steps-post"
    _assert_units(fig)


def test_simulate_figure_in_degrees(run8: Any) -> None:
    _, traj = run8
    rad, deg = trajectory_figure(traj), trajectory_figure(traj, degrees=True)
    np.testing.assert_allclose(deg.axes[0].lines[0].get_ydata(), rad.axes[0].lines[0].get_ydata() * DEG)
    assert deg.axes[0].get_ylabel() == "φ [deg]" and deg.axes[1].get_ylabel() == "φ̇ [deg/s]"
    assert deg.axes[3].get_ylabel() == "lm [m]"  # lengths stay in metres


def test_simulate_and_solve_pass_degrees_and_the_title(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    seen: dict[str, Any] = {}

    def trajectory(traj: Any, path: Any, **kw: Any) -> Path:
        seen["simulate"] = kw
        return Path(path)

    def solution(sol: Any, report: Any, path: Any, degrees: bool = False, exact: Any = None) -> Path:
        seen["solve"], seen["exact"] = degrees, exact
        return Path(path)

    monkeypatch.setattr("problems.plots.trajectories.plot_trajectory", trajectory)
    monkeypatch.setattr("problems.plots.solutions.plot_solution", solution)
    assert main(["simulate", "--run", "8", "--degrees", "--plot", str(tmp_path / "s.png")]) == 0
    assert seen["simulate"]["degrees"] is True and "thesis run 8" in seen["simulate"]["title"]
    args = ["solve", "min-time", "--model", "minimal", "--nodes", "20", "--quiet", "--plot", str(tmp_path / "m.png")]
    assert main([*args, "--degrees"]) == 0 and seen["solve"] is True
    assert main(args) == 0 and seen["solve"] is False
    assert seen["exact"] is None  # certified by its replay: no exact curve
    # trapezoidal on 20 intervals: certified by the exact shooting, so the figure gets the exact switching's curve
    assert main([*args, "--scheme", "trapezoidal"]) == 0
    what, traj = seen["exact"]
    assert what == "exact switching" and abs(traj.value_at("phi", traj.t[-1])) < 1e-8


# ------------------------------------------------------------------------------------------------ track


def test_tracking_figure_title_units_and_degrees(solutions: dict[str, Solution]) -> None:
    sol = solutions["minimal"]
    rep = replay(sol)
    t_data = np.linspace(0.0, sol.t_final, 30)
    phi_data = sol.output("phi", t_data) + 1e-3
    rad = tracking_figure(sol, rep, t_data, phi_data)
    deg = tracking_figure(sol, rep, t_data, phi_data, degrees=True)
    assert "minimal model, N = 20 LGR-3: rms fit error 1.00e-03 rad over 30 samples" in _title(rad)
    assert "rms fit error 5.73e-02 deg" in _title(deg)  # 1e-3 rad = 0.0573 deg
    np.testing.assert_allclose(deg.axes[0].lines[1].get_ydata(), rad.axes[0].lines[1].get_ydata() * DEG)
    assert "a (replay, exact model)" in [ln.get_label() for ln in rad.axes[1].lines]
    _assert_units(rad)
    _assert_units(deg)


def test_the_exact_shot_is_drawn_when_it_certifies_the_answer(complete: tuple[Solution, ReplayReport]) -> None:
    # the exact switching's trajectory (ExactSwitching.trajectory) over phi, phi_dot and Ft, dotted: it ends at the
    # exact T (the complete min-time optimum on 20 intervals: the shot's T within 1e-3 s of the mesh's)
    from ocp.switching import shoot_switches

    sol, rep = complete
    shot = shoot_switches(sol, sol.problem)
    assert shot is not None and shot.success
    traj = shot.trajectory(sol.problem)
    assert traj.t[-1] == pytest.approx(shot.t_final, rel=1e-12) and abs(shot.t_final - sol.t_final) < 1e-3
    assert abs(traj.value_at("phi", shot.t_final)) < 1e-8  # the exact model reaches full extension
    fig = solution_figure(sol, rep, exact=("exact switching", traj))
    for ax in (fig.axes[0], fig.axes[1], fig.axes[3]):
        (line,) = [ln for ln in ax.lines if ln.get_label() == "exact switching (exact model)"]
        assert line.get_linestyle() == ":" and line.get_xdata()[-1] == pytest.approx(shot.t_final, rel=1e-12)
    labels = [t.get_text() for t in fig.axes[3].get_legend().get_texts()]
    assert "exact switching (exact model)" in labels
    assert not any(ln.get_label().startswith("exact") for ln in solution_figure(sol, rep).axes[0].lines)
