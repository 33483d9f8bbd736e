"""``kneeocp compare``, ``kneeocp convergence`` and ``kneeocp sweep``."""

from __future__ import annotations

import argparse
import csv
import io
import json
from pathlib import Path
from typing import Any

from ocp.atomic import write_text_atomic
from ocp.options import SCHEMES

from .cli_common import CliError, parse_sets
from .max_force import VARIANTS
from .plots_ocp import plot_comparison, plot_sweep
from .studies import PROBLEMS, StudySpec, compare, convergence
from .sweep import parse_vary, run_sweep

MODEL_CHOICES = ("complete", "simplified-complete", "reduced", "minimal")

TABLE_COLUMNS = (
    "model",
    "states",
    "success",
    "status",
    "final_time",
    "peak_tendon_force",
    "objective",
    "iterations",
    "solve_seconds",
    "phi_backoff",
    "replay_final_angle",
    "replay_final_angle_error",
    "replay_min_angle",
)


def _spec(args: argparse.Namespace, problem: str) -> StudySpec:
    params = parse_sets(args.set)
    try:
        return StudySpec(
            problem=problem,
            variant=args.variant,
            t_final=args.t_final,
            nodes=args.nodes,
            scheme=getattr(args, "scheme", "lgr"),
            hessian=args.hessian,
            starts=args.starts,
            seed=args.seed,
            changes=params.changes(),
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _common(p: argparse.ArgumentParser, nodes: int = 100) -> None:
    p.add_argument("problem", choices=PROBLEMS)
    p.add_argument("--variant", default="peak", choices=VARIANTS, help="max-force variant")
    p.add_argument("--t-final", type=float, default=None)
    p.add_argument("--nodes", type=int, default=nodes)
    p.add_argument("--hessian", default="limited-memory", choices=("exact", "limited-memory"))
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    p.add_argument("--starts", type=int, default=1, help="initial guesses per solve (multi-start)")
    p.add_argument("--seed", type=int, default=0, help="seed of the random guesses")


def register(subparsers: Any) -> None:
    cp = subparsers.add_parser("compare", help="one problem on every model, one table")
    _common(cp)
    cp.add_argument("--models", nargs="+", choices=MODEL_CHOICES, default=list(MODEL_CHOICES))
    cp.add_argument("--scheme", default="lgr", choices=SCHEMES)
    cp.add_argument("--out", default="out/compare")
    cp.set_defaults(handler=_compare)
    cv = subparsers.add_parser("convergence", help="objective and replay error against the mesh")
    _common(cv)
    cv.add_argument("--model", default="minimal", choices=MODEL_CHOICES)
    cv.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES))
    cv.add_argument("--meshes", "--nodes-list", dest="meshes", nargs="+", type=int, default=[25, 50, 100, 200])
    cv.add_argument("--replay-tol", type=float, default=1e-4)
    cv.add_argument("--out", default="out/convergence")
    cv.set_defaults(handler=_convergence)
    sw = subparsers.add_parser("sweep", help="a parameter grid, warm-started, in parallel")
    _common(sw)
    sw.add_argument("--model", default="minimal", choices=MODEL_CHOICES)
    sw.add_argument("--scheme", default="lgr", choices=SCHEMES)
    sw.add_argument("--vary", action="append", required=True, metavar="NAME=START:STOP:COUNT")
    sw.add_argument("--workers", type=int, default=2)
    sw.add_argument("--scheduler", default=None, help="Dask scheduler address (needs pip install '.[cluster]')")
    sw.add_argument("--resume", action="store_true", help="skip the points already in OUT/points.jsonl")
    sw.add_argument("--out", default="out/sweep")
    sw.add_argument("--no-progress", action="store_true")
    sw.set_defaults(handler=_sweep)


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _print_table(rows: list[dict[str, Any]], cols: tuple[str, ...]) -> None:
    cells = [[_fmt(r.get(c)) for c in cols] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(cols)]
    print("  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True)))
    for row in cells:
        print("  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)))


def _write_rows(path: Path, rows: list[dict[str, Any]], cols: tuple[str, ...]) -> None:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else r.get(c) for c in cols])
    write_text_atomic(path, buf.getvalue())


def _compare(args: argparse.Namespace) -> int:
    spec = _spec(args, args.problem)
    rows, sols = compare(spec, [m.replace("-", "_") for m in args.models])
    _print_table(rows, TABLE_COLUMNS)
    out = Path(args.out)
    _write_rows(out / "compare.csv", rows, TABLE_COLUMNS)
    write_text_atomic(out / "compare.json", json.dumps({"spec": vars(spec), "rows": rows}, indent=1, default=repr))
    if sols:
        plot_comparison([(m, s) for m, s in sols.items()], out / "compare.png")
    print(f"wrote {out}/compare.csv, compare.json, compare.png")
    return 0 if all(r["success"] for r in rows) else 1


def _convergence(args: argparse.Namespace) -> int:
    spec = _spec(args, args.problem)
    res = convergence(spec, args.model.replace("-", "_"), args.schemes, args.meshes, args.replay_tol)
    cols = (
        "scheme",
        "nodes",
        "success",
        "final_time",
        "objective",
        "iterations",
        "solve_seconds",
        "phi_backoff",
        "replay_final_angle",
        "replay_final_angle_error",
        "replay_min_angle",
    )
    _print_table(res["rows"], cols)
    for scheme, s in res["schemes"].items():
        orders = ", ".join(_fmt(o) for o in s["observed_orders"]) or "-"
        print(
            f"{scheme}: observed orders {orders}; smallest mesh with |replay phi(T) error| < "
            f"{args.replay_tol:g} rad: {_fmt(s['smallest_mesh_meeting_replay_tol'])}"
        )
    out = Path(args.out)
    _write_rows(out / "convergence.csv", res["rows"], cols)
    write_text_atomic(out / "convergence.json", json.dumps(res, indent=1, default=repr))
    return 0


def _sweep(args: argparse.Namespace) -> int:
    spec = _spec(args, args.problem)
    if args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    varies = [parse_vary(v) for v in args.vary]
    rows = run_sweep(
        spec,
        args.model.replace("-", "_"),
        varies,
        args.out,
        workers=args.workers,
        resume=args.resume,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    names = [n for n, _ in varies]
    shown = ("status", "final_time", "objective", "iterations", "replay_final_angle", "replay_min_angle")
    _print_table(rows, (*names, *shown))
    plot_sweep(rows, names, Path(args.out) / "sweep.png", spec.problem)
    failed = sum(not r.get("success") for r in rows)
    print(f"wrote {args.out}/sweep.csv, sweep.json, sweep.png; {len(rows) - failed}/{len(rows)} points converged")
    return 0
