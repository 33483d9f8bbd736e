"""Tracking a measured knee angle (issue 16): bad data files are one-line errors with nothing written, the OpenSim
reader gives the CSV's fit, a min-time solution exported and tracked gives its excitation back, and synthetic
motions with a known excitation are recovered (slow)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ocp import IpoptSettings, Solution
from problems.cli import main
from problems.motion_data import MotionDataError, read_motion
from problems.track import recovery, synthetic_motion, track

QUIET = IpoptSettings(print_level=0)


def _csv(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _motion_rows(n: int = 21, step: float = 0.01) -> list[tuple[float, float]]:
    return [(i * step, math.pi / 2 - 0.5 * (i * step) ** 2) for i in range(n)]


def _csv_text(rows: list[tuple[float, float]], header: str = "t,phi") -> str:
    return header + "\n" + "".join(f"{t!r},{p!r}\n" for t, p in rows)


BAD_FILES = {
    "empty": ("", "the file is empty"),
    "header only": ("t,phi\n", "no data rows"),
    "one row": ("t,phi\n0,1.5\n", "1 sample(s)"),
    "wrong columns": (_csv_text(_motion_rows(), "time,angle"), "no time column 't'"),
    "not a number": ("t,phi\n0,1.5\n0.01,abc\n0.02,1.5\n", "'abc' is not a number"),
    "unsorted": (_csv_text([(0.0, 1.5), (0.02, 1.5), (0.01, 1.5), (0.03, 1.5)]), "times go backwards"),
    "duplicate time": (_csv_text([(0.0, 1.5), (0.01, 1.5), (0.01, 1.4), (0.02, 1.5)]), "appears twice"),
    "gap": (_csv_text([(0.0, 1.5), (0.01, 1.5), (0.2, 1.5), (0.21, 1.5)]), "a gap of 0.19 s"),
    "nan gap": (
        "t,phi\n0,1.5\n0.01,1.5\n" + "".join(f"{0.01 * i},nan\n" for i in range(2, 9)) + "0.09,1.5\n",
        "a gap of 0.08 s",
    ),
    "degrees as radians": (_csv_text([(0.01 * i, 90.0 - i) for i in range(5)]), "beyond pi; are they in degrees"),
    "flexion negative": (_csv_text([(0.01 * i, -1.5 + 0.01 * i) for i in range(5)]), "--flexion-negative"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_data_is_a_one_line_error_and_nothing_is_written(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text, message = BAD_FILES[case]
    data = _csv(tmp_path / "data.csv", text)
    outs = [tmp_path / name for name in ("s.npz", "s.json", "s.csv", "s.sto", "s.png")]
    flags = ["--save", "--json", "--csv", "--sto", "--plot"]
    argv = ["track", "--data", str(data), "--quiet"] + [
        x for f, o in zip(flags, outs, strict=True) for x in (f, str(o))
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and err.startswith("kneeocp: error: ")
    assert not any(o.exists() for o in outs)


def test_missing_file_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["track", "--data", str(tmp_path / "none.csv"), "--json", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and err.count("\n") == 1
    assert not (tmp_path / "o.json").exists()


def test_treatments_are_noted(tmp_path: Path) -> None:
    rows = _motion_rows()
    text = _csv_text(rows[:5] + [rows[4]] + rows[5:]) + "0.25,\n"  # a duplicated row and a row without an angle
    m = read_motion(_csv(tmp_path / "d.csv", text))
    assert m.n_samples == len(rows)
    assert any("duplicated" in n for n in m.notes) and any("missing" in n for n in m.notes)


def test_opensim_header_degrees_and_sign(tmp_path: Path) -> None:
    rows = _motion_rows()
    body = "".join(f"{t!r}\t{-math.degrees(p)!r}\t0\n" for t, p in rows)
    mot = tmp_path / "d.mot"
    mot.write_text(
        f"d\nversion=1\nnRows={len(rows)}\nnColumns=3\ninDegrees=yes\nendheader\ntime\tknee_angle_r\tx\n{body}"
    )
    m = read_motion(mot, flexion_negative=True)
    assert np.allclose(m.phi, [p for _, p in rows], atol=1e-12)
    with pytest.raises(MotionDataError, match="says its angles are in degrees"):
        read_motion(mot, degrees=False)
    mot.write_text(f"d\nversion=1\ntime\tknee_angle_r\n{body}")
    with pytest.raises(MotionDataError, match="endheader"):
        read_motion(mot)


def test_mot_gives_the_csv_fit(tmp_path: Path) -> None:
    synth = synthetic_motion("burst", rate=100.0, duration=0.5)
    t, phi = synth.motion.t, synth.motion.phi
    csv = _csv(tmp_path / "d.csv", _csv_text(list(zip(t.tolist(), phi.tolist(), strict=True))))
    body = "".join(f"{float(a)!r}\t{math.degrees(b)!r}\n" for a, b in zip(t, phi, strict=True))
    mot = tmp_path / "d.mot"
    mot.write_text(f"d\nversion=1\ninDegrees=yes\nendheader\ntime\tknee_angle_r\n{body}")
    a = track(read_motion(csv), "minimal", n_intervals=40, ipopt=QUIET)
    b = track(read_motion(mot), "minimal", n_intervals=40, ipopt=QUIET)
    # the degrees round trip changes the data in the last bits; the fits agree to IPOPT's tolerance
    assert np.max(np.abs(a.output("phi", t) - b.output("phi", t))) < 1e-4
    assert a.objective == pytest.approx(b.objective, rel=1e-3)
    assert float(a.u[0] @ np.diff(a.t)) == pytest.approx(float(b.u[0] @ np.diff(b.t)), rel=1e-3)


def test_min_time_exported_and_tracked_recovers_its_excitation(tmp_path: Path) -> None:
    sol, mot, out = tmp_path / "mt.npz", tmp_path / "mt.mot", tmp_path / "tr.json"
    assert main(["solve", "min-time", "--model", "minimal", "--nodes", "40", "--quiet", "--save", str(sol)]) == 0
    assert main(["export", str(sol), "--out", str(mot)]) == 0
    assert main(["track", "--model", "minimal", "--data", str(mot), "--quiet", "--json", str(out)]) == 0
    mt = Solution.load(str(sol))
    want = float(mt.u[0] @ np.diff(mt.t))
    got = json.loads(out.read_text())
    assert got["problem"] == "track" and got["success"]
    for key in ("status", "iterations", "objective", "rms_angle_error", "max_angle_error", "solve_seconds", "replay"):
        assert key in got
    assert got["excitation_integral"]["n"] == pytest.approx(want, rel=0.1)  # measured: see docs/tracking.md
    assert got["rms_angle_error"] < 5e-3


def test_export_csv_reads_back(tmp_path: Path) -> None:
    sol, csv = tmp_path / "mt.npz", tmp_path / "mt.csv"
    assert main(["solve", "min-time", "--model", "minimal", "--nodes", "20", "--quiet", "--save", str(sol)]) == 0
    assert main(["export", str(sol), "--format", "csv", "--out", str(csv)]) == 0
    m = read_motion(csv)  # header 't [s]', 'phi [rad]'
    assert m.n_samples == 21 and m.phi[0] == pytest.approx(math.pi / 2)


def test_solve_sto_is_the_export_of_its_solution(tmp_path: Path) -> None:
    sol, sto, exported = tmp_path / "mt.npz", tmp_path / "mt.sto", tmp_path / "exported.sto"
    argv = ["solve", "min-time", "--model", "minimal", "--nodes", "20", "--quiet", "--save", str(sol)]
    argv += ["--sto", str(sto)]
    assert main(argv) == 0
    assert main(["export", str(sol), "--out", str(exported)]) == 0
    # the header's first line is the file's stem; the rest is the same table
    assert sto.read_text().splitlines()[1:] == exported.read_text().splitlines()[1:]
    m = read_motion(sto)  # OpenSim names and degrees: read back as a motion in radians
    assert m.n_samples == 21 and m.phi[0] == pytest.approx(math.pi / 2)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["burst", "plateau", "two-bursts"])
def test_synthetic_recovery_minimal(case: str) -> None:
    synth = synthetic_motion(case, "minimal", rate=200.0)
    r = recovery(synth, track(synth.motion, "minimal", ipopt=QUIET))
    assert r["rms_fit_truth"] < r["rms_noise"]
    assert abs(r["int_n_rel_error"]) < 0.05
    assert abs(r["onset_error"]) < 0.02 and abs(r["offset_error"]) < 0.02


@pytest.mark.slow
@pytest.mark.parametrize("model", ["complete", "simplified_complete", "reduced"])
def test_synthetic_recovery_plateau_per_model(model: str) -> None:
    # each model tracks its own data (docs/tracking.md#recovery: the measured accuracy per model)
    synth = synthetic_motion("plateau", model, rate=200.0)
    r = recovery(synth, track(synth.motion, model, ipopt=QUIET))
    assert r["rms_fit_truth"] < r["rms_noise"]
    assert abs(r["int_n_rel_error"]) < 0.05
    assert abs(r["onset_error"]) < 0.02 and abs(r["offset_error"]) < 0.02


def test_a_failed_exact_fine_stage_is_solved_again_with_lbfgs(monkeypatch: pytest.MonkeyPatch) -> None:
    import problems.track as tr
    from ocp import SolveFailed

    real = tr.solve

    def failing_exact(problem, options, guess):  # type: ignore[no-untyped-def]
        if options.ipopt.hessian == "exact-structured" and options.n_intervals == 160:
            raise SolveFailed("exact fine stage failed (test)", "Maximum_Iterations_Exceeded", 7, {}, 0.1)
        return real(problem, options, guess)

    monkeypatch.setattr(tr, "solve", failing_exact)
    synth = synthetic_motion("plateau", rate=100.0, duration=0.8)
    sol = track(synth.motion, "minimal", n_intervals=160, ipopt=QUIET)
    roles = [(st.role, st.status, st.kept) for st in sol.stages]
    assert roles[0][0] == "coarse" and roles[1] == ("fine", "Maximum_Iterations_Exceeded", False)
    assert sol.stages[-1].kept and sol.options.ipopt.hessian == "exact-structured"  # the options asked for
    assert sol.iterations == sum(st.iterations for st in sol.stages)
    assert recovery(synth, sol)["rms_fit_truth"] < recovery(synth, sol)["rms_noise"]
