"""What a solve means, in words: the answer line that leads a command's output, the verdict that ends it, and the
short explanations of what may read as a worry (issue 15, items 3 and 6).

Every function here only formats numbers already computed (the solution, its summary, its replay); none changes a
number.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from dynamics import get_model
from ocp import Solution, Stage
from ocp.refine import Refinement
from ocp.solve import stage_label
from ocp.switching import ExactSwitching

from ..registry import Headline

SWITCH_LEVEL = 0.5
"""An input counts as on at or above this level and off below it, for the switch times of the answer line."""

REPLAY_WARN_RAD = 1e-3
"""[rad] A replay whose angle strays further than this from the optimiser's trajectory (``max |dphi|``) gets a
warning line: the optimum's motion is not what the exact model does with its excitation to that precision."""

STATUS_NOTES = {
    "Solved_To_Acceptable_Level": (
        "Solved_To_Acceptable_Level: IPOPT stopped at its looser 'acceptable' tolerances (the objective no longer "
        "changed); this is a converged optimum, and the exact-model replay below is what certifies it"
    ),
}
"""Explanations of IPOPT statuses that read as a worry but are not, printed once after their first use."""

REPLAY_NOTE = (
    "replay: the optimal excitation integrated on the exact (unsmoothed) model; error = the replay's final angle "
    "minus the optimiser's"
)
GUARD_NOTE = (
    "backed off (the guard): the first optimum's replay went past full extension (phi < 0), so it was re-solved "
    "with phi >= 0 tightened by this margin"
)


def _time(t: float) -> str:
    return f"{t:.3f} s"


def switch_times(solution: Solution, name: str) -> list[tuple[float, float, bool]]:
    """``(t_from, t_to, on)`` of every switch of input ``name`` across :data:`SWITCH_LEVEL` (``on``: upwards).

    A switch through intervals at intermediate levels (more than 1 % of the input's range from both its lowest
    and highest value) spans them: ``t_from`` is where they start, ``t_to`` where they end; a clean switch has
    ``t_from == t_to``, a mesh node."""
    u = solution.inputs[name]
    t = solution.t
    lo, hi = float(u.min()), float(u.max())
    margin = 0.01 * (hi - lo)

    def between(k: int) -> bool:
        return lo + margin < u[k] < hi - margin

    on = u >= SWITCH_LEVEL
    crossings = [k for k in range(len(u) - 1) if on[k] != on[k + 1]]
    out = []
    for i, k in enumerate(crossings):
        # the span stops at the neighbouring crossings: a run of graded intervals holding several switches
        # gives each its own part of the run, not the whole run
        first = crossings[i - 1] + 1 if i > 0 else 0
        last = crossings[i + 1] if i + 1 < len(crossings) else len(u)
        b = k + 1
        while b - 1 >= first and between(b - 1):
            b -= 1
        e = k + 1
        while e < last and between(e):
            e += 1
        out.append((float(t[b]), float(t[e]), bool(on[k + 1])))
    return out


def switch_phrase(solution: Solution, name: str) -> str:
    """``the excitation switches off between 0.254 and 0.258 s`` (or at a time, or stays on/off throughout)."""
    u = solution.inputs[name]
    who = "the excitation" if name == "n" else f"the hamstrings' excitation {name}"
    switches = switch_times(solution, name)
    if not switches:
        return f"{who} stays {'on' if u[0] >= SWITCH_LEVEL else 'off'} throughout"

    def when(a: float, b: float) -> str:
        return f"at {_time(a)}" if _time(a) == _time(b) else f"between {a:.3f} and {_time(b)}"

    words = [f"{'on' if up else 'off'} {when(a, b)}" for a, b, up in switches[:4]]
    more = f" (and {len(switches) - 4} more switches)" if len(switches) > 4 else ""
    start = "" if u[0] >= SWITCH_LEVEL or not switches[0][2] else "starts off, "
    return f"{who} {start}switches {', then '.join(words)}{more}"


def _switches(solution: Solution) -> str:
    return "; ".join(switch_phrase(solution, name) for name in solution.model.input_names)


def _times(shot: dict[str, Any]) -> str:
    """A described exact shot's switch times, every input's, in seconds to 0.1 ms."""
    return ", ".join(f"{t:.4f}" for ts in shot["switch_times"].values() for t in ts)


def _exact(summary: dict[str, Any], force: bool = False) -> str:
    """``; exactly (bang-bang, on the exact model) at 0.2565 s, T = 0.2714 s`` when the shooting converged and
    certifies its answer; with ``force``, also the exact ``Ft(T)`` when the shot's problem fixed it (the timed
    max-force peak)."""
    exact = summary.get("switching")
    if not exact or not exact["success"] or exact.get("misses"):
        return ""
    times = _times(exact)
    ft = exact["finals"].get("Ft") if force else None
    at = f", Ft(T) = {ft:.1f} N" if ft is not None and math.isfinite(ft) else ""
    removed = exact.get("removed_arcs") or []
    how = "shot on the exact model" + (f", without the mesh's {', '.join(removed)}" if removed else "")
    if not times:  # constant inputs: only T was shot
        return f"; exactly ({how}) T = {exact['t_final']:.4f} s{at}"
    return f"; exactly (bang-bang, {how}) at {times} s, T = {exact['t_final']:.4f} s{at}"


def _exact_maximum(summary: dict[str, Any]) -> str:
    """``; the exact maximum (bang-bang, shot on the exact model): Ft = 2520.4 N at t_f = 0.4835 s, switches at ...``
    when the posed problem's exact optimum is what certifies the answer (the timing's own shooting did not)."""
    optimum = summary.get("exact_optimum")
    if summary.get("certified_by") != "exact optimum" or not optimum or "Ft" not in optimum["finals"]:
        return ""
    return (
        f"; the exact maximum (bang-bang, shot on the exact model): Ft = {optimum['finals']['Ft']:.1f} N at "
        f"t_f = {optimum['t_final']:.4f} s, switches at {_times(optimum)} s"
    )


def _target_angle(solution: Solution) -> float:
    """The user's ``φ(T)``: the problem's terminal value, unless the guard raised it to its back-off."""
    target = float(solution.problem.terminal.get("phi", 0.0))
    backoff = solution.phi_backoff
    return 0.0 if backoff > 0 and math.isclose(target, backoff, rel_tol=1e-12, abs_tol=0.0) else target


def answer_line(solution: Solution, summary: dict[str, Any]) -> str:
    """The first line of ``solve``/``replay``: the optimum in plain words and units."""
    name = solution.problem.name
    if name == "min-time":
        target = _target_angle(solution)
        where = (
            "full extension (phi = 0)"
            if target == 0.0
            else f"the target angle phi = {target:g} rad ({math.degrees(target):.1f} deg)"
        )
        return f"The leg reaches {where} in {solution.t_final:.4f} s; {_switches(solution)}{_exact(summary)}."
    if name.startswith("max-force"):
        peak, t_peak = summary["peak_tendon_force"], summary["t_peak_tendon_force"]
        if name == "max-force-impulse":
            return (
                f"Largest tendon impulse {solution.objective:.5g} N*s (integral of Ft dt over {solution.t_final:g} s); "
                f"peak quadriceps tendon force {peak:.0f} N at {t_peak:.3g} s; {_switches(solution)}{_exact(summary)}."
            )
        how = " while the leg only extends (phi_dot <= 0)" if name == "max-force-extension" else ""
        return (
            f"Peak quadriceps tendon force {peak:.0f} N at {t_peak:.3g} s{how}, from rest hanging with the "
            f"excitation n in [0, 1]; {_switches(solution)}{_exact(summary, force=True)}{_exact_maximum(summary)}."
        )
    return f"{name} on {solution.model.name}: objective {solution.objective:.6g} ({summary['objective_description']})."


def stage_lines(solution: Solution) -> list[str]:
    """One compact line per IPOPT stage: ``IPOPT stage 1/2, solve, N=100: 100 iterations, ..., 0.50 s``."""
    n = len(solution.stages)
    return [_stage_line(i + 1, n, st) for i, st in enumerate(solution.stages)]


def _stage_line(i: int, n: int, stage: Stage) -> str:
    """The stage's line; its note (why it ran, or how its problem differed) in brackets."""
    kept = ", kept" if stage.kept else ""
    note = f" ({stage.note})" if stage.note else ""
    return (
        f"IPOPT stage {i}/{n}, {stage_label(stage.role, stage.n_intervals)}: {stage.iterations} iterations, "
        f"{stage.status}, {stage.solve_seconds:.2f} s{note}{kept}"
    )


def replay_warning(replay_summary: dict[str, Any]) -> str | None:
    """A warning when the replay strays from the optimiser's trajectory by more than :data:`REPLAY_WARN_RAD`."""
    err = replay_summary.get("max_angle_error")
    if err is None or not err > REPLAY_WARN_RAD:
        return None
    return (
        f"the exact-model replay strays up to {err:.2e} rad ({math.degrees(err):.2f} deg) from the optimiser's "
        f"angle (more than {REPLAY_WARN_RAD:g} rad): the optimum's motion is only approximately what the exact "
        "model does with this excitation; --refine (or a finer --nodes) narrows the gap"
    )


def eccentric_note(solution: Solution, peak: float) -> str | None:
    """Why ``Ft`` may exceed ``Fmax``: the force-velocity factor ``Fv > 1`` of a lengthening fibre (spec 2.7)."""
    fmax = solution.problem.params.Fmax
    if not peak > fmax:
        return None
    text = (
        f"the peak Ft {peak:.0f} N exceeds Fmax = {fmax:.0f} N, the isometric maximum: a lengthening (eccentric) "
        "fibre pulls harder, by the force-velocity factor Fv up to 2"
    )
    if "Fv" in solution.model.output_names:
        _, t_peak = solution.peak("Ft")
        fv = float(solution.output("Fv", np.array([t_peak]))[0])
        text += f" (Fv = {fv:.2f} at the peak)"
    return text + ", plus the passive forces"


IDLE_SHARE = 0.05
"""An input off for more than this share of ``T`` from the start, while the leg hangs at rest, gets the idle note."""

DIP_RAD = 1e-7
"""[rad] The optimiser's interpolated ``φ`` below ``−DIP_RAD`` between collocation points gets a warning."""


def idle_note(solution: Solution) -> str | None:
    """Why an optimum may start with every input off: the leg hangs at rest, so the wait changes nothing."""
    lows = solution.u.max(axis=0) < 1e-3
    if not lows[0]:
        return None
    k = int(np.argmin(lows)) if not lows.all() else lows.size
    wait = float(solution.t[k])
    speed = solution.states.get("phi_dot")
    if wait <= IDLE_SHARE * solution.t_final or speed is None or np.max(np.abs(speed[: k + 1])) > 1e-6:
        return None
    return (
        f"every input is off for the first {wait:.3f} s, while the leg hangs at rest: that wait changes nothing "
        f"(the same motion could start at once and peak {wait:.3f} s earlier); only the tie-break term on T "
        "discourages it, weakly, so the peak's time is not unique"
    )


def graded_note(solution: Solution) -> str | None:
    """What intermediate input levels mean when they are more than the single interval of a switch."""
    u = solution.u
    mid = (u > 1e-3) & (u < 1 - 1e-3)
    counts = mid.sum(axis=1)
    if counts.max() <= 3:
        return None
    i = int(np.argmax(counts))
    name = solution.model.input_names[i]
    span = solution.t[np.flatnonzero(mid[i])]
    return (
        f"{name} takes intermediate levels on {int(counts[i])} of {solution.n_intervals} intervals (between "
        f"{span[0]:.3f} and {span[-1]:.3f} s): the optimum grades the excitation there instead of switching it, "
        "resolved only to the mesh's interval length (--refine checks it against the exact model)"
    )


def dip_warning(min_angle: float) -> str | None:
    """A warning when the optimiser's own ``φ`` dips below 0 between collocation points."""
    if not min_angle < -DIP_RAD:
        return None
    return (
        f"the optimiser's trajectory dips to phi = {min_angle:.2e} rad between collocation points (phi >= 0 holds "
        "at the points only); --refine splits those intervals until the dip is gone"
    )


def refinement_lines(refinement: Refinement | None) -> list[str]:
    """The refinement's rounds and outcome (``solve --refine``), one line per round after a heading."""
    if refinement is None:
        return []
    acc = refinement.accuracy
    first, last = refinement.rounds[0], refinement.rounds[-1]
    head = (
        f"refinement (accuracy: phi within {acc.limit_state:g} rad, other states within {acc.relative:g} of their "
        f"scale): {len(refinement.rounds) - 1} re-solves, N {first.n_intervals} -> {last.n_intervals}"
    )
    if last.smoothing_narrowed > 1:
        head += f", smoothing narrowed {last.smoothing_narrowed:g}x"
    outcome = (
        f"met: the replay stays within {last.replay_error:.2g} of the tolerance"
        if refinement.certified
        else f"NOT met: {refinement.reason}"
    )
    rounds = [
        f"  round {i}: N = {r.n_intervals}, replay {r.replay_error:.3g} x tolerance (worst in {r.worst_state}), "
        + (f"worst interval {r.worst_interval} at {r.worst_local_error:.3g} x, " if r.worst_local_error > 0 else "")
        + (f"smoothing narrowed {r.smoothing_narrowed:g}x, " if r.smoothing_narrowed > 1 else "")
        + f"{r.iterations} iterations, {r.seconds:.2f} s"
        for i, r in enumerate(refinement.rounds)
    ]
    return [f"{head}; {outcome}", *rounds]


def switching_lines(switching: ExactSwitching | None) -> list[str]:
    """The exact switch times of a bang-bang optimum beside the mesh's estimate."""
    if switching is None:
        return []
    parts = []
    for bang, mesh in zip(switching.inputs, switching.mesh_switches, strict=True):
        if not bang.switches:
            continue
        arcs = " -> ".join(f"{v:g}" for v in bang.values)
        at = ", ".join(f"{t:.6f}" for t in bang.switches)
        was = ", ".join(f"{t:.6f}" for t in mesh)
        parts.append(f"{bang.name} {arcs} at {at} s (mesh estimate {was} s)")
    if switching.removed:
        parts.append(f"without the mesh's {', '.join(switching.removed)}")
    miss = ", ".join(f"{n} {v:.1e}" for n, v in switching.terminal_miss.items())
    status = "" if switching.success else f"; NOT converged: {switching.message}"
    parts = parts or ["no switch (" + ", ".join(f"{b.name} = {b.values[0]:g}" for b in switching.inputs) + ")"]
    return [
        f"exact switching (bang-bang; shooting on the exact model): {'; '.join(parts)}; T = {switching.t_final:.6f} s "
        f"(mesh {switching.mesh_t_final:.6f} s); terminal miss {miss or 'none'}{status}",
        *([f"  note: {switching.note}"] if switching.note else []),
        "  note: the mesh can only switch at its nodes; the interval at an intermediate level is its approximation "
        "of a switch inside it, which the shooting places exactly",
    ]


def exact_optimum_lines(optimum: ExactSwitching | None, posed: str, units: dict[str, str]) -> list[str]:
    """The exact model's optimum of the problem as posed (``posed``: its objective in words), shot from the settled
    answer's switching, when settling replaced the problem (the max-force peak's timing)."""
    if optimum is None:
        return []
    finals = ", ".join(f"{n} = {v:.7g} {units.get(n, '')}".rstrip() for n, v in optimum.finals.items())
    arcs = "; ".join(
        f"{b.name} {' -> '.join(f'{v:g}' for v in b.values)} at {', '.join(f'{t:.6f}' for t in b.switches)} s"
        for b in optimum.inputs
        if b.switches
    )
    status = "" if optimum.success else f"; NOT converged: {optimum.message}"
    removed = (
        f" (without the mesh's {', '.join(optimum.removed)}: the exact model does better)" if optimum.removed else ""
    )
    return [
        f"exact optimum of the problem as posed ({posed}; shooting on the exact model): {finals} at "
        f"t_f = {optimum.t_final:.6f} s, {arcs}{removed}{status}",
        "  note: the answer above is timed; this is the optimum itself, which does not depend on the mesh or the start",
    ]


def _value(v: float, unit: str) -> str:
    return f"{v:.5g} {unit}"


def _solved(rows: list[dict[str, Any]], column: str) -> list[dict[str, Any]]:
    return [r for r in rows if r.get("success") and isinstance(r.get(column), int | float) and math.isfinite(r[column])]


def _reported(rows: list[dict[str, Any]], headline: Headline) -> Headline:
    """``headline`` on its exact column when every converged row has an exact value, else as it is."""
    good = [r for r in rows if r.get("success")]
    if headline.exact and good and len(_solved(good, headline.exact)) == len(good):
        return replace(headline, column=headline.exact, words=f"{headline.words} (exact model)")
    return headline


def compare_answer(rows: list[dict[str, Any]], headline: Headline, nodes: int) -> str:
    """The first line of ``compare``: the best and worst model by the problem's headline quantity."""
    headline = _reported(rows, headline)
    good = _solved(rows, headline.column)
    tail = f"{len(good)}/{len(rows)} models solved at N = {nodes}"
    if not good:
        return f"No model was solved ({tail})."
    ranked = sorted(good, key=lambda r: r[headline.column], reverse=headline.maximize)
    best, worst = ranked[0], ranked[-1]
    word = ("largest", "smallest") if headline.maximize else ("shortest", "longest")
    first = f"{headline.words[0].upper()}{headline.words[1:]}"
    if len(ranked) == 1:
        return f"{first}: {_value(best[headline.column], headline.unit)} on the {_title(best)} model ({tail})."
    return (
        f"{first}: {word[0]} on the {_title(best)} model ({_value(best[headline.column], headline.unit)}), "
        f"{word[1]} on the {_title(worst)} model ({_value(worst[headline.column], headline.unit)}); {tail}."
    )


def _title(row: dict[str, Any]) -> str:
    """A row's model in words (``simplified complete``, not its key ``simplified_complete``)."""
    return get_model(row["model"]).title


def sweep_answer(rows: list[dict[str, Any]], headline: Headline, names: list[str], units: dict[str, str]) -> str:
    """The first line of ``sweep``: how the headline quantity moves over the grid, and its extremes."""
    headline = _reported(rows, headline)
    good = _solved(rows, headline.column)
    tail = f"{len(good)}/{len(rows)} points converged"
    if not good:
        return f"No point of the sweep converged ({tail})."

    def where(r: dict[str, Any]) -> str:
        return ", ".join(f"{n} = {r[n]:g}{' ' + units[n] if units.get(n) else ''}" for n in names)

    lo = min(good, key=lambda r: r[headline.column])
    hi = max(good, key=lambda r: r[headline.column])
    first = f"{headline.words[0].upper()}{headline.words[1:]}"
    return (
        f"{first} ranges from {_value(lo[headline.column], headline.unit)} (at {where(lo)}) to "
        f"{_value(hi[headline.column], headline.unit)} (at {where(hi)}) over the grid; {tail}."
    )


def convergence_answer(result: dict[str, Any], headline: Headline, model: str, replay_tol: float) -> str:
    """The first line of ``convergence``: the headline value on the finest converged mesh and, per scheme, the
    smallest mesh whose replay meets the tolerance."""
    headline = _reported(result["rows"], headline)
    good = _solved(result["rows"], headline.column)
    if not good:
        return f"No mesh converged on the {model} model."
    finest = max(good, key=lambda r: r["nodes"])
    per = "; ".join(
        f"{scheme}: adequate from N = {s['smallest_mesh_meeting_replay_tol']}"
        if s["smallest_mesh_meeting_replay_tol"] is not None
        else f"{scheme}: no mesh adequate"
        for scheme, s in result["schemes"].items()
    )
    return (
        f"{headline.words[0].upper()}{headline.words[1:]} on the {model} model: "
        f"{_value(finest[headline.column], headline.unit)} on the finest mesh ({finest['scheme']}, "
        f"N = {finest['nodes']}); {per} (the replay's phi(T) within {replay_tol:g} rad)."
    )
