"""The result of a successful solve: arrays by name, the solver's honest record, interpolation, and files.

A :class:`Solution` is only ever built from an optimal IPOPT return; a failed solve raises
:class:`SolveFailed` (with the last iterate attached for inspection) instead.

Files: ``save(path)`` writes one ``.npz`` archive holding the arrays and a JSON metadata record (problem,
parameters, options, solver record, library versions), atomically. ``load(path)`` checks the format tag,
names and shapes and raises :class:`SolutionFileError` on a corrupt or foreign file.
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

from dynamics import (
    OUTPUT_UNITS,
    KneeParameters,
    PiecewiseConstant,
    Smoothing,
    get_model,
    ode_function,
    outputs_function,
)

from .atomic import write_atomic
from .collocation import lagrange_basis
from .options import CollocationOptions
from .problem import FreeTime, MaximizeFinalOutput, MaximizeIntegral, MinimizeFinalTime, OcpProblem

FORMAT = "kneeocp-solution/1"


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


@dataclass(frozen=True, eq=False)
class Solution:
    """An optimal solution of an :class:`~ocp.problem.OcpProblem`.

    ``t_points``/``x_points`` hold every collocation point (``(n_states, N·m + 1)``), ``t``/``states`` the mesh
    nodes, ``n`` the constant neural input of each interval. The solver record: ``status`` (IPOPT's
    ``return_status``), ``success``, ``iterations``, ``objective`` (the optimised quantity in physical units:
    ``T`` [s], a final value, or an integral), ``wall_time_s`` (the IPOPT call), ``build_time_s``
    (transcription and solver set-up), ``max_constraint_violation`` (recomputed at the returned point, in the
    scaled NLP units, bounds included), ``min_phi`` (over 20 points per interval of the interpolant).
    ``multipliers`` are IPOPT's bound and constraint multipliers at the returned point (``lam_x``, ``lam_g``, in the
    NLP's own variable and constraint order), kept only to warm-start the hyperextension guard's re-solve; they are
    not written to solution files.
    """

    problem: OcpProblem
    options: CollocationOptions
    tau: np.ndarray
    t_points: np.ndarray
    x_points: np.ndarray
    n: np.ndarray
    t_final: float
    status: str
    success: bool
    iterations: int
    objective: float
    wall_time_s: float
    build_time_s: float
    max_constraint_violation: float
    min_phi: float = field(default=float("nan"))
    guess: str = ""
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
    def m(self) -> int:
        return self.tau.size - 1

    @property
    def n_intervals(self) -> int:
        return self.n.size

    @property
    def t(self) -> np.ndarray:
        """Mesh node times, ``(N + 1,)``."""
        return self.t_points[:: self.m]

    @property
    def states(self) -> dict[str, np.ndarray]:
        """States at the mesh nodes, by name."""
        return {s: self.x_points[i, :: self.m] for i, s in enumerate(self.model.state_names)}

    def control_function(self) -> PiecewiseConstant:
        """``n(t)`` exactly as the transcription assumed: constant on each mesh interval."""
        return PiecewiseConstant(self.t, self.n)

    def control(self, t: float | np.ndarray) -> np.ndarray:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.clip(np.searchsorted(self.t, tt, side="right") - 1, 0, self.n_intervals - 1)
        return self.n[k] if np.ndim(t) else self.n[k][0]

    def evaluate(self, t: float | np.ndarray) -> np.ndarray:
        """States at any times from the collocation polynomial of each interval, ``(n_states, len(t))``."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        N, m = self.n_intervals, self.m
        nodes = self.t
        k = np.clip(np.searchsorted(nodes, tt, side="right") - 1, 0, N - 1)
        hk = nodes[k + 1] - nodes[k]
        s = np.clip((tt - nodes[k]) / hk, 0.0, 1.0)
        if self.options.scheme == "hermite-simpson":
            f = ode_function(self.model, self.problem.smoothing)
            pv = self.problem.params.vector()
            x0, x1 = self.x_points[:, k * m], self.x_points[:, k * m + 2]
            f0 = np.asarray(f(x0, self.n[k].reshape(1, -1), pv)) * hk
            f1 = np.asarray(f(x1, self.n[k].reshape(1, -1), pv)) * hk
            h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
            h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
            out = h00 * x0 + h10 * f0 + h01 * x1 + h11 * f1
        else:
            weights = np.stack([b(s) for b in lagrange_basis(self.tau)], axis=1)  # (len(t), m + 1)
            points = self.x_points[:, k[:, None] * m + np.arange(m + 1)]  # (n_states, len(t), m + 1)
            out = np.einsum("nij,ij->ni", points, weights)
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
        vals = fo(
            x, self.control(t).reshape(1, -1), np.repeat(np.array(self.problem.params.vector())[:, None], t.size, 1)
        )
        return {name: np.asarray(v).ravel() for name, v in zip(OUTPUT_UNITS, vals, strict=True)}

    def output(self, name: str, t: np.ndarray | None = None) -> np.ndarray:
        """A state or output at times ``t`` (default: the mesh nodes)."""
        tt = self.t if t is None else np.asarray(t, dtype=float)
        if name in self.model.state_names:
            return self.evaluate(tt)[self.model.index(name)]
        if name == "n":
            return self.control(tt)
        return self.outputs_at(tt)[name]

    def peak(self, name: str = "Ft") -> tuple[float, float]:
        """``(largest value, time)`` of a state or output on the dense grid."""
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
        }

    # --- files ----------------------------------------------------------------------------------------
    def save(self, path: str) -> None:
        """Write the solution as ``.npz`` (arrays + JSON metadata), atomically."""
        meta = {
            "format": FORMAT,
            "problem": self.problem.describe(),
            "params": self.problem.params.as_dict(),
            "options": self.options.describe(),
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
            "n": self.n,
            "meta": np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8),
        }

        def write(handle: Any) -> None:
            buf = io.BytesIO()
            np.savez(buf, **arrays)
            handle.write(buf.getvalue())

        write_atomic(path, write)

    @staticmethod
    def load(path: str) -> Solution:
        """Read a file written by :meth:`save`; raises :class:`SolutionFileError` when it is not one."""
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
        except FileNotFoundError:
            raise
        except Exception as exc:  # zip/npz errors come in many types
            raise SolutionFileError(f"{path}: not a readable solution file ({exc})") from None
        required = {"tau", "t_points", "x_points", "n", "meta"}
        if not required <= set(arrays):
            raise SolutionFileError(f"{path}: not a kneeocp solution file (missing {sorted(required - set(arrays))})")
        try:
            meta = json.loads(arrays["meta"].tobytes().decode("utf-8"))
        except Exception as exc:
            raise SolutionFileError(f"{path}: corrupt metadata ({exc})") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise SolutionFileError(f"{path}: not a kneeocp solution file (format {meta.get('format')!r})")
        try:
            return _from_meta(meta, arrays)
        except (KeyError, TypeError, ValueError) as exc:
            raise SolutionFileError(f"{path}: inconsistent solution file ({exc})") from None


def _from_meta(meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> Solution:
    pd = meta["problem"]
    model = get_model(pd["model"])
    params = KneeParameters(**meta["params"])
    ft = pd["final_time"]
    final_time: float | FreeTime = FreeTime(ft["lower"], ft["upper"], ft["guess"]) if ft["free"] else float(ft["value"])
    kind, args = pd["objective_type"], pd["objective_args"]
    objective = {
        "MinimizeFinalTime": MinimizeFinalTime,
        "MaximizeFinalOutput": MaximizeFinalOutput,
        "MaximizeIntegral": MaximizeIntegral,
    }[kind](**args)
    problem = OcpProblem(
        name=pd["name"],
        model=model,
        params=params,
        objective=objective,
        final_time=final_time,
        x0=tuple(pd["x0"]),
        terminal={k: float(v) for k, v in pd["terminal"].items()},
        bounds={k: (v[0], v[1]) for k, v in pd["bounds"].items()},
        smoothing=Smoothing(**pd["smoothing"]),
        description=pd.get("description", ""),
    )
    od = dict(meta["options"])
    od["ipopt_extra"] = tuple(tuple(kv) for kv in od.get("ipopt_extra", []))
    if od.get("mesh") is not None:
        od["mesh"] = tuple(od["mesh"])
    if od.get("shared_inputs") is not None:
        od["shared_inputs"] = tuple(od["shared_inputs"])
    options = CollocationOptions(**od)
    tau, t_points, x_points, n = (np.asarray(arrays[k], dtype=float) for k in ("tau", "t_points", "x_points", "n"))
    m, N = tau.size - 1, options.n_intervals
    if n.shape != (N,) or t_points.shape != (N * m + 1,) or x_points.shape != (model.n_states, N * m + 1):
        raise ValueError(
            f"array shapes do not match {N} intervals of {m} points and {model.n_states} states: "
            f"n {n.shape}, t_points {t_points.shape}, x_points {x_points.shape}"
        )
    if not (np.all(np.isfinite(x_points)) and np.all(np.isfinite(n)) and np.all(np.isfinite(t_points))):
        raise ValueError("non-finite values in the arrays")
    if n.min() < 0 or n.max() > 1:
        raise ValueError("neural input outside [0, 1]")
    rec = meta["solver"]
    return Solution(
        problem=problem,
        options=options,
        tau=tau,
        t_points=t_points,
        x_points=x_points,
        n=n,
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
        ipopt_objective=float(rec.get("ipopt_objective", float("nan"))),
        phi_backoff=float(rec.get("phi_backoff", 0.0)),
        guard_time_s=float(rec.get("guard_seconds", 0.0)),
    )
