"""The ``kneeocp`` console script: argparse with one subcommand module per task.

A subcommand module (or any object) has ``register(subparsers)``, which adds its parsers and sets
``handler=fn`` with ``fn(args) -> int`` as their default. To add commands, append the module to :data:`COMMANDS`.
Bad input — a :class:`~problems.cli.errors.CliError`, an argparse error, or a ``ValueError``/``KeyError`` from the
library — is printed as one line ``kneeocp: error: ...`` on stderr with exit status 2, never as a traceback; a
run that cannot go on (a :class:`~problems.cli.errors.CliFailure`, a file that cannot be written, a failed
simulation) with exit status 1.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any, NoReturn, Protocol

from dynamics import SimulationFailed

from . import params, replay, reproduce, simulate, solve, studies, track
from .errors import CliError, CliFailure
from .formatting import DefaultsFormatter
from .pipe import reader_may_leave
from .solve_options import with_antagonist

PROG = "kneeocp"


class Command(Protocol):
    """What :data:`COMMANDS` holds: something that adds its subparsers."""

    def register(self, subparsers: Any) -> None: ...


COMMANDS: list[Command] = [simulate, reproduce, solve, replay, studies, track, params]
"""Subcommand modules in help order: simulate, reproduce, solve, replay, then compare, convergence, sweep (studies),
track and export, params."""


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one-line :class:`CliError` instead of usage text and ``exit(2)``, and
    whose help shows the defaults (:class:`~problems.cli.formatting.DefaultsFormatter`); so are its subparsers."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", DefaultsFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        where = self.prog.removeprefix(PROG).strip()
        raise CliError(f"{where}: {message}" if where else message)


def build_parser() -> argparse.ArgumentParser:
    """The ``kneeocp`` parser with every command of :data:`COMMANDS` registered."""
    parser = _Parser(prog=PROG, description="Optimal control of Hill-based knee muscle models.")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.register(subparsers)
    return parser


def _fail(message: str, status: int) -> int:
    print(f"{PROG}: {' '.join(message.split())}", file=sys.stderr)
    return status


def _name_the_antagonist(args: argparse.Namespace) -> None:
    """With ``--antagonist``, the chosen models are their ``+hamstrings`` variants (one place for every command)."""
    if not getattr(args, "antagonist", False):
        return
    if getattr(args, "model", None) is not None:
        args.model = with_antagonist(args.model, True)
    if getattr(args, "models", None) is not None:
        args.models = [with_antagonist(m, True) for m in args.models]


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``kneeocp`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:  # a bare `kneeocp`: say what it can do, as a usage error (exit 2)
        print(parser.format_help(), end="", file=sys.stderr)
        return 2
    with reader_may_leave():
        return _run(parser, argv)


def _run(parser: argparse.ArgumentParser, argv: list[str]) -> int:
    """Parse ``argv`` and run its command; every failure is one line on stderr and an exit status."""
    try:
        args = parser.parse_args(argv)
        _name_the_antagonist(args)
        return int(args.handler(args))
    except CliFailure as exc:
        return _fail(f"error: {exc.message}", 1)
    except CliError as exc:
        return _fail(f"error: {exc.message}", 2)
    except (ValueError, KeyError) as exc:
        return _fail(f"error: {exc.args[0] if exc.args else type(exc).__name__}", 2)
    except SimulationFailed as exc:
        return _fail(f"simulation failed: {exc}", 1)
    except OSError as exc:
        return _fail(f"error: {exc.filename or ''}: {exc.strerror or exc}", 1)
    except SystemExit as exc:  # --help prints and exits 0
        return exc.code if isinstance(exc.code, int) else 0
    except KeyboardInterrupt:
        return _fail("interrupted", 130)
