"""``kneeocp compare``, ``kneeocp convergence`` and ``kneeocp sweep``: the studies, printed as tables and written."""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from dynamics import KneeParameters
from ocp import SCHEMES

from ..files import write_study_json, write_table
from ..plots.convergence import plot_convergence
from ..plots.solutions import plot_comparison
from ..plots.sweeps import plot_sweep
from ..settings import BoundError
from ..studies.compare import compare
from ..studies.convergence import convergence
from ..studies.grid import MAX_GRID_POINTS, grid, grid_size, parse_vary
from ..studies.spec import StudySpec
from ..studies.sweep import CONFIG, JOURNAL, point_errors, run_sweep
from ..studies.sweep_workers import SCHEDULER_TIMEOUT, SweepError
from ..summary import REPLAY_COLUMNS
from .arguments import MODEL_CHOICES, ignored_sets, parse_sets
from .errors import CliError, CliFailure
from .formatting import RawDescriptionFormatter
from .outputs import check_outputs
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

SWEEP_FILES = ("sweep.csv", "sweep.json", "sweep.png", JOURNAL, CONFIG)
"""What a sweep writes into ``--out`` (and ``sweep.lock``, held while it runs)."""

SWEEP_EPILOG = f"""\
output folder: OUT/points.jsonl (one line per finished point, written at once), OUT/sweep_config.json (the
sweep), and at the end OUT/sweep.csv, sweep.json, sweep.png. OUT/sweep.lock is held while a sweep runs: a
second sweep into the same OUT is refused. A journal holding points is never deleted: --resume continues it
(only with its sweep_config.json, of the same sweep), --overwrite discards it.

grid: at most {MAX_GRID_POINTS} points (all --vary together) unless --max-points allows more.

exit status: 0 every point has the solver's answer (converged, or failed as the solver reports: the physics);
1 some point failed for another reason (a crash, parameters out of range; see 'message' in sweep.json), or the
sweep could not run (OUT locked or holding a journal, a scheduler that does not answer or is not Dask, a file
that cannot be written); 2 bad options (nothing is written); 130 interrupted (--resume continues).
"""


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
    cp.add_argument("--out", default="out/compare", metavar="DIR", help="folder of the table, JSON and figure")
    cp.set_defaults(handler=_compare)
    cv = subparsers.add_parser(
        "convergence",
        help="objective and replay error against the mesh",
        parents=[*study, solver_options(), model_option(STUDY_MODEL)],
    )
    cv.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES))
    cv.add_argument("--meshes", "--nodes-list", dest="meshes", nargs="+", type=int, default=[25, 50, 100, 200])
    cv.add_argument("--nodes", nargs="*", action=_NodesRefused, default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    cv.add_argument("--replay-tol", type=float, default=1e-4)
    cv.add_argument("--out", default="out/convergence", metavar="DIR", help="folder of the table and JSON")
    cv.set_defaults(handler=_convergence)
    sw = subparsers.add_parser(
        "sweep",
        help="a parameter grid, warm-started, in parallel",
        parents=[*study, nodes_option(), solver_options(), model_option(STUDY_MODEL), scheme_option()],
        epilog=SWEEP_EPILOG,
        formatter_class=RawDescriptionFormatter,
    )
    sw.add_argument("--vary", action="append", required=True, metavar="NAME=START:STOP:COUNT")
    sw.add_argument("--workers", type=int, default=2, help="local worker processes")
    sw.add_argument("--scheduler", default=None, help="Dask scheduler address (needs pip install '.[cluster]')")
    sw.add_argument(
        "--scheduler-timeout",
        type=float,
        default=SCHEDULER_TIMEOUT,
        metavar="S",
        help=f"seconds for the scheduler to answer (default {SCHEDULER_TIMEOUT:g})",
    )
    sw.add_argument("--resume", action="store_true", help="skip the points already in OUT/points.jsonl")
    sw.add_argument("--overwrite", action="store_true", help="discard the points of an earlier sweep in OUT")
    sw.add_argument(
        "--max-points",
        type=int,
        default=MAX_GRID_POINTS,
        metavar="K",
        help=f"largest grid allowed (default {MAX_GRID_POINTS})",
    )
    sw.add_argument("--out", default="out/sweep", metavar="DIR", help="folder of the journal, table and figure")
    sw.add_argument("--no-progress", action="store_true")
    sw.set_defaults(handler=_sweep)


def _spec(args: argparse.Namespace, models: list[str]) -> StudySpec:
    """The study's problem and solve settings; ``convergence`` has no ``--nodes`` or ``--scheme`` (it varies them).

    The problem is built once on each of ``models`` here, so a bound or target it cannot take is a usage error
    before any solve (a sweep would otherwise record it as a failed point)."""
    params = parse_sets(args.set)
    vary_names = [f"{v.partition('=')[0].strip()}=0" for v in getattr(args, "vary", None) or []]
    ignored_sets([*args.set, *vary_names], models)  # warned: a sweep of such a parameter draws a flat line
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
    out = Path(args.out)
    check_outputs(
        {f"--out ({name})": out / name for name in ("compare.csv", "compare.json")},
        figures={"--out (compare.png)": out / "compare.png"},
        folders={"--out": out},
    )
    rows, sols = compare(spec, models)
    _print_table(rows, COMPARE_COLUMNS)
    write_table(out / "compare.csv", COMPARE_COLUMNS, rows)
    write_study_json(out / "compare.json", {"spec": asdict(spec), "rows": rows})
    if sols:
        plot_comparison([(m, s) for m, s in sols.items()], out / "compare.png")
    print(f"wrote {out}/compare.csv, compare.json, compare.png")
    return 0 if all(r["success"] for r in rows) else 1


def _convergence(args: argparse.Namespace) -> int:
    model = args.model.replace("-", "_")
    spec = _spec(args, [model])
    out = Path(args.out)
    check_outputs(
        {f"--out ({name})": out / name for name in ("convergence.csv", "convergence.json")},
        figures={"--out (convergence.png)": out / "convergence.png"},
        folders={"--out": out},
    )
    res = convergence(spec, model, args.schemes, args.meshes, args.replay_tol)
    _print_table(res["rows"], CONVERGENCE_COLUMNS)
    for scheme, s in res["schemes"].items():
        orders = ", ".join(_fmt(o) for o in s["observed_orders"]) or "-"
        print(
            f"{scheme}: observed orders {orders}; smallest mesh with |replay phi(T) error| < "
            f"{args.replay_tol:g} rad: {_fmt(s['smallest_mesh_meeting_replay_tol'])}"
        )
    write_table(out / "convergence.csv", CONVERGENCE_COLUMNS, res["rows"])
    write_study_json(out / "convergence.json", res)
    plot_convergence(res, out / "convergence.png", spec)
    print(f"wrote {out}/convergence.csv, convergence.json, convergence.png")
    return 0


def _sweep_grid(args: argparse.Namespace) -> list[tuple[str, list[float]]]:
    """The ``--vary`` values, each and together at most ``--max-points`` (checked before any grid is built)."""
    if args.max_points < 1:
        raise CliError(f"--max-points must be >= 1, got {args.max_points}")
    varies = [parse_vary(v, args.max_points) for v in args.vary]
    names = [n for n, _ in varies]
    if len(set(names)) < len(names):
        raise CliError(f"--vary: a parameter is varied twice ({', '.join(names)})")
    size = grid_size(varies)
    if size > args.max_points:
        raise CliError(f"--vary: the grid has {size} points, more than --max-points {args.max_points}")
    return varies


def _check_points(spec: StudySpec, varies: list[tuple[str, list[float]]]) -> None:
    """Every grid point's parameters with ``--set`` valid together (else a usage error, not failed rows)."""
    base = KneeParameters()
    for point in grid(varies):
        try:
            base.replace(**{**spec.changes, **point})
        except (ValueError, KeyError) as exc:
            shown = ", ".join(f"{k}={v:g}" for k, v in point.items())
            raise CliError(f"--vary point {shown} with --set: {exc.args[0] if exc.args else exc}") from None


def _sweep(args: argparse.Namespace) -> int:
    """Handler of ``kneeocp sweep``; its exit status is documented in :data:`SWEEP_EPILOG`."""
    model = args.model.replace("-", "_")
    spec = _spec(args, [model])
    if args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    if not args.scheduler_timeout > 0 or args.scheduler_timeout == float("inf"):
        raise CliError(f"--scheduler-timeout must be a finite number of seconds > 0, got {args.scheduler_timeout}")
    if args.resume and args.overwrite:
        raise CliError("--resume and --overwrite exclude each other")
    varies = _sweep_grid(args)
    _check_points(spec, varies)
    out = Path(args.out)
    check_outputs(
        {f"--out ({name})": out / name for name in SWEEP_FILES if not name.endswith(".png")},
        figures={"--out (sweep.png)": out / "sweep.png"},
        folders={"--out": out},
    )
    try:
        rows = run_sweep(
            spec,
            model,
            varies,
            out,
            workers=args.workers,
            resume=args.resume,
            scheduler=args.scheduler,
            progress=not args.no_progress,
            overwrite=args.overwrite,
            scheduler_timeout=args.scheduler_timeout,
        )
    except SweepError as exc:
        raise CliFailure(str(exc)) from None
    names = [n for n, _ in varies]
    _print_table(rows, (*names, *SWEEP_SHOWN))
    plot_sweep(rows, names, out / "sweep.png", spec.entry.objective_label, spec, model)
    failed = sum(not r.get("success") for r in rows)
    print(f"wrote {args.out}/sweep.csv, sweep.json, sweep.png; {len(rows) - failed}/{len(rows)} points converged")
    errors = point_errors(rows)
    if errors:
        first = errors[0]
        print(
            f"kneeocp: error: {len(errors)} point(s) failed for a reason that is not the solver, first "
            f"{first['status']}: {' '.join(str(first.get('message', '')).split())}",
            file=sys.stderr,
        )
        return 1
    return 0
