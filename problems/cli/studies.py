"""``kneeocp compare``, ``kneeocp convergence`` and ``kneeocp sweep``: the studies, printed as tables and written."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from dynamics import KneeParameters
from ocp import SCHEMES

from ..files import write_study_json, write_table
from ..settings import BoundError
from ..studies.compare import compare
from ..studies.convergence import convergence
from ..studies.grid import MAX_GRID_POINTS, grid, grid_size, parse_vary
from ..studies.spec import StudySpec
from ..studies.sweep import CONFIG, JOURNAL, point_errors, run_sweep, status_words
from ..studies.sweep_workers import SCHEDULER_TIMEOUT, SweepError
from ..summary import COLUMN_UNITS, REPLAY_COLUMNS, column_header, objective_unit
from .answer import compare_answer, convergence_answer, sweep_answer
from .arguments import MODEL_CHOICES, ignored_sets, parse_sets
from .errors import CliError, CliFailure
from .formatting import RawDescriptionFormatter
from .outputs import check_outputs
from .solve_options import (
    ANTAGONIST_HELP,
    check_starts,
    check_t_final,
    check_workers,
    model_option,
    nodes_option,
    problem_argument,
    problem_settings,
    scheme_option,
    settings_options,
    solver_options,
    starts_workers_option,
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
    "exact_final_time",
    "peak_tendon_force",
    "exact_peak_tendon_force",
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
    "exact_final_time",
    "objective",
    "iterations",
    "solve_seconds",
    *REPLAY_COLUMNS,
)
"""Columns of ``convergence.csv`` and of its printed table."""

SWEEP_SHOWN = (
    "status",
    "final_time",
    "exact_final_time",
    "objective",
    "iterations",
    "replay_final_angle",
    "replay_min_angle",
)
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
        description="Solve one problem on each model with the same settings, replay each optimum on its exact "
        "model, and print one table row per model (T, peak Ft, objective, iterations, replay). Writes "
        "OUT/compare.csv (the table), OUT/compare.json (the settings and the rows) and OUT/compare.png (every "
        "model's optimum in one figure).",
        parents=[*study, nodes_option(), solver_options(), starts_workers_option(), scheme_option()],
    )
    cp.add_argument(
        "--models",
        nargs="+",
        choices=MODEL_CHOICES,
        default=list(MODEL_CHOICES),
        help="the models to compare, in table order",
    )
    cp.add_argument("--antagonist", action="store_true", help=ANTAGONIST_HELP)
    cp.add_argument("--out", default="out/compare", metavar="DIR", help="folder of the table, JSON and figure")
    cp.set_defaults(handler=_compare)
    cv = subparsers.add_parser(
        "convergence",
        help="objective and replay error against the mesh",
        description="Solve one problem on one model for every scheme and mesh size, and print how the objective and "
        "the replay's final-angle error change with the mesh: the observed order of each scheme and the smallest "
        "mesh whose replay misses phi(T) by less than --replay-tol. Writes OUT/convergence.csv (the table) and "
        "OUT/convergence.json (the rows, orders and smallest meshes).",
        parents=[*study, solver_options(), starts_workers_option(), model_option(STUDY_MODEL)],
    )
    cv.add_argument(
        "--schemes",
        nargs="+",
        choices=SCHEMES,
        default=list(SCHEMES),
        help="collocation schemes to compare (see solve --scheme)",
    )
    cv.add_argument(
        "--meshes",
        "--nodes-list",
        dest="meshes",
        nargs="+",
        type=int,
        default=[25, 50, 100, 200],
        metavar="N",
        help="mesh sizes, in mesh intervals N",
    )
    cv.add_argument("--nodes", nargs="*", action=_NodesRefused, default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    cv.add_argument(
        "--replay-tol",
        type=float,
        default=1e-4,
        metavar="RAD",
        help="[rad] the replay's |phi(T) error| a mesh must stay below to count as adequate",
    )
    cv.add_argument("--out", default="out/convergence", metavar="DIR", help="folder of the table and JSON")
    cv.set_defaults(handler=_convergence)
    sw = subparsers.add_parser(
        "sweep",
        help="a parameter grid, warm-started, in parallel",
        description="Solve one problem on one model at every point of a grid of parameter values (--vary, "
        "repeatable: the grid is the product), each point warm-started from its neighbour, in parallel worker "
        "processes or on a Dask cluster, and print one table row per point. Writes the files listed below.",
        parents=[*study, nodes_option(), solver_options(), model_option(STUDY_MODEL), scheme_option()],
        epilog=SWEEP_EPILOG,
        formatter_class=RawDescriptionFormatter,
    )
    sw.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="NAME=START:STOP:COUNT|NAME=v1,v2,...",
        help="a parameter (a --set name, in its SI unit) and its values: START:STOP:COUNT for COUNT evenly spaced "
        "values from START to STOP, or a list v1,v2,... (e.g. Bm=0,100,257.1; rho=inf,2); repeatable, the grid "
        "is the product of all; required",
    )
    sw.add_argument("--workers", type=int, default=2, help="local worker processes")
    sw.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="Dask scheduler address, e.g. tcp://host:8786 (needs pip install '.[cluster]'); default: local processes",
    )
    sw.add_argument(
        "--scheduler-timeout",
        type=float,
        default=SCHEDULER_TIMEOUT,
        metavar="S",
        help=f"[s] how long the scheduler may take to answer (default {SCHEDULER_TIMEOUT:g})",
    )
    sw.add_argument("--resume", action="store_true", help="skip the points already in OUT/points.jsonl")
    sw.add_argument("--overwrite", action="store_true", help="discard the points of an earlier sweep in OUT")
    sw.add_argument(
        "--max-points",
        type=int,
        default=MAX_GRID_POINTS,
        metavar="K",
        help=f"largest grid allowed, in points (default {MAX_GRID_POINTS})",
    )
    sw.add_argument("--out", default="out/sweep", metavar="DIR", help="folder of the journal, table and figure")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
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


def _units(spec: StudySpec, names: list[str] | tuple[str, ...] = ()) -> dict[str, str]:
    """The unit of every column a study prints: :data:`~problems.summary.COLUMN_UNITS`, the objective's, and each
    varied parameter's (``KneeParameters``' field metadata)."""
    units = {f.name: f.metadata["unit"] for f in dataclasses.fields(KneeParameters) if f.name in names}
    return {**COLUMN_UNITS, **units, "objective": objective_unit(spec.problem, spec.variant)}


def _cell(row: dict[str, Any], col: str) -> str:
    """A printed table's cell; a failed row's status reads ``failed`` (its reason is listed under the table)."""
    if col == "status" and row.get("success") is False:
        return "failed"
    return _fmt(row.get(col))


def _print_table(
    rows: list[dict[str, Any]], cols: tuple[str, ...], units: dict[str, str], keys: tuple[str, ...]
) -> None:
    """A table with its units in the header (``final_time [s]``), then each failed row's reason in words, the row
    named by its ``keys`` columns (``Bm=0``)."""
    heads = [column_header(c, units) for c in cols]
    cells = [[_cell(r, c) for c in cols] for r in rows]
    widths = [max(len(h), *(len(row[i]) for row in cells)) for i, h in enumerate(heads)]
    print("  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True)).rstrip())
    for row in cells:
        print("  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)).rstrip())
    for r in rows:
        if r.get("success") is False:
            where = ", ".join(f"{k}={_fmt(r.get(k))}" for k in keys)
            print(f"  {where}: {status_words(r)}")


def _wrote(paths: list[Path]) -> None:
    """One ``wrote PATH`` line per file written."""
    for path in paths:
        print(f"wrote {path}")


def _compare(args: argparse.Namespace) -> int:
    models = [m.replace("-", "_") for m in args.models]
    spec = _spec(args, models)
    out = Path(args.out)
    check_outputs(
        {f"--out ({name})": out / name for name in ("compare.csv", "compare.json")},
        figures={"--out (compare.png)": out / "compare.png"},
        folders={"--out": out},
    )
    check_workers(args)
    rows, sols = compare(spec, models, args.workers)
    print(compare_answer(rows, spec.entry.headline, spec.nodes))
    _print_table(rows, COMPARE_COLUMNS, _units(spec), ("model",))
    write_table(out / "compare.csv", COMPARE_COLUMNS, rows)
    write_study_json(out / "compare.json", {"spec": asdict(spec), "rows": rows})
    written = [out / "compare.csv", out / "compare.json"]
    if sols:
        from ..plots.solutions import plot_comparison  # matplotlib only to draw

        plot_comparison([(m, s) for m, s in sols.items()], out / "compare.png")
        written.append(out / "compare.png")
    _wrote(written)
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
    check_workers(args)
    res = convergence(spec, model, args.schemes, args.meshes, args.replay_tol, args.workers)
    print(convergence_answer(res, spec.entry.headline, model, args.replay_tol))
    _print_table(res["rows"], CONVERGENCE_COLUMNS, _units(spec), ("scheme", "nodes"))
    for scheme, s in res["schemes"].items():
        orders = ", ".join(_fmt(o) for o in s["observed_orders"]) or "-"
        print(
            f"{scheme}: observed orders {orders}; smallest mesh with |replay phi(T) error| < "
            f"{args.replay_tol:g} rad: {_fmt(s['smallest_mesh_meeting_replay_tol'])}"
        )
    write_table(out / "convergence.csv", CONVERGENCE_COLUMNS, res["rows"])
    write_study_json(out / "convergence.json", res)
    from ..plots.convergence import plot_convergence  # matplotlib only to draw

    plot_convergence(res, out / "convergence.png", spec)
    _wrote([out / "convergence.csv", out / "convergence.json", out / "convergence.png"])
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
    print(sweep_answer(rows, spec.entry.headline, names, _units(spec, names)))
    _print_table(rows, (*names, *SWEEP_SHOWN), _units(spec, names), tuple(names))
    from ..plots.sweeps import plot_sweep  # matplotlib only to draw

    plot_sweep(rows, names, out / "sweep.png", spec.entry.objective_label, spec, model)
    failed = sum(not r.get("success") for r in rows)
    _wrote([out / "sweep.csv", out / "sweep.json", out / "sweep.png"])
    print(f"{len(rows) - failed}/{len(rows)} points converged")
    errors = point_errors(rows)
    if errors:
        first = errors[0]
        where = ", ".join(f"{n}={_fmt(first.get(n))}" for n in names)
        kind = first.get("error_type") or first.get("status")
        print(
            f"kneeocp: error: {len(errors)} point(s) failed for a reason that is not the solver, first at {where}: "
            f"{status_words(first)} ({kind})",
            file=sys.stderr,
        )
        return 1
    return 0
