"""Replay: integrate the exact (unsmoothed) model under the optimal control and compare with the optimiser.

The control is the solution's own piecewise-constant ``n(t)`` (the transcription's assumption), the integrator
the adaptive stiff simulator of the dynamics layer, restarting at every mesh node. A control that only works
inside the NLP shows up here as a large ``final_state_error`` or a negative ``min_phi``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dynamics import Trajectory, simulate

from .solution import Solution


@dataclass(frozen=True, eq=False)
class ReplayReport:
    """Deviation of the replay from the optimiser's trajectory, per state, on a dense grid."""

    trajectory: Trajectory
    t: np.ndarray
    replay_states: np.ndarray
    optimum_states: np.ndarray
    state_names: tuple[str, ...]
    max_abs_error: dict[str, float]
    rms_error: dict[str, float]
    final_state_error: dict[str, float]
    min_phi: float
    t_min_phi: float
    success: bool
    message: str
    nfev: int

    @property
    def final_angle_error(self) -> float:
        """``φ_replay(T) − φ_opt(T)`` [rad]; for a target ``φ(T) = 0`` it is the miss."""
        return self.final_state_error["phi"]

    @property
    def final_angle(self) -> float:
        """``φ_replay(T)`` [rad]: where the exact model ends (negative: past full extension)."""
        return float(self.replay_states[self.state_names.index("phi"), -1])

    def summary(self) -> dict[str, Any]:
        """The replay's record, JSON-ready (the angle entries are the knee models')."""
        common = {
            "max_abs_error": self.max_abs_error,
            "rms_error": self.rms_error,
            "final_state_error": self.final_state_error,
            "success": self.success,
            "message": self.message,
            "nfev": self.nfev,
        }
        if "phi" not in self.state_names:
            return common
        return {
            "final_angle": self.final_angle,
            "final_angle_error": self.final_angle_error,
            "final_angular_velocity_error": self.final_state_error["phi_dot"],
            "max_angle_error": self.max_abs_error["phi"],
            "rms_angle_error": self.rms_error["phi"],
            "min_angle": self.min_phi,
            "t_min_angle": self.t_min_phi,
            **common,
        }


CERTIFY_TOLERANCE: dict[str, float] = {"phi": 1e-4, "phi_dot": 0.05}
"""How far the replay's final state may miss a terminal condition of the problem and still certify the optimum:
``φ`` within 1e-4 rad, ``φ̇`` within 0.05 rad/s. ``φ̇(T)`` is sensitive at the end of the braking arc: the default
optima replay to ``|φ̇(T)|`` up to 1.2e-3 rad/s, a bounded input to 4.6e-3 rad/s, the uncertified ``Mm = 1e-9``
optimum to 0.57 rad/s (see docs/decisions.md#hostile-inputs)."""


CERTIFY_SCALE_SHARE = 1e-2
"""A terminal condition on a quantity without its own entry in :data:`CERTIFY_TOLERANCE` (the timed max-force
peak's ``Ft(T)``) is met within 1e-2 of the quantity's scale (``Ft``: 10 N). Before this check existed such
conditions were not checked, and the complete model's timed peak read certified with a replay 58 N short at
``T`` (docs/decisions.md#certify-any-terminal)."""


def terminal_tolerance(model: Any, name: str, tolerance: dict[str, float] | None = None) -> float:
    """How far a final ``name`` may miss its terminal condition and still certify: ``tolerance``'s entry (default
    :data:`CERTIFY_TOLERANCE`) for a state it names, else :data:`CERTIFY_SCALE_SHARE` of the quantity's scale."""
    tol = CERTIFY_TOLERANCE if tolerance is None else tolerance
    if name in tol and name in model.state_names:
        return tol[name]
    return CERTIFY_SCALE_SHARE * model.scale(name)


def certify(report: ReplayReport, terminal: dict[str, float], tolerance: dict[str, float] | None = None) -> list[str]:
    """The terminal conditions ``terminal`` (a problem's) that the replay's final state misses beyond ``tolerance``
    (default :data:`CERTIFY_TOLERANCE`, and :data:`CERTIFY_SCALE_SHARE` of its scale for any other state or
    output), each in words; an empty list certifies the optimum: the exact model under its control does what the
    optimiser claims."""
    tol = CERTIFY_TOLERANCE if tolerance is None else tolerance
    model = report.trajectory.model
    T = float(report.t[-1])
    misses = []
    for name, target in terminal.items():
        allowed = terminal_tolerance(model, name, tol)
        if name in tol and name in report.state_names:
            reached = float(report.replay_states[report.state_names.index(name), -1])
        else:
            reached = report.trajectory.value_at(name, T)
        if not abs(reached - target) <= allowed:
            misses.append(
                f"{name}(T) = {reached:.4g} misses the target {target:g} by {reached - target:.2g} "
                f"(tolerance {allowed:g})"
            )
    return misses


DEFAULTS = ("cvodes", 1e-10, 1e-11)
"""``replay``'s integrator, relative tolerance and absolute-tolerance scale."""


def replay(
    solution: Solution, method: str = DEFAULTS[0], rtol: float = DEFAULTS[1], atol_scale: float = DEFAULTS[2]
) -> ReplayReport:
    """Replay ``solution``'s control on the exact model (see the module docstring).

    With the default integrator settings, a replay the solve already made (``solution.replay_report``, from the
    hyperextension guard) is returned as it is.
    """
    if solution.replay_report is not None and (method, rtol, atol_scale) == DEFAULTS:
        return solution.replay_report
    prob = solution.problem
    traj = simulate(
        prob.model,
        prob.params,
        solution.control_function(),
        solution.t_final,
        prob.initial_state(),
        method=method,
        rtol=rtol,
        atol_scale=atol_scale,
        smoothing=None,
    )
    t = solution.dense_times()
    rep = traj.state_at(t)
    opt = solution.evaluate(t)
    names = prob.model.state_names
    err = rep - opt
    max_abs = {s: float(np.max(np.abs(err[i]))) for i, s in enumerate(names)}
    rms = {s: float(np.sqrt(np.mean(err[i] ** 2))) for i, s in enumerate(names)}
    final = {s: float(err[i, -1]) for i, s in enumerate(names)}
    limit = prob.model.limit_state
    min_phi, t_min = traj.extremum(limit, "min") if limit is not None else (float("nan"), float("nan"))
    return ReplayReport(
        trajectory=traj,
        t=t,
        replay_states=rep,
        optimum_states=opt,
        state_names=names,
        max_abs_error=max_abs,
        rms_error=rms,
        final_state_error=final,
        min_phi=min_phi,
        t_min_phi=t_min,
        success=traj.success,
        message=traj.message,
        nfev=traj.nfev,
    )
