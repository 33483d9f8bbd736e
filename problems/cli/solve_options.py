"""The solve options shared by ``solve``, ``compare``, ``convergence`` and ``sweep``, each declared once.

Each function returns a parent parser (``argparse`` ``parents=``) holding one group of options; a command lists
the groups it takes, so an option has one spelling, one default and one validation everywhere. Checks that need
the parsed values (``--starts``, ``--t-final``, ``--bound``, ``--target-angle``, ``--effort``) are functions here
too, called by every command that takes them.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from collections.abc import Iterable, Iterator

from dynamics import ANTAGONIST_SUFFIX, get_model
from ocp import SCHEMES, AdaptedMesh, CollocationOptions, GradedMesh, IpoptSettings, UniformMesh, scheme_from_name
from ocp.mesh import MeshKind
from ocp.options import MAX_INTERVALS

from ..max_force import VARIANTS
from ..numbers import NotANumber, NotFinite, finite_number
from ..registry import PROBLEMS
from ..settings import TARGET_RANGE, Bound, ProblemSettings
from .arguments import MODEL_CHOICES
from .errors import CliError

DEFAULT_NODES = 100
"""Mesh intervals ``N`` unless ``--nodes`` says otherwise."""

HESSIANS = ("exact", "limited-memory")
"""Values of ``--hessian``: IPOPT's exact Hessian or its L-BFGS approximation."""


def positive_int(text: str) -> int:
    """An integer >= 2 (a mesh size), for ``type=``."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"must be >= 2, got {value}")
    return value


def positive_float(text: str) -> float:
    """A finite number > 0 (a tolerance), for ``type=``."""
    try:
        value = finite_number(text)
    except NotANumber:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}") from None
    except NotFinite:
        value = -1.0  # refused below, with the same message as a value <= 0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def nodes_int(text: str) -> int:
    """A mesh size ``N`` in ``[2, MAX_INTERVALS]`` (beyond, IPOPT's memory runs out), for ``type=``."""
    value = positive_int(text)
    if value > MAX_INTERVALS:
        raise argparse.ArgumentTypeError(
            f"must be <= {MAX_INTERVALS} (the memory of larger transcriptions runs out), got {value}"
        )
    return value


def _parent() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(add_help=False)


ANTAGONIST_HELP = (
    "add the hamstrings as an antagonist: a second muscle with its own neural input n_h in [0, 1] that flexes the "
    "knee (docs/model.md); default off (the thesis' model)"
)


def model_option(default: str) -> argparse.ArgumentParser:
    """``--model``, one of ``dynamics.MODELS``, and ``--antagonist``."""
    p = _parent()
    p.add_argument(
        "--model",
        default=default,
        choices=MODEL_CHOICES,
        help="knee model: complete (6 states, muscle mass and tendon force as states), simplified-complete (5 states, "
        "tendon force from tendon length), reduced (4 states, no muscle mass), minimal (3 states, rigid tendon); "
        f"docs/model.md; default {default}",
    )
    p.add_argument("--antagonist", action="store_true", help=ANTAGONIST_HELP)
    return p


def with_antagonist(name: str, antagonist: bool) -> str:
    """A model's CLI name with the hamstrings added when ``antagonist`` (``complete`` -> ``complete+hamstrings``)."""
    return f"{name}{ANTAGONIST_SUFFIX}" if antagonist else name


def problem_argument() -> argparse.ArgumentParser:
    """The positional problem of a study, one of :data:`problems.registry.PROBLEMS`."""
    p = _parent()
    p.add_argument(
        "problem",
        choices=tuple(PROBLEMS),
        help="min-time: shortest extension from hanging to phi = 0 at rest; max-force: largest tendon force",
    )
    return p


def variant_options() -> argparse.ArgumentParser:
    """``--variant`` and ``--t-final`` of max-force (checked by :func:`check_t_final`)."""
    p = _parent()
    p.add_argument(
        "--variant",
        default="peak",
        choices=VARIANTS,
        help="max-force only: peak = the largest Ft(t_f) at a free final time t_f, the leg free to move either way; "
        "extension = the same with the leg only extending (phi_dot <= 0); impulse = the largest integral of Ft dt "
        "[N*s] over a fixed horizon",
    )
    p.add_argument(
        "--t-final",
        type=float,
        default=None,
        metavar="S",
        help="max-force only, [s]: the upper bound of the free t_f (peak, extension; default 1 s) or the fixed "
        "horizon (impulse; default 0.3 s)",
    )
    return p


def nodes_option() -> argparse.ArgumentParser:
    """``--nodes``: the mesh intervals ``N`` of one solve."""
    p = _parent()
    p.add_argument(
        "--nodes",
        type=nodes_int,
        default=DEFAULT_NODES,
        metavar="N",
        help=f"mesh intervals N (the inputs are constant on each), 2 to {MAX_INTERVALS} (default %(default)s)",
    )
    return p


def scheme_option() -> argparse.ArgumentParser:
    """``--scheme``, one of ``ocp.SCHEMES`` (the scheme registry)."""
    p = _parent()
    p.add_argument(
        "--scheme",
        default="lgr",
        choices=list(SCHEMES),
        help="collocation scheme, how the ODE is enforced on each interval: lgr (Legendre-Gauss-Radau with --degree "
        "d points, order 2d-1), hermite-simpson (cubic states, order 4), trapezoidal (order 2)",
    )
    return p


def solver_options() -> argparse.ArgumentParser:
    """``--hessian``, ``--set`` and the multi-start's ``--starts`` and ``--seed``."""
    p = _parent()
    p.add_argument(
        "--hessian",
        default="limited-memory",
        choices=HESSIANS,
        help="IPOPT's Hessian: limited-memory (L-BFGS, faster here) or exact (CasADi's exact second derivatives)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change a model parameter, in its SI unit (kneeocp params lists names, units and values); repeatable; "
        "default: the thesis values",
    )
    p.add_argument(
        "--starts",
        type=int,
        default=None,
        help="initial guesses to try (multi-start), keeping the best; default: the problem's own guesses "
        "(1 for min-time, the variant's bursts for max-force)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the random guesses (multi-start beyond the problem's own guesses)"
    )
    return p


STARTS_WORKERS = 2
"""Processes that solve a multi-start's starts by default: the machines this runs on have two cores, and the starts
are independent (docs/decisions.md#parallel-starts)."""


def starts_workers_option() -> argparse.ArgumentParser:
    """``--workers`` of ``solve``, ``compare`` and ``convergence``: processes that solve each multi-start's starts
    side by side (checked by :func:`check_workers`)."""
    p = _parent()
    p.add_argument(
        "--workers",
        type=int,
        default=STARTS_WORKERS,
        help=f"processes that solve the multi-start's starts side by side (default {STARTS_WORKERS}; 1: one after "
        "the other); the best optimum is the same whatever the number",
    )
    return p


def check_workers(args: argparse.Namespace) -> None:
    """``--workers`` is at least 1."""
    if args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")


def settings_options() -> argparse.ArgumentParser:
    """``--bound`` and ``--effort``, which every problem takes (checked by :func:`problem_settings`)."""
    p = _parent()
    p.add_argument(
        "--bound",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="bound a state, input or output of the model over the whole trajectory, in its unit (e.g. Ft=0:3000 "
        "[N], n=0:0.8); leave a side empty for no limit (Ft=:3000); intersected with the model's and the problem's "
        "own bounds; repeatable; default none. A bound the problem cannot meet otherwise (e.g. phi=0.1:0.2 for "
        "min-time, whose target is 0) is left to IPOPT, which reports it infeasible",
    )
    p.add_argument(
        "--effort",
        type=float,
        default=0.0,
        metavar="W",
        help="add W * integral of the sum of the inputs squared dt to the objective; W in the objective's unit per "
        "s (dimensionless s/s for min-time, N/s for max-force peak/extension, N for impulse); default 0 (off). A "
        "maximum becomes -value + W*integral, minimised, and that is the objective reported",
    )
    return p


def target_option() -> argparse.ArgumentParser:
    """``--target-angle`` (alias ``--target``) of min-time (checked by :func:`problem_settings`)."""
    p = _parent()
    p.add_argument(
        "--target-angle",
        "--target",
        dest="target_angle",
        type=float,
        default=None,
        metavar="PHI",
        help="min-time: the final knee angle phi(T) [rad], reached at rest (phi_dot(T) = 0), in [0, pi/2); "
        "default 0 (full extension)",
    )
    return p


def parse_bound(item: str) -> tuple[str, Bound]:
    """``NAME=LO:HI`` as ``(name, (lo, hi))``, an empty side as ``None``; :class:`CliError` naming ``--bound``."""
    name, sep, limits = item.partition("=")
    name = name.strip()
    lo_text, colon, hi_text = limits.partition(":")
    if not sep or not name or not colon:
        raise CliError(f"--bound expects NAME=LO:HI (a side may be empty: NAME=:HI), got {item!r}")
    sides: list[float | None] = []
    for text in (lo_text.strip(), hi_text.strip()):
        if not text:
            sides.append(None)
            continue
        try:
            sides.append(finite_number(text))
        except NotANumber:
            raise CliError(f"--bound {name}: {text!r} is not a number") from None
        except NotFinite:
            raise CliError(
                f"--bound {name}: limits must be finite numbers (leave a side empty for none), got {text!r}"
            ) from None
    lo, hi = sides
    if lo is None and hi is None:
        raise CliError(f"--bound {name}: give LO, HI or both, got {item!r}")
    if lo is not None and hi is not None and lo > hi:
        raise CliError(f"--bound {name}: LO {lo:g} > HI {hi:g}")
    return name, (lo, hi)


def parse_bounds(items: Iterable[str], models: Iterable[str]) -> dict[str, Bound]:
    """Every ``--bound``, each name once and a quantity of every model in ``models``."""
    bounds: dict[str, Bound] = {}
    for item in items:
        name, bound = parse_bound(item)
        if name in bounds:
            raise CliError(f"--bound {name}: given twice; give one NAME=LO:HI per quantity")
        for model in models:
            m = get_model(model)
            if name not in m.quantity_names:
                raise CliError(
                    f"--bound {name}: the {m.name} model has no quantity {name!r}; "
                    f"its states, inputs and outputs: {', '.join(dict.fromkeys(m.quantity_names))}"
                )
        bounds[name] = bound
    return bounds


def problem_settings(args: argparse.Namespace, problem: str, models: Iterable[str]) -> ProblemSettings:
    """The :class:`~problems.settings.ProblemSettings` of ``--target-angle``, ``--bound`` and ``--effort`` for
    ``problem`` on each of ``models``; :class:`CliError` naming the option on bad input."""
    target = getattr(args, "target_angle", None)
    if target is not None:
        lo, hi = TARGET_RANGE
        if problem != "min-time":
            raise CliError(f"--target-angle is a min-time option; {problem} has no target angle")
        if not (math.isfinite(target) and lo <= target < hi):
            raise CliError(f"--target-angle must lie in [0, pi/2) = [0, {hi:.6g}) rad, got {target:g}")
    effort = args.effort
    if not (math.isfinite(effort) and effort >= 0.0):
        raise CliError(f"--effort must be a finite weight >= 0, got {effort:g}")
    bounds = parse_bounds(args.bound, models)
    return ProblemSettings(target_angle=0.0 if target is None else target, bounds=bounds, effort=effort)


def check_starts(args: argparse.Namespace) -> None:
    """``--starts``, when given, is at least 1."""
    if args.starts is not None and args.starts < 1:
        raise CliError(f"--starts must be >= 1, got {args.starts}")


def check_t_final(args: argparse.Namespace) -> None:
    """``--t-final``, when given, is a finite duration above max-force's smallest ``t_f`` (1 ms)."""
    if args.t_final is not None and not (math.isfinite(args.t_final) and args.t_final > 0.001):
        raise CliError(f"--t-final must be a duration > 0.001 s, got {args.t_final:g}")


def collocation_options(args: argparse.Namespace, grading: float) -> CollocationOptions:
    """``kneeocp solve``'s options; ``grading`` is the problem's mesh grading unless ``--grading`` is given."""
    try:
        ratio = grading if args.grading is None else args.grading
        if ratio != 1.0:
            mesh: MeshKind = GradedMesh(ratio)
        else:
            mesh = UniformMesh() if args.uniform_mesh else AdaptedMesh()
        return CollocationOptions(
            n_intervals=args.nodes,
            scheme=scheme_from_name(args.scheme, args.degree),
            mesh=mesh,
            continuation=not args.no_continuation,
            guard_hyperextension=not args.no_guard,
            ipopt=IpoptSettings(
                hessian=args.hessian, tol=args.tol, max_iter=args.max_iter, print_level=print_level(args)
            ),
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None


VERBOSE_LEVEL = 5
"""IPOPT's ``print_level`` under ``--verbose``: one log line per iteration (IPOPT's own default)."""


def verbosity_options() -> argparse.ArgumentParser:
    """``--verbose`` (IPOPT's full log, on stderr) and ``--quiet`` (only the answer and the verdict lines)."""
    p = _parent()
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--verbose",
        action="store_true",
        help="print IPOPT's full iteration log of every stage on stderr, each after a header line naming the stage "
        "(--- IPOPT: guard re-solve ..., N=100 ---); default: one line per stage in the report",
    )
    group.add_argument(
        "--quiet", action="store_true", help="print only the answer (first line) and the verdict (last line)"
    )
    return p


def print_level(args: argparse.Namespace) -> int:
    """IPOPT's ``print_level``: :data:`VERBOSE_LEVEL` with ``--verbose``, else 0 (the report has a line per stage)."""
    return VERBOSE_LEVEL if getattr(args, "verbose", False) else 0


@contextlib.contextmanager
def ipopt_log(args: argparse.Namespace) -> Iterator[None]:
    """With ``--verbose``, IPOPT's log (CasADi prints it on ``sys.stdout``) goes to stderr, so stdout is the
    report whose first line is the answer under every verbosity (docs/decisions.md#cli-output)."""
    if getattr(args, "verbose", False):
        with contextlib.redirect_stdout(sys.stderr):
            yield
    else:
        yield
