"""A hand-built exact shot for tests that only read its fields (problems.cli.verdict, problems.cli.solve._shots,
problems.max_force.exact_timing): a converged timed max-force peak of the reduced model, 1 -> 0 -> 1."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from ocp.switching import BangBang, ExactSwitching

TIMED_PEAK = ExactSwitching(
    inputs=(BangBang("n", (1.0, 0.0, 1.0), (0.2209, 0.3619)),),
    t_final=0.3843,
    objective=0.3843,
    terminal_miss={"Ft": -1e-8},
    min_limit_state=1e-5,
    success=True,
    message="Optimization terminated successfully",
    simulations=115,
    seconds=1.1,
    mesh_switches=((0.2210, 0.3650),),
    mesh_t_final=0.3864,
    finals={"Ft": 2621.53},
)


def exact_shot(**changes: Any) -> ExactSwitching:
    """:data:`TIMED_PEAK` with ``changes``."""
    return replace(TIMED_PEAK, **changes)
