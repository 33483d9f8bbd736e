"""``solve``'s exact shots (problems.cli.solve._shots): the posed problem's optimum, then the answer's timing at the
exact maximum, then, when that does not converge, the timing as the mesh posed it (docs/decisions.md#shot-certificate);
and the problem the answer's shot solved, which a mesh optimum above the exact one is re-solved as
(docs/decisions.md#refine-from-shot)."""

from __future__ import annotations

from dataclasses import replace

import pytest
from exact_shots import exact_shot

import problems.cli.solve as cli_solve
from problems.cli.answer import switching_lines
from problems.max_force import max_tendon_force
from problems.registry import PROBLEMS

SHOT = exact_shot(simulations=100, seconds=1.0, finals={"Ft": 6678.6})  # the exact maximum the timing is posed at


@pytest.fixture
def shots(monkeypatch):
    """``shoot_switches`` replaced by a record of the problems shot; ``outcomes`` says which converge, by whether
    the problem has a terminal Ft (the timing) and its target."""
    calls: list[dict[str, float]] = []
    outcomes: dict[str, bool] = {}

    def fake(solution, problem, structure=None, fallback=None, reduce=False):
        target = problem.terminal.get("Ft")
        key = "posed" if target is None else "exact" if target == pytest.approx(0.995 * 6678.6) else "mesh"
        calls.append({"which": key, "fallback": fallback is not None, "reduce": reduce, "structure": structure})
        removed = outcomes.get("removed", ()) if key == "posed" else ()
        return replace(
            SHOT,
            success=outcomes[key],
            message=f"{key} shot",
            simulations=10 * len(calls),
            seconds=0.5,
            removed=removed,
            mesh_switches=((0.02, 0.09, 0.28, 0.43),) if removed else SHOT.mesh_switches,
        )

    monkeypatch.setattr(cli_solve, "shoot_switches", fake)
    return calls, outcomes


def _problems():
    posed = max_tendon_force("minimal")
    settled = replace(posed, terminal={"Ft": 6645.0})  # the timing at 0.995 of the mesh's maximum
    return posed, settled


def test_the_answer_is_the_timing_at_the_exact_maximum_when_it_converges(shots):
    calls, outcomes = shots
    outcomes.update(posed=True, exact=True, mesh=True)
    optimum, answer, solved = cli_solve._shots(PROBLEMS["max-force"], *_problems(), solution=None)
    assert [c["which"] for c in calls] == ["posed", "exact"] and calls[1]["fallback"]
    assert calls[0]["reduce"] and not calls[1]["reduce"] and calls[1]["structure"] is None  # the mesh's arcs
    assert optimum.success and answer.message == "exact shot" and answer.removed == ()
    assert solved.terminal == {"Ft": pytest.approx(0.995 * 6678.6)}  # the problem the answer's shot solved


def test_the_answer_goes_without_the_arcs_the_exact_maximum_went_without(shots):
    # the complete model's peak: the exact maximum drops the mesh's early n = 0 arc, and the timing is shot on the
    # maximum's arcs, labelled with the mesh's switch times and the arc it went without
    calls, outcomes = shots
    outcomes.update(posed=True, exact=True, mesh=True, removed=("n = 0 on [0.02129, 0.09066] s",))
    optimum, answer, solved = cli_solve._shots(PROBLEMS["max-force"], *_problems(), solution=None)
    assert [c["which"] for c in calls] == ["posed", "exact"]
    assert calls[1]["structure"] == optimum.inputs
    assert answer.removed == optimum.removed == ("n = 0 on [0.02129, 0.09066] s",)
    assert answer.mesh_switches == ((0.02, 0.09, 0.28, 0.43),)


def test_the_mesh_timing_is_shot_when_the_exact_timing_does_not_converge(shots):
    calls, outcomes = shots
    outcomes.update(posed=True, exact=False, mesh=True)
    _, answer, solved = cli_solve._shots(PROBLEMS["max-force"], *_problems(), solution=None)
    assert [c["which"] for c in calls] == ["posed", "exact", "mesh"]
    assert answer.success and answer.simulations == 20 + 30 and answer.seconds == 1.0  # both tries counted
    assert answer.message == "mesh shot (the timing at the mesh's maximum; at the exact maximum: exact shot)"
    assert solved.terminal == {"Ft": 6645.0}  # the mesh's timing, which converged
    # the report says which problem the answer's shot solved: the mesh's target, not 0.995 of the exact maximum
    assert answer.note.startswith("this shot solves ") and "did not converge (exact shot)" in answer.note
    assert answer.describe()["note"] == answer.note
    assert f"  note: {answer.note}" in switching_lines(answer)


def test_when_no_timing_converges_the_exact_one_is_reported_with_every_try_counted(shots):
    calls, outcomes = shots
    outcomes.update(posed=True, exact=False, mesh=False)
    _, answer, solved = cli_solve._shots(PROBLEMS["max-force"], *_problems(), solution=None)
    assert not answer.success and answer.simulations == 50 and answer.seconds == 1.0
    assert answer.message == "exact shot; the timing at the mesh's maximum: mesh shot"
    assert answer.note == ""  # the answer's shot is of the problem it names (and says it did not converge)
    assert solved.terminal == {"Ft": pytest.approx(0.995 * 6678.6)}


def test_an_unconverged_maximum_leaves_the_timing_as_the_mesh_posed_it(shots):
    calls, outcomes = shots
    outcomes.update(posed=False, exact=True, mesh=True)
    optimum, answer, solved = cli_solve._shots(PROBLEMS["max-force"], *_problems(), solution=None)
    assert [c["which"] for c in calls] == ["posed", "mesh"] and not calls[1]["fallback"]
    assert not optimum.success and answer.message == "mesh shot" and solved.terminal == {"Ft": 6645.0}
