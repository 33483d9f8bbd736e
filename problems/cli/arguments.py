"""Values of the ``kneeocp`` arguments: model names (from ``dynamics.MODELS``), parameter changes, initial states.

Every parsing error is a :class:`~problems.cli.errors.CliError` whose one-line message names the option and the
field that is wrong; :func:`problems.cli.main` prints it as ``kneeocp: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Mapping

import numpy as np

from dynamics import MODELS, KneeModel, KneeParameters, get_model

from ..numbers import NotANumber, NotFinite, finite_number
from .errors import CliError

MODEL_CHOICES: tuple[str, ...] = tuple(name.replace("_", "-") for name in MODELS)
"""The models of ``dynamics.MODELS`` in the CLI's spelling (hyphens: ``simplified-complete``)."""

MODEL_METAVAR = "{" + ",".join(MODEL_CHOICES) + "}"
"""How ``--model`` shows its choices where it also accepts the underscore spelling (``simulate``)."""

OFF_WORDS = frozenset({"inf", "+inf", "infinity", "none", "off"})
"""Values of ``--set rho=...`` that switch series modulation off (``rho = inf``)."""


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
        return finite_number(text)
    except NotANumber:
        raise CliError(f"{option} {name}: {text!r} is not a number") from None
    except NotFinite:
        raise CliError(f"{option} {name}: must be finite, got {text!r}") from None


def parse_sets(items: Iterable[str] | None, base: KneeParameters | None = None) -> KneeParameters:
    """``["NAME=VALUE", ...]`` applied to ``base`` (default: the thesis values) and validated together.

    ``rho=inf`` (or ``none``/``off``) switches series modulation off. Unknown names, a name given twice (rather
    than the last one winning silently), values that are not numbers and values out of range raise
    :class:`CliError` with ``KneeParameters``' own message.
    """
    p = base if base is not None else KneeParameters()
    changes: dict[str, float] = {}
    known = KneeParameters.names()
    for item in items or ():
        name, text = _split(item, "--set", "NAME")
        if name not in known:
            raise CliError(f"--set {name}: unknown parameter {name!r}; known: {', '.join(known)}")
        if name in changes:
            raise CliError(f"--set {name}: given twice; give one NAME=VALUE per parameter")
        changes[name] = _number(name, text, "--set", allow_off=name == "rho")
    if not changes:
        return p
    try:
        return p.replace(**changes)
    except (KeyError, ValueError, TypeError) as exc:
        shown = " ".join(f"{k}={v:g}" for k, v in changes.items())
        raise CliError(f"--set {shown}: {_message(exc)}") from None


def parse_initial(model: KneeModel, items: Iterable[str] | None) -> dict[str, float]:
    """``["STATE=VALUE", ...]`` as a dict of state values; the state must exist in ``model``, each once."""
    values: dict[str, float] = {}
    for item in items or ():
        name, text = _split(item, "--initial", "STATE")
        if name not in model.state_names:
            raise CliError(
                f"--initial {name}: the {model.name} model has no state {name!r}; "
                f"states: {', '.join(model.state_names)}"
            )
        if name in values:
            raise CliError(f"--initial {name}: given twice; give one STATE=VALUE per state")
        values[name] = _number(name, text, "--initial")
    return values


def initial_warning(model: KneeModel, values: Mapping[str, float], start: str) -> str | None:
    """What ``--initial`` leaves as it was: the other states keep ``start``'s values and are not derived from the
    ones given (a knee angle without its matching fibre length starts out of equilibrium, a transient follows);
    ``None`` when every state is given or none."""
    if not values or set(values) == set(model.state_names):
        return None
    kept = [s for s in model.state_names if s not in values]
    return (
        f"--initial sets {', '.join(values)} only; {', '.join(kept)} keep the values of {start} (not derived from "
        "the states given, so the start may be out of equilibrium)"
    )


def apply_initial(model: KneeModel, x0: np.ndarray, values: Mapping[str, float]) -> np.ndarray:
    """A copy of ``x0`` with the named states replaced."""
    x = np.array(x0, dtype=float)
    for name, value in values.items():
        x[model.index(name)] = value
    return x


def ignored_sets(items: Iterable[str] | None, model_names: Iterable[str]) -> list[str]:
    """The ``--set`` names that none of ``model_names`` uses (:func:`dynamics.base.parameter_roles`), each warned
    about on stderr in one line; a sweep of such a parameter would only draw a flat line."""
    from dynamics.base import parameter_roles

    names = [_split(item, "--set", "NAME")[0] for item in items or ()]
    models = [get_model(m) for m in model_names]
    known = set(KneeParameters.names())  # unknown names are refused elsewhere, with their own message
    ignored = [n for n in names if n in known and all(parameter_roles(m)[n] == "unused" for m in models)]
    for name in ignored:
        which = ", ".join(m.name for m in models)
        print(
            f"kneeocp: warning: --set {name} has no effect on the {which} model{'s' if len(models) > 1 else ''} "
            f"(kneeocp params --model M lists what each model uses)",
            file=sys.stderr,
        )
    return ignored
