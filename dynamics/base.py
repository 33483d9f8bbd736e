"""The model contract and the one bridge from a model to numbers: :func:`ode_function`.

A :class:`Model` declares its states, inputs and outputs by name (with units and scales), its bounds and its
parameter type, and implements :meth:`Model.evaluate`: the state derivative and the named outputs for symbolic
state ``x``, input vector ``u`` (ordered as ``input_names``) and parameters ``p``. :func:`ode_function` compiles it,
once per (model, smoothing), into a ``casadi.Function`` ``(x, u, p) -> xdot`` and :func:`outputs_function` into
``(x, u, p) -> outputs``. The optimiser and the simulator both call these; nothing else computes a model's dynamics.
"""

from __future__ import annotations

import abc
import functools
import math
from collections.abc import Mapping
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from . import components as C
from .components import Expr, Smoothing
from .parameters import KneeParameters

UNITS: Mapping[str, str] = {
    "phi": "rad",
    "phi_dot": "rad/s",
    "Ft": "N",
    "lm": "m",
    "lm_dot": "m/s",
    "a": "-",
    "n": "-",
    "lt": "m",
    "Fact": "N",
    "Fp": "N",
    "Fd": "N",
    "Fl": "-",
    "Fv": "-",
    "Kt": "N/m",
    "Mt": "N*m",
    "Mp": "N*m",
    "Md": "N*m",
    "G": "N*m",
    "phi_ddot": "rad/s^2",
}
"""Units of the knee models' quantities. ``Mt = rp·Ft`` is the tendon's extensor moment; ``J·φ̈ = G − Mt + Mp + Md``.
A model with other quantities declares their units in its own ``extra_units``."""

UNIT_SCALE: Mapping[str, float] = {
    "rad": 1.0,
    "rad/s": 10.0,
    "N": 1000.0,
    "m": 0.1,
    "m/s": 0.5,
    "N*m": 10.0,
    "N/m": 1e5,
    "-": 1.0,
    "rad/s^2": 100.0,
}
"""Typical magnitude of a quantity by its unit: the default scale of states (tolerances, NLP variables) and of
outputs (path constraints, objectives). A model overrides it per name in ``extra_scales``."""


class Model(abc.ABC):
    """What the optimiser and the simulator need of any model: names, units, scales, bounds, dynamics.

    ``parameters_type`` is a frozen dataclass with ``vector()`` (values in a fixed order), ``as_dict()`` (which its
    constructor takes back) and ``symbolic(kind)`` (a CasADi symbol vector and the same names bound to its entries);
    a default-constructed one is the model's default parameters.

    ``state_bounds`` hold at every point of a trajectory (the model's range of validity); ``node_bounds`` only at
    the mesh nodes of a transcription (sign conditions a collocation polynomial may cross between nodes by its
    transcription error, where the model stays defined). ``limit_state`` names a state whose lower bound the
    replay must respect (the knee's ``φ ≥ 0``: no hyperextension), or ``None``.
    """

    name: ClassVar[str]
    label: ClassVar[str]
    state_names: ClassVar[tuple[str, ...]]
    input_names: ClassVar[tuple[str, ...]]
    output_names: ClassVar[tuple[str, ...]]
    parameters_type: ClassVar[type]
    extra_units: ClassVar[Mapping[str, str]] = {}
    extra_scales: ClassVar[Mapping[str, float]] = {}
    limit_state: ClassVar[str | None] = None
    smooth_note: ClassVar[str] = ""

    @abc.abstractmethod
    def evaluate(self, x: Any, u: Any, p: Any, s: Smoothing | None) -> tuple[list[Expr], dict[str, Expr]]:
        """State derivative (in ``state_names`` order) and outputs (exactly ``output_names``)."""

    @abc.abstractmethod
    def rest_state(self, p: Any) -> np.ndarray:
        """The default initial state of a problem or simulation."""

    def state_bounds(self, p: Any) -> dict[str, tuple[float, float]]:
        """Bounds that hold along the whole trajectory, by state name."""
        return {}

    def node_bounds(self, p: Any) -> dict[str, tuple[float, float]]:
        """Bounds that hold at mesh nodes only (see the class docstring), by state name."""
        return {}

    def input_bounds(self) -> dict[str, tuple[float, float]]:
        """Bounds of every input, by name (neural inputs: ``[0, 1]``)."""
        return {name: (0.0, 1.0) for name in self.input_names}

    def check_parameters(self, p: Any) -> None:
        """Reject parameters of the wrong type or that this model cannot use (a clear error, not a no-op)."""
        if not isinstance(p, self.parameters_type):
            raise TypeError(f"the {self.name} model takes {self.parameters_type.__name__}, got {type(p).__name__}")

    # --- derived from the declarations ----------------------------------------------------------------
    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    def unit(self, name: str) -> str:
        """Unit of a state, input or output."""
        if name in self.extra_units:
            return self.extra_units[name]
        if name in UNITS and name in self.quantity_names:
            return UNITS[name]
        raise KeyError(f"{self.name} has no quantity {name!r}; it has: {', '.join(self.quantity_names)}")

    def scale(self, name: str) -> float:
        """Typical magnitude of a state, input or output (:data:`UNIT_SCALE` by unit unless the model says)."""
        if name in self.extra_scales:
            return float(self.extra_scales[name])
        return UNIT_SCALE.get(self.unit(name), 1.0)

    @property
    def quantity_names(self) -> tuple[str, ...]:
        return (*self.state_names, *self.input_names, *self.output_names)

    @property
    def state_scale(self) -> np.ndarray:
        return np.array([self.scale(s) for s in self.state_names])

    def index(self, state: str) -> int:
        try:
            return self.state_names.index(state)
        except ValueError:
            raise KeyError(f"{self.name} has no state {state!r}; states: {', '.join(self.state_names)}") from None

    def input_index(self, name: str) -> int:
        try:
            return self.input_names.index(name)
        except ValueError:
            raise KeyError(f"{self.name} has no input {name!r}; inputs: {', '.join(self.input_names)}") from None

    def state(self, **values: float) -> np.ndarray:
        """A state vector from named values; unnamed states are 0, unknown names raise ``KeyError``."""
        x = np.zeros(self.n_states)
        for k, v in values.items():
            x[self.index(k)] = v
        return x

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other)

    def __hash__(self) -> int:
        return hash(type(self))


class KneeModel(Model):
    """A knee-extensor model: the lower leg's angle ``φ`` (0 = full extension) and neural input ``n ∈ [0, 1]``."""

    input_names = ("n",)
    parameters_type = KneeParameters
    limit_state = "phi"
    uses_rho: ClassVar[bool] = True

    def rest_state(self, p: KneeParameters) -> np.ndarray:
        """Active runs' initial state: at rest hanging, ``φ = π/2``, ``Ft = 0``, ``lm = lms``, ``a = 0``."""
        return self._named_state(phi=math.pi / 2, lm=p.lms)

    def passive_state(self, p: KneeParameters, lm0: float | None = None) -> np.ndarray:
        """Passive runs' initial state: full extension ``φ = 0``, ``lm = l0 − lts`` (or ``lm0``), rest 0."""
        return self._named_state(lm=p.l0 - p.lts if lm0 is None else lm0)

    def _named_state(self, **values: float) -> np.ndarray:
        return self.state(**{k: v for k, v in values.items() if k in self.state_names})

    def state_bounds(self, p: KneeParameters) -> dict[str, tuple[float, float]]:
        """``φ ≥ 0`` (no hyperextension), ``0 ≤ a ≤ 1`` and, where ``lm`` is a state, the fibre-length range."""
        bounds = {"phi": (0.0, math.inf), "a": (0.0, 1.0), "lm": C.fibre_length_range(p)}
        return {k: v for k, v in bounds.items() if k in self.state_names}

    def check_parameters(self, p: KneeParameters) -> None:
        super().check_parameters(p)
        if not self.uses_rho and math.isfinite(p.rho):
            raise ValueError(
                f"KneeParameters.rho has no effect on the {self.name} model (rigid tendon); leave it at inf (off)"
            )


def _symbols(model: Model) -> tuple[Any, Any, Any, Any]:
    x = ca.SX.sym("x", model.n_states)
    u = ca.SX.sym("u", model.n_inputs)
    pv, p = model.parameters_type.symbolic(ca.SX)
    return x, u, pv, p


def _tag(smoothing: Smoothing | None) -> str:
    return "exact" if smoothing is None else "smooth"


@functools.cache
def ode_function(model: Model, smoothing: Smoothing | None = None) -> ca.Function:
    """``casadi.Function`` ``(x, u, p) -> xdot`` of a model; ``p`` is the parameters' ``vector()``."""
    x, u, pv, p = _symbols(model)
    xdot, _ = model.evaluate(x, u, p, smoothing)
    return ca.Function(
        f"{model.name}_ode_{_tag(smoothing)}", [x, u, pv], [ca.vertcat(*xdot)], ["x", "u", "p"], ["xdot"]
    )


@functools.cache
def outputs_function(model: Model, smoothing: Smoothing | None = None) -> ca.Function:
    """``casadi.Function`` ``(x, u, p) -> outputs`` with one named output per entry of ``model.output_names``."""
    x, u, pv, p = _symbols(model)
    _, out = model.evaluate(x, u, p, smoothing)
    names = list(model.output_names)
    if set(out) != set(names):
        raise RuntimeError(
            f"{model.name}.evaluate returns outputs {sorted(out)}, but the model declares {sorted(names)}"
        )
    return ca.Function(
        f"{model.name}_outputs_{_tag(smoothing)}", [x, u, pv], [out[k] for k in names], ["x", "u", "p"], names
    )


@functools.cache
def jacobian_function(model: Model, smoothing: Smoothing | None = None) -> ca.Function:
    """``∂xdot/∂x`` of :func:`ode_function`, for the stiff integrators' Newton iterations."""
    f = ode_function(model, smoothing)
    x, u, pv, _ = _symbols(model)
    xdot = f(x, u, pv)
    return ca.Function(f"{f.name()}_jac", [x, u, pv], [ca.jacobian(xdot, x)], ["x", "u", "p"], ["jac"])
