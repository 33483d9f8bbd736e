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
from .components import Expr, Smoothing, recording_breakpoints
from .parameters import Hamstrings, KneeParameters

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
    activation_threshold: ClassVar[bool] = False
    """Whether the fibre velocity switches branch where the activation crosses a threshold (the reduced model's
    ``a = c``, spec 5.22): below it the active branch has no effect, so an optimiser cannot see what switching a
    muscle on would do (a problem that must do so widens ``Smoothing.activation``: problems/smoothing.py)."""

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


MUSCLE_QUANTITIES = ("Ft", "lm", "lm_dot", "a", "n", "lt", "Fact", "Fp", "Fd", "Fl", "Fv", "Kt", "Mt")
"""The quantities one muscle–tendon unit has; the hamstrings' are these names with the suffix ``_h``."""

UNITS = {**UNITS, **{f"{name}_h": UNITS[name] for name in MUSCLE_QUANTITIES}}


class KneeModel(Model):
    """A knee model: the lower leg's angle ``φ`` (0 = full extension) driven by the quadriceps (neural input
    ``n ∈ [0, 1]``) and, with ``antagonist=True``, by the hamstrings too (input ``n_h``, spec antagonist.md).

    A subclass writes one muscle–tendon unit (:meth:`muscle`: its states ``muscle_states``, their derivatives,
    its tendon force and its outputs) in terms of the parameters it is given; the quadriceps are that unit with
    :class:`~dynamics.parameters.KneeParameters`, the hamstrings the same unit with its
    :class:`~dynamics.parameters.Hamstrings` view (path ``l0_h − r_h·φ``), and the joint
    ``J·φ̈ = G − rp·Ft + r_h·Ft_h + Mp + Md`` (4.19 with the flexor's moment) joins them. Without the antagonist
    the model is exactly the thesis' (the same expression graph, operation for operation).
    """

    base_name: ClassVar[str]
    base_title: ClassVar[str]
    muscle_states: ClassVar[tuple[str, ...]]
    muscle_outputs: ClassVar[tuple[str, ...]]
    """The unit's outputs (joint outputs are added): what :meth:`muscle` returns, in declaration order."""
    parameters_type = KneeParameters
    limit_state = "phi"
    uses_rho: ClassVar[bool] = True

    def __init__(self, antagonist: bool = False) -> None:
        self.antagonist = bool(antagonist)

    @abc.abstractmethod
    def muscle(self, xm: list[Any], phi: Expr, phi_dot: Expr, n: Expr, p: Any, s: Smoothing | None) -> tuple:
        """``(derivatives of muscle_states, tendon force, outputs)`` of one muscle–tendon unit with parameters ``p``."""

    # --- names, derived from the unit and the antagonist flag -------------------------------------------
    @property
    def name(self) -> str:  # type: ignore[override]
        return f"{self.base_name}+hamstrings" if self.antagonist else self.base_name

    @property
    def title(self) -> str:
        """The model in words: ``simplified complete``, ``complete with hamstrings``."""
        return f"{self.base_title} with hamstrings" if self.antagonist else self.base_title

    @property
    def label(self) -> str:  # type: ignore[override]
        """``complete (6 states)``, ``complete with hamstrings (10 states)``."""
        return f"{self.title} ({self.n_states} states)"

    @property
    def state_names(self) -> tuple[str, ...]:  # type: ignore[override]
        hamstrings = tuple(f"{k}_h" for k in self.muscle_states) if self.antagonist else ()
        return ("phi", "phi_dot", *self.muscle_states, *hamstrings)

    @property
    def input_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return ("n", "n_h") if self.antagonist else ("n",)

    @property
    def output_names(self) -> tuple[str, ...]:  # type: ignore[override]
        joint = ("Mt", "Mp", "Md", "G", "phi_ddot")
        names = tuple(k for k in OUTPUT_ORDER if k in self.muscle_outputs or k in joint)
        if self.antagonist:
            names += tuple(f"{k}_h" for k in OUTPUT_ORDER if k in self.muscle_outputs) + ("Mt_h",)
        return names

    # --- the equations ----------------------------------------------------------------------------------
    def evaluate(self, x: Any, u: Any, p: Any, s: Smoothing | None) -> tuple[list[Expr], dict[str, Expr]]:
        phi, phi_dot = x[0], x[1]
        k = len(self.muscle_states)
        xq, Ft, out = self.muscle([x[2 + i] for i in range(k)], phi, phi_dot, u[0], p, s)
        xh: list[Expr] = []
        flexor = None
        if self.antagonist:
            xh, Ft_h, out_h = self.muscle([x[2 + k + i] for i in range(k)], phi, phi_dot, u[1], Hamstrings(p), s)
            flexor = p.r_h * Ft_h
            out.update({f"{name}_h": v for name, v in out_h.items()})
            out["Mt_h"] = flexor
        out.update(
            G=C.gravity_moment(phi, p),
            Mp=C.passive_joint_moment(phi, p),
            Md=C.joint_damping_moment(phi_dot, p),
            Mt=p.rp * Ft,
            phi_ddot=C.joint_acceleration(phi, phi_dot, Ft, p, flexor),
        )
        return [phi_dot, out["phi_ddot"], *xq, *xh], out

    # --- states and bounds ------------------------------------------------------------------------------
    def rest_state(self, p: KneeParameters) -> np.ndarray:
        """Active runs' initial state: at rest hanging, ``φ = π/2``, ``Ft = 0``, ``lm = lms``, ``a = 0`` (and the
        hamstrings likewise: ``Ft_h = 0``, ``lm_h = lms_h``)."""
        return self._named_state(phi=math.pi / 2, lm=p.lms, lm_h=p.lms_h)

    def passive_state(self, p: KneeParameters, lm0: float | None = None) -> np.ndarray:
        """Passive runs' initial state: full extension ``φ = 0``, ``lm = l0 − lts`` (or ``lm0``), rest 0; the
        hamstrings, stretched there, in their static balance ``Ft_h = Fp_h(lm_h)``, ``lm_h + lt_h(Ft_h) = l0_h``."""
        values = {"lm": p.l0 - p.lts if lm0 is None else lm0}
        if self.antagonist:
            values["lm_h"], values["Ft_h"] = _static_fibre(Hamstrings(p))
        return self._named_state(**values)

    def _named_state(self, **values: float) -> np.ndarray:
        return self.state(**{k: v for k, v in values.items() if k in self.state_names})

    def state_bounds(self, p: KneeParameters) -> dict[str, tuple[float, float]]:
        """``φ ≥ 0`` (no hyperextension), ``0 ≤ a ≤ 1`` and, where ``lm`` is a state, the fibre-length range (and
        the hamstrings' ``a_h`` and ``lm_h`` likewise)."""
        bounds = {"phi": (0.0, math.inf), "a": (0.0, 1.0), "lm": C.fibre_length_range(p)}
        bounds.update({"a_h": (0.0, 1.0), "lm_h": C.fibre_length_range(Hamstrings(p))})
        return {k: v for k, v in bounds.items() if k in self.state_names}

    def check_parameters(self, p: KneeParameters) -> None:
        super().check_parameters(p)
        if not self.uses_rho and math.isfinite(p.rho):
            raise ValueError(
                f"KneeParameters.rho has no effect on the {self.name} model (rigid tendon); leave it at inf (off)"
            )

    def __repr__(self) -> str:
        return f"{type(self).__name__}(antagonist=True)" if self.antagonist else f"{type(self).__name__}()"

    def __eq__(self, other: object) -> bool:
        return type(self) is type(other) and self.antagonist == other.antagonist  # type: ignore[attr-defined]

    def __hash__(self) -> int:
        return hash((type(self), self.antagonist))


OUTPUT_ORDER = ("Ft", "lm", "lt", "lm_dot", "Fact", "Fp", "Fd", "Fl", "Fv", "Kt", "Mt", "Mp", "Md", "G", "phi_ddot")
"""The order of the knee models' outputs (each model declares the ones it has)."""


def _static_fibre(p: Any) -> tuple[float, float]:
    """Fibre length and tendon force of a unit at rest at its path length ``l0``: ``Fp(lm) = Ft``,
    ``lm + lt(Ft) = l0``, solved on the fibre length (spec antagonist.md, passive initial state)."""
    from scipy.optimize import brentq

    def gap(lm: float) -> float:
        return float(lm + C.tendon_length(C.parallel_force(lm, p), p) - p.l0)

    return (lm := brentq(gap, 0.5 * p.lms, p.l0 - p.lts + 1e-9, xtol=1e-15)), float(C.parallel_force(lm, p))


def _symbols(model: Model) -> tuple[Any, Any, Any, Any]:
    x = ca.SX.sym("x", model.n_states)
    u = ca.SX.sym("u", model.n_inputs)
    pv, p = model.parameters_type.symbolic(ca.SX)
    return x, u, pv, p


def _tag(smoothing: Smoothing | None) -> str:
    return "exact" if smoothing is None else "smooth"


def _fname(model: Model) -> str:
    """The model's name as a CasADi function name (letters, digits, single underscores)."""
    return model.name.replace("+", "_")


@functools.cache
def ode_function(model: Model, smoothing: Smoothing | None = None) -> ca.Function:
    """``casadi.Function`` ``(x, u, p) -> xdot`` of a model; ``p`` is the parameters' ``vector()``."""
    x, u, pv, p = _symbols(model)
    xdot, _ = model.evaluate(x, u, p, smoothing)
    return ca.Function(
        f"{_fname(model)}_ode_{_tag(smoothing)}", [x, u, pv], [ca.vertcat(*xdot)], ["x", "u", "p"], ["xdot"]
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
        f"{_fname(model)}_outputs_{_tag(smoothing)}", [x, u, pv], [out[k] for k in names], ["x", "u", "p"], names
    )


@functools.cache
def breakpoints_function(model: Model, smoothing: Smoothing | None = None) -> ca.Function:
    """``casadi.Function`` ``(x, u, p) -> (b, w)``: the argument ``b`` of every primitive of the model (with
    ``smoothing``) that depends on the states or inputs, and its smoothing width ``w`` (0 where exact;
    ``dynamics.components.recording_breakpoints``). Where an entry of ``b`` changes sign the exact model has a kink,
    smoothed over ``|b| < w``: a collocation polynomial cannot follow it inside an interval if the interval spans
    much more than ``w`` of ``b`` (``ocp.refine.kink_cuts`` cuts there)."""
    x, u, pv, p = _symbols(model)
    with recording_breakpoints() as found:
        model.evaluate(x, u, p, smoothing)
    z = ca.vertcat(x, u)
    kept = [(b, w) for b, w in found if isinstance(b, ca.SX) and ca.depends_on(b, z)]
    return ca.Function(
        f"{_fname(model)}_breakpoints_{_tag(smoothing)}",
        [x, u, pv],
        [ca.vertcat(*[b for b, _ in kept]), ca.DM([w for _, w in kept])],
        ["x", "u", "p"],
        ["b", "w"],
    )


@functools.cache
def jacobian_function(model: Model, smoothing: Smoothing | None = None) -> ca.Function:
    """``∂xdot/∂x`` of :func:`ode_function`, for the stiff integrators' Newton iterations."""
    f = ode_function(model, smoothing)
    x, u, pv, _ = _symbols(model)
    xdot = f(x, u, pv)
    return ca.Function(f"{f.name()}_jac", [x, u, pv], [ca.jacobian(xdot, x)], ["x", "u", "p"], ["jac"])


@functools.cache
def parameter_roles(model: Model) -> dict[str, str]:
    """What each parameter does in ``model``: ``"dynamics"`` (the state derivative depends on it), ``"outputs"``
    (only reported outputs do), ``"initial state"`` (only the default initial state does) or ``"unused"`` — read from
    the model's own CasADi expressions (their sparsity in the parameter vector), not from a hand-kept list."""
    x, u, pv, p = _symbols(model)
    xdot, out = model.evaluate(x, u, p, None)
    names = list(model.parameters_type().as_dict())

    def depends(expr: Any) -> set[int]:
        return set(ca.jacobian(expr, pv).sparsity().get_col())

    in_dynamics = depends(ca.vertcat(*xdot))
    in_outputs = depends(ca.vertcat(*out.values()))
    base = model.parameters_type()
    x0 = model.rest_state(base)
    roles = {}
    for i, name in enumerate(names):
        if i in in_dynamics:
            roles[name] = "dynamics"
        elif i in in_outputs:
            roles[name] = "outputs"
        else:
            value = getattr(base, name)
            changed = base.replace(**{name: value * 1.01 + 0.01}) if math.isfinite(value) else base
            roles[name] = "initial state" if not np.array_equal(model.rest_state(changed), x0) else "unused"
    return roles
