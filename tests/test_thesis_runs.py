"""Thesis Chapter VII runs against the spec's Tables 7.1–7.3, and the simplified complete model's Table 7.4 claims.

Bar (spec, "The thesis' simulation runs"): 1 % on Max V and Max Ft, 2 mrad on the extension, for every run but run 4
(erratic; not a target). The thesis' numbers are ode45 output samples, so an exact solution differs from them by up to
1 % in Max Ft (run 2: 39.53 N exact vs 39.17 N printed); a larger difference means a mistake in the implementation.
"""

from __future__ import annotations

import functools
import math

import pytest

from dynamics import Trajectory
from problems.thesis import (
    EXTENSION_TOLERANCE,
    RELATIVE_TOLERANCE,
    RUNS,
    TABLE_RUNS,
    ThesisRun,
    compare,
    get_run,
    measure,
    run_thesis,
)

TARGETS = [n for n in TABLE_RUNS if RUNS[n].target]


@functools.cache
def simulated(number: int) -> tuple[ThesisRun, Trajectory]:
    """Each run simulated once per session (runs 8, 22, 24 are reused by several tests)."""
    return run_thesis(number)


def test_runs_are_the_spec_tables() -> None:
    assert TABLE_RUNS == tuple(range(1, 25))
    assert TARGETS == [n for n in range(1, 25) if n != 4]
    assert sorted(n for n, r in RUNS.items() if not r.values) == [25, 26, 28, 29, 30, 31]
    for n in range(1, 8):
        assert set(RUNS[n].values) == {"max_speed", "t_max_speed", "max_Ft", "t_max_Ft"}
        assert RUNS[n].burst is None and RUNS[n].initial == "passive"
    for n in range(8, 25):
        assert set(RUNS[n].values) == {"extension", "t_extension", "max_speed", "max_Ft"}
        assert RUNS[n].burst == (0.0, 0.2) and RUNS[n].initial == "active"
    assert all(r.duration == 3.0 for r in RUNS.values())
    # Spot checks of the parameter columns and the values (spec tables, verbatim).
    assert (RUNS[1].params.Ep, RUNS[6].params.Ep, RUNS[7].params.Ep) == (0.70, 0.94, 0.47)
    assert (RUNS[4].params.Bm, RUNS[14].params.Mm, RUNS[16].params.Bm, RUNS[21].params.Ep) == (0.0, 0.05, 1500, 1.80)
    assert (RUNS[22].params.rho, RUNS[23].params.rho, RUNS[24].params.rho) == (1.0, 1.0, 0.2)
    assert math.isinf(RUNS[8].params.rho)
    assert RUNS[2].values["max_Ft"] == 39.17 and RUNS[13].values["max_Ft"] == 1840
    assert RUNS[16].values["extension"] == 0.238 and RUNS[24].values["max_Ft"] == 2307
    assert not RUNS[4].target and "erratic" in RUNS[4].note


def test_initial_states() -> None:
    p = RUNS[1].params
    assert RUNS[1].x0().tolist() == pytest.approx([0.0, 0.0, 0.0, p.l0 - p.lts, 0.0, 0.0])  # lm0 = 0.0441
    assert RUNS[8].x0().tolist() == pytest.approx([math.pi / 2, 0.0, 0.0, 0.0959, 0.0, 0.0])
    assert RUNS[28].x0().tolist() == pytest.approx([0.0, 0.0, 0.0959, 0.0, 0.0])  # simplified complete: no Ft state
    with pytest.raises(KeyError, match="unknown thesis run 27"):
        get_run(27)


@pytest.mark.parametrize("number", TARGETS)
def test_run_reproduces_thesis_table(number: int) -> None:
    run, traj = simulated(number)
    rows = {r.quantity: r for r in compare(run, traj)}
    assert set(rows) == set(run.values)
    for q in ("max_speed", "max_Ft"):
        r = rows[q]
        assert abs(r.ours / r.thesis - 1.0) <= RELATIVE_TOLERANCE, f"run {number} {q}: thesis {r.thesis}, ours {r.ours}"
        assert r.passes
    if "extension" in rows:
        r = rows["extension"]
        assert abs(r.ours - r.thesis) <= EXTENSION_TOLERANCE, f"run {number} extension: {r.thesis} vs {r.ours}"
        # The extension happens shortly after the burst ends at 0.2 s; the table's time agrees within 2 ms.
        assert abs(rows["t_extension"].ours - run.values["t_extension"]) < 0.002


def test_compare_rows_and_differences() -> None:
    run, traj = simulated(8)
    rows = compare(run, traj)
    assert [r.quantity for r in rows] == ["extension", "t_extension", "max_speed", "max_Ft"]
    ext, _, speed, force = rows
    assert ext.kind == "abs" and ext.diff == pytest.approx(ext.ours - 0.069)
    assert speed.kind == "rel" and speed.diff == pytest.approx(speed.ours / 8.81 - 1.0)
    assert force.tolerance == RELATIVE_TOLERANCE and rows[1].tolerance is None and rows[1].passes is None
    # Table 7.2's Max V is the extension speed (phi_dot < 0, around t = 0.08 s).
    assert 0.05 < measure(traj)["t_max_speed"] < 0.12
    assert traj.value_at("phi_dot", measure(traj)["t_max_speed"]) < 0


def test_simplified_complete_passive_slack_comes_to_rest_hanging() -> None:
    """Run 28 (Section 7.4): started at full extension with slack tendon, the SC model comes to rest at π/2."""
    _, traj = simulated(28)
    assert abs(traj.states["phi"][-1] - math.pi / 2) < 0.02  # measured 1.5682 rad at 3 s
    assert traj.outputs["Ft"][0] == 0.0 and traj.outputs["Ft"][-1] < 1.0  # slack again once at rest


def test_complete_passive_slack_settles_short_of_hanging() -> None:
    """Run 29 (Section 7.4, spec): the complete model settles near 1.24 rad, held by a stretched muscle."""
    _, traj = simulated(29)
    assert abs(traj.states["phi"][-1] - 1.24) < 0.05  # measured 1.2410 rad at 3 s
    assert traj.states["lm"][-1] > 0.125  # the muscle stays stretched beyond lmc (Figure 7.16 b)


def test_simplified_complete_active_matches_complete_run_8() -> None:
    """Run 26 vs run 8 (Figure 7.17: "the two models show identical behavior")."""
    sc, complete = measure(simulated(26)[1]), measure(simulated(8)[1])
    assert abs(sc["extension"] - complete["extension"]) <= EXTENSION_TOLERANCE  # measured 0.52 mrad
    assert abs(sc["max_Ft"] / complete["max_Ft"] - 1.0) <= RELATIVE_TOLERANCE  # measured 0.002 %


def test_simplified_complete_strong_modulation_reaches_larger_force() -> None:
    """Run 31 vs 24 (Figure 7.18 c, d): at ρ = 0.2 the SC model "reaches an unusually large force" (measured 3382 N
    vs 2307 N) while the extension stays close (measured −2.1 mrad; 5 mrad allowed)."""
    sc, complete = measure(simulated(31)[1]), measure(simulated(24)[1])
    assert sc["max_Ft"] > 1.3 * complete["max_Ft"]
    assert abs(sc["extension"] - complete["extension"]) < 0.005
