"""The NLP functions shared by solves of the same NLP (ocp.jacobian): the guard's re-solve reuses the solve's
oracle and Jacobian, with iterates identical to building them anew."""

from __future__ import annotations

import pytest

from dynamics import KneeParameters
from ocp import CollocationOptions, IpoptSettings, solve
from ocp import jacobian as shared
from ocp.backoff import backed_off
from ocp.collocation import transcribe
from problems.min_time import min_time_extension

OPTIONS = CollocationOptions(n_intervals=20, ipopt=IpoptSettings(print_level=0))


def _functions(problem):
    return shared.nlp_functions(transcribe(problem, OPTIONS).nlp, True)


def test_the_same_nlp_with_other_bounds_shares_its_functions():
    problem = min_time_extension("minimal")
    oracle, jacobian = _functions(problem)
    again = _functions(problem)  # a new transcription, new symbols, the same expressions
    assert again[0] is oracle and again[1] is jacobian
    guarded = _functions(backed_off(problem, 1e-5))  # φ ≥ δ and φ(T) = δ are variable bounds
    assert guarded[1] is jacobian
    assert jacobian.name_out() == ["g", "jac_g_x"] and jacobian.size_out(1) == (
        oracle.size1_out(1),
        oracle.size1_in(0),
    )


def test_another_nlp_gets_its_own_functions():
    problem = min_time_extension("minimal")
    _, jacobian = _functions(problem)
    stiffer = min_time_extension("minimal", KneeParameters(Bm=100.0))  # a constant of the dynamics changes
    assert _functions(stiffer)[1] is not jacobian
    assert shared.nlp_functions(transcribe(problem, OPTIONS).nlp, False)[1] is not jacobian  # not expanded


@pytest.mark.slow
def test_a_guard_re_solve_on_shared_functions_is_the_same_to_the_last_bit(monkeypatch):
    # the complete model's default min-time solve is backed off once by its guard (9 iterations): with the functions
    # shared and with both built anew (a cache of size 0) T and the iterations are identical
    problem = min_time_extension("complete")
    options = CollocationOptions(ipopt=IpoptSettings(print_level=0))
    shared_run = solve(problem, options)
    assert [st.role for st in shared_run.stages] == ["solve", "guard"]
    monkeypatch.setattr(shared, "CACHE_SIZE", 0)
    shared._cache.clear()
    fresh = solve(problem, options)
    assert not shared._cache
    assert fresh.t_final == shared_run.t_final and fresh.iterations == shared_run.iterations
    assert fresh.phi_backoff == shared_run.phi_backoff
