"""``kneeocp replay FILE``: a saved solution replayed on the exact model and reported as ``solve`` reports it."""

from __future__ import annotations

import argparse
from typing import Any

from ocp import Solution, SolutionFileError

from ..plots.style import DEGREES_HELP
from .errors import CliError
from .outputs import check_outputs
from .solution_report import finish


def register(subparsers: Any) -> None:
    """Add ``replay`` to the ``kneeocp`` parser."""
    rp = subparsers.add_parser(
        "replay",
        help="replay a saved solution on the exact model",
        description="Integrate a saved solution's excitation (kneeocp solve --save) on the exact, unsmoothed model "
        "and report it as solve does: the answer, how far the replay strays from the optimiser's trajectory, and "
        "whether it meets the terminal conditions (the verdict, last line); --json and --plot write the summary and "
        "a figure.",
    )
    rp.add_argument("file", help="a solution saved with kneeocp solve --save (.npz)")
    rp.add_argument("--json", metavar="FILE", help="write the summary as JSON; default: not written")
    rp.add_argument(
        "--plot", metavar="FILE", help="write a figure of the solution and its replay (.png, .pdf, .svg); default: none"
    )
    rp.add_argument(
        "--quiet", action="store_true", help="print only the answer (first line) and the verdict (last line)"
    )
    rp.add_argument("--degrees", "--plot-degrees", dest="plot_degrees", action="store_true", help=DEGREES_HELP)
    rp.set_defaults(handler=_replay)


def load_solution(path: str) -> Solution:
    """A solution file, or a one-line :class:`CliError` naming it (missing, or not a kneeocp solution)."""
    try:
        return Solution.load(path)
    except FileNotFoundError:
        raise CliError(f"no such file: {path}") from None
    except SolutionFileError as exc:
        raise CliError(str(exc)) from None


def _replay(args: argparse.Namespace) -> int:
    check_outputs({"--json": args.json}, figures={"--plot": args.plot}, inputs={"replay FILE": args.file})
    solution = load_solution(args.file)
    args.save = None
    return finish(args, solution)
