"""What ``solve`` and ``replay`` print and write of a solution: its summary lines, the file, the JSON, the plot."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ocp import Solution, SolveFailed, Stage, replay
from ocp.multistart import MultiStartResult
from ocp.replay import certify

from ..export import export_solution
from ..files import write_json
from ..plots.solutions import plot_solution
from ..summary import solution_summary


def finish(args: argparse.Namespace, solution: Solution, extra: dict[str, Any] | None = None) -> int:
    """Replay ``solution``, print its summary, and write ``--save``, ``--json``, ``--sto`` and ``--plot`` when asked.

    An optimum whose replay misses a terminal condition beyond :data:`ocp.replay.CERTIFY_TOLERANCE` is
    *uncertified*: a line ``kneeocp: uncertified: ...`` on stderr, ``certified: false`` and the misses in the JSON,
    exit status 1; the files asked for are still written, for inspection (docs/decisions.md#hostile-inputs)."""
    report = replay(solution)
    summary = solution_summary(solution, report)
    misses = certify(report, solution.problem.terminal)
    summary["certified"] = not misses
    summary["certification"] = "; ".join(misses) if misses else "the replay meets the terminal conditions"
    if extra:
        summary.update(extra)
    rs = summary["replay"]
    print(
        f"{summary['problem']} on {summary['model']}: {summary['status']} after {summary['iterations']} iterations "
        f"in {summary['solve_seconds']:.2f} s (build {summary['build_seconds']:.2f} s)\n"
        f"  objective {summary['objective']:.6g} ({summary['objective_description']}), "
        f"T = {summary['final_time']:.6f} s, "
        f"peak Ft {summary['peak_tendon_force']:.1f} N at {summary['t_peak_tendon_force']:.4f} s\n"
        f"  constraint violation {summary['max_constraint_violation']:.1e}, min phi {summary['min_angle']:.2e} rad\n"
        f"  replay (exact model): phi(T) {rs['final_angle']:.2e} rad (error {rs['final_angle_error']:.2e}), "
        f"max |dphi| {rs['max_angle_error']:.2e} rad, rms {rs['rms_angle_error']:.2e} rad, "
        f"min phi {rs['min_angle']:.2e} rad"
    )
    if summary["effort"] > 0 or getattr(args, "bound", None):
        bounds = summary["bounds"].items()
        shown = ", ".join(f"{n} in [{_side(lo, '-inf')}, {_side(hi, 'inf')}]" for n, (lo, hi) in bounds)
        print(
            f"  effort W = {summary['effort']:g}, integral of sum u^2 dt = {summary['effort_integral']:.6g} s; "
            f"bounds: {shown or 'none'}"
        )
    if solution.phi_backoff > 0:
        print(f"  phi >= 0 backed off by {solution.phi_backoff:.2e} rad so the replay does not hyperextend")
    if len(solution.stages) > 1:
        print("  stages: " + "; ".join(_stage_line(st) for st in solution.stages))
    for note in solution.notes:
        print(f"  warning: {note}")
    if args.save:
        solution.save(args.save)
        print(f"  saved {args.save}")
    if args.json:
        write_json(args.json, summary)
    if getattr(args, "sto", None):
        export_solution(solution, args.sto, "sto")
        print(f"  OpenSim storage {args.sto}")
    if args.plot:
        plot_solution(solution, report, args.plot)
        print(f"  plot {args.plot}")
    if misses:
        print(
            f"kneeocp: uncertified: {solution.status}, but the exact-model replay {'; '.join(misses)}", file=sys.stderr
        )
        return 1
    return 0


def _side(value: float | None, none: str) -> str:
    return none if value is None else f"{value:g}"


def _stage_line(stage: Stage) -> str:
    """One IPOPT solve in a few words: ``fine N=200 (warm start ...): 45 it, Solve_Succeeded, kept``."""
    kept = ", kept" if stage.kept else ""
    return f"{stage.role} N={stage.n_intervals}: {stage.iterations} it, {stage.status}{kept}"


def failed(exc: SolveFailed) -> int:
    """Print a failed solve's status and message on stderr; exit status 1."""
    print(f"kneeocp: solve failed: {exc.status}: {exc}", file=sys.stderr)
    return 1


def report_multistart(result: MultiStartResult) -> dict[str, Any]:
    """Print the multi-start's one line (starts converged, objective range, best guess); return its record."""
    ms = result.summary()
    print(
        f"multi-start: {ms['converged']}/{ms['starts']} converged, objective {ms['objective_min']:.6g} to "
        f"{ms['objective_max']:.6g}; best from {result.best.guess}"
    )
    return ms
