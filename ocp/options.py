"""Numerical options of the collocation transcription and of IPOPT (the method, apart from the problem)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

SCHEMES = ("lgr", "hermite-simpson", "trapezoidal")
ORDERS = {"hermite-simpson": 4, "trapezoidal": 2}
"""Declared orders of accuracy; LGR of degree d has order 2d − 1 (Radau IIA)."""
CONTINUATION_FROM = 150
"""Smallest ``n_intervals`` solved by mesh continuation (see ``CollocationOptions.continuation``)."""


@dataclass(frozen=True)
class CollocationOptions:
    """How to transcribe and solve.

    ``n_intervals`` mesh intervals (equal, or graded by ``mesh_grading``); the neural input is constant on each
    interval (for every scheme), which is exactly what the replay integrates. ``degree`` applies to LGR only.
    """

    n_intervals: int = 100
    scheme: str = "lgr"
    degree: int = 3
    hessian: str = "limited-memory"
    """``limited-memory`` (L-BFGS, the default) or ``exact`` (CasADi's exact Hessian): the exact Hessian is strongly
    indefinite along the bang-bang arcs, which made IPOPT slower and land in worse optima (see
    docs/decisions.md#lbfgs)."""
    tol: float = 1e-8
    max_iter: int = 3000
    print_level: int = 5
    linear_solver: str = "mumps"
    mumps_pivot_order: int = 0
    """MUMPS' fill-reducing ordering (its ICNTL(7); IPOPT's ``mumps_pivot_order``; used only with
    ``linear_solver="mumps"``): 0 AMD, 2 AMF, 3 SCOTCH, 4 PORD, 5 METIS, 6 QAMD, 7 MUMPS' automatic choice (IPOPT's
    default). AMD, because its iterations were the fastest (see docs/decisions.md#mumps-amd)."""
    mu_strategy: str = "adaptive"
    control_regularization: float = 1e-6
    """Weight of ``Σ (n_k − n_{k−1})²`` added to the scaled objective, against chattering on flat arcs; the
    reported objective excludes it."""
    mesh_grading: float = 1.0
    """Ratio of the first interval's length to the last's (geometric grading); 1 = uniform mesh, > 1 refines
    toward the final time (where a peak-force problem needs resolution), < 1 toward the start."""
    mesh: tuple[float, ...] | None = None
    """Explicit interval lengths as fractions of ``T`` (``n_intervals`` positive numbers, normalised to sum 1);
    overrides ``mesh_grading``. :func:`ocp.mesh.adapted_mesh` computes one from a trajectory."""
    adapt_mesh: bool = True
    """Place the intervals by the local error of the guess' trajectory (:mod:`ocp.mesh`) when neither ``mesh``
    nor ``mesh_grading`` is given and the guess comes from a simulation or a previous solution, so the fast
    transients are resolved (see docs/decisions.md#adapted-meshes)."""
    expand: bool = True
    """Expand the MX transcription to SX before IPOPT: more set-up, faster iterations (see
    docs/decisions.md#expand-sx)."""
    lbfgs_history: int = 3
    """L-BFGS memory (IPOPT's ``limited_memory_max_history``); 3 rather than IPOPT's 6, faster in most settings
    (see docs/decisions.md#lbfgs-history)."""
    continuation: bool = True
    """Mesh continuation for fine meshes: when ``n_intervals ≥ 150`` and the guess is a simulation, first solve on
    ``n_intervals // 4`` intervals, then warm-start the fine mesh (adapted to the coarse solution's control)
    (``ocp.solve.WARM_IPOPT``, ``ocp.solve.WARM_INPUT_SCALING``); not with ``hessian="exact"``. The reported
    iterations and times are the sum of both stages. Fewer iterations than a direct solve on fine meshes (see
    docs/decisions.md#continuation)."""
    shared_inputs: tuple[int, ...] | None = None
    """Which intervals share one neural input: an input number per interval (``0, 0, 0, 1, 2, ...``, each the
    same as or one more than the one before); ``None`` gives every interval its own. :func:`ocp.solve.mesh_for`
    sets it with the adapted mesh (see ``min_input_interval``)."""
    min_input_interval: float = 0.0
    """Where the adapted mesh is finer than this many average intervals (``T/N``) before the guess' input first
    changes (the activation onset at t = 0, resolved for the states' sake), consecutive intervals share one input
    until together they span it; 0 (the default) gives every interval its own input. Off because the gain was
    mixed (see docs/decisions.md#shared-inputs-off)."""
    input_scaling: float = 0.0
    """Exponent ``p`` of the input variables' scaling in the NLP: ``n_k = ũ_k·(T/(N·h_k))^p`` with
    ``0 ≤ ũ_k ≤ (N·h_k/T)^p``, so that the inputs of short intervals move as far per L-BFGS step as the others.
    0 (unscaled) for the solves you start; the continuation's fine stage uses ``ocp.solve.WARM_INPUT_SCALING``
    (see docs/decisions.md#fine-stage-input-scaling)."""
    guard_hyperextension: bool = True
    """After the solve, replay the control on the exact model; if it goes past full extension (``φ < 0``),
    re-solve warm (primal-dual) on the same mesh with ``φ ≥ δ`` backed off by twice the overshoot
    (:mod:`ocp.backoff`). The replay is kept as ``Solution.replay_report``, so a later :func:`ocp.replay.replay`
    costs nothing (see docs/decisions.md#guard)."""
    acceptable_tol: float = 1e-3
    acceptable_obj_change_tol: float = 1e-6
    """IPOPT stops as ``Solved_To_Acceptable_Level`` once, for ``acceptable_iter`` iterations in a row, the
    objective changes by less than this (relative), the dual infeasibility is below ``acceptable_tol`` and the
    constraints and complementarity hold to 1e-6; it stops L-BFGS creeping on for hundreds of iterations that
    change ``T`` by less than its spread (see docs/decisions.md#acceptable-stop)."""
    acceptable_iter: int = 10
    ipopt_extra: tuple[tuple[str, Any], ...] = ()

    def __post_init__(self) -> None:
        if not isinstance(self.n_intervals, int) or self.n_intervals < 2:
            raise ValueError(f"CollocationOptions.n_intervals must be an integer >= 2, got {self.n_intervals!r}")
        if self.scheme not in SCHEMES:
            raise ValueError(f"CollocationOptions.scheme must be one of {', '.join(SCHEMES)}, got {self.scheme!r}")
        if not isinstance(self.degree, int) or not 1 <= self.degree <= 9:
            raise ValueError(f"CollocationOptions.degree must be an integer in [1, 9], got {self.degree!r}")
        if self.hessian not in ("exact", "limited-memory"):
            raise ValueError(f"CollocationOptions.hessian must be 'exact' or 'limited-memory', got {self.hessian!r}")
        if not self.tol > 0:
            raise ValueError(f"CollocationOptions.tol must be > 0, got {self.tol!r}")
        if not (isinstance(self.mesh_grading, int | float) and 1e-3 <= self.mesh_grading <= 1e3):
            raise ValueError(f"CollocationOptions.mesh_grading must lie in [0.001, 1000], got {self.mesh_grading!r}")
        if self.mesh is not None:
            fr = np.asarray(self.mesh, dtype=float)
            if fr.shape != (self.n_intervals,) or not np.all(np.isfinite(fr)) or not np.all(fr > 0):
                raise ValueError(
                    f"CollocationOptions.mesh must be {self.n_intervals} positive interval fractions, "
                    f"got {fr.size} values (min {fr.min() if fr.size else float('nan'):g})"
                )
            object.__setattr__(self, "mesh", tuple(float(v) for v in fr / fr.sum()))
        if self.shared_inputs is not None:
            ids = np.asarray(self.shared_inputs)
            steps = np.diff(ids)
            if ids.shape != (self.n_intervals,) or ids[0] != 0 or not np.all((steps == 0) | (steps == 1)):
                raise ValueError(
                    f"CollocationOptions.shared_inputs must be {self.n_intervals} input numbers starting at 0, each "
                    f"equal to or one more than the one before, got {len(ids)} values"
                )
            object.__setattr__(self, "shared_inputs", tuple(int(v) for v in ids))
        if not 0 <= self.input_scaling <= 2:
            raise ValueError(f"CollocationOptions.input_scaling must lie in [0, 2], got {self.input_scaling!r}")
        if not self.min_input_interval >= 0:
            raise ValueError(f"CollocationOptions.min_input_interval must be >= 0, got {self.min_input_interval!r}")
        if self.mumps_pivot_order not in (0, 2, 3, 4, 5, 6, 7):
            raise ValueError(
                "CollocationOptions.mumps_pivot_order must be one of 0, 2, 3, 4, 5, 6, 7 (1 is a user-given order), "
                f"got {self.mumps_pivot_order!r}"
            )
        if not isinstance(self.lbfgs_history, int) or self.lbfgs_history < 1:
            raise ValueError(f"CollocationOptions.lbfgs_history must be an integer >= 1, got {self.lbfgs_history!r}")
        if not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ValueError(f"CollocationOptions.max_iter must be an integer >= 1, got {self.max_iter!r}")

    def coarse_intervals(self) -> int | None:
        """Intervals of the continuation's coarse stage, or ``None`` when ``continuation`` does not apply."""
        if not self.continuation or self.n_intervals < CONTINUATION_FROM or self.hessian == "exact":
            return None
        return self.n_intervals // 4

    def mesh_fractions(self) -> np.ndarray:
        """Interval lengths as fractions of ``T`` (sum 1), geometric from first to last by ``mesh_grading``."""
        if self.mesh is not None:
            return np.array(self.mesh)
        N = self.n_intervals
        w = self.mesh_grading ** (-np.arange(N) / max(N - 1, 1))
        return w / w.sum()

    @property
    def order(self) -> int:
        """Declared order of the scheme."""
        return 2 * self.degree - 1 if self.scheme == "lgr" else ORDERS[self.scheme]

    def ipopt_options(self) -> dict[str, Any]:
        opts: dict[str, Any] = {
            "tol": self.tol,
            "max_iter": self.max_iter,
            "print_level": self.print_level,
            "linear_solver": self.linear_solver,
            "mu_strategy": self.mu_strategy,
            "hessian_approximation": self.hessian,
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
        opts.update(dict(self.ipopt_extra))
        return opts

    def describe(self) -> dict[str, Any]:
        d = {k: v for k, v in vars(self).items() if k != "ipopt_extra"}
        d["mesh"] = None if self.mesh is None else list(self.mesh)
        d["shared_inputs"] = None if self.shared_inputs is None else list(self.shared_inputs)
        d["ipopt_extra"] = [list(kv) for kv in self.ipopt_extra]
        return d
