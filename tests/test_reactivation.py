"""The wider activation window where an optimum switches a reduced-model muscle on from below ``a = c``
(problems/smoothing.py): which problems get it, that every other problem keeps its smoothing (so its numbers stay
bit-identical), and the two optima it makes reachable — the reduced model's free antagonist and its maximum-force
countermovement (docs/decisions.md#reactivation-smoothing)."""

from __future__ import annotations

import pytest

from dynamics import KneeParameters, PiecewiseConstant, get_model
from dynamics.components import Smoothing
from problems.max_force import max_tendon_force
from problems.min_time import MIN_TIME_SMOOTHING, min_time_extension
from problems.registry import get_problem
from problems.settings import ProblemSettings
from problems.smoothing import REACTIVATION_ACTIVATION_SMOOTHING, reactivation_smoothing

MODELS = ("complete", "simplified_complete", "reduced", "minimal")


def test_only_the_reduced_model_switches_branch_at_an_activation_threshold():
    # spec 5.22: the reduced model's fibre velocity changes branch at a = c; the others have no such switch
    assert [get_model(m).activation_threshold for m in MODELS] == [False, False, True, False]
    assert get_model("reduced", antagonist=True).activation_threshold


@pytest.mark.parametrize("model", MODELS)
def test_one_input_min_time_keeps_its_smoothing(model):
    # the thesis' minimum-time optima stay bit-identical: no problem without a switch-on gets the wider window
    assert min_time_extension(model).smoothing == MIN_TIME_SMOOTHING.get(model, Smoothing())


def test_the_reduced_models_antagonist_and_countermovement_get_the_wider_window():
    assert min_time_extension("reduced+hamstrings").smoothing.activation == REACTIVATION_ACTIVATION_SMOOTHING
    assert max_tendon_force("reduced", variant="peak").smoothing.activation == REACTIVATION_ACTIVATION_SMOOTHING
    # extension (phi_dot <= 0: no fall, no countermovement) and impulse keep the default window
    assert max_tendon_force("reduced", variant="extension").smoothing == Smoothing()
    assert max_tendon_force("reduced", variant="impulse").smoothing == Smoothing()
    for model in ("complete+hamstrings", "minimal+hamstrings", "minimal"):
        assert reactivation_smoothing(get_model(model), Smoothing()) == Smoothing()


def test_a_silent_antagonist_keeps_the_default_window():
    # n_h bounded to 0 switches nothing on; with the wider window its N = 60 solve failed (3000 iterations)
    entry = get_problem("min-time")
    silent = ProblemSettings(0.05, {"n_h": (0.0, 0.0)})
    built = entry.build("reduced+hamstrings", KneeParameters(), "", None, silent)
    assert built.smoothing.activation == Smoothing().activation
    free = entry.build("reduced+hamstrings", KneeParameters(), "", None, ProblemSettings(0.05))
    assert free.smoothing.activation == REACTIVATION_ACTIVATION_SMOOTHING


REDUCED_NODES = 60
"""Mesh intervals of the reduced model's free/silent pair (N = 100 in docs/antagonist.md)."""

REDUCED_FREE_T = 0.234380
"""[s] Free antagonist, target 0.05 rad, N = 60 (docs/decisions.md#reactivation-smoothing)."""


REDUCED_SILENT_T = 0.240410
"""[s] Silent antagonist, target 0.05 rad, N = 60, the default window (docs/decisions.md#reactivation-smoothing)."""


@pytest.fixture(scope="module")
def reduced_pair() -> tuple:
    """The reduced model's min-time optima to ``φ(T) = 0.05`` rad, the antagonist free (from the default brake
    guess) and silent (``n_h`` bounded to 0), through the registry as ``kneeocp solve`` builds them."""
    from ocp import CollocationOptions, IpoptSettings, solve
    from problems.registry import guesses

    entry = get_problem("min-time")
    options = CollocationOptions(n_intervals=REDUCED_NODES, ipopt=IpoptSettings(print_level=0))
    pair = []
    for bounds in ({}, {"n_h": (0.0, 0.0)}):
        problem = entry.build("reduced+hamstrings", KneeParameters(), "", None, ProblemSettings(0.05, bounds))
        pair.append(solve(problem, options, guesses(entry, "", 1, 0, problem)[0]))
    return tuple(pair)


@pytest.mark.slow
def test_the_reduced_models_free_antagonist_converges_and_is_faster_than_the_silent_one(reduced_pair):
    # it failed at 3000 iterations with the default window (docs/antagonist.md#the-reduced-models-free-antagonist)
    free, silent = reduced_pair
    assert free.success and silent.success
    assert silent.t_final == pytest.approx(REDUCED_SILENT_T, abs=5e-5)
    assert free.t_final == pytest.approx(REDUCED_FREE_T, abs=5e-5)
    assert free.t_final < silent.t_final * (1 - 0.02)  # 2.5 % faster: the brake lets the quadriceps drive longer
    assert float(free.inputs["n_h"].max()) > 0.99  # the hamstrings fire at full excitation to brake


@pytest.mark.slow
def test_the_reduced_models_antagonist_replays_land_on_the_optimisers_angle(reduced_pair):
    from ocp import replay

    for sol in reduced_pair:
        rep = replay(sol)
        assert abs(rep.final_state_error["phi"]) < 1e-4  # issue 14: within 1e-4 rad of the optimiser's angle
        assert rep.min_phi >= 0.0


REDUCED_BURST_PEAK = 1574.6
"""[N] The reduced model's burst optimum of max-force peak: the isometric peak at the burst's start, 0.018 s
(docs/compare-max-force before the wider window)."""


@pytest.mark.slow
def test_the_reduced_models_countermovement_beats_the_burst_peak_by_half():
    # issue 13 item 4: every model's peak at least 1.5 times its burst peak; from the rise-fall-rise start
    from ocp import CollocationOptions, IpoptSettings, replay, solve

    problem = max_tendon_force("reduced")
    start = PiecewiseConstant([0.0, 0.15, 0.4, 10.0], [1.0, 0.0, 1.0])
    sol = solve(problem, CollocationOptions(ipopt=IpoptSettings(print_level=0)), start)
    peak, _ = sol.peak("Ft")
    assert sol.success
    assert peak > 1.5 * REDUCED_BURST_PEAK  # 2627 N, 1.67 times
    rep = replay(sol)
    # the exact model, driven by the optimal excitation, ends within 0.5 % of the optimiser's peak (6 N of 2627)
    assert abs(rep.final_state_error["Ft"]) < 5e-3 * peak
    assert rep.min_phi >= 0.0
