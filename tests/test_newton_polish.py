"""The Newton polish of a converged shooting (ocp.shot_polish.newton_polished): on smooth functions with the
simulations' noise level added, it lands on the optimum (found without noise, to 1e-14) with its active constraints
and terminal conditions held, and it leaves SLSQP's answer where its model does not hold
(docs/decisions.md#newton-polish)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import minimize

from ocp.shot_polish import NEWTON_STEP, newton_polished

NOISE = 1e-10
"""Relative noise on every function value: a simulation's at rtol 1e-10."""


def _noisy(f, seed: int = 0):
    rng = np.random.default_rng(seed)
    return lambda z: f(np.asarray(z, dtype=float)) * (1.0 + NOISE * rng.standard_normal())


def _start(x: list[float]) -> SimpleNamespace:
    return SimpleNamespace(x=np.array(x), success=True, message="SLSQP converged")


# a cost with its minimum at (0.4, 0.7, 1.0), curvatures of order 1 (the scaled max-force cost's)
CENTRE = np.array([0.4, 0.7, 1.0])
CURVATURE = np.array([[2.0, 0.3, 0.1], [0.3, 1.5, -0.2], [0.1, -0.2, 1.0]])


def _cost(z: np.ndarray) -> float:
    d = z - CENTRE
    return -1.0 + 0.5 * float(d @ CURVATURE @ d) + 0.1 * float(d[0] ** 3)


def _inactive(z: np.ndarray) -> np.ndarray:
    return np.array([0.5, *np.diff(np.concatenate([[0.0], z]))])  # a path margin and the order, none active


def _reference(cost, constraints) -> np.ndarray:
    """The optimum of the noiseless functions, to SLSQP's 1e-14."""
    found = minimize(cost, CENTRE, method="SLSQP", constraints=constraints, options={"ftol": 1e-14, "maxiter": 500})
    assert found.success
    return np.asarray(found.x)


def test_an_unconstrained_optimum_is_found_to_the_noise_level():
    polished = newton_polished(_start([0.402, 0.698, 1.003]), _noisy(_cost), _inactive, (0.01, 2.0))
    assert np.max(np.abs(polished.x - CENTRE)) < 2e-5  # from 3e-3 off
    assert _cost(polished.x) - _cost(CENTRE) < 1e-10
    assert "polished by" in polished.message and polished.success


def test_an_active_path_constraint_is_held():
    # the limit state's margin g = z0 + z1 - 1.2 >= 0, active at the optimum: the cost's minimum on g = 0
    def path(z: np.ndarray) -> np.ndarray:
        return np.array([z[0] + z[1] - 1.2, *np.diff(np.concatenate([[0.0], z]))])

    best = _reference(_cost, [{"type": "eq", "fun": lambda z: path(z)[0]}])
    start = best + np.array([2e-3, -2e-3, 1e-3])  # on the constraint, off the optimum along it
    polished = newton_polished(_start(list(start)), _noisy(_cost), path, (0.01, 2.0))
    assert polished.success and abs(path(polished.x)[0]) <= 1e-9
    assert np.max(np.abs(polished.x - best)) < 2e-5
    assert _cost(polished.x) - _cost(best) < 1e-10 < _cost(start) - _cost(best)


def test_a_terminal_condition_is_held():
    # the timing's form: the cost's minimum with a terminal condition z0 * z2 + z1 ** 2 = 0.9
    def terminal(z: np.ndarray) -> np.ndarray:
        return np.array([z[0] * z[2] + z[1] ** 2 - 0.9])

    best = _reference(_cost, [{"type": "eq", "fun": lambda z: terminal(z)[0]}])
    start = best + np.array([2e-3, -2e-3, 0.0])
    start[2] = (0.9 - start[1] ** 2) / start[0]  # on the condition
    polished = newton_polished(_start(list(start)), _noisy(_cost), _inactive, (0.01, 2.0), _noisy(terminal))
    assert polished.success and abs(terminal(polished.x)[0]) < 1e-7
    assert np.max(np.abs(polished.x - best)) < 2e-5
    assert _cost(polished.x) - _cost(best) < 1e-10 < _cost(start) - _cost(best)


def test_a_flat_direction_leaves_slsqps_answer():
    # the cost does not change along z0 (a wait at rest): no Newton step is defined, SLSQP's answer stands
    def cost(z: np.ndarray) -> float:
        d = z[1:] - CENTRE[1:]
        return float(d @ d)

    start = _start([0.3, 0.701, 0.999])
    assert newton_polished(start, _noisy(cost), _inactive, (0.01, 2.0)) is start


def test_a_stencil_past_a_bound_leaves_slsqps_answer():
    # a switch within two stencil steps of t = 0, and a final time at the edge of its range
    assert newton_polished(s := _start([NEWTON_STEP, 0.7, 1.0]), _cost, _inactive, (0.01, 2.0)) is s
    assert newton_polished(s := _start([0.4, 0.7, 2.0 - NEWTON_STEP]), _cost, _inactive, (0.01, 2.0)) is s


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_answer_does_not_depend_on_the_noise(seed):
    polished = newton_polished(_start([0.399, 0.703, 0.998]), _noisy(_cost, seed), _inactive, (0.01, 2.0))
    assert np.max(np.abs(polished.x - CENTRE)) < 2e-5 and _cost(polished.x) - _cost(CENTRE) < 1e-10
