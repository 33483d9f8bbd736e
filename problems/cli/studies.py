"""``kneeocp compare``, ``kneeocp convergence`` and ``kneeocp sweep``: the studies, printed as tables and written."""

from __future__ import annotations

import argparse
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ocp import SCHEMES

from ..files import write_study_json, write_table
from ..plots.solutions import plot_comparison
from ..plots.sweeps import plot_sweep
from ..settings import BoundError
from ..studies.compare import compare
from ..studies.convergence import convergence
from ..studies.grid import parse_vary
from ..studies.spec import StudySpec
from ..studies.sweep import run_sweep
from ..summary import REPLAY_COLUMNS
from .arguments import MODEL_CHOICES, parse_sets
from .errors import CliError
from .solve_options import (
    ANTAGONIST_HELP,
    check_starts,
    check_t_final,
    model_option,
    nodes_option,
    problem_argument,
    problem_settings,
    scheme_option,
    settings_options,
    solver_options,
    target_option,
    variant_options,
)

STUDY_MODEL = "minimal"
"""The model of ``convergence`` and ``sweep`` unless ``--model`` says otherwise."""

COMPARE_COLUMNS = (
    "model",
    "states",
    "success",
    "status",
    "final_time",
    "peak_tendon_force",
    "objective",
    "iterations",
    "solve_seconds",
    *REPLAY_COLUMNS,
)
"""Columns of ``compare.csv`` and of its printed table."""

CONVERGENCE_COLUMNS = (
    "scheme",
    "nodes",
    "success",
    "final_time",
    "objective",
    "iterations",
    "solve_seconds",
    *REPLAY_COLUMNS,
)
"""Columns of ``convergence.csv`` and of its printed table."""

SWEEP_SHOWN = ("status", "final_time", "objective", "iterations", "replay_final_angle", "replay_min_angle")
"""Columns of the printed sweep table after the varied parameters (``sweep.csv`` has all of them)."""


class _NodesRefused(argparse.Action):
    """``convergence --nodes``: an error naming ``--meshes`` (without it, argparse would read ``--nodes`` as an
    abbreviation of ``--nodes-list`` and solve one mesh)."""

    def __call__(
        self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any, option: Any
    ) -> None:
        raise CliError("convergence: --nodes is not an option of convergence, which solves each mesh of --meshes N ...")


def register(subparsers: Any) -> None:
    """Add ``compare``, ``convergence`` and ``sweep`` to the ``kneeocp`` parser."""
    study = [problem_argument(), variant_options(), settings_options(), target_option()]
    cp = subparsers.add_parser(
        "compare",
        help="one problem on every model, one table",
        parents=[*study, nodes_option(), solver_options(), scheme_option()],
    )
    cp.add_argument("--models", nargs="+", choices=MODEL_CHOICES, default=list(MODEL_CHOICES))
    cp.add_argument("--antagonist", action="store_true", help=ANTAGONIST_HELP)
    cp.add_argument("--out", default="out/compare")
    cp.set_defaults(handler=_compare)
    cv = subparsers.add_parser(
        "convergence",
        help="objective and replay error against the mesh",
        parents=[*study, solver_options(), model_option(STUDY_MODEL)],
    )
    cv.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES))
    cv.add_argument("--meshes", "--nodes-list", dest="meshes", nargs="+", type=int, default=[25, 50, 100, 200])
    cv.add_argument("--nodes", nargs="*", action=_NodesRefused, help=argparse.SUPPRESS)
    cv.add_argument("--replay-tol", type=float, default=1e-4)
    cv.add_argument("--out", default="out/convergence")
    cv.set_defaults(handler=_convergence)
    sw = subparsers.add_parser(
        "sweep",
        help="a parameter grid, warm-started, in parallel",
        parents=[*study, nodes_option(), solver_options(), model_option(STUDY_MODEL), scheme_option()],
    )
    sw.add_argument("--vary", action="append", required=True, metavar="NAME=START:STOP:COUNT")
    sw.add_argument("--workers", type=int, default=2)
    sw.add_argument("--scheduler", default=None, help="Dask scheduler address (needs pip install '.[cluster]')")
    sw.add_argument("--resume", action="store_true", help="skip the points already in OUT/points.jsonl")
    sw.add_argument("--out", default="out/sweep")
    sw.add_argument("--no-progress", action="store_true")
    sw.set_defaults(handler=_sweep)


def _spec(args: argparse.Namespace, models: list[str]) -> StudySpec:
    """The study's problem and solve settings; ``convergence`` has no ``--nodes`` or ``--scheme`` (it varies them).

    The problem is built once on each of ``models`` here, so a bound or target it cannot take is a usage error
    before any solve (a sweep would otherwise record it as a failed point)."""
    params = parse_sets(args.set)
    check_t_final(args)
    check_starts(args)
    settings = problem_settings(args, args.problem, models)
    try:
        spec = StudySpec(
            problem=args.problem,
            variant=args.variant,
            t_final=args.t_final,
            nodes=getattr(args, "nodes", StudySpec.nodes),
            scheme=getattr(args, "scheme", StudySpec.scheme),
            hessian=args.hessian,
            starts=args.starts,
            seed=args.seed,
            changes=params.changes(),
            settings=settings,
        )
        for model in models:
            spec.build(model, params)
    except BoundError as exc:
        raise CliError(f"--{exc}") from None
    except (ValueError, KeyError) as exc:
        raise CliError(str(exc.args[0] if exc.args else exc)) from None
    return spec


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


def _compare(args: argparse.Namespace) -> int:
    models = [m.replace("-", "_") for m in args.models]
    spec = _spec(args, models)
    rows, sols = compare(spec, models)
    _print_table(rows, COMPARE_COLUMNS)
    out = Path(args.out)
    write_table(out / "compare.csv", COMPARE_COLUMNS, rows)
    write_study_json(out / "compare.json", {"spec": asdict(spec), "rows": rows})
    if sols:
        plot_comparison([(m, s) for m, s in sols.items()], out / "compare.png")
    print(f"wrote {out}/compare.csv, compare.json, compare.png")
    return 0 if all(r["success"] for r in rows) else 1


def _convergence(args: argparse.Namespace) -> int:
    model = args.model.replace("-", "_")
    spec = _spec(args, [model])
    res = convergence(spec, model, args.schemes, args.meshes, args.replay_tol)
    _print_table(res["rows"], CONVERGENCE_COLUMNS)
    for scheme, s in res["schemes"].items():
        orders = ", ".join(_fmt(o) for o in s["observed_orders"]) or "-"
        print(
            f"{scheme}: observed orders {orders}; smallest mesh with |replay phi(T) error| < "
            f"{args.replay_tol:g} rad: {_fmt(s['smallest_mesh_meeting_replay_tol'])}"
        )
    out = Path(args.out)
    write_table(out / "convergence.csv", CONVERGENCE_COLUMNS, res["rows"])
    write_study_json(out / "convergence.json", res)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    model = args.model.replace("-", "_")
    spec = _spec(args, [model])
    if args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    varies = [parse_vary(v) for v in args.vary]
    rows = run_sweep(
        spec,
        model,
        varies,
        args.out,
        workers=args.workers,
        resume=args.resume,
        scheduler=args.scheduler,
        progress=not args.no_progress,
    )
    names = [n for n, _ in varies]
    _print_table(rows, (*names, *SWEEP_SHOWN))
    plot_sweep(rows, names, Path(args.out) / "sweep.png", spec.entry.objective_label)
    failed = sum(not r.get("success") for r in rows)
    print(f"wrote {args.out}/sweep.csv, sweep.json, sweep.png; {len(rows) - failed}/{len(rows)} points converged")
    return 0
