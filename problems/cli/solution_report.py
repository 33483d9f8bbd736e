"""What ``solve`` and ``replay`` print and write of a solution: its summary lines, the file, the JSON, the plot."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from dynamics import SimulationFailed, Trajectory
from ocp import Solution, SolveFailed, replay
from ocp.exact_start import FROM_SHOT_NOTE
from ocp.multistart import MultiStartResult
from ocp.refine import Refinement
from ocp.replay import certify
from ocp.solve import plain_guess
from ocp.switching import ExactSwitching

from ..export import export_solution
from ..files import write_json
from ..max_force import TIMING_NOTE
from ..summary import solution_summary
from .answer import (
    GUARD_NOTE,
    REPLAY_NOTE,
    STATUS_NOTES,
    answer_line,
    dip_warning,
    eccentric_note,
    exact_optimum_lines,
    graded_note,
    idle_note,
    refinement_lines,
    replay_warning,
    stage_lines,
    switching_lines,
)
from .verdict import Verdict, replay_checks, verdict

NOTES = (TIMING_NOTE, FROM_SHOT_NOTE)
"""The starts of the solution notes printed as notes (what was done and why), not as warnings."""


def finish(
    args: argparse.Namespace,
    solution: Solution,
    extra: dict[str, Any] | None = None,
    multistart: MultiStartResult | None = None,
    refinement: Refinement | None = None,
    switching: ExactSwitching | None = None,
    exact_optimum: tuple[ExactSwitching, str] | None = None,
) -> int:
    """Replay ``solution``, print its report, and write ``--save``, ``--json``, ``--sto`` and ``--plot`` when asked.

    The report's first line is the answer in words (:func:`~problems.cli.answer.answer_line`), its last the
    verdict (:class:`~problems.cli.verdict.Verdict`); between them the solver's record, the replay, each IPOPT
    stage in one line and the notes that explain what may read as a worry. With ``--quiet`` only the first and
    last lines are printed (the warnings of a certified optimum go to stderr).

    An optimum whose replay misses a terminal condition beyond :data:`ocp.replay.CERTIFY_TOLERANCE`, or whose
    ``refinement`` (``solve --refine``) does not meet its accuracy, is certified only by a shooting on the exact
    model: ``switching`` (a bang-bang optimum's exact switch times, reported beside the mesh's answer) or
    ``exact_optimum`` (the exact optimum of the problem as posed, and its objective in words, when settling replaced
    the problem), see :mod:`problems.cli.verdict`. Otherwise it is *uncertified*: the verdict says so, a line
    ``kneeocp: uncertified: ...`` goes to stderr, the JSON has ``certified: false`` and the misses, and the exit
    status is 1; the files asked for are still written, for inspection (docs/decisions.md#hostile-inputs)."""
    report = replay(solution)
    summary = solution_summary(solution, report)
    misses = certify(report, solution.problem.terminal)
    if refinement is not None:
        summary["refinement"] = refinement.describe()
        if not refinement.certified:
            misses.append(f"misses the accuracy asked for: {refinement.reason}")
    optimum, posed = exact_optimum if exact_optimum is not None else (None, "")
    met = replay_checks(bool(solution.problem.terminal), refinement is not None)
    judged = verdict(misses, switching, optimum, solution.model, met)
    if switching is not None:
        summary["switching"] = {**switching.describe(), "misses": list(judged.shot or ())}
    if optimum is not None:
        summary["exact_optimum"] = {
            "objective_description": posed,
            **optimum.describe(),
            "misses": list(judged.optimum or ()),
        }
    summary.update(judged.describe())
    if extra:
        summary.update(extra)
    quiet = bool(getattr(args, "quiet", False))
    lines = _body(args, solution, summary, multistart)
    units = {n: solution.model.unit(n) for n in (optimum.finals if optimum is not None else {})}
    found = refinement_lines(refinement) + switching_lines(switching) + exact_optimum_lines(optimum, posed, units)
    lines += [f"  {line}" for line in found]
    warnings = _warnings(solution, summary)
    print(answer_line(solution, summary))
    if not quiet:
        for line in lines:
            print(line)
        for warning in warnings:
            print(f"  warning: {warning}")
    elif summary["certified"]:  # an uncertified optimum's stderr line says what is wrong, in one line
        for warning in warnings:
            print(f"kneeocp: warning: {warning}", file=sys.stderr)
    write_solution_files(args, solution, summary, quiet)
    if args.plot:
        exact = _exact_curve(judged, switching, optimum, solution)
        from ..plots.solutions import plot_solution  # matplotlib is imported only to draw

        plot_solution(solution, report, args.plot, degrees=getattr(args, "plot_degrees", False), exact=exact)
        if not quiet:
            print(f"  plot {args.plot}")
    print(judged.line())
    if not judged.certified:
        print(f"kneeocp: uncertified: {solution.status}, but the exact-model replay {judged.words()}", file=sys.stderr)
        return 1
    return 0


def _exact_curve(
    judged: Verdict, switching: ExactSwitching | None, optimum: ExactSwitching | None, solution: Solution
) -> tuple[str, Trajectory] | None:
    """The exact shot the figure adds when it certifies the answer (the mesh's trajectory does not), labelled."""
    shot = {"exact shooting": (switching, "exact switching"), "exact optimum": (optimum, "exact optimum")}
    found = shot.get(judged.by or "")
    if found is None or found[0] is None:
        return None
    try:
        return found[1], found[0].trajectory(solution.problem)
    except SimulationFailed:
        return None


def write_solution_files(args: argparse.Namespace, solution: Solution, summary: dict[str, Any], quiet: bool) -> None:
    """``--save`` (the solution file), ``--json`` (``summary``) and ``--sto`` (OpenSim storage), each when asked,
    with a line saying so unless ``quiet``."""
    if args.save:
        solution.save(args.save)
        if not quiet:
            print(f"  saved {args.save}")
    if args.json:
        write_json(args.json, summary)
        if not quiet:
            print(f"  wrote {args.json}")
    if getattr(args, "sto", None):
        export_solution(solution, args.sto, "sto")
        if not quiet:
            print(f"  wrote {args.sto} (OpenSim storage)")


def _body(
    args: argparse.Namespace, solution: Solution, summary: dict[str, Any], multistart: MultiStartResult | None
) -> list[str]:
    """The report between the answer and the verdict (every number the summary printed before issue 15)."""
    rs = summary["replay"]
    lines = [] if multistart is None else [multistart_line(multistart)]
    lines.append(
        f"{summary['problem']} on {summary['model']}: {summary['status']} after {summary['iterations']} iterations "
        f"in {summary['solve_seconds']:.2f} s (build {summary['build_seconds']:.2f} s)"
    )
    statuses = [summary["status"], *(st.status for st in solution.stages)]
    lines += [f"  note: {STATUS_NOTES[s]}" for s in dict.fromkeys(statuses) if s in STATUS_NOTES]
    lines += [
        f"  objective {summary['objective']:.6g} ({summary['objective_description']}), "
        f"T = {summary['final_time']:.6f} s, "
        f"peak Ft {summary['peak_tendon_force']:.1f} N at {summary['t_peak_tendon_force']:.4f} s",
        f"  constraint violation {summary['max_constraint_violation']:.1e}, min phi {summary['min_angle']:.2e} rad",
        f"  replay (exact model): phi(T) {rs['final_angle']:.2e} rad (error {rs['final_angle_error']:.2e}), "
        f"max |dphi| {rs['max_angle_error']:.2e} rad, rms {rs['rms_angle_error']:.2e} rad, "
        f"min phi {rs['min_angle']:.2e} rad",
        f"  note: {REPLAY_NOTE}",
    ]
    if summary["effort"] > 0 or getattr(args, "bound", None):
        bounds = summary["bounds"].items()
        shown = ", ".join(f"{n} in [{_side(lo, '-inf')}, {_side(hi, 'inf')}]" for n, (lo, hi) in bounds)
        lines.append(
            f"  effort W = {summary['effort']:g}, integral of sum u^2 dt = {summary['effort_integral']:.6g} s; "
            f"bounds: {shown or 'none'}"
        )
    if solution.phi_backoff > 0:
        lines.append(f"  phi >= 0 backed off by {solution.phi_backoff:.2e} rad so the replay does not hyperextend")
        lines.append(f"  note: {GUARD_NOTE}")
    lines += [f"  {line}" for line in stage_lines(solution)]
    if summary.get("phases"):
        spent = ", ".join(f"{p['phase']} {p['seconds']:.2f} s" for p in summary["phases"])
        lines.append(f"  time spent (wall): {spent}; then the replay and this report")
    eccentric = eccentric_note(solution, summary["peak_tendon_force"])
    if eccentric and solution.problem.name.startswith("max-force"):
        lines.append(f"  note: {eccentric}")
    lines += [f"  note: {note}" for note in (idle_note(solution), graded_note(solution)) if note]
    lines += [f"  note: {note}" for note in solution.notes if note.startswith(NOTES)]
    return lines


def _warnings(solution: Solution, summary: dict[str, Any]) -> list[str]:
    """What went wrong without failing the solve: the guard's notes, a replay far from the optimiser."""
    far = replay_warning(summary["replay"])
    dip = dip_warning(summary["min_angle"])
    notes = [note for note in solution.notes if not note.startswith(NOTES)]
    return [*notes, *(w for w in (dip, far) if w)]


def _side(value: float | None, none: str) -> str:
    return none if value is None else f"{value:g}"


def failed(exc: SolveFailed) -> int:
    """Print a failed solve's status and message on stderr; exit status 1."""
    print(f"kneeocp: solve failed: {exc.status}: {exc}", file=sys.stderr)
    return 1


def report_multistart(result: MultiStartResult) -> dict[str, Any]:
    """The multi-start's record for the JSON (its line is :func:`multistart_line`)."""
    return result.summary()


def multistart_line(result: MultiStartResult) -> str:
    """What the starts were: ``multi-start: 3/4 converged, objective ... to ...; best from ...``, or, for one
    start, ``one start (no multi-start), from ...``; guesses in words (:func:`~problems.cli.answer.plain_guess`)."""
    ms = result.summary()
    best = plain_guess(result.best.guess)
    if ms["starts"] == 1:
        return f"one start (no multi-start), from {best}"
    return (
        f"multi-start: {ms['converged']}/{ms['starts']} starts converged, objective {ms['objective_min']:.6g} to "
        f"{ms['objective_max']:.6g}; best from {best}"
    )
