"""Helpers shared by the ``kneeocp`` subcommands: parsing model, parameter and state arguments, writing files.

Every parsing error is a :class:`CliError` whose one-line message names the option and the field that is wrong;
``problems.cli.main`` prints it as ``kneeocp: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dynamics import MODELS, KneeModel, KneeParameters, get_model
from ocp.atomic import write_text_atomic

MODEL_NAMES: tuple[str, ...] = tuple(k.replace("_", "-") for k in MODELS)
"""The CLI's spelling of the models: complete, simplified-complete, reduced, minimal."""

OFF_WORDS = frozenset({"inf", "+inf", "infinity", "none", "off"})
"""Values of ``--set rho=...`` that switch series modulation off (``rho = inf``)."""


class CliError(Exception):
    """Bad command-line input; the message is one line naming what is wrong."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))

    @property
    def message(self) -> str:
        return str(self.args[0])


def _message(exc: BaseException) -> str:
    """The text of a ``KeyError``/``ValueError`` without ``KeyError``'s quoting."""
    return str(exc.args[0]) if exc.args else type(exc).__name__


def parse_model(name: str, option: str = "--model") -> KneeModel:
    """A model from its CLI name (``simplified-complete`` or ``simplified_complete``)."""
    try:
        return get_model(name)
    except KeyError as exc:
        raise CliError(f"{option}: {_message(exc)}") from None


def _split(item: str, option: str, what: str) -> tuple[str, str]:
    name, sep, value = item.partition("=")
    name, value = name.strip(), value.strip()
    if not sep or not name or not value:
        raise CliError(f"{option} expects {what}=VALUE, got {item!r}")
    return name, value


def _number(name: str, text: str, option: str, allow_off: bool = False) -> float:
    if allow_off and text.lower() in OFF_WORDS:
        return math.inf
    try:
        value = float(text)
    except ValueError:
        raise CliError(f"{option} {name}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise CliError(f"{option} {name}: must be finite, got {text!r}")
    return value


def parse_sets(items: Iterable[str] | None, base: KneeParameters | None = None) -> KneeParameters:
    """``["NAME=VALUE", ...]`` applied to ``base`` (default: the thesis values) and validated together.

    ``rho=inf`` (or ``none``/``off``) switches series modulation off. Unknown names, values that are not numbers
    and values out of range raise :class:`CliError` with ``KneeParameters``' own message.
    """
    p = base if base is not None else KneeParameters()
    changes: dict[str, float] = {}
    known = KneeParameters.names()
    for item in items or ():
        name, text = _split(item, "--set", "NAME")
        if name not in known:
            raise CliError(f"--set {name}: unknown parameter {name!r}; known: {', '.join(known)}")
        changes[name] = _number(name, text, "--set", allow_off=name == "rho")
    if not changes:
        return p
    try:
        return p.replace(**changes)
    except (KeyError, ValueError, TypeError) as exc:
        shown = " ".join(f"{k}={v:g}" for k, v in changes.items())
        raise CliError(f"--set {shown}: {_message(exc)}") from None


def parse_initial(model: KneeModel, items: Iterable[str] | None) -> dict[str, float]:
    """``["STATE=VALUE", ...]`` as a dict of state values; the state must exist in ``model``."""
    values: dict[str, float] = {}
    for item in items or ():
        name, text = _split(item, "--initial", "STATE")
        if name not in model.state_names:
            raise CliError(
                f"--initial {name}: the {model.name} model has no state {name!r}; "
                f"states: {', '.join(model.state_names)}"
            )
        values[name] = _number(name, text, "--initial")
    return values


def apply_initial(model: KneeModel, x0: np.ndarray, values: Mapping[str, float]) -> np.ndarray:
    """A copy of ``x0`` with the named states replaced."""
    x = np.array(x0, dtype=float)
    for name, value in values.items():
        x[model.index(name)] = value
    return x


def _jsonable(value: Any) -> Any:
    """Numpy scalars and arrays to Python; non-finite floats to ``null`` (strict JSON has no NaN/inf)."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: str | os.PathLike[str], data: Mapping[str, Any]) -> Path:
    """Write ``data`` as strict, indented JSON, atomically (non-finite numbers become ``null``)."""
    text = json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n"
    return write_text_atomic(path, text)


def write_csv(path: str | os.PathLike[str], columns: Mapping[str, tuple[str, Sequence[float] | np.ndarray]]) -> Path:
    """Write columns ``name -> (unit, values)`` as CSV with header ``name [unit]``, atomically."""
    arrays = {name: np.asarray(values, dtype=float).ravel() for name, (_, values) in columns.items()}
    lengths = {a.size for a in arrays.values()}
    if len(lengths) > 1:
        raise ValueError(f"write_csv: columns differ in length: { {k: a.size for k, a in arrays.items()} }")
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([f"{name} [{unit}]" for name, (unit, _) in columns.items()])
    for row in zip(*arrays.values(), strict=True):
        writer.writerow([repr(float(v)) for v in row])
    return write_text_atomic(path, buf.getvalue())
