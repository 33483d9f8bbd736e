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
import math
import platform
import zipfile
import zlib
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np
import scipy

from dynamics import Inputs, PiecewiseConstant, Smoothing, get_model, ode_function, outputs_function

from .atomic import write_atomic
from .collocation import point_times
from .mesh import MeshLayout
from .options import MAX_INTERVALS, CollocationOptions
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

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        """Pickled with every field (a multi-start's worker process sends its failures back)."""
        return self.__class__, (str(self), self.status, self.iterations, self.iterate, self.wall_time_s)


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

    @classmethod
    def failed(cls, role: str, n_intervals: int, failure: SolveFailed, started_from: str = "", note: str = "") -> Stage:
        """The stage of a solve that raised ``failure``: its status, iterations and seconds, no objective, not kept."""
        return cls(role, n_intervals, failure.status, failure.iterations, failure.wall_time_s, None, started_from, note)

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
        """Read a file written by :meth:`save`; raises :class:`SolutionFileError` naming ``path`` when it is not one.
        ``model``: the model object for a model not in :data:`dynamics.MODELS` (its name must match the file's).

        Only the archive's known members are read, each after its declared shape and size were checked against
        what the metadata implies (a small file cannot make it decompress gigabytes), never with pickles."""
        try:
            archive = zipfile.ZipFile(path)
        except FileNotFoundError:
            raise
        except IsADirectoryError:
            raise SolutionFileError(f"{path}: is a directory, not a kneeocp solution file") from None
        except (zipfile.BadZipFile, ValueError, EOFError, OSError):
            raise SolutionFileError(
                f"{path}: not a kneeocp solution file (not a readable solution file: no .npz archive, or a cut one)"
            ) from None
        with archive:
            try:
                meta, arrays = _read_archive(archive, model)
            except SolutionFileError as exc:
                raise SolutionFileError(f"{path}: {exc}") from None
            except (zipfile.BadZipFile, EOFError, OSError, ValueError, zlib.error) as exc:
                raise SolutionFileError(f"{path}: not a readable kneeocp solution file ({exc})") from None
        try:
            if meta["format"] == "kneeocp-solution/1":
                meta, arrays = _upgrade_format_1(meta, arrays)
            return _from_meta(meta, arrays, model)
        except SolutionFileError as exc:
            raise SolutionFileError(f"{path}: {exc}") from None
        except KeyError as exc:
            raise SolutionFileError(f"{path}: inconsistent solution file (missing entry {exc})") from None
        except (TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise SolutionFileError(f"{path}: inconsistent solution file ({exc})") from None


MEMBERS = ("meta", "tau", "t_points", "x_points", "u", "n")
"""The archive members a solution file may hold (``n``: format 1's single input); any other is refused."""

MAX_META_BYTES = 1 << 20
"""Largest metadata record read [bytes] (a solution's is a few kB, its mesh fractions included)."""


def after(earlier: Solution, later: Solution, *notes: str) -> Solution:
    """``later`` with the record of every solve behind it: ``earlier``'s stages (no longer kept) before its own, the
    iterations and seconds (IPOPT, build, guard) of both, and both solutions' notes followed by ``notes``."""
    return replace(
        later,
        iterations=earlier.iterations + later.iterations,
        wall_time_s=earlier.wall_time_s + later.wall_time_s,
        build_time_s=earlier.build_time_s + later.build_time_s,
        guard_time_s=earlier.guard_time_s + later.guard_time_s,
        stages=tuple(replace(st, kept=False) for st in earlier.stages) + later.stages,
        notes=(*earlier.notes, *later.notes, *notes),
    )


def after_failure(
    solution: Solution, failure: SolveFailed, role: str, n_intervals: int, what: str, *notes: str
) -> Solution:
    """``solution`` with a solve that failed after it in its record: a stage (not kept) with the failure's status,
    iterations and seconds, which the totals include (the work was spent, though nothing came of it), and
    ``notes``."""
    stage = Stage.failed(role, n_intervals, failure, note=what)
    return replace(
        solution,
        iterations=solution.iterations + failure.iterations,
        wall_time_s=solution.wall_time_s + failure.wall_time_s,
        stages=(*solution.stages, stage),
        notes=(*solution.notes, *notes),
    )


def _member_header(archive: zipfile.ZipFile, name: str) -> tuple[zipfile.ZipInfo, tuple[int, ...], np.dtype, int]:
    """The ``.npy`` member ``name``'s zip entry, shape, dtype and header length, read without its data."""
    info = archive.getinfo(f"{name}.npy")
    with archive.open(info) as fp:
        version = np.lib.format.read_magic(fp)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(fp)
        else:
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(fp)
        header = fp.tell()
    if dtype.hasobject or fortran:
        raise SolutionFileError(f"not a kneeocp solution file (member {name} holds {dtype} data)")
    return info, shape, dtype, header


def _member(archive: zipfile.ZipFile, name: str, shape: tuple[int, ...], kinds: str = "fiu") -> np.ndarray:
    """Member ``name`` read after checking that its declared shape is ``shape`` and its size what that needs."""
    info, declared, dtype, header = _member_header(archive, name)
    if dtype.kind not in kinds:
        raise SolutionFileError(f"not a kneeocp solution file (member {name} holds {dtype} data)")
    if declared != shape:
        raise SolutionFileError(
            f"inconsistent solution file (array shapes do not match the metadata: {name} {declared}, not {shape})"
        )
    if info.file_size != header + int(np.prod(shape, dtype=np.int64)) * dtype.itemsize:
        raise SolutionFileError(f"inconsistent solution file (member {name} declares {info.file_size} bytes)")
    with archive.open(info) as fp:
        return np.lib.format.read_array(fp, allow_pickle=False)


def _read_archive(archive: zipfile.ZipFile, model: Any = None) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metadata record and the arrays of a solution archive, each member checked before it is read."""
    names = archive.namelist()
    unknown = [n for n in names if not n.endswith(".npy") or n.removesuffix(".npy") not in MEMBERS]
    if unknown:
        raise SolutionFileError(f"not a kneeocp solution file (unknown member {unknown[0]!r})")
    if "meta.npy" not in names:
        raise SolutionFileError("not a kneeocp solution file (no metadata)")
    _, shape, _, _ = _member_header(archive, "meta")
    if len(shape) != 1 or shape[0] > MAX_META_BYTES:
        raise SolutionFileError(f"not a kneeocp solution file (metadata of shape {shape})")
    raw = _member(archive, "meta", shape, kinds="u")
    try:
        meta = json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise SolutionFileError(f"not a kneeocp solution file (corrupt metadata: {exc})") from None
    fmt = meta.get("format") if isinstance(meta, dict) else None
    if fmt not in FORMATS_READ:
        raise SolutionFileError(
            f"not a kneeocp solution file this version reads (format {fmt!r}; it reads {', '.join(FORMATS_READ)})"
        )
    shapes = _expected_shapes(meta, model)
    missing = sorted(k for k in shapes if f"{k}.npy" not in names)
    if missing:
        raise SolutionFileError(f"not a kneeocp solution file (missing {missing})")
    return meta, {k: _member(archive, k, s) for k, s in shapes.items()}


def _expected_shapes(meta: dict[str, Any], model: Any = None) -> dict[str, tuple[int, ...]]:
    """The array shapes the metadata implies: ``N`` intervals of ``m`` points, the states and inputs named (by the
    record, or by its model for a format-1 file without names)."""
    from .schemes import scheme_from_description, scheme_from_name

    try:
        od = meta["options"]
        if "state_names" in meta and "input_names" in meta:
            ns, nu = len(meta["state_names"]), len(meta["input_names"])
        else:
            named = model if model is not None else get_model(meta["problem"]["model"])
            ns, nu = named.n_states, named.n_inputs
        if meta["format"] == "kneeocp-solution/1":
            scheme = scheme_from_name(od["scheme"], od.get("degree"))
        else:
            scheme = scheme_from_description(od["scheme"])
        N = od["n_intervals"]
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise SolutionFileError(f"inconsistent solution file (options or names unreadable: {exc})") from None
    if not isinstance(N, int) or isinstance(N, bool) or not 2 <= N <= MAX_INTERVALS:
        raise SolutionFileError(
            f"inconsistent solution file (n_intervals {N!r} not an integer in [2, {MAX_INTERVALS}])"
        )
    m, points = scheme.m, N * scheme.m + 1
    shapes: dict[str, tuple[int, ...]] = {"tau": (m + 1,), "t_points": (points,), "x_points": (ns, points)}
    if meta["format"] == "kneeocp-solution/1":
        shapes["n"] = (N,)
    else:
        shapes["u"] = (nu, N)
    return shapes


def _count(rec: dict[str, Any], key: str) -> int:
    """A record entry that must be a finite integer >= 0 (``iterations``)."""
    value = rec[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        raise SolutionFileError(f"inconsistent solution file ({key} {value!r} is not a finite integer >= 0)")
    if value != int(value):
        raise SolutionFileError(f"inconsistent solution file ({key} {value!r} is not an integer)")
    return int(value)


def _check_time_grid(t_points: np.ndarray, t_final: float, mesh: MeshLayout, tau: np.ndarray) -> None:
    """``final_time`` is a finite duration the simulator integrates, and ``t_points`` the mesh's point times for it
    (strictly increasing, from 0 to ``final_time``)."""
    from dynamics.simulate import MAX_T_FINAL

    if not (math.isfinite(t_final) and 0.0 < t_final <= MAX_T_FINAL):
        raise SolutionFileError(
            f"inconsistent solution file (final_time {t_final!r} is not a duration in (0, {MAX_T_FINAL:g}] s)"
        )
    if not np.all(np.diff(t_points) > 0):
        raise SolutionFileError("inconsistent solution file (t_points are not strictly increasing)")
    expected = point_times(mesh.array(), tau, t_final)
    gap = float(np.max(np.abs(t_points - expected)))
    if gap > 1e-9 * t_final:
        raise SolutionFileError(
            f"inconsistent solution file (t_points end at {t_points[-1]:.9g} s, final_time is {t_final:.9g} s; "
            f"they differ from the mesh's point times by up to {gap:.3g} s)"
        )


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
    for key in ("problem", "params", "options", "mesh", "solver"):
        if not isinstance(meta[key], dict):
            raise SolutionFileError(f"inconsistent solution file ({key} is a {type(meta[key]).__name__}, not a record)")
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
    if not isinstance(rec, dict):
        raise SolutionFileError(f"inconsistent solution file (the solver record is a {type(rec).__name__})")
    t_final = float(rec["final_time"])
    _check_time_grid(t_points, t_final, mesh, tau)
    stages = tuple(Stage(**st) for st in rec.get("stages", []))
    return Solution(
        problem=problem,
        options=options,
        mesh=mesh,
        t_points=t_points,
        x_points=x_points,
        u=u,
        t_final=t_final,
        status=str(rec["status"]),
        success=bool(rec["success"]),
        iterations=_count(rec, "iterations"),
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
