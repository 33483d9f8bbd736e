"""Tracking a 1 s motion at 200 Hz on N = 200 intervals: the former solve against the ways tried to speed it up.

Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_track.py [--models minimal complete] [--cases plateau]
        [--variants ...] [--repeats 1] [--out benchmarks/results]

The data are :func:`problems.track.synthetic_motion` of the model itself (noise 0.005 rad, seed 0), tracked at the
default weights. The variants, each a complete solve from the passive guess:

* ``baseline``: the former ``track()``: ``ocp.solve`` with L-BFGS and the generic continuation (a coarse N/4 stage
  with the fine smoothing weight, the fine stage, and a direct fine solve when the fine stage ends 0.5 % above the
  coarse objective), the objective unscaled;
* ``exact-direct``: CasADi's exact Hessian on the fine mesh from the passive guess, the objective scaled;
* ``lbfgs``: :func:`problems.track.solve_tracking` with L-BFGS on both stages;
* ``exact-casadi``: ``solve_tracking``, CasADi's exact Hessian on the fine stage, not expanded (expanded, its
  build alone took 2 s);
* ``default``: ``solve_tracking`` as shipped: the exact Hessian assembled point by point (``ocp.hessian``), the
  NLP expanded;
* ``structured-mx``: the same, not expanded.

Columns: ``total_s`` is the wall time of the whole call (build, IPOPT, guard replay), the quantity of the issue's
target (< 3 s); ``ipopt_s`` and ``build_s`` as the solution reports them (summed over stages); ``ratio`` is
``total_s`` over the baseline's of the same model and case, measured in the same run (the machine is shared, so
only ratios compare across runs); the recovery columns are those of :func:`problems.track.recovery` (fit against the
noise-free angle, relative error of ``∫n dt``, onset and offset errors). Writes ``track.csv`` into ``--out``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace
from typing import Any

from ocp import IpoptSettings, SolveFailed, solve
from problems.files import write_table
from problems.track import (
    CASES,
    recovery,
    solve_tracking,
    synthetic_motion,
    track_motion,
    tracking_guess,
    tracking_options,
)

VARIANTS = ("baseline", "exact-direct", "lbfgs", "exact-casadi", "default", "structured-mx")
N = 200
QUIET = IpoptSettings(print_level=0)
COLUMNS = (
    "model",
    "case",
    "variant",
    "status",
    "iterations",
    "stages",
    "total_s",
    "ipopt_s",
    "build_s",
    "ratio",
    "objective",
    "rms_fit_truth",
    "rms_noise",
    "int_n_rel_error",
    "onset_error",
    "offset_error",
)


def run(variant: str, problem: Any) -> Any:
    """One solve of ``variant`` (module docstring)."""
    if variant == "baseline":
        options = replace(tracking_options(problem, N, ipopt=QUIET, method="lbfgs"), ipopt=QUIET)
        return solve(problem, options, tracking_guess(problem))
    if variant == "exact-direct":
        options = tracking_options(problem, N, ipopt=QUIET, method="exact", continuation=False)
        return solve(problem, replace(options, ipopt=replace(options.ipopt, hessian="exact")), tracking_guess(problem))
    if variant == "lbfgs":
        return solve_tracking(problem, tracking_options(problem, N, ipopt=QUIET, method="lbfgs"))
    options = tracking_options(problem, N, ipopt=QUIET, method="exact")
    if variant == "exact-casadi":
        options = replace(options, ipopt=replace(options.ipopt, hessian="exact"), expand=False)
    elif variant == "structured-mx":
        options = replace(options, expand=False)
    return solve_tracking(problem, options)


def measure(model: str, case: str, variant: str, repeats: int) -> dict[str, Any]:
    synth = synthetic_motion(case, model, rate=200.0)
    problem = track_motion(model, synth.motion.t, synth.motion.phi)
    row: dict[str, Any] = {"model": model, "case": case, "variant": variant}
    totals = []
    sol = None
    for _ in range(repeats):
        started = time.perf_counter()
        try:
            sol = run(variant, problem)
        except SolveFailed as exc:
            row.update(status=exc.status, iterations=exc.iterations, total_s=time.perf_counter() - started)
            return row
        totals.append(time.perf_counter() - started)
    assert sol is not None
    r = recovery(synth, sol)
    row.update(
        status=sol.status,
        iterations=sol.iterations,
        stages=" ".join(f"{st.role}:{st.iterations}" for st in sol.stages),
        total_s=statistics.median(totals),
        ipopt_s=sol.wall_time_s,
        build_s=sol.build_time_s,
        objective=sol.objective,
        **{k: r[k] for k in ("rms_fit_truth", "rms_noise", "int_n_rel_error", "onset_error", "offset_error")},
    )
    return row


def line(row: dict[str, Any]) -> str:
    """One row of the table, printed as it is measured."""
    nan = float("nan")
    g = row.get
    return (
        f"{g('model'):9s} {g('case'):10s} {g('variant'):14s} {g('status', '')[:22]:22s} it={g('iterations')} "
        f"[{g('stages', '')}] total={g('total_s', nan):.2f} s ipopt={g('ipopt_s', nan):.2f} "
        f"build={g('build_s', nan):.2f} ratio={g('ratio', nan):.2f} fit={g('rms_fit_truth', nan):.2e} "
        f"int_n={g('int_n_rel_error', nan):+.3f} on={g('onset_error', nan) * 1e3:+.1f} ms "
        f"off={g('offset_error', nan) * 1e3:+.1f} ms"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", nargs="+", default=["minimal", "complete"])
    ap.add_argument("--cases", nargs="+", default=["plateau"], choices=CASES)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--repeats", type=int, default=1, help="solves per variant; the median total is reported")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results"))
    args = ap.parse_args(argv)
    rows = []
    for model in args.models:
        for case in args.cases:
            for variant in args.variants:
                row = measure(model, case, variant, args.repeats)
                rows.append(row)
                base = next(
                    (r for r in rows if r["model"] == model and r["case"] == case and r["variant"] == "baseline"), None
                )
                if base is not None:
                    row["ratio"] = row["total_s"] / base["total_s"]
                print(line(row), flush=True)
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "track.csv")
    write_table(path, COLUMNS, rows)
    print(f"wrote {os.path.relpath(path)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
