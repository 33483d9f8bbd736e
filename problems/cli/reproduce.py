"""``kneeocp reproduce``: the thesis' Chapter VII runs simulated and compared with its tables."""

from __future__ import annotations

import argparse
from typing import Any

from ..thesis.reproduction import DEFAULT_OUT, reproduce
from .outputs import check_outputs


def register(subparsers: Any) -> None:
    """Add ``reproduce`` to the ``kneeocp`` parser."""
    rp = subparsers.add_parser(
        "reproduce",
        help="simulate the thesis' Chapter VII runs and compare with its tables",
        description="Simulate every run of the thesis' Chapter VII and compare each with its table (final angle, "
        "times, peaks) within the thesis' own error bars; writes one figure per run and the results as JSON.",
    )
    rp.add_argument("--out", default=str(DEFAULT_OUT), metavar="DIR", help=f"figures and JSON (default {DEFAULT_OUT})")
    rp.add_argument("--no-figures", action="store_true", help="print the tables only")
    rp.set_defaults(handler=run_reproduce)


def run_reproduce(args: argparse.Namespace) -> int:
    """Handler of ``kneeocp reproduce``: its :func:`exit_status`."""
    check_outputs(folders={"--out": args.out})
    return exit_status(reproduce(args.out, figures=not args.no_figures))


def exit_status(results: list[dict[str, Any]]) -> int:
    """0 if every run simulated and every target run is within the bar, else 1."""
    bad = [r["run"] for r in results if r["error"] or (r["target"] and any(x["passes"] is False for x in r["rows"]))]
    return 1 if bad else 0
