"""``kneeocp params``: every parameter with its value, unit, meaning and source, and what the chosen model does with
it (read from the model's own equations: :func:`dynamics.base.parameter_roles`)."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from dynamics import KneeParameters
from dynamics.base import parameter_roles

from .arguments import MODEL_CHOICES, parse_model, parse_sets
from .solve_options import ANTAGONIST_HELP

ROLE_WORDS = {
    "dynamics": "yes",
    "outputs": "reported outputs only",
    "initial state": "initial state only",
    "unused": "NO (no effect)",
}
"""How the ``used`` column reads each role."""


def register(subparsers: Any) -> None:
    """Add ``params`` to the ``kneeocp`` parser."""
    pp = subparsers.add_parser(
        "params",
        help="list every parameter: value, unit, meaning, source, and whether a model uses it",
        description="List every model parameter (the names --set takes) with its value, unit, meaning and thesis "
        "source; with --model, whether that model's equations use it.",
    )
    pp.add_argument(
        "--model",
        choices=MODEL_CHOICES,
        default=None,
        help="say whether this model uses each parameter; default: no model column",
    )
    pp.add_argument("--antagonist", action="store_true", help=ANTAGONIST_HELP)
    pp.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="show the values after these changes (SI units); repeatable; default: the thesis values",
    )
    pp.set_defaults(handler=run_params)


def run_params(args: argparse.Namespace) -> int:
    """Handler of ``kneeocp params``: one table, one line per parameter."""
    p = parse_sets(args.set)
    model = parse_model(args.model) if args.model is not None else None
    roles = parameter_roles(model) if model is not None else {}
    rows = []
    for f in dataclasses.fields(KneeParameters):
        row = [f.name, f"{getattr(p, f.name):g}", f.metadata["unit"], f.metadata["doc"], f.metadata["source"]]
        if model is not None:
            row.append(ROLE_WORDS[roles[f.name]])
        rows.append(row)
    head = ["name", "value", "unit", "meaning", "source"] + ([f"used by {model.name}"] if model is not None else [])
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    if model is not None:
        unused = [f.name for f in dataclasses.fields(KneeParameters) if roles[f.name] == "unused"]
        print(f"{len(rows)} parameters; the {model.label} model ignores {len(unused)} of them")
    else:
        print(f"{len(rows)} parameters (SI units; --model M says which ones a model uses)")
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)).rstrip())
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip())
    return 0
