"""How much one solve's iterations and seconds can be trusted: the spread of IPOPT's path under rounding noise.

On the complete model the L-BFGS path is chaotic: a change at rounding level (a different summation order in an
interpolation, another BLAS) moves a solve's iteration count 2–3×, while ``T`` moves by less than 1e-4. A single
solve repeated gives the same path every time, so ``bench_min_time.py``'s median of repeats says nothing about
that spread. This script solves the same minimum-time problem ``--seeds`` times, each with the leg's mass ``m``
scaled by ``1 + k·1e-12`` (k = 0, 1, ...; a change far below any physical meaning, like the rounding a different
machine makes), with the default options, and prints per model and ``N`` the smallest, median and largest
iteration count and IPOPT seconds (guard re-solves included), the spread of ``T``, the smallest replay angle,
and the growth of the median seconds from the smallest to the largest ``N``.

Not a test: ``PYTHONPATH=. python benchmarks/bench_path_spread.py [--models minimal complete] [--nodes 50 100 200]
[--seeds 8] [--option NAME=VALUE ...] [--out benchmarks/results]``; ``--option`` changes a ``CollocationOptions``
or ``IpoptSettings`` field (a Python literal), so an option is judged on the spread, not on one path. Writes
``path_spread.csv`` into ``--out``, atomically.
"""

from __future__ import annotations

import argparse
import ast
import csv
import io
import statistics
from dataclasses import replace
from pathlib import Path

from dynamics import KneeParameters
from ocp import CollocationOptions, IpoptSettings, SolveFailed, replay, solve
from ocp.atomic import write_atomic
from problems.min_time import min_time_extension

STEP = 1e-12
"""Relative change of the leg mass ``m`` between seeds."""


def _options(N: int, changes: dict) -> CollocationOptions:
    """The default options at ``N`` intervals, quiet, with ``changes`` to ``IpoptSettings`` or
    ``CollocationOptions`` fields (by name)."""
    ipopt_fields = set(IpoptSettings.__dataclass_fields__)
    ipopt = IpoptSettings(print_level=0, **{k: v for k, v in changes.items() if k in ipopt_fields})
    return CollocationOptions(n_intervals=N, ipopt=ipopt, **{k: v for k, v in changes.items() if k not in ipopt_fields})


def spread(model: str, N: int, seeds: int, changes: dict | None = None, first: int = 0) -> dict[str, float | int | str]:
    """Solve ``seeds`` perturbed copies (k = first, first + 1, ...) of minimum-time extension on ``model``."""
    base = KneeParameters()
    its, secs, Ts, min_phis, fails = [], [], [], [], 0
    for k in range(first, first + seeds):
        problem = min_time_extension(model, replace(base, m=base.m * (1.0 + k * STEP)))
        try:
            sol = solve(problem, _options(N, changes or {}))
        except SolveFailed:
            fails += 1
            continue
        its.append(sol.iterations)
        secs.append(sol.wall_time_s)
        Ts.append(sol.t_final)
        min_phis.append(replay(sol).min_phi)
    if not its:
        return {"model": model, "N": N, "solved": 0, "failed": fails}
    return {
        "model": model,
        "N": N,
        "solved": len(its),
        "failed": fails,
        "iter_min": min(its),
        "iter_median": statistics.median(its),
        "iter_max": max(its),
        "solve_s_min": min(secs),
        "solve_s_median": statistics.median(secs),
        "solve_s_max": max(secs),
        "T_median": statistics.median(Ts),
        "T_spread_rel": (max(Ts) - min(Ts)) / statistics.median(Ts),
        "replay_min_phi": min(min_phis),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=["minimal", "complete"])
    ap.add_argument("--nodes", nargs="+", type=int, default=[50, 100, 200])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--first-seed", type=int, default=0, help="k of the first perturbation")
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE", help="an options change")
    ap.add_argument("--out", default="benchmarks/results")
    args = ap.parse_args(argv)
    changes = {}
    for item in args.option:
        name, _, value = item.partition("=")
        changes[name] = ast.literal_eval(value)
    if changes:
        print(f"options changed: {changes}")
    rows = []
    head = (
        f"{'model':9s} {'N':>4s} {'ok':>3s}  {'iterations min/med/max':>22s}  {'solve s min/med/max':>20s}  "
        f"{'T median':>9s} {'T spread':>9s} {'min phi':>9s}"
    )
    print(head)
    for model in args.models:
        for N in args.nodes:
            r = spread(model, N, args.seeds, changes, args.first_seed)
            rows.append(r)
            if not r["solved"]:
                print(f"{model:9s} {N:4d}   0  all {r['failed']} solves failed")
                continue
            print(
                f"{model:9s} {N:4d} {r['solved']:3d}  {r['iter_min']:6d} {r['iter_median']:7.1f} {r['iter_max']:6d}  "
                f"{r['solve_s_min']:6.3f} {r['solve_s_median']:6.3f} {r['solve_s_max']:6.3f}  "
                f"{r['T_median']:9.6f} {r['T_spread_rel']:9.1e} {r['replay_min_phi']:+9.1e}",
                flush=True,
            )
        ok = [r for r in rows if r["model"] == model and r["solved"]]
        if len(ok) >= 2:
            lo, hi = ok[0], ok[-1]
            print(
                f"{model}: median solve grows {hi['solve_s_median'] / lo['solve_s_median']:.1f}x from N = {lo['N']} "
                f"to N = {hi['N']} (fastest paths {hi['solve_s_min'] / lo['solve_s_min']:.1f}x, slowest "
                f"{hi['solve_s_max'] / lo['solve_s_max']:.1f}x)"
            )
    keys = sorted({k for r in rows for k in r}, key=lambda k: list(rows[0]).index(k) if k in rows[0] else 99)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys)
    writer.writeheader()
    writer.writerows(rows)
    out = Path(args.out) / "path_spread.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(str(out), lambda handle: handle.write(buf.getvalue().encode("utf-8")))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
