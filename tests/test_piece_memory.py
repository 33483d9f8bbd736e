"""The CVODES pieces a simulation remembers (docs/decisions.md#piece-memory): a simulation sharing a prefix with a
recent one takes that prefix from memory, and its trajectory is the one integrated afresh, bit for bit."""

from __future__ import annotations

import numpy as np

from dynamics import PiecewiseConstant, get_model, simulate
from dynamics.integrators import _remembered_piece, cvodes_piece


def _switched(second: float) -> PiecewiseConstant:
    """Full excitation, off at 0.1 s, on again at ``second`` [s]: the shooting's kind of input."""
    return PiecewiseConstant(np.array([0.0, 0.1, second, 0.3]), np.array([1.0, 0.0, 1.0]))


def test_a_shared_prefix_is_taken_from_memory_and_changes_nothing() -> None:
    model = get_model("minimal")
    _remembered_piece.cache_clear()
    simulate(model, control=_switched(0.2), t_final=0.3)
    assert _remembered_piece.cache_info().misses == 3  # three input segments, each integrated
    moved = simulate(model, control=_switched(0.2 + 1e-6), t_final=0.3)
    info = _remembered_piece.cache_info()
    assert (info.hits, info.misses) == (1, 5)  # [0, 0.1] s from memory; the two segments after it integrated
    _remembered_piece.cache_clear()
    fresh = simulate(model, control=_switched(0.2 + 1e-6), t_final=0.3)
    assert np.array_equal(moved.t, fresh.t)
    for name in model.state_names:
        assert np.array_equal(moved.states[name], fresh.states[name])
    assert np.array_equal(moved["Ft"], fresh["Ft"])
    assert np.array_equal(moved.state_at(np.array([0.15, 0.25])), fresh.state_at(np.array([0.15, 0.25])))


def test_the_same_piece_asked_for_again_is_the_same_read_only_object() -> None:
    model = get_model("minimal")
    p = model.parameters_type()
    x, pv = model.rest_state(p), np.array(p.vector())
    args = (model, None, x, pv, lambda t: np.array([1.0]), 0.0, 0.1, 1e-9, 1e-10, np.inf)
    first, again = cvodes_piece(*args), cvodes_piece(*args)
    assert again is first
    assert not (first.t.flags.writeable or first.y.flags.writeable or first.u.flags.writeable)
