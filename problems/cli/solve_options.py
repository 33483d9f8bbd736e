"""The solve options shared by ``solve``, ``compare``, ``convergence`` and ``sweep``, each declared once.

Each function returns a parent parser (``argparse`` ``parents=``) holding one group of options; a command lists
the groups it takes, so an option has one spelling, one default and one validation everywhere. Checks that need
the parsed values (``--starts``, ``--t-final``) are functions here too, called by every command that takes them.
"""

from __future__ import annotations

import argparse
import math

from ocp import SCHEMES, AdaptedMesh, CollocationOptions, GradedMesh, IpoptSettings, UniformMesh, scheme_from_name
from ocp.mesh import MeshKind

from ..max_force import VARIANTS
from ..registry import PROBLEMS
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


def _parent() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(add_help=False)


def model_option(default: str) -> argparse.ArgumentParser:
    """``--model``, one of ``dynamics.MODELS``."""
    p = _parent()
    p.add_argument("--model", default=default, choices=MODEL_CHOICES, help=f"default {default}")
    return p


def problem_argument() -> argparse.ArgumentParser:
    """The positional problem of a study, one of :data:`problems.registry.PROBLEMS`."""
    p = _parent()
    p.add_argument("problem", choices=tuple(PROBLEMS))
    return p


def variant_options() -> argparse.ArgumentParser:
    """``--variant`` and ``--t-final`` of max-force (checked by :func:`check_t_final`)."""
    p = _parent()
    p.add_argument("--variant", default="peak", choices=VARIANTS, help="max-force variant")
    p.add_argument("--t-final", type=float, default=None, help="upper bound of t_f (peak/extension) or horizon")
    return p


def nodes_option() -> argparse.ArgumentParser:
    """``--nodes``: the mesh intervals ``N`` of one solve."""
    p = _parent()
    p.add_argument("--nodes", type=positive_int, default=DEFAULT_NODES, help="mesh intervals N")
    return p


def scheme_option() -> argparse.ArgumentParser:
    """``--scheme``, one of ``ocp.SCHEMES`` (the scheme registry)."""
    p = _parent()
    p.add_argument("--scheme", default="lgr", choices=list(SCHEMES))
    return p


def solver_options() -> argparse.ArgumentParser:
    """``--hessian``, ``--set`` and the multi-start's ``--starts`` and ``--seed``."""
    p = _parent()
    p.add_argument("--hessian", default="limited-memory", choices=HESSIANS)
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="parameter change (repeatable)")
    p.add_argument(
        "--starts",
        type=int,
        default=None,
        help="initial guesses to try (multi-start), keeping the best; default: the problem's own guesses "
        "(1 for min-time, the variant's bursts for max-force)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the random guesses (multi-start)")
    return p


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
                hessian=args.hessian, tol=args.tol, max_iter=args.max_iter, print_level=0 if args.quiet else 5
            ),
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None
