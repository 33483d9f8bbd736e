"""The four Hill-based knee-extensor models of the thesis, written once in CasADi symbols."""

from .base import UNITS, KneeModel, Model, jacobian_function, ode_function, outputs_function
from .complete import Complete
from .components import Smoothing
from .controls import (
    AnyInputs,
    Burst,
    Control,
    FunctionControl,
    Inputs,
    Passive,
    PiecewiseConstant,
    PiecewiseLinear,
    as_inputs,
)
from .minimal import Minimal
from .parameters import PASSIVE_EP, Hamstrings, KneeParameters
from .reduced import Reduced
from .simplified_complete import SimplifiedComplete
from .simulate import simulate
from .trajectory import SimulationFailed, Trajectory

MODELS: dict[str, Model] = {
    "complete": Complete(),
    "simplified_complete": SimplifiedComplete(),
    "reduced": Reduced(),
    "minimal": Minimal(),
}
"""Every model by name (CLI spelling uses hyphens: ``simplified-complete``)."""


ANTAGONIST_SUFFIX = "+hamstrings"
"""How a model with the antagonist is named (``complete+hamstrings``)."""


def get_model(name: str, antagonist: bool = False) -> Model:
    """The model called ``name`` (``simplified-complete`` and ``simplified_complete`` both work), with the
    hamstrings antagonist when ``antagonist`` is true or the name ends in ``+hamstrings``."""
    key = name.replace("-", "_")
    if key.endswith(ANTAGONIST_SUFFIX):
        key, antagonist = key[: -len(ANTAGONIST_SUFFIX)], True
    if key not in MODELS:
        known = ", ".join(k.replace("_", "-") for k in MODELS)
        raise KeyError(f"unknown model {name!r}; choose one of: {known}")
    model = MODELS[key]
    return type(model)(antagonist=True) if antagonist else model


__all__ = [
    "MODELS",
    "PASSIVE_EP",
    "UNITS",
    "AnyInputs",
    "Burst",
    "Complete",
    "Control",
    "FunctionControl",
    "Inputs",
    "KneeModel",
    "Hamstrings",
    "KneeParameters",
    "Model",
    "Minimal",
    "Passive",
    "PiecewiseConstant",
    "PiecewiseLinear",
    "Reduced",
    "SimplifiedComplete",
    "SimulationFailed",
    "Smoothing",
    "Trajectory",
    "as_inputs",
    "get_model",
    "jacobian_function",
    "ode_function",
    "outputs_function",
    "simulate",
]
