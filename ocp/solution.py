"""The result of a successful solve: arrays by name, the solver's honest record, interpolation, and files.

A :class:`Solution` is only ever built from an optimal IPOPT return; a failed solve raises
:class:`SolveFailed` (with the last iterate attached for inspection) instead. Its ``stages`` list every IPOPT
solve behind it (continuation, guard re-solves) as typed records.

Files: ``save(path)`` writes one ``.npz`` archive holding the arrays and a JSON metadata record (format
:data:`FORMAT`: problem, parameters, options, mesh, solver record, library versions), atomically. ``load(path)``
checks the format, names and shapes and raises :class:`SolutionFileError` on a corrupt or foreign file; files of
the previous format (``kneeocp-solution/1``, one input ``n``) are read too.
"""

from __future__ import annotations

import io
import json
import platform
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import scipy

from dynamics import Inputs, PiecewiseConstant, Smoothing, get_model, ode_function, outputs_function

from .atomic import write_atomic
from .mesh import MeshLayout
from .options import CollocationOptions
from .problem import OcpProblem

FORMAT = "kneeocp-solution/2"
"""The solution-file format this code writes."""
FORMATS_READ = ("kneeocp-solution/1", FORMAT)
"""The formats :meth:`Solution.load` reads (``/1``: single input ``n``, flat options)."""


class SolveFailed(RuntimeError):
    """IPOPT did not return an optimal point. ``status``, ``iterations``, the seconds IPOPT ran
    (``wall_time_s``, 0 when unknown) and the last ``iterate`` are attached."""

    def __init__(
        self,
        message: str,
        status: str,
        iterations: int,
        iterate: dict[str, Any] | None = None,
        wall_time_s: float = 0.0,
    ):
        super().__init__(message)
        self.status = status
        self.iterations = iterations
        self.iterate = iterate
        self.wall_time_s = wall_time_s


class SolutionFileError(ValueError):
    """A solution file that is corrupt, truncated or not a solution file."""


@dataclass(frozen=True)
class Stage:
    """One IPOPT solve behind a solution: its ``role`` (``solve``; a continuation's ``coarse``, ``fine`` or
    ``direct`` stage; a ``guard`` re-solve), mesh size, status, iterations, seconds, objective (``None`` when it
    failed), what it was started from, and whether its optimum is the one returned (``kept``)."""

    role: str
    n_intervals: int
    status: str
    iterations: int
    solve_seconds: float
    objective: float | None
    started_from: str
    note: str = ""
    kept: bool = False

    def describe(self) -> dict[str, Any]:
        return dict(vars(self))


@dataclass(frozen=True, eq=False)
class Solution:
    """An optimal solution of an :class:`~ocp.problem.OcpProblem`.

    ``t_points``/``x_points`` hold every collocation point (``(n_states, N·m + 1)``), ``u`` the constant inputs of
    each interval (``(n_inputs, N)``, in the model's input order; by name: ``inputs``), ``mesh`` the layout solved.
    The solver record: ``status`` (IPOPT's ``return_status``), ``success``, ``iterations`` (all stages),
    ``objective`` (the problem's objective in physical units: ``T`` [s], a final value, an integral),
    ``wall_time_s`` (the IPOPT calls), ``build_time_s`` (transcription and solver set-up),
    ``max_constraint_violation`` (recomputed at the returned point, in the scaled NLP units, bounds included),
    ``min_phi`` (over 20 points per interval of the interpolant; NaN for a model without ``φ``), ``guess`` (what the
    first stage started from) and ``stages``. ``multipliers`` are IPOPT's ``lam_x``/``lam_g`` at the returned
    point, kept only to warm-start the hyperextension guard's re-solve; they are not written to files.
    """

    problem: OcpProblem
    options: CollocationOptions
    mesh: MeshLayout
    t_points: np.ndarray
    x_points: np.ndarray
    u: np.ndarray
    t_final: float
    status: str
    success: bool
    iterations: int
    objective: float
    wall_time_s: float
    build_time_s: float
    max_constraint_violation: float
    min_phi: float = float("nan")
    guess: str = ""
    stages: tuple[Stage, ...] = ()
    notes: tuple[str, ...] = ()
    """What went wrong but did not fail the solve (the guard could not keep the replay short of extension)."""
    ipopt_objective: float = float("nan")
    phi_backoff: float = 0.0
    guard_time_s: float = 0.0
    replay_report: Any = field(default=None, repr=False)
    multipliers: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)

    # --- arrays by name ---------------------------------------------------------------------------
    @property
    def model(self) -> Any:
        return self.problem.model

    @property
    def tau(self) -> np.ndarray:
        return self.options.scheme.tau

    @property
    def m(self) -> int:
        return self.options.scheme.m

    @property
    def n_intervals(self) -> int:
        return self.u.shape[1]

    @property
    def t(self) -> np.ndarray:
        """Mesh node times, ``(N + 1,)``."""
        return self.t_points[:: self.m]

    @property
    def states(self) -> dict[str, np.ndarray]:
        """States at the mesh nodes, by name."""
        return {s: self.x_points[i, :: self.m] for i, s in enumerate(self.model.state_names)}

    @property
    def inputs(self) -> dict[str, np.ndarray]:
        """Each input's value on each mesh interval, by name."""
        return {name: self.u[i] for i, name in enumerate(self.model.input_names)}

    def control_function(self) -> Inputs:
        """The inputs exactly as the transcription assumed: constant on each mesh interval."""
        return Inputs(self.model.input_names, {n: PiecewiseConstant(self.t, v) for n, v in self.inputs.items()})

    def _interval(self, tt: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, self.n_intervals - 1)

    def control(self, t: float | np.ndarray) -> np.ndarray:
        """The inputs at times ``t``: ``(n_inputs,)`` for a scalar time, else ``(n_inputs, len(t))``."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        values = self.u[:, self._interval(tt)]
        return values[:, 0] if np.ndim(t) == 0 else values

    def evaluate(self, t: float | np.ndarray) -> np.ndarray:
        """States at any times from the scheme's interpolant of each interval, ``(n_states, len(t))``."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        m = self.m
        nodes = self.t
        k = self._interval(tt)
        hk = nodes[k + 1] - nodes[k]
        s = np.clip((tt - nodes[k]) / hk, 0.0, 1.0)
        points = self.x_points[:, k[:, None] * m + np.arange(m + 1)]  # (n_states, len(t), m + 1)
        f = ode_function(self.model, self.problem.smoothing)
        pv = self.problem.params.vector()

        def slope(x: np.ndarray) -> np.ndarray:
            return np.asarray(f(x, self.u[:, k], pv))

        out = self.options.scheme.interpolate(points, s, hk, slope)
        return out[:, 0] if np.ndim(t) == 0 else out

    def dense_times(self, per_interval: int = 20) -> np.ndarray:
        """``per_interval`` equally spaced times in every mesh interval, nodes included."""
        nodes = self.t
        s = np.linspace(0.0, 1.0, per_interval + 1)[:-1]
        inner = nodes[:-1, None] + (nodes[1:] - nodes[:-1])[:, None] * s[None, :]
        return np.concatenate([inner.ravel(), [self.t_final]])

    def outputs_at(self, t: np.ndarray, smoothing: Smoothing | None | str = "problem") -> dict[str, np.ndarray]:
        """Model outputs along the interpolated trajectory (by default with the problem's smoothed model)."""
        s = self.problem.smoothing if smoothing == "problem" else smoothing
        x = self.evaluate(t)
        fo = outputs_function(self.model, s).map(t.size)
        vals = fo(x, self.control(t), np.repeat(np.array(self.problem.params.vector())[:, None], t.size, 1))
        vals = vals if isinstance(vals, tuple | list) else [vals]
        return {name: np.asarray(v).ravel() for name, v in zip(self.model.output_names, vals, strict=True)}

    def output(self, name: str, t: np.ndarray | None = None) -> np.ndarray:
        """A state, input or output at times ``t`` (default: the mesh nodes)."""
        tt = self.t if t is None else np.asarray(t, dtype=float)
        model = self.model
        if name in model.state_names:
            return self.evaluate(tt)[model.index(name)]
        if name in model.input_names:
            return self.control(tt)[model.input_index(name)]
        if name in model.output_names:
            return self.outputs_at(tt)[name]
        raise KeyError(f"the {model.name} model has no quantity {name!r}; it has: {', '.join(model.quantity_names)}")

    def peak(self, name: str = "Ft") -> tuple[float, float]:
        """``(largest value, time)`` of a state, input or output on the dense grid."""
        tt = self.dense_times()
        v = self.output(name, tt)
        i = int(np.argmax(v))
        return float(v[i]), float(tt[i])

    def record(self) -> dict[str, Any]:
        """The solver's record, JSON-ready."""
        return {
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "objective": self.objective,
            "ipopt_objective": self.ipopt_objective,
            "final_time": self.t_final,
            "solve_seconds": self.wall_time_s,
            "build_seconds": self.build_time_s,
            "max_constraint_violation": self.max_constraint_violation,
            "min_angle": self.min_phi,
            "guess": self.guess,
            "phi_backoff": self.phi_backoff,
            "guard_seconds": self.guard_time_s,
            "stages": [st.describe() for st in self.stages],
            "notes": list(self.notes),
        }

    # --- files ----------------------------------------------------------------------------------------
    def save(self, path: str) -> None:
        """Write the solution as ``.npz`` (arrays + JSON metadata), atomically."""
        meta = {
            "format": FORMAT,
            "problem": self.problem.describe(),
            "state_names": list(self.model.state_names),
            "input_names": list(self.model.input_names),
            "params": self.problem.params.as_dict(),
            "options": self.options.describe(),
            "mesh": self.mesh.describe(),
            "solver": self.record(),
            "versions": {
                "python": platform.python_version(),
                "casadi": ca.__version__,
                "numpy": np.__version__,
                "scipy": scipy.__version__,
            },
        }
        arrays = {
            "tau": self.tau,
            "t_points": self.t_points,
            "x_points": self.x_points,
            "u": self.u,
            "meta": np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8),
        }

        def write(handle: Any) -> None:
            buf = io.BytesIO()
            np.savez(buf, **arrays)
            handle.write(buf.getvalue())

        write_atomic(path, write)

    @staticmethod
    def load(path: str, model: Any = None) -> Solution:
        """Read a file written by :meth:`save`; raises :class:`SolutionFileError` when it is not one. ``model``: the
        model object for a model not in :data:`dynamics.MODELS` (its name must match the file's)."""
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except FileNotFoundError:
            raise
        except Exception as exc:  # zip/npz errors come in many types
            raise SolutionFileError(f"{path}: not a readable solution file ({exc})") from None
        if "meta" not in arrays:
            raise SolutionFileError(f"{path}: not a kneeocp solution file (no metadata)")
        try:
            meta = json.loads(arrays["meta"].tobytes().decode("utf-8"))
        except Exception as exc:
            raise SolutionFileError(f"{path}: corrupt metadata ({exc})") from None
        fmt = meta.get("format") if isinstance(meta, dict) else None
        if fmt not in FORMATS_READ:
            raise SolutionFileError(
                f"{path}: not a kneeocp solution file this version reads "
                f"(format {fmt!r}; it reads {', '.join(FORMATS_READ)})"
            )
        if fmt == "kneeocp-solution/1":
            meta, arrays = _upgrade_format_1(meta, arrays)
        required = {"tau", "t_points", "x_points", "u"}
        if not required <= set(arrays):
            raise SolutionFileError(f"{path}: not a kneeocp solution file (missing {sorted(required - set(arrays))})")
        try:
            return _from_meta(meta, arrays, model)
        except (KeyError, TypeError, ValueError) as exc:
            raise SolutionFileError(f"{path}: inconsistent solution file ({exc})") from None


def _upgrade_format_1(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> tuple[dict[str, Any], dict[str, Any]]:
    """A format-1 record (one input ``n``, flat options, objective by class name) in today's shapes."""
    from .mesh import GradedMesh, UniformMesh
    from .objectives import Lagrange, MaximizeFinalOutput, MinimizeFinalTime
    from .options import IpoptSettings
    from .schemes import scheme_from_name

    meta = dict(meta)
    pd = dict(meta["problem"])
    kind, args = pd.pop("objective_type"), pd.pop("objective_args")
    objectives = {
        "MinimizeFinalTime": lambda: MinimizeFinalTime(),
        "MaximizeFinalOutput": lambda: MaximizeFinalOutput(**args),
        "MaximizeIntegral": lambda: Lagrange(args["name"], power=1, maximize_value=True),
    }
    if kind not in objectives:
        raise SolutionFileError(f"format-1 file with an unknown objective {kind!r}")
    pd["objective_spec"] = objectives[kind]().to_json()
    meta["problem"] = pd
    od = meta["options"]
    grading = float(od.get("mesh_grading", 1.0))
    options = CollocationOptions(
        n_intervals=int(od["n_intervals"]),
        scheme=scheme_from_name(od["scheme"], od.get("degree")),
        mesh=UniformMesh() if grading == 1.0 else GradedMesh(grading),
        continuation=bool(od.get("continuation", True)),
        guard_hyperextension=bool(od.get("guard_hyperextension", True)),
        control_regularization=float(od.get("control_regularization", 1e-6)),
        expand=bool(od.get("expand", True)),
        ipopt=IpoptSettings(
            **{k: od[k] for k in IpoptSettings.__dataclass_fields__ if k in od and k != "extra"},
            extra=tuple(tuple(kv) for kv in od.get("ipopt_extra", [])),
        ),
    )
    fractions = od.get("mesh") or list(options.mesh.fractions(options.n_intervals))
    meta["options"] = options.describe()
    meta["mesh"] = {"fractions": fractions, "input_scaling": float(od.get("input_scaling", 0.0))}
    arrays = dict(arrays)
    if "n" in arrays:
        arrays["u"] = np.asarray(arrays.pop("n"), dtype=float).reshape(1, -1)
    return meta, arrays


def _from_meta(meta: dict[str, Any], arrays: dict[str, np.ndarray], model: Any = None) -> Solution:
    pd = meta["problem"]
    if model is None:
        model = get_model(pd["model"])
    elif model.name != pd["model"]:
        raise ValueError(f"the file holds a solution of the {pd['model']} model, not of {model.name}")
    for key, names in (("state_names", model.state_names), ("input_names", model.input_names)):
        if key in meta and tuple(meta[key]) != tuple(names):
            raise ValueError(f"the file's {key} {meta[key]} are not the {model.name} model's {list(names)}")
    params = model.parameters_type(**meta["params"])
    problem = OcpProblem.from_description(pd, model, params)
    options = CollocationOptions.from_description(meta["options"])
    mesh = MeshLayout(tuple(meta["mesh"]["fractions"]), float(meta["mesh"]["input_scaling"]))
    tau, t_points, x_points, u = (np.asarray(arrays[k], dtype=float) for k in ("tau", "t_points", "x_points", "u"))
    m, N, nu = options.scheme.m, options.n_intervals, model.n_inputs
    if tau.shape != options.scheme.tau.shape or not np.allclose(tau, options.scheme.tau, rtol=0, atol=1e-12):
        raise ValueError(f"the points tau do not match the {options.scheme} scheme")
    if mesh.n_intervals != N:
        raise ValueError(f"the mesh has {mesh.n_intervals} intervals, the options {N}")
    if u.shape != (nu, N) or t_points.shape != (N * m + 1,) or x_points.shape != (model.n_states, N * m + 1):
        raise ValueError(
            f"array shapes do not match {N} intervals of {m} points, {model.n_states} states and {nu} inputs: "
            f"u {u.shape}, t_points {t_points.shape}, x_points {x_points.shape}"
        )
    if not (np.all(np.isfinite(x_points)) and np.all(np.isfinite(u)) and np.all(np.isfinite(t_points))):
        raise ValueError("non-finite values in the arrays")
    for i, name in enumerate(model.input_names):
        lo, hi = model.input_bounds()[name]
        if u[i].min() < lo or u[i].max() > hi:
            raise ValueError(f"input {name} outside [{lo:g}, {hi:g}]")
    rec = meta["solver"]
    stages = tuple(Stage(**st) for st in rec.get("stages", []))
    return Solution(
        problem=problem,
        options=options,
        mesh=mesh,
        t_points=t_points,
        x_points=x_points,
        u=u,
        t_final=float(rec["final_time"]),
        status=str(rec["status"]),
        success=bool(rec["success"]),
        iterations=int(rec["iterations"]),
        objective=float(rec["objective"]),
        wall_time_s=float(rec["solve_seconds"]),
        build_time_s=float(rec["build_seconds"]),
        max_constraint_violation=float(rec["max_constraint_violation"]),
        min_phi=float(rec["min_angle"]),
        guess=str(rec.get("guess", "")),
        stages=stages,
        notes=tuple(str(n) for n in rec.get("notes", [])),
        ipopt_objective=float(rec.get("ipopt_objective", float("nan"))),
        phi_backoff=float(rec.get("phi_backoff", 0.0)),
        guard_time_s=float(rec.get("guard_seconds", 0.0)),
    )
