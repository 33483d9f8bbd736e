"""Reproduce the thesis' Chapter VII: simulate every run, print Tables 7.1–7.3 side by side, draw the figures.

``reproduce(out_dir)`` prints, per run, the thesis value, ours and the difference (relative for Max V and Max Ft,
in mrad for the extension, in ms for the times), the wall time, and one line per reconstructed Table 7.4 run
(25, 26, 28–31). The spec's bar is 1 % on Max V and Max Ft and 2 mrad on the extension for every run but run 4; the
times are not a target (``ode45`` output samples of flat maxima, up to about 10 ms off). Figures (PNG) go to
``out_dir``: 7.2 phase portraits, 7.3 tendon forces of the passive runs, 7.4–7.6 run 8's states, 7.12 series
modulation (runs 8, 22, 24), 7.16 slack tendon (run 29 complete vs run 28 simplified complete) and 7.17–7.18
(complete vs simplified complete, active).
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TextIO

from dynamics import SimulationFailed, Trajectory, jacobian_function, ode_function, outputs_function

from ..files import write_json
from .measure import Row, compare, measure
from .runs import RUNS, ThesisRun, run_thesis

DEFAULT_OUT = Path("out/reproduce")
"""Where ``kneeocp reproduce`` writes its figures and ``comparison.json`` unless told otherwise."""


def _warm_up(runs: list[ThesisRun]) -> None:
    """Build each model's CasADi functions once, so per-run wall times measure integration only."""
    for model in {r.model for r in runs}:
        ode_function(model)
        jacobian_function(model)
        outputs_function(model)


def _row_dict(row: Row) -> dict[str, Any]:
    return {
        "quantity": row.quantity,
        "thesis": row.thesis,
        "ours": row.ours,
        "diff": row.diff,
        "kind": row.kind,
        "tolerance": row.tolerance,
        "passes": row.passes,
    }


def _cell(row: Row) -> str:
    """``thesis  ours  diff`` with the difference in %, mrad or ms."""
    if row.kind == "rel":
        diff = f"{100 * row.diff:+6.2f} %"
    elif row.quantity == "extension":
        diff = f"{1000 * row.diff:+5.2f} mrad"
    else:
        diff = f"{1000 * row.diff:+6.1f} ms"
    return f"{row.thesis:>8.4g} {row.ours:>8.4g} {diff:>10}"


_HEADERS = {
    "max_speed": "Max V [rad/s]",
    "t_max_speed": "at [s]",
    "max_Ft": "Max Ft [N]",
    "t_max_Ft": "at [s]",
    "extension": "extension [rad]",
    "t_extension": "at [s]",
}


def _print_table(title: str, results: list[dict[str, Any]], out: TextIO) -> None:
    if not results:
        return
    quantities = list(RUNS[results[0]["run"]].values)
    print(f"\n{title}   (each column: thesis, ours, difference)", file=out)
    head = "run model               " + " ".join(f"{_HEADERS[q]:^28}" for q in quantities) + "   wall [s]"
    print(head, file=out)
    for res in results:
        if res["error"]:
            print(f"{res['run']:>3} {res['model']:<20}SIMULATION FAILED: {res['error']}", file=out)
            continue
        cells = " ".join(f"{_cell(row):>28}" for row in res["row_objects"])
        verdict = "" if res["target"] else f"   {res['note'].split(':')[0]}"
        bad = [r.quantity for r in res["row_objects"] if r.passes is False]
        if bad:
            verdict += f"   OUTSIDE THE BAR: {', '.join(bad)}"
        print(f"{res['run']:>3} {res['model']:<20}{cells} {res['wall_time_s']:>9.2f}{verdict}", file=out)


def _print_reconstructed(results: list[dict[str, Any]], by_number: dict[int, dict[str, Any]], out: TextIO) -> None:
    title = "Table 7.4 (simplified complete): numbers lost in the OCR, settings reconstructed from Section 7.4"
    print(f"\n{title}", file=out)
    for res in results:
        if res["error"]:
            print(f"{res['run']:>3} {res['model']:<20} SIMULATION FAILED: {res['error']}", file=out)
            continue
        line = (
            f"{res['run']:>3} {res['model']:<20} {res['setting']:<80} final φ {res['final_angle']:.4f} rad "
            f"(π/2 {res['final_angle'] - math.pi / 2:+.4f}), min φ {res['extension']:.4f}, "
            f"Max V {res['max_speed']:.3f}, Max Ft {res['max_Ft']:.1f} N, {res['wall_time_s']:.2f} s"
        )
        other = by_number.get(res["compare_with"] or -1)
        if other is not None and not other["error"] and res["initial"] == "active":
            line += (
                f"; vs run {other['run']}: extension {1000 * (res['extension'] - other['extension']):+.2f} mrad, "
                f"Max Ft {100 * (res['max_Ft'] / other['max_Ft'] - 1):+.2f} %"
            )
        print(line, file=out)


def reproduce(
    out_dir: str | os.PathLike[str] = DEFAULT_OUT,
    stream: TextIO | None = None,
    figures: bool = True,
    runs: Mapping[int, ThesisRun] | None = None,
    simulate_run: Callable[[int], tuple[ThesisRun, Trajectory]] = run_thesis,
) -> list[dict[str, Any]]:
    """Simulate every run in ``runs`` (default :data:`~problems.thesis.runs.RUNS`) with ``simulate_run`` (default
    :func:`~problems.thesis.runs.run_thesis`), print the comparison, write figures and JSON.

    Returns one dict per run: ``run``, ``model``, ``table``, ``target``, ``note``, ``method``, ``wall_time_s``,
    ``error`` (``None``, or the message of a failed simulation, which is reported and skipped), the measured
    ``max_speed``, ``max_Ft``, ``extension``, ``final_angle`` and ``rows`` (thesis, ours, diff, tolerance, passes
    per quantity; empty for runs 25–31).
    """
    out = stream if stream is not None else sys.stdout
    out_path = Path(out_dir)
    run_table = RUNS if runs is None else runs
    runs_list = list(run_table.values())
    _warm_up(runs_list)
    results: list[dict[str, Any]] = []
    trajs: dict[int, Trajectory] = {}
    started = time.perf_counter()
    for run in runs_list:
        changes = ", ".join(f"{k}={v:g}" for k, v in run.changes.items())
        res: dict[str, Any] = {
            "run": run.number,
            "model": run.model_name,
            "table": run.table,
            "target": run.target,
            "note": run.note,
            "initial": run.initial,
            "setting": f"{run.input_label} {run.initial_label}, {changes}",
            "method": run.integrator,
            "compare_with": run.compare_with,
            "error": None,
        }
        t0 = time.perf_counter()
        try:
            _, traj = simulate_run(run.number)
        except SimulationFailed as exc:
            res.update(error=str(exc), wall_time_s=time.perf_counter() - t0, rows=[], row_objects=[])
            results.append(res)
            continue
        res["wall_time_s"] = time.perf_counter() - t0
        trajs[run.number] = traj
        rows = compare(run, traj)
        m = measure(traj)
        res.update({k: m[k] for k in ("max_speed", "max_Ft", "extension", "final_angle")})
        res.update(n_steps=traj.n_steps, rows=[_row_dict(r) for r in rows], row_objects=rows)
        results.append(res)
    total = time.perf_counter() - started
    by_number = {r["run"]: r for r in results}
    targets = [r for r in results if run_table[r["run"]].values and r["target"]]
    inside = [r for r in targets if not r["error"] and all(row["passes"] is not False for row in r["rows"])]
    print(
        f"{len(inside)} of {len(targets)} target runs of the thesis' Chapter VII match its tables within the bar "
        f"(1 % Max V and Max Ft, 2 mrad extension); run 4 is not a target (erratic, see docs/model.md). "
        f"Simulated {len(results)} runs in {total:.1f} s.\n",
        file=out,
    )
    for table, title in (
        ("7.1", "Table 7.1: passive runs"),
        ("7.2", "Table 7.2: active runs (burst 0-0.2 s)"),
        ("7.3", "Table 7.3: series modulation"),
    ):
        _print_table(title, [r for r in results if r["table"] == table], out)
    _print_reconstructed([r for r in results if r["table"] == "7.4"], by_number, out)

    print(f"\n{len(inside)} of {len(targets)} target runs within the bar.", file=out)
    for r in results:
        del r["row_objects"]
    write_json(out_path / "comparison.json", {"runs": results})
    if figures:
        from ..plots.thesis_figures import thesis_figures  # matplotlib is imported only to draw

        for path in thesis_figures(trajs, out_path):
            print(f"wrote {path}", file=out)
    return results
