"""Which certificate a solve's answer gets (problems.cli.verdict): the replay, the exact shooting of its bang-bang
answer, or the exact optimum of the problem as posed, in that order (docs/decisions.md#shot-certificate)."""

from __future__ import annotations

from dataclasses import replace

import pytest
from exact_shots import exact_shot

from dynamics import get_model
from problems.cli.verdict import replay_checks, verdict

MODEL = get_model("minimal")

SHOT = exact_shot()  # a converged timed max-force peak (terminal Ft met to 1e-8 N, phi well above 0)
# the same arcs' exact maximum of the problem as posed (no terminal condition)
OPTIMUM = replace(SHOT, t_final=0.4032, objective=2634.3, terminal_miss={}, finals={"Ft": 2634.70})
MESH = ["misses the accuracy asked for: the replay's Ft deviates by 29 N (tolerance 1 N)"]
UNCONVERGED = replace(SHOT, success=False, message="stopped after 251 simulations, its budget, before converging")


def test_a_replay_that_meets_everything_certifies_whatever_the_shots():
    judged = verdict([], UNCONVERGED, None, MODEL)
    assert judged.by == "replay" and judged.certified
    assert judged.line() == "certified: the exact-model replay meets the terminal conditions"


@pytest.mark.parametrize(
    ("terminal", "refined", "words"),
    [
        (True, True, "meets the terminal conditions and follows the optimiser within the accuracy asked for"),
        (True, False, "meets the terminal conditions"),
        (False, True, "follows the optimiser within the accuracy asked for"),
        (False, False, "has no terminal condition to meet (--refine checks that it follows the optimiser)"),
    ],
)
def test_the_replay_certificate_says_what_it_checked(terminal, refined, words):
    # the max-force extension and impulse have no terminal condition: unrefined, their replay has nothing to miss
    judged = verdict([], None, None, MODEL, replay_checks(terminal, refined))
    assert judged.line() == f"certified: the exact-model replay {words}"
    assert judged.describe()["certification"] == f"the replay {words}"


def test_a_converged_shot_certifies_when_the_replay_misses():
    judged = verdict(MESH, SHOT, OPTIMUM, MODEL)
    assert judged.by == "exact shooting" and judged.shot == () and judged.trajectory == tuple(MESH)
    assert judged.line().startswith("certified by the exact shooting: ")
    assert judged.line().endswith(f"whose replay {MESH[0]}")
    assert judged.describe() == {
        "certified": True,
        "certified_by": "exact shooting",
        "trajectory_misses": MESH,
        "certification": f"the exact shooting of the bang-bang answer meets them; the mesh's own trajectory: {MESH[0]}",
    }


def test_the_posed_problems_exact_optimum_certifies_when_the_timing_shot_does_not():
    judged = verdict(MESH, UNCONVERGED, OPTIMUM, MODEL)
    assert judged.by == "exact optimum" and judged.optimum == ()
    assert judged.shot == (
        "the exact shooting did not converge (stopped after 251 simulations, its budget, before converging)",
    )
    line = judged.line()
    assert line.startswith("certified by the exact optimum of the problem as posed: ")
    assert line.endswith(f"nor the timing, whose shooting {judged.shot[0]}")


@pytest.mark.parametrize(
    ("optimum", "why"),
    [
        (replace(OPTIMUM, min_limit_state=-3e-7), "the exact shot's phi goes to -3e-07"),
        (
            replace(OPTIMUM, bound_violations={"phi_dot": 5.4e-4}),
            "the exact shot's phi_dot passes its bound by 0.00054 rad/s",
        ),
        (replace(OPTIMUM, success=False, message="Positive directional derivative for linesearch"), "did not converge"),
    ],
)
def test_nothing_certifies_when_every_certificate_misses(optimum, why):
    judged = verdict(MESH, UNCONVERGED, optimum, MODEL)
    assert judged.by is None and not judged.certified
    assert any(why in m for m in judged.optimum)
    assert judged.line() == f"uncertified: the exact-model replay {MESH[0]}; {judged.shot[0]}"
    assert judged.describe()["certification"] == f"{MESH[0]}; {judged.shot[0]}"


def test_without_shots_only_the_replay_can_certify():
    judged = verdict(MESH, None, None, MODEL)
    assert judged.by is None and judged.shot is None and judged.optimum is None
    assert judged.line() == f"uncertified: the exact-model replay {MESH[0]}"
