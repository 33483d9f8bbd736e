"""The model interface and the one bridge from a model to numbers: :func:`ode_function`.

Each model implements :meth:`KneeModel.evaluate`, which returns the state derivative and the named outputs
for symbolic state ``x``, neural input ``n`` and parameters ``p``. :func:`ode_function` compiles it, once per
(model, smoothing), into a ``casadi.Function`` ``(x, n, p) -> xdot`` and :func:`outputs_function` into
``(x, n, p) -> (Ft, lm, ...)``. The optimiser and the simulator both call these; nothing else computes a
model's dynamics.
"""

from __future__ import annotations

import abc
import functools
import math
from typing import Any, ClassVar

import casadi as ca
import numpy as np

from .components import Expr, Smoothing
from .parameters import KneeParameters, SymbolicParameters

OUTPUT_UNITS: dict[str, str] = {
    "Ft": "N",
    "lm": "m",
    "lt": "m",
    "lm_dot": "m/s",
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
"""Units of the derived outputs. ``Mt = rp·Ft`` is the tendon's extensor moment; ``J·φ̈ = G − Mt + Mp + Md``."""

STATE_UNITS: dict[str, str] = {
    "phi": "rad",
    "phi_dot": "rad/s",
    "Ft": "N",
    "lm": "m",
    "lm_dot": "m/s",
    "a": "-",
}


class KneeModel(abc.ABC):
    """A knee-extensor model: named states in spec order, dynamics and outputs in CasADi symbols."""

    name: ClassVar[str]
    label: ClassVar[str]
    state_names: ClassVar[tuple[str, ...]]
    uses_rho: ClassVar[bool] = True
    nonnegative: ClassVar[tuple[str, ...]] = ()
    """States the model requires to stay >= 0 (the reduced model's ``Ft``); the OCP layer bounds them."""
    smooth_note: ClassVar[str] = ""

    @abc.abstractmethod
    def evaluate(self, x: Any, n: Expr, p: Any, s: Smoothing | None) -> tuple[list[Expr], dict[str, Expr]]:
        """State derivative (list in ``state_names`` order) and outputs (keys of ``OUTPUT_UNITS``)."""

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    def index(self, state: str) -> int:
        try:
            return self.state_names.index(state)
        except ValueError:
            raise KeyError(f"{self.name} has no state {state!r}; states: {', '.join(self.state_names)}") from None

    def state(self, p: KneeParameters, **values: float) -> np.ndarray:
        """A state vector from named values; unnamed states are 0."""
        x = np.zeros(self.n_states)
        for k, v in values.items():
            if k in self.state_names:
                x[self.index(k)] = v
        return x

    def rest_state(self, p: KneeParameters) -> np.ndarray:
        """Active runs' initial state: at rest hanging, ``φ = π/2``, ``Ft = 0``, ``lm = lms``, ``a = 0``."""
        return self.state(p, phi=math.pi / 2, lm=p.lms)

    def passive_state(self, p: KneeParameters, lm0: float | None = None) -> np.ndarray:
        """Passive runs' initial state: full extension ``φ = 0``, ``lm = l0 − lts`` (or ``lm0``), rest 0."""
        return self.state(p, lm=p.l0 - p.lts if lm0 is None else lm0)

    def check_parameters(self, p: KneeParameters) -> None:
        """Reject parameters this model cannot use (a clear error instead of a silent no-op)."""
        if not self.uses_rho and math.isfinite(p.rho):
            raise ValueError(
                f"KneeParameters.rho has no effect on the {self.name} model (rigid tendon); leave it at inf (off)"
            )

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other)

    def __hash__(self) -> int:
        return hash(type(self))


def _symbols(model: KneeModel) -> tuple[Any, Any, Any, SymbolicParameters]:
    x = ca.SX.sym("x", model.n_states)
    n = ca.SX.sym("n")
    pv, p = SymbolicParameters.symbol(ca.SX)
    return x, n, pv, p


@functools.cache
def ode_function(model: KneeModel, smoothing: Smoothing | None = None) -> ca.Function:
    """``casadi.Function`` ``(x, n, p) -> xdot`` of a model; ``p`` is ``KneeParameters.vector()``."""
    x, n, pv, p = _symbols(model)
    xdot, _ = model.evaluate(x, n, p, smoothing)
    tag = "exact" if smoothing is None else "smooth"
    return ca.Function(f"{model.name}_ode_{tag}", [x, n, pv], [ca.vertcat(*xdot)], ["x", "n", "p"], ["xdot"])


@functools.cache
def outputs_function(model: KneeModel, smoothing: Smoothing | None = None) -> ca.Function:
    """``casadi.Function`` ``(x, n, p) -> outputs`` with one named output per entry of ``OUTPUT_UNITS``."""
    x, n, pv, p = _symbols(model)
    _, out = model.evaluate(x, n, p, smoothing)
    names = list(OUTPUT_UNITS)
    missing = set(names) - set(out)
    if missing:
        raise RuntimeError(f"{model.name}.evaluate lacks outputs {sorted(missing)}")
    tag = "exact" if smoothing is None else "smooth"
    return ca.Function(f"{model.name}_outputs_{tag}", [x, n, pv], [out[k] for k in names], ["x", "n", "p"], names)


@functools.cache
def jacobian_function(model: KneeModel, smoothing: Smoothing | None = None) -> ca.Function:
    """``∂xdot/∂x`` of :func:`ode_function`, for the stiff integrators' Newton iterations."""
    f = ode_function(model, smoothing)
    x, n, pv, _ = _symbols(model)
    xdot = f(x, n, pv)
    return ca.Function(f"{f.name()}_jac", [x, n, pv], [ca.jacobian(xdot, x)], ["x", "n", "p"], ["jac"])
