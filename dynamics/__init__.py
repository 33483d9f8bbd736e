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
from .parameters import PASSIVE_EP, KneeParameters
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


def get_model(name: str) -> Model:
    """The model called ``name`` (``simplified-complete`` and ``simplified_complete`` both work)."""
    key = name.replace("-", "_")
    if key not in MODELS:
        known = ", ".join(k.replace("_", "-") for k in MODELS)
        raise KeyError(f"unknown model {name!r}; choose one of: {known}")
    return MODELS[key]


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
