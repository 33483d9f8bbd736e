"""The certification report of issue 13 ("What it must show"): every model and problem solved with refinement at the
defaults, the min-time answers from every path a user can take, and the complete model at Bm = 500.

Run from the repository root (``docs/regenerate.py`` runs each part as one of its studies):

    python docs/certified/run.py                     # every part (about 20 minutes on 2 loaded cores)
    python docs/certified/run.py --only max-force    # some parts: min-time, max-force (its three variants),
                                                     # max-force-peak, -extension, -impulse, reproducible, unreachable

``min-time`` and ``max-force-*`` run ``kneeocp solve PROBLEM --model M --refine --json ...`` (the command line itself,
so its defaults are what is certified) and write one row per model to ``docs/certified/certified.csv``; a part re-run
replaces its own rows and keeps the others. Each solve's JSON and printed output stay next to the table
(``PROBLEM-MODEL.json``/``.txt``). ``reproducible`` measures the min-time ``T`` (mesh and exact switching) of each
model from a cold solve, a warm start from the Bm = 100 N*s/m optimum, an uninterrupted sweep over
Bm = 100, 180, 257.1, the same sweep interrupted (SIGINT after its first point) and resumed, and on a local Dask
cluster: ``reproducible.csv``. ``unreachable`` runs ``kneeocp solve min-time --model complete --set Bm=500``:
``unreachable.csv``, and solves the reachability problem behind its verdict on N = 100, 200 and 400 intervals:
``reachability.csv``. Afterwards the tables of ``docs/certified.md`` between its ``generated`` markers are rewritten
from the CSV files; the prose around them is not.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))  # this checkout's packages, here and in the processes a Dask cluster spawns

OUT = ROOT / "docs" / "certified"
PAGE = ROOT / "docs" / "certified.md"
MODELS = ("complete", "simplified-complete", "reduced", "minimal")
"""The models in table order (command-line names)."""

PROBLEMS: dict[str, tuple[str, ...]] = {
    "min-time": ("min-time",),
    "max-force-peak": ("max-force", "--variant", "peak"),
    "max-force-extension": ("max-force", "--variant", "extension"),
    "max-force-impulse": ("max-force", "--variant", "impulse"),
}
"""Each certified problem and its ``kneeocp solve`` arguments."""

PARTS = (*PROBLEMS, "min-time", "max-force", "reproducible", "unreachable")
NEIGHBOUR_BM = 100.0
"""[N*s/m] The neighbour a warm start and the sweeps start from (the Bm sweep of docs/README.md has this point)."""

SWEEP_BM = (NEIGHBOUR_BM, 180.0, 257.1)
"""[N*s/m] The sweeps' grid: one chain (``--workers 1``), the default Bm = 257.1 last, so that inside the sweep it is
warm-started from 180, and after the interruption the resumed sweep solves 180 cold and 257.1 warm from that."""

DEFAULT_BM = 257.1

PATHS = ("cold", "warm", "sweep", "resumed", "dask")
"""The paths to a min-time answer ``reproducible.csv`` compares, in table order."""

CERTIFIED_COLUMNS = (
    "problem",
    "model",
    "certified",
    "certified_by",
    "status",
    "result",
    "result_unit",
    "final_time",
    "peak_tendon_force",
    "burst_peak_tendon_force",
    "exact_final_time",
    "exact_miss_phi",
    "exact_miss_phi_dot",
    "exact_final_force",
    "exact_maximum",
    "exact_maximum_converged",
    "rounds",
    "round_nodes",
    "round_worst_interval",
    "round_worst_local_error",
    "round_replay_error",
    "round_worst_state",
    "round_smoothing_narrowed",
    "round_iterations",
    "round_seconds",
    "replay_error",
    "replay_worst_state",
    "replay_max_phi_error",
    "replay_final_phi_error",
    "min_phi_optimum",
    "min_phi_replay",
    "iterations",
    "wall_seconds",
    "load",
    "reason",
)
"""``certified.csv``: a ``round_*`` column lists every refinement round, ``;``-separated (the first round is the
unrefined solve; its iterations and seconds are those of the solution it kept, the best start of a multi-start);
``replay_*`` and ``min_phi_*`` are the returned solution's (the last round's): the replay's worst deviation over the
dense grid in tolerances and its state, its worst and final ``φ`` deviation [rad], and the dense minimum of ``φ`` on
the optimiser's interpolant and on the replay [rad]. ``exact_final_time`` and ``exact_final_force`` are the answer's
converged exact shot (its ``T``; the timed max-force peak's ``Ft(T)``), ``certified_by`` says which certificate holds
(``replay`` or ``exact shooting``). ``load`` is the machine's one-minute load average at the start."""

REPRODUCIBLE_COLUMNS = (
    "model",
    "path",
    "Bm",
    "success",
    "final_time",
    "exact_final_time",
    "relative_mesh",
    "relative_exact",
    "exact_miss_phi",
    "exact_miss_phi_dot",
    "iterations",
    "warm_started",
    "how",
    "seconds",
)
"""``reproducible.csv``: ``relative_*`` is ``|T − T_cold| / T_cold`` of the mesh's and the exact ``T`` at the same
Bm (the cold solve at Bm = 257.1; the uninterrupted sweep's point at 180)."""

UNREACHABLE_COLUMNS = ("model", "Bm", "outcome", "status", "final_time", "closest_phi", "message", "wall_seconds")

REACH_MESHES = (100, 200, 400)
"""Meshes on which ``unreachable`` solves the reachability problem of the complete model at Bm = 500 itself."""

REACH_COLUMNS = (
    "nodes",
    "status",
    "iterations",
    "final_time",
    "mesh_final_phi",
    "replay_min_phi",
    "own_model_error",
    "own_model_state",
    "seconds",
)
"""``reachability.csv``: the reachability optimum (``min φ(T)`` from the 0.6 s burst, as ``solve`` asks it) per mesh:
``φ(T)`` on the optimiser's mesh, the smallest ``φ`` of its exact-model replay, and how far the control replayed on
the optimiser's own smoothed model strays from the optimiser's trajectory (worst state, in tolerances of
``ocp.refine.Accuracy``; above 1 the mesh does not resolve the motion it reports)."""


def _cli(args: Iterable[str]) -> list[str]:
    return [sys.executable, "-m", "problems", *args]


def _semicolons(values: Iterable[Any], fmt: Callable[[Any], str] = str) -> str:
    return ";".join(fmt(v) for v in values)


def _num(value: Any) -> str:
    return "" if value is None or (isinstance(value, float) and not math.isfinite(value)) else repr(float(value))


def burst_peak(model: str) -> float:
    """[N] The peak tendon force of the thesis' burst (``n = 1`` on [0, 0.2] s) from rest hanging on the exact model:
    what the issue's 1.5x countermovement target is measured against."""
    from dynamics import Burst, KneeParameters, get_model, simulate

    m = get_model(model)
    traj = simulate(m, KneeParameters(), Burst(0.0, 0.2), 0.3, rtol=1e-10, atol_scale=1e-11)
    return float(traj.extremum("Ft", "max")[0])


def certify(problem: str, model: str) -> dict[str, Any]:
    """One row of ``certified.csv``: ``kneeocp solve ... --refine`` of ``problem`` on ``model``, read from its JSON
    (or, if the solve failed, its message)."""
    stem = f"{problem}-{model}"
    json_path = OUT / f"{stem}.json"
    json_path.unlink(missing_ok=True)
    args = [
        "solve",
        *PROBLEMS[problem],
        "--model",
        model,
        "--refine",
        "--quiet",
        "--json",
        str(json_path.relative_to(ROOT)),
    ]
    load = os.getloadavg()[0]
    started = time.perf_counter()
    done = subprocess.run(_cli(args), cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - started
    (OUT / f"{stem}.txt").write_text(
        f"$ {shlex.join(('kneeocp', *args))}\n{done.stdout}{done.stderr}exit {done.returncode}\n"
    )
    row: dict[str, Any] = {"problem": problem, "model": model.replace("-", "_"), "wall_seconds": f"{wall:.1f}"}
    row["load"] = f"{load:.2f}"
    if problem.startswith("max-force"):
        row["burst_peak_tendon_force"] = _num(burst_peak(model))
    if not json_path.exists():
        words = " ".join((done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1].split())
        row.update(certified=False, status="failed", reason=words.removeprefix("kneeocp: "))
        return row
    s = json.loads(json_path.read_text())
    rounds = s["refinement"]["rounds"]
    last = rounds[-1]
    impulse = problem == "max-force-impulse"
    row.update(
        certified=bool(s["certified"]),
        status=s["status"],
        result=_num(
            s["final_time"] if problem == "min-time" else s["objective"] if impulse else s["peak_tendon_force"]
        ),
        result_unit="s" if problem == "min-time" else "N*s" if impulse else "N",
        final_time=_num(s["final_time"]),
        peak_tendon_force=_num(s["peak_tendon_force"]),
        rounds=len(rounds),
        round_nodes=_semicolons(r["n_intervals"] for r in rounds),
        round_worst_interval=_semicolons(r["worst_interval"] for r in rounds),
        round_worst_local_error=_semicolons((r["worst_local_error"] for r in rounds), lambda v: _num(v) or "nan"),
        round_replay_error=_semicolons((r["replay_error"] for r in rounds), lambda v: f"{v:.4g}"),
        round_worst_state=_semicolons(r["worst_state"] for r in rounds),
        round_smoothing_narrowed=_semicolons(r["smoothing_narrowed"] for r in rounds),
        round_iterations=_semicolons(r["iterations"] for r in rounds),
        round_seconds=_semicolons((r["seconds"] for r in rounds), lambda v: f"{v:.2f}"),
        replay_error=_num(last["replay_error"]),
        replay_worst_state=last["worst_state"],
        replay_max_phi_error=_num(s["replay"]["max_angle_error"]),
        replay_final_phi_error=_num(s["replay"]["final_angle_error"]),
        min_phi_optimum=_num(last["min_limit_optimum"]),
        min_phi_replay=_num(last["min_limit_replay"]),
        iterations=s["iterations"],
        certified_by=s.get("certified_by") or "",
        reason="" if s.get("certified_by") == "replay" else s["certification"],
    )
    optimum = s.get("exact_optimum")  # the max-force peak: its maximum shot on the exact model
    if optimum and "Ft" in optimum["finals"]:
        row.update(exact_maximum=_num(optimum["finals"]["Ft"]), exact_maximum_converged=bool(optimum["success"]))
    exact = s.get("switching")
    if exact and exact["success"]:
        row.update(
            exact_final_time=_num(exact["t_final"]),
            exact_miss_phi=_num(exact["terminal_miss"].get("phi")),
            exact_miss_phi_dot=_num(exact["terminal_miss"].get("phi_dot")),
            exact_final_force=_num(exact["finals"].get("Ft")),
        )
    return row


def _merge(path: Path, columns: tuple[str, ...], rows: list[dict[str, Any]], keys: tuple[str, ...]) -> None:
    """Write ``rows`` into the CSV ``path``, replacing the rows with the same ``keys`` and keeping the others."""
    old = list(csv.DictReader(open(path, newline=""))) if path.exists() else []
    new_keys = {tuple(str(r[k]) for k in keys) for r in rows}
    kept = [r for r in old if tuple(r[k] for k in keys) not in new_keys]
    order = {p: i for i, p in enumerate((*PROBLEMS, *PATHS))} | {m.replace("-", "_"): i for i, m in enumerate(MODELS)}

    def rank(value: Any) -> float:
        return order.get(str(value), float(value) if str(value).replace(".", "", 1).isdigit() else 99)

    merged = sorted(kept + rows, key=lambda r: tuple(rank(r[k]) for k in keys))
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
        writer.writeheader()
        writer.writerows(merged)
    print(f"wrote {path.relative_to(ROOT)}", flush=True)


def _journal_points(path: Path) -> int:
    if not path.exists():
        return 0
    return path.read_text().count("\n")


def _sweep(model: str, out: Path, extra: tuple[str, ...] = (), interrupt_after: int = 0) -> tuple[int, str]:
    """``kneeocp sweep min-time`` over :data:`SWEEP_BM` into ``out``; with ``interrupt_after``, SIGINT once the journal
    holds that many points. Returns the exit status and the points the journal held when it ended."""
    vary = "Bm=" + ",".join(f"{b:g}" for b in SWEEP_BM)
    args = ["sweep", "min-time", "--model", model, "--vary", vary, "--workers", "1", "--no-progress", "--out", str(out)]
    proc = subprocess.Popen(_cli([*args, *extra]), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if interrupt_after:
        while proc.poll() is None and _journal_points(out / "points.jsonl") < interrupt_after:
            time.sleep(0.05)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate()
    if proc.returncode not in (0, 130):
        raise RuntimeError(f"sweep exited {proc.returncode}: {stderr.strip()[-500:]}")
    return proc.returncode, f"{_journal_points(out / 'points.jsonl')} points in the journal"


def _sweep_rows(out: Path) -> dict[float, dict[str, Any]]:
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    return {float(r["Bm"]): r for r in rows}


def reproducible(model: str) -> list[dict[str, Any]]:
    """The min-time rows of ``reproducible.csv`` of ``model`` (see the module docstring)."""
    import distributed

    from dynamics import KneeParameters
    from ocp import solve
    from ocp.switching import shoot_switches
    from problems.studies.spec import StudySpec, solve_spec

    spec = StudySpec(problem="min-time")
    rows: list[dict[str, Any]] = []

    def solved(path: str, how: str, sol: Any, seconds: float, warm: bool) -> None:
        exact = shoot_switches(sol, spec.build(model, KneeParameters()))
        ok = exact is not None and exact.success
        rows.append(
            {
                "model": model.replace("-", "_"),
                "path": path,
                "Bm": DEFAULT_BM,
                "success": True,
                "final_time": sol.t_final,
                "exact_final_time": exact.t_final if ok else None,
                "exact_miss_phi": exact.terminal_miss["phi"] if ok else None,
                "exact_miss_phi_dot": exact.terminal_miss["phi_dot"] if ok else None,
                "iterations": sol.iterations,
                "warm_started": warm,
                "how": how,
                "seconds": round(seconds, 2),
            }
        )

    started = time.perf_counter()
    cold, _ = solve_spec(spec, model, KneeParameters())
    solved("cold", "the default guess (kneeocp solve/compare)", cold, time.perf_counter() - started, False)
    neighbour, _ = solve_spec(spec, model, KneeParameters(Bm=NEIGHBOUR_BM))
    started = time.perf_counter()
    warm = solve(spec.build(model, KneeParameters()), spec.options(), neighbour)
    solved("warm", f"warm start from the Bm = {NEIGHBOUR_BM:g} optimum only", warm, time.perf_counter() - started, True)

    with tempfile.TemporaryDirectory(prefix="kneeocp-certified-") as tmp:
        base = Path(tmp)
        sweeps: list[tuple[str, Path, str]] = []
        started = time.perf_counter()
        _sweep(model, base / "sweep")
        sweeps.append(("sweep", base / "sweep", f"{time.perf_counter() - started:.1f} s"))
        started = time.perf_counter()
        code, held = _sweep(model, base / "resumed", interrupt_after=1)
        stopped = f"SIGINT, exit {code}, {held}"
        _sweep(model, base / "resumed", ("--resume",))
        sweeps.append(("resumed", base / "resumed", f"{stopped}; resumed; {time.perf_counter() - started:.1f} s"))
        started = time.perf_counter()
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True) as cluster:
            _sweep(model, base / "dask", ("--scheduler", cluster.scheduler_address))
        sweeps.append(("dask", base / "dask", f"local Dask cluster, 1 worker; {time.perf_counter() - started:.1f} s"))
        for path, folder, how in sweeps:
            for bm, r in sorted(_sweep_rows(folder).items()):
                rows.append(
                    {
                        "model": model.replace("-", "_"),
                        "path": path,
                        "Bm": bm,
                        "success": r["success"],
                        "final_time": r["final_time"],
                        "exact_final_time": r["exact_final_time"],
                        "iterations": r["iterations"],
                        "warm_started": r["warm_started"],
                        "how": f"Bm = {', '.join(f'{b:g}' for b in SWEEP_BM)}, one chain: {how}",
                        "seconds": round(float(r["wall_seconds"]), 2),
                    }
                )
    reference = {DEFAULT_BM: rows[0]} | {r["Bm"]: r for r in rows if r["path"] == "sweep" and r["Bm"] != DEFAULT_BM}
    for r in rows:
        ref = reference.get(r["Bm"])
        for column, value in (("relative_mesh", "final_time"), ("relative_exact", "exact_final_time")):
            if ref is not None and r[value] is not None and ref[value] is not None:
                r[column] = abs(float(r[value]) - float(ref[value])) / float(ref[value])
    return rows


def unreachable() -> dict[str, Any]:
    """The row of ``unreachable.csv``: ``kneeocp solve min-time --model complete --set Bm=500``, solved or not."""
    json_path = OUT / "complete-Bm500.json"
    json_path.unlink(missing_ok=True)
    args = ["solve", "min-time", "--model", "complete", "--set", "Bm=500", "--json", str(json_path.relative_to(ROOT))]
    started = time.perf_counter()
    done = subprocess.run(_cli(args), cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - started
    (OUT / "complete-Bm500.txt").write_text(
        f"$ {shlex.join(('kneeocp', *args))}\n{done.stdout}{done.stderr}exit {done.returncode}\n"
    )
    row: dict[str, Any] = {"model": "complete", "Bm": 500.0, "wall_seconds": f"{wall:.1f}"}
    if json_path.exists():
        s = json.loads(json_path.read_text())
        return row | {"outcome": "solved", "status": s["status"], "final_time": s["final_time"], "message": ""}
    message = " ".join(done.stderr.strip().splitlines()[-1].split()).removeprefix("kneeocp: solve failed: ")
    status, _, words = message.partition(": ")
    marker = "gets on the exact model is phi = "
    closest = words.split(marker, 1)[1].split(" ", 1)[0] if marker in words else ""
    outcome = "unreachable" if status == "Unreachable_Target" else "failed"
    return row | {"outcome": outcome, "status": status, "closest_phi": closest, "message": words}


def reachability() -> list[dict[str, Any]]:
    """The rows of ``reachability.csv`` (see :data:`REACH_COLUMNS`)."""
    import numpy as np

    from dynamics import Burst, KneeParameters
    from ocp import CollocationOptions, IpoptSettings, SolveFailed, replay, solve
    from ocp.guess import SimulatedGuess
    from ocp.reach import reachability_problem
    from ocp.refine import Accuracy, own_model_errors
    from problems.min_time import min_time_extension

    reach = reachability_problem(min_time_extension("complete", KneeParameters(Bm=500.0)))
    rows: list[dict[str, Any]] = []
    for nodes in REACH_MESHES:
        started = time.perf_counter()
        options = CollocationOptions(n_intervals=nodes, ipopt=IpoptSettings(print_level=0))
        try:
            sol = solve(reach, options, SimulatedGuess(Burst(0.0, 0.6)))
        except SolveFailed as exc:
            rows.append({"nodes": nodes, "status": exc.status, "seconds": round(time.perf_counter() - started, 1)})
            continue
        ratios = own_model_errors(sol, Accuracy())
        worst = int(np.argmax(ratios))
        rows.append(
            {
                "nodes": nodes,
                "status": sol.status,
                "iterations": sol.iterations,
                "final_time": sol.t_final,
                "mesh_final_phi": sol.objective,
                "replay_min_phi": replay(sol).min_phi,
                "own_model_error": float(ratios[worst]),
                "own_model_state": reach.model.state_names[worst],
                "seconds": round(time.perf_counter() - started, 1),
            }
        )
        print(f"reachability N = {nodes}: {rows[-1]}", flush=True)
    return rows


def _read(name: str) -> list[dict[str, str]]:
    path = OUT / name
    return list(csv.DictReader(open(path, newline=""))) if path.exists() else []


def _g(text: str, digits: int = 2) -> str:
    """A number as the page prints it: ``digits`` significant digits in ``e`` notation below 1e-3 (minus as −)."""
    if text in ("", "None", "nan"):
        return ""
    v = float(text)
    s = f"{v:.{digits - 1}e}" if v != 0 and abs(v) < 1e-3 else f"{v:.{digits}g}"
    if "e" in s:
        mantissa, exponent = s.split("e")
        s = f"{mantissa}e{int(exponent)}"
    return s.replace("-", "−")


LABEL = {
    "complete": "complete",
    "simplified_complete": "simplified complete",
    "reduced": "reduced",
    "minimal": "minimal",
}


def certified_tables() -> str:
    """The markdown tables of ``certified.csv``, one per problem, each with its source comment and the reasons."""
    rows = _read("certified.csv")
    out = []
    for problem in PROBLEMS:
        mine = [r for r in rows if r["problem"] == problem]
        if not mine:
            continue
        at = f"@problem={problem}"
        what = "T [s]" if problem == "min-time" else "∫Ft dt [N·s]" if problem.endswith("impulse") else "peak Ft [N]"
        fields = [
            f"result{at}",
            f"exact_final_time{at}" if problem == "min-time" else f"burst_peak_tendon_force{at}",
            f"round_nodes{at}",
            f"round_replay_error{at}",
            f"round_iterations{at}",
            f"round_seconds{at}",
            f"replay_max_phi_error{at}",
            f"min_phi_optimum{at}",
            f"min_phi_replay{at}",
            f"wall_seconds{at}",
        ]
        second = "exact T [s]" if problem == "min-time" else "burst peak [N]"
        out += [
            f"### {problem}",
            "",
            f"<!-- table certified/certified.csv by model: - | {' | '.join(fields)} -->",
            f"| model | certified | {what} | {second} | N per round | replay error per round [tol.] "
            "| iterations per round | seconds per round | replay max abs Δφ [rad] | min φ optimiser [rad] "
            "| min φ replay [rad] | wall [s] |",
            "|---" * 12 + "|",
        ]
        for r in mine:
            if r["status"] == "failed":
                out.append(f"| {LABEL[r['model']]} | failed |" + " |" * 10)
                continue
            result = f"{float(r['result']):.9g}" if problem == "min-time" else f"{float(r['result']):.1f}"
            second_cell = (
                f"{float(r['exact_final_time']):.9g}" if problem == "min-time" and r["exact_final_time"] else ""
            )
            if problem != "min-time" and r["burst_peak_tendon_force"]:
                second_cell = f"{float(r['burst_peak_tendon_force']):.1f}"
            cells = [
                LABEL[r["model"]],
                _verdict(r),
                result,
                second_cell,
                " → ".join(r["round_nodes"].split(";")),
                " → ".join(_g(v, 3) for v in r["round_replay_error"].split(";")),
                " → ".join(r["round_iterations"].split(";")),
                " → ".join(r["round_seconds"].split(";")),
                _g(r["replay_max_phi_error"]),
                _g(r["min_phi_optimum"]),
                _g(r["min_phi_replay"]),
                r["wall_seconds"],
            ]
            out.append("| " + " | ".join(cells) + " |")
        for by, heading in (
            ("exact shooting", "Certified by the exact shooting of the answer; the mesh's own trajectory:"),
            (
                "exact optimum",
                "Certified by the exact optimum of the problem as posed; the answer's shooting and trajectory:",
            ),
        ):
            held = [f"- {LABEL[r['model']]}: {r['reason']}" for r in mine if r.get("certified_by") == by]
            out += ["", heading, "", *held] if held else []
        reasons = [f"- {LABEL[r['model']]}: {r['reason']}" for r in mine if r["certified"] != "True"]
        out += ["", "Not certified, and why:", "", *reasons] if reasons else []
        out.append("")
    return "\n".join(out)


def _verdict(row: dict[str, str]) -> str:
    """A row's certified cell: ``yes`` (by the replay), ``yes, exact shot`` (by the exact shooting of its bang-bang
    answer, while the mesh's trajectory misses), ``yes, exact optimum`` (by the posed problem's exact optimum) or
    ``no``."""
    if row["certified"] != "True":
        return "no"
    return {"exact shooting": "yes, exact shot", "exact optimum": "yes, exact optimum"}.get(
        row.get("certified_by"), "yes"
    )


def _reproducible_block(intro: str, fields: list[str], headings: list[str]) -> list[str]:
    """One table of ``reproducible.csv``: an introduction (none for the first), the checked-table comment naming
    ``fields`` and the header row ``headings``."""
    lead = ["", intro, ""] if intro else []
    return [
        *lead,
        f"<!-- table certified/reproducible.csv by model: {' | '.join(fields)} -->",
        "| " + " | ".join(headings) + " |",
        "|---" * len(headings) + "|",
    ]


def reproducible_tables() -> str:
    """The exact and mesh ``T`` from every path, at the default Bm and at the interrupted point, Bm = 180."""
    rows = _read("reproducible.csv")
    if not rows:
        return ""
    models = list(dict.fromkeys(r["model"] for r in rows))
    by_model = {m: {(r["path"], float(r["Bm"])): r for r in rows if r["model"] == m} for m in models}
    at = f"@Bm={DEFAULT_BM:g}"
    fields = [f"exact_final_time@path=cold{at}"] + [f"relative_exact@path={p}{at}" for p in PATHS[1:]]
    fields += [f"exact_miss_phi@path=cold{at}", f"exact_miss_phi_dot@path=cold{at}"]
    headings = ["model", "exact T, cold [s]", "warm", "sweep", "resumed", "Dask"]
    out = _reproducible_block("", fields, [*headings, "exact miss φ(T) [rad]", "exact miss φ̇(T) [rad/s]"])
    for m, mine in by_model.items():
        cold = mine[("cold", DEFAULT_BM)]
        cells = [LABEL[m], f"{float(cold['exact_final_time']):.10g}"]
        cells += [_g(mine[(p, DEFAULT_BM)]["relative_exact"]) for p in PATHS[1:]]
        cells += [_g(cold["exact_miss_phi"]), _g(cold["exact_miss_phi_dot"])]
        out.append("| " + " | ".join(cells) + " |")
    fields = [f"final_time@path=cold{at}"] + [f"relative_mesh@path={p}{at}" for p in PATHS[1:]]
    intro = "The mesh's own `T` (LGR-3, N = 100) from the same solves, and its relative distance from the cold one:"
    out += _reproducible_block(intro, fields, ["model", "mesh T, cold [s]", *headings[2:]])
    for m, mine in by_model.items():
        cells = [LABEL[m], f"{float(mine[('cold', DEFAULT_BM)]['final_time']):.9g}"]
        cells += [_g(mine[(p, DEFAULT_BM)]["relative_mesh"]) for p in PATHS[1:]]
        out.append("| " + " | ".join(cells) + " |")
    at = "@Bm=180"
    fields = [f"exact_final_time@path=sweep{at}"] + [f"relative_exact@path={p}{at}" for p in PATHS[3:]]
    fields += [f"final_time@path=sweep{at}"] + [f"relative_mesh@path={p}{at}" for p in PATHS[3:]]
    intro = (
        "At Bm = 180 N·s/m, the point the interruption hits (solved cold after the resume, warm from Bm = 100 in the "
        "uninterrupted sweep), against the uninterrupted sweep:"
    )
    out += _reproducible_block(
        intro, fields, ["model", "exact T, sweep [s]", "resumed", "Dask", "mesh T, sweep [s]", "resumed", "Dask"]
    )
    for m, mine in by_model.items():
        sweep = mine[("sweep", 180.0)]
        cells = [LABEL[m], f"{float(sweep['exact_final_time']):.10g}"]
        cells += [_g(mine[(p, 180.0)]["relative_exact"]) for p in PATHS[3:]]
        cells += [f"{float(sweep['final_time']):.9g}"] + [_g(mine[(p, 180.0)]["relative_mesh"]) for p in PATHS[3:]]
        out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def unreachable_table() -> str:
    """The markdown tables of ``unreachable.csv`` and ``reachability.csv``."""
    rows = _read("unreachable.csv")
    if not rows:
        return ""
    out = [
        "<!-- table certified/unreachable.csv by model: Bm | - | - | closest_phi | wall_seconds -->",
        "| model | Bm [N·s/m] | outcome | status | closest φ [rad] | wall [s] |",
        "|---" * 6 + "|",
    ]
    for r in rows:
        cells = [
            r["model"],
            f"{float(r['Bm']):g}",
            r["outcome"],
            f"`{r['status']}`",
            r["closest_phi"],
            r["wall_seconds"],
        ]
        out.append("| " + " | ".join(cells) + " |")
    reach = _read("reachability.csv")
    if reach:
        fields = "status | iterations | final_time | mesh_final_phi | replay_min_phi | own_model_error | - | seconds"
        out += [
            "",
            "The reachability problem itself (`min φ(T)` over every excitation and `T` up to 1 s, from the 0.6 s "
            "burst):",
            "",
            f"<!-- table certified/reachability.csv by nodes: {fields} -->",
            "| N | status | iterations | T [s] | φ(T) optimiser [rad] | min φ replay [rad] "
            "| own-model replay error [tol.] | in | seconds |",
            "|---" * 9 + "|",
        ]
        for r in reach:
            if not r["final_time"]:
                out.append(f"| {r['nodes']} | `{r['status']}` |" + " |" * 7)
                continue
            cells = [
                r["nodes"],
                f"`{r['status']}`",
                r["iterations"],
                f"{float(r['final_time']):.4f}",
                _g(r["mesh_final_phi"]),
                _g(r["replay_min_phi"], 3),
                f"{float(r['own_model_error']):.0f}",
                r["own_model_state"],
                r["seconds"],
            ]
            out.append("| " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def rewrite_page() -> None:
    """Replace each ``<!-- generated NAME -->`` … ``<!-- end generated NAME -->`` block of ``docs/certified.md``."""
    text = PAGE.read_text()
    for name, body in (
        ("certified", certified_tables()),
        ("reproducible", reproducible_tables()),
        ("unreachable", unreachable_table()),
    ):
        begin, end = f"<!-- generated {name} -->\n", f"<!-- end generated {name} -->"
        if begin in text and end in text and body:
            head, rest = text.split(begin, 1)
            text = head + begin + body + rest[rest.index(end) :]
    PAGE.write_text(text)
    print(f"wrote {PAGE.relative_to(ROOT)}", flush=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", nargs="+", choices=PARTS, metavar="PART", help=f"run these: {', '.join(PARTS)}")
    parser.add_argument("--models", nargs="+", choices=MODELS, default=list(MODELS), help="the models (default: all)")
    args = parser.parse_args(argv)
    chosen = set(args.only or PARTS)
    if "max-force" in chosen:
        chosen |= {p for p in PROBLEMS if p.startswith("max-force")}
    OUT.mkdir(parents=True, exist_ok=True)
    for problem in PROBLEMS:
        if problem in chosen:
            rows = []
            for model in args.models:
                row = certify(problem, model)
                print(
                    f"{problem} {model}: certified {row['certified']}, {row.get('result', '')} {row.get('reason', '')}"
                )
                rows.append(row)
            _merge(OUT / "certified.csv", CERTIFIED_COLUMNS, rows, ("problem", "model"))
    if "reproducible" in chosen:
        rows = []
        for model in args.models:
            rows += reproducible(model)
            print(f"reproducible {model}: {len(rows)} rows", flush=True)
        _merge(OUT / "reproducible.csv", REPRODUCIBLE_COLUMNS, rows, ("model", "path", "Bm"))
    if "unreachable" in chosen:
        row = unreachable()
        print(f"unreachable: {row['outcome']} {row['status']}", flush=True)
        _merge(OUT / "unreachable.csv", UNREACHABLE_COLUMNS, [row], ("model", "Bm"))
        _merge(OUT / "reachability.csv", REACH_COLUMNS, reachability(), ("nodes",))
    rewrite_page()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
