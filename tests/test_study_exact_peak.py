"""The studies' max-force peak on the exact model (``exact_peak_tendon_force``): the same from a cold solve, a
sweep's warm start and a resumed sweep, where the mesh's peaks are not (issue 13, item 5)."""

from __future__ import annotations

import pytest

from dynamics import KneeParameters
from problems.registry import get_problem
from problems.studies.spec import StudySpec, solve_spec
from problems.summary import solution_row

SOLVE_EXACT_MAXIMUM = 5482.00756
"""``kneeocp solve max-force --model minimal``'s exact maximum [N] (docs/certified.md), shot from its timed answer."""


@pytest.mark.slow
def test_the_exact_peak_is_the_same_cold_in_a_sweep_and_resumed(sweep_and_resume):
    # the minimal model over Bm = 180, 257.1 N*s/m: uninterrupted, 257.1 is warm-started from 180 (and keeps it: a
    # longer rest, mesh peak 5482.229 N); resumed from a journal holding only 180, 257.1 is solved cold (5481.891 N).
    # Shot on the exact model both give 5482.00754-5482.00758 N, as does the solve's timed answer (7e-9 relative
    # apart; docs/decisions.md#study-peak)
    spec, vary = StudySpec(problem="max-force"), [("Bm", [180.0, 257.1])]
    swept, resumed = sweep_and_resume(spec, "minimal", vary)
    params = KneeParameters().replace(Bm=257.1)
    cold, _ = solve_spec(spec, "minimal", params)
    cold_row = solution_row("minimal", cold, None, 0.0, spec.build("minimal", params))

    rows = [swept[1], resumed[1], cold_row]
    assert swept[1]["warm_started"] and not resumed[1]["warm_started"]
    mesh = [r["peak_tendon_force"] for r in rows]
    assert max(mesh) - min(mesh) > 1e-5 * SOLVE_EXACT_MAXIMUM  # the mesh's peaks differ (measured 6.2e-5)
    for r in rows:
        assert r["exact_peak_tendon_force"] == pytest.approx(SOLVE_EXACT_MAXIMUM, rel=1e-6)
    assert swept[0]["exact_peak_tendon_force"] == pytest.approx(resumed[0]["exact_peak_tendon_force"], rel=1e-12)


def test_the_max_force_answer_line_reports_the_exact_peak_when_every_row_has_one():
    from problems.cli.answer import compare_answer

    headline = get_problem("max-force").headline
    rows = [
        {"model": "minimal", "success": True, "peak_tendon_force": 5481.9, "exact_peak_tendon_force": 5482.0},
        {"model": "reduced", "success": True, "peak_tendon_force": 2627.4, "exact_peak_tendon_force": 2634.7},
    ]
    line = compare_answer(rows, headline, 100)
    assert "(exact model)" in line and "5482" in line and "2634.7" in line
    rows[1]["exact_peak_tendon_force"] = None  # one row without: the mesh's peaks for all
    line = compare_answer(rows, headline, 100)
    assert "(exact model)" not in line and "5481.9" in line and "2627.4" in line
