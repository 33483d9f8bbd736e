"""The method, apart from the problem: the transcription (:class:`CollocationOptions`) and IPOPT's settings
(:class:`IpoptSettings`). Nothing the solver decides is written back into them: a :class:`~ocp.solution.Solution`
records the mesh it used and its stages."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any

from .mesh import MESH_KINDS, AdaptedMesh, MeshKind, mesh_from_description
from .schemes import LGR, Scheme, scheme_from_description, scheme_from_name

CONTINUATION_FROM = 150
"""Smallest ``n_intervals`` solved by mesh continuation (see ``CollocationOptions.continuation``)."""

MAX_INTERVALS = 20_000
"""Most mesh intervals ``n_intervals`` a transcription takes: IPOPT's memory grows about linearly in ``N`` (the
defect matrices are sparse) and runs out of a workstation's memory well before ``N = 10^5`` (see
docs/decisions.md#max-intervals)."""

HESSIANS = ("limited-memory", "exact", "exact-structured")
"""IPOPT's Hessian approximations: L-BFGS (the default), CasADi's exact Hessian, or the same exact Hessian
assembled point by point (:mod:`ocp.hessian`)."""

LINEAR_SOLVERS = ("mumps", "ma27", "ma57", "ma77", "ma86", "ma97", "pardiso", "pardisomkl", "spral", "wsmp")
"""IPOPT's names for its linear solvers. CasADi's IPOPT has MUMPS; the others need their libraries (an HSL solver
without the HSL library fails as ``Invalid_Option``, before IPOPT's first iteration)."""


@dataclass(frozen=True)
class IpoptSettings:
    """IPOPT's own settings (its option names in the docstrings); ``extra`` passes any other IPOPT option."""

    hessian: str = "limited-memory"
    """``limited-memory`` (L-BFGS, the default) or ``exact`` (CasADi's exact Hessian): the exact Hessian is strongly
    indefinite along the bang-bang arcs, which made IPOPT slower and land in worse optima (see
    docs/decisions.md#lbfgs). ``exact-structured``: the exact Hessian assembled from one small Hessian of the
    dynamics per collocation point (:mod:`ocp.hessian`; a fixed final time with only the defects as constraints,
    CasADi's exact Hessian otherwise), much faster to build (docs/decisions.md#tracking-speed)."""
    tol: float = 1e-8
    max_iter: int = 3000
    print_level: int = 5
    """IPOPT's log on ``sys.stdout``: 0 silent, 5 (the default for library callers, as in IPOPT itself) one line
    per iteration, each stage's log after a header line naming the stage (``ocp.solve.stage_header``). Silence a
    solve with ``CollocationOptions(ipopt=IpoptSettings(print_level=0))``; ``kneeocp`` runs at 0 unless
    ``--verbose``."""
    linear_solver: str = "mumps"
    mumps_pivot_order: int = 0
    """MUMPS' fill-reducing ordering (its ICNTL(7); used only with ``linear_solver="mumps"``): 0 AMD, 2 AMF,
    3 SCOTCH, 4 PORD, 5 METIS, 6 QAMD, 7 MUMPS' automatic choice (IPOPT's default). AMD, because its iterations were
    the fastest (see docs/decisions.md#mumps-amd)."""
    mu_strategy: str = "adaptive"
    lbfgs_history: int = 3
    """L-BFGS memory (``limited_memory_max_history``); 3 rather than IPOPT's 6, faster in most settings (see
    docs/decisions.md#lbfgs-history)."""
    acceptable_tol: float = 1e-3
    acceptable_obj_change_tol: float = 1e-6
    """IPOPT stops as ``Solved_To_Acceptable_Level`` once, for ``acceptable_iter`` iterations in a row, the
    objective changes by less than this (relative), the dual infeasibility is below ``acceptable_tol`` and the
    constraints and complementarity hold to 1e-6; it stops L-BFGS creeping on for hundreds of iterations that
    change ``T`` by less than its spread (see docs/decisions.md#acceptable-stop)."""
    acceptable_iter: int = 10
    extra: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if self.hessian not in HESSIANS:
            raise ValueError(f"IpoptSettings.hessian must be one of {', '.join(HESSIANS)}, got {self.hessian!r}")
        for name in ("tol", "acceptable_tol", "acceptable_obj_change_tol"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"IpoptSettings.{name} must be a finite number > 0, got {value!r}")
        for name in ("max_iter", "lbfgs_history", "acceptable_iter"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"IpoptSettings.{name} must be an integer >= 1, got {value!r}")
        if self.linear_solver not in LINEAR_SOLVERS:
            raise ValueError(
                f"IpoptSettings.linear_solver must be one of {', '.join(LINEAR_SOLVERS)}, got {self.linear_solver!r}"
            )
        if self.mumps_pivot_order not in (0, 2, 3, 4, 5, 6, 7):
            raise ValueError(
                "IpoptSettings.mumps_pivot_order must be one of 0, 2, 3, 4, 5, 6, 7 (1 is a user-given order), "
                f"got {self.mumps_pivot_order!r}"
            )
        object.__setattr__(self, "extra", tuple((str(k), v) for k, v in self.extra))

    def options(self) -> dict[str, Any]:
        """The ``ipopt`` options dictionary of ``casadi.nlpsol``."""
        opts: dict[str, Any] = {
            "tol": self.tol,
            "max_iter": self.max_iter,
            "print_level": self.print_level,
            "linear_solver": self.linear_solver,
            "mu_strategy": self.mu_strategy,
            "hessian_approximation": "limited-memory" if self.hessian == "limited-memory" else "exact",
            "limited_memory_max_history": self.lbfgs_history,
            "acceptable_tol": self.acceptable_tol,
            "acceptable_obj_change_tol": self.acceptable_obj_change_tol,
            "acceptable_iter": self.acceptable_iter,
            "acceptable_constr_viol_tol": 1e-6,
            "acceptable_compl_inf_tol": 1e-6,
            "sb": "yes",
        }
        if self.linear_solver == "mumps":
            opts["mumps_pivot_order"] = self.mumps_pivot_order
        opts.update(dict(self.extra))
        return opts

    def describe(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["extra"] = [list(kv) for kv in self.extra]
        return d

    @staticmethod
    def from_description(d: dict[str, Any]) -> IpoptSettings:
        d = dict(d)
        d["extra"] = tuple(tuple(kv) for kv in d.get("extra", []))
        return IpoptSettings(**d)


@dataclass(frozen=True)
class CollocationOptions:
    """How to transcribe: ``n_intervals`` mesh intervals of a ``mesh`` kind, a collocation ``scheme``; how to solve:
    ``ipopt``. The inputs are constant on each interval (for every scheme), exactly what the replay integrates."""

    n_intervals: int = 100
    scheme: Scheme = field(default_factory=LGR)
    """A :class:`~ocp.schemes.Scheme` (a scheme's name is accepted too: ``"hermite-simpson"``)."""
    mesh: MeshKind = field(default_factory=AdaptedMesh)
    """Where the intervals go: :class:`~ocp.mesh.AdaptedMesh` (the default: placed by the local error of the
    guess' trajectory, so the fast transients are resolved; see docs/decisions.md#adapted-meshes),
    ``UniformMesh``, ``GradedMesh(ratio)`` or ``ExplicitMesh(fractions)``."""
    continuation: bool = True
    """Mesh continuation for fine meshes: when ``n_intervals ≥ 150`` and the guess is a simulation, first solve on
    ``n_intervals // 4`` intervals, then warm-start the fine mesh (adapted to the coarse solution's control);
    not with the exact Hessian. Fewer iterations than a direct solve on fine meshes (see
    docs/decisions.md#continuation)."""
    guard_hyperextension: bool = True
    """After the solve, replay the control on the exact model; if it goes past full extension (``φ < 0``),
    re-solve warm (primal-dual) on the same mesh with ``φ ≥ δ`` backed off by twice the overshoot
    (:mod:`ocp.backoff`; see docs/decisions.md#guard)."""
    control_regularization: float = 1e-6
    """Weight of ``Σ (u_k − u_{k−1})²`` added to the scaled objective, against chattering on flat arcs; the
    reported objective excludes it."""
    expand: bool = True
    """Expand the MX transcription to SX before IPOPT: more set-up, faster iterations (see
    docs/decisions.md#expand-sx)."""
    ipopt: IpoptSettings = field(default_factory=IpoptSettings)

    def __post_init__(self) -> None:
        n = self.n_intervals
        if not isinstance(n, int) or isinstance(n, bool) or not 2 <= n <= MAX_INTERVALS:
            raise ValueError(f"CollocationOptions.n_intervals must be an integer in [2, {MAX_INTERVALS}], got {n!r}")
        if isinstance(self.scheme, str):
            object.__setattr__(self, "scheme", scheme_from_name(self.scheme))
        if not isinstance(self.scheme, Scheme):
            raise TypeError(f"CollocationOptions.scheme must be a Scheme or a scheme's name, got {self.scheme!r}")
        if not isinstance(self.mesh, MESH_KINDS):
            raise TypeError(
                f"CollocationOptions.mesh must be a mesh kind ({', '.join(k.__name__ for k in MESH_KINDS)})"
            )
        self.mesh.check(self.n_intervals)
        if not (math.isfinite(self.control_regularization) and self.control_regularization >= 0):
            raise ValueError(
                f"CollocationOptions.control_regularization must be >= 0, got {self.control_regularization!r}"
            )

    def coarse_intervals(self) -> int | None:
        """Intervals of the continuation's coarse stage, or ``None`` when ``continuation`` does not apply."""
        if not self.continuation or self.n_intervals < CONTINUATION_FROM or self.ipopt.hessian != "limited-memory":
            return None
        return self.n_intervals // 4

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description; :meth:`from_description` reads it back."""
        return {
            "n_intervals": self.n_intervals,
            "scheme": self.scheme.describe(),
            "mesh": self.mesh.describe(),
            "continuation": self.continuation,
            "guard_hyperextension": self.guard_hyperextension,
            "control_regularization": self.control_regularization,
            "expand": self.expand,
            "ipopt": self.ipopt.describe(),
        }

    @staticmethod
    def from_description(d: dict[str, Any]) -> CollocationOptions:
        return CollocationOptions(
            n_intervals=int(d["n_intervals"]),
            scheme=scheme_from_description(d["scheme"]),
            mesh=mesh_from_description(d["mesh"]),
            continuation=bool(d["continuation"]),
            guard_hyperextension=bool(d["guard_hyperextension"]),
            control_regularization=float(d["control_regularization"]),
            expand=bool(d["expand"]),
            ipopt=IpoptSettings.from_description(d["ipopt"]),
        )
