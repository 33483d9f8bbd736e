"""Tracking a measured knee angle: the neural excitation ``n(t)`` that makes a model follow ``φ_data(t)``.

The problem (issue 16; docs/tracking.md) minimises, over the data's span ``T``,

    J = ∫(φ − φ_data(t))² dt + W·∫Σu² dt + S·Σ_k (u_k − u_{k−1})²/h̄,

with the inputs ``u ∈ [0, 1]`` constant on each mesh interval, ``φ ≥ 0`` (the model's bounds) and ``h̄ = T/N``.
The first two terms are the problem's objective (:class:`~ocp.WeightedSum` of :class:`~ocp.Lagrange` terms, so
a saved solution reads back with the library's own objectives). The smoothness term is the transcription's
``control_regularization`` (``CollocationOptions``), set by :func:`tracking_options` so that it equals
``S·Σ(Δu)²/h̄ ≈ S·∫ṅ² dt`` in the objective's units (rad²·s) whatever ``N``: without it an effort term lets ``n``
chatter (activation rises ten times faster than it decays) and ``∫n dt`` is underestimated. The reported objective
excludes it, as the library reports every solve. :func:`solve_tracking` solves it coarse to fine, the fine stage with
the exact Hessian (docs/tracking.md#speed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from dynamics import Burst, KneeParameters, Model, Passive, PiecewiseLinear, get_model, simulate
from ocp import (
    CollocationOptions,
    IpoptSettings,
    Lagrange,
    OcpProblem,
    Reference,
    SimulatedGuess,
    Solution,
    SolveFailed,
    Stage,
    UniformMesh,
    WarmStart,
    WeightedSum,
    solve,
)
from ocp.options import CONTINUATION_FROM
from ocp.solve import WARM_IPOPT

from .motion_data import Motion

DEFAULT_EFFORT = 1e-4
"""[rad²] ``W`` of ``W·∫Σu² dt``: chosen by the weight study of docs/tracking.md#weights (synthetic data of the
minimal model, 200 Hz, 0.005 rad noise)."""

DEFAULT_SMOOTHNESS = 1e-7
"""[rad²·s²] ``S`` of ``S·Σ(Δu)²/h̄ ≈ S·∫ṅ² dt``, from the same study."""

INTERVAL = 0.005
"""[s] Target mesh interval: the default ``N`` is ``ceil(T/0.005)``; 10 ms intervals leave the exact-model replay
3–10 mrad off the fit, 5 ms is enough (issue 16)."""

MIN_INTERVALS = 10
"""The fewest mesh intervals of a default mesh (a very short motion still gets a few)."""

START_TOLERANCE = 0.05
"""[rad] ``start="rest"`` needs the data's first angle within this of hanging (``π/2``), ten times the noise."""

START_WINDOW = 0.025
"""[s] ``start="data"`` fits a line to the samples of the first 25 ms (at least three) for ``φ(0)`` and ``φ̇(0)``."""

STARTS = ("rest", "data")


def initial_state(model: Model, params: Any, t: np.ndarray, phi: np.ndarray, start: str = "rest") -> np.ndarray:
    """``x0`` of a tracking problem: ``rest``, the model's rest state hanging (the data must start there, within
    :data:`START_TOLERANCE`); ``data``, the joint's angle and velocity from a line fitted to the first
    :data:`START_WINDOW` of samples, the muscles passive (``a = 0``, a slack tendon ``Ft = 0`` with the fibre
    taking the path: ``lm = l0 + rp·φ − lts``, ``lm_dot = rp·φ̇``; spec 4.11), which needs ``φ(0) ≤ π/2`` (fibre at
    most slack) and no antagonist."""
    if start not in STARTS:
        raise ValueError(f"start must be one of {', '.join(STARTS)}, got {start!r}")
    rest = model.rest_state(params)
    if start == "rest":
        gap = float(phi[0] - rest[model.index("phi")])
        if abs(gap) > START_TOLERANCE:
            raise ValueError(
                f"the data start at phi = {phi[0]:.4g} rad, {gap:+.3g} rad from rest hanging (pi/2); start from the "
                "data's first samples instead (start='data', --start data)"
            )
        return rest
    window = t <= t[0] + START_WINDOW
    if window.sum() < 3:
        window = np.arange(t.size) < 3
    slope, intercept = np.polyfit(t[window] - t[0], phi[window], 1)
    phi0, phidot0 = max(float(intercept), 0.0), float(slope)
    if getattr(model, "antagonist", False):
        raise ValueError("start='data' has no passive state for the antagonist yet; start from rest")
    if phi0 > math.pi / 2 + 1e-9:
        raise ValueError(f"start='data' needs phi(0) <= pi/2 (a slack quadriceps), the data start at {phi0:.4g} rad")
    values = {"phi": phi0, "phi_dot": phidot0, "Ft": 0.0, "a": 0.0}
    values["lm"] = params.l0 + params.rp * phi0 - params.lts
    values["lm_dot"] = params.rp * phidot0
    return model.state(**{k: v for k, v in values.items() if k in model.state_names})


def tracking_objective(model: Model, t: np.ndarray, phi: np.ndarray, effort: float) -> WeightedSum:
    """``∫(φ − φ_data)² dt + W·∫Σu² dt`` (the data linear between samples)."""
    if not (math.isfinite(effort) and effort >= 0):
        raise ValueError(f"effort must be a finite weight >= 0, got {effort!r}")
    tracking = Lagrange("phi", reference=Reference(tuple(t), tuple(phi)))
    return WeightedSum(((1.0, tracking), *((effort, Lagrange(name)) for name in model.input_names)))


def track_motion(
    model: str | Model,
    t: np.ndarray,
    phi: np.ndarray,
    params: KneeParameters | None = None,
    effort: float = DEFAULT_EFFORT,
    start: str = "rest",
    description: str = "",
) -> OcpProblem:
    """The tracking problem of the module docstring for samples ``phi`` [rad] at ``t`` [s] (strictly increasing,
    from 0): fixed final time ``T = t[-1]``, ``x0`` by :func:`initial_state`."""
    m = get_model(model) if isinstance(model, str) else model
    p = params if params is not None else m.parameters_type()
    t = np.asarray(t, dtype=float)
    phi = np.asarray(phi, dtype=float)
    if t.ndim != 1 or t.shape != phi.shape or t.size < 2:
        raise ValueError(f"t and phi must be two 1-D arrays of the same length >= 2, got {t.shape} and {phi.shape}")
    if abs(t[0]) > 1e-12:
        raise ValueError(f"t must start at 0, got {t[0]:g} s (Motion shifts a file's times)")
    x0 = initial_state(m, p, t, phi, start)
    return OcpProblem(
        name="track",
        model=m,
        params=p,
        objective=tracking_objective(m, t, phi, effort),
        final_time=float(t[-1]),
        x0=tuple(float(v) for v in x0),
        description=description or f"track {t.size} samples over {t[-1]:g} s from {start}",
    )


def default_intervals(duration: float) -> int:
    """``N = ceil(T/INTERVAL)`` (about 5 ms intervals), at least :data:`MIN_INTERVALS`."""
    return max(MIN_INTERVALS, math.ceil(duration / INTERVAL - 1e-9))


def smoothness_regularization(smoothness: float, n_intervals: int, duration: float) -> float:
    """The ``control_regularization`` that adds ``S·Σ(Δu)²/h̄`` to the objective: the NLP minimises the objective
    over its scale ``scale(φ)²·T = T`` (rad²·s), so ``c = S/(h̄·T) = S·N/T²``."""
    if not (math.isfinite(smoothness) and smoothness >= 0):
        raise ValueError(f"smoothness must be a finite weight >= 0, got {smoothness!r}")
    return smoothness * n_intervals / duration**2


def tracking_options(
    problem: OcpProblem,
    n_intervals: int | None = None,
    smoothness: float = DEFAULT_SMOOTHNESS,
    ipopt: IpoptSettings | None = None,
    method: str = "exact",
    **kw: Any,
) -> CollocationOptions:
    """A uniform mesh of about 5 ms intervals (:func:`default_intervals`) unless ``n_intervals`` is given, with the
    smoothness weight as the control regularisation (:func:`smoothness_regularization`) and the fine stage's
    IPOPT settings of ``method`` (:func:`fine_ipopt`)."""
    T = float(problem.final_time)  # type: ignore[arg-type]
    n = default_intervals(T) if n_intervals is None else n_intervals
    settings = fine_ipopt(ipopt or IpoptSettings(), method)
    return CollocationOptions(
        n_intervals=n,
        mesh=UniformMesh(),
        control_regularization=smoothness_regularization(smoothness, n, T),
        ipopt=settings,
        **kw,
    )


METHODS = ("exact", "lbfgs")
"""How :func:`solve_tracking` solves: ``exact``, the fine mesh with IPOPT's exact Hessian warm-started from an
L-BFGS solve on a quarter of the intervals (the default, docs/tracking.md#speed); ``lbfgs``, L-BFGS on both."""

OBJECTIVE_SCALING = 1.0 / 0.005**2
"""IPOPT's ``obj_scaling_factor`` of a tracking solve: the NLP's objective is about the residual's mean square
(``(0.005 rad)²`` on noisy data), this brings it near 1 so that IPOPT's tolerances on the dual infeasibility
(``tol``, ``acceptable_tol``) are relative to a unit objective rather than satisfied from the first iterations
(docs/decisions.md#tracking-speed)."""


def fine_ipopt(ipopt: IpoptSettings, method: str = "exact") -> IpoptSettings:
    """``ipopt`` with the Hessian of ``method`` and :data:`OBJECTIVE_SCALING` (unless ``extra`` sets its own)."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    hessian = "exact-structured" if method == "exact" else "limited-memory"
    extra = ipopt.extra
    if not any(k == "obj_scaling_factor" for k, _ in extra):
        extra = (("obj_scaling_factor", OBJECTIVE_SCALING), *extra)
    return replace(ipopt, hessian=hessian, extra=extra)


def coarse_options(options: CollocationOptions, smoothness: float, duration: float) -> CollocationOptions | None:
    """The coarse stage of :func:`solve_tracking`: a quarter of the intervals (when ``N >= 150``), L-BFGS,
    expanded, without the objective scaling, the same smoothness weight ``S`` on its own mesh (so its objective
    means what the fine one does), no guard (its optimum is only a start); ``None`` for a mesh too coarse to
    continue from."""
    if not options.continuation or options.n_intervals < CONTINUATION_FROM:
        return None
    n = options.n_intervals // 4
    return replace(
        options,
        n_intervals=n,
        continuation=False,
        guard_hyperextension=False,
        expand=True,
        control_regularization=smoothness_regularization(smoothness, n, duration),
        ipopt=replace(
            options.ipopt,
            hessian="limited-memory",
            extra=_unscaled(options.ipopt.extra),
            max_iter=min(options.ipopt.max_iter, COARSE_MAX_ITER),
        ),
    )


def _unscaled(extra: tuple[tuple[str, Any], ...]) -> tuple[tuple[str, Any], ...]:
    """IPOPT's ``extra`` without :data:`OBJECTIVE_SCALING` (the coarse stage: L-BFGS took more iterations with it,
    docs/decisions.md#tracking-speed)."""
    return tuple(kv for kv in extra if kv != ("obj_scaling_factor", OBJECTIVE_SCALING))


COARSE_MAX_ITER = 1000
"""The coarse stage gives up after 1000 iterations: where it converged it took 129–464; on the reduced model it runs
to 3000 without converging (docs/decisions.md#tracking-speed), and the fallback of :func:`solve_tracking` starts."""

GUESS_MODEL = "minimal"
"""The model whose tracking solution starts the fallback of :func:`solve_tracking`."""


def solve_tracking(problem: OcpProblem, options: CollocationOptions) -> Solution:
    """Solve a tracking problem coarse to fine: :func:`coarse_options` from the passive guess
    (:func:`tracking_guess`), then ``options`` (the fine mesh, its own Hessian) warm-started from it with the
    continuation's warm IPOPT settings. A mesh too coarse to continue from is solved directly from the passive guess;
    when the coarse stage fails, the fine mesh is solved from the excitation the :data:`GUESS_MODEL` model estimates
    from the same data, simulated on this model (:func:`fallback_guess`; the reduced model's coarse stage fails
    from rest); when the fine stage fails with the exact Hessian, it is solved again with L-BFGS from the same
    start. The solution's stages, iterations and seconds include every stage."""
    T = float(problem.final_time)  # type: ignore[arg-type]
    coarse_opts = coarse_options(options, smoothness_of_options(options, T), T)
    direct = replace(options, continuation=False)
    if coarse_opts is None:
        return replace(solve(problem, direct, tracking_guess(problem)), options=options)
    try:
        coarse = solve(problem, coarse_opts, tracking_guess(problem))
    except SolveFailed as exc:
        failed = Stage.failed("coarse", coarse_opts.n_intervals, exc, "passive")
        guess, before = fallback_guess(problem, options)
        if guess is None:
            return _with_stages(solve(problem, direct, tracking_guess(problem)), options, (failed,))
        return _with_stages(solve(problem, direct, guess), options, (failed, *before))
    fine_opts = replace(direct, ipopt=replace(options.ipopt, extra=WARM_IPOPT + options.ipopt.extra))
    before: tuple[Stage, ...] = (replace(coarse.stages[0], role="coarse", kept=False),)
    try:
        fine = solve(problem, fine_opts, WarmStart(coarse))
    except SolveFailed as exc:
        if fine_opts.ipopt.hessian == "limited-memory":
            raise
        # the exact Hessian's fine stage failed: L-BFGS from the same start (the former solver's fine stage)
        before += (Stage.failed("fine", options.n_intervals, exc, "warm"),)
        lbfgs = replace(fine_opts, ipopt=replace(fine_opts.ipopt, hessian="limited-memory"))
        fine = solve(problem, lbfgs, WarmStart(coarse))
    return _with_stages(fine, options, before, coarse)


def fallback_guess(problem: OcpProblem, options: CollocationOptions) -> tuple[SimulatedGuess | None, tuple[Stage, ...]]:
    """The excitation :data:`GUESS_MODEL` estimates from ``problem``'s data (its initial joint state and
    activation, the same parameters, weights and mesh) as a simulated guess of ``problem``'s model, and that
    solve's stages; ``(None, ())`` on the :data:`GUESS_MODEL` model itself or when its solve fails."""
    model = problem.model
    if model.name == GUESS_MODEL:
        return None, ()
    guide = get_model(GUESS_MODEL)
    x0 = problem.initial_state()
    t, phi = reference_of(problem)
    guide_problem = replace(
        track_motion(guide, t, phi, problem.params, effort_of(problem)),
        x0=tuple(float(x0[model.index(name)]) for name in guide.state_names),
    )
    try:
        guide_solution = solve_tracking(guide_problem, options)
    except SolveFailed:
        return None, ()
    control = guide_solution.control_function()["n"]
    stages = tuple(replace(st, role=f"{GUESS_MODEL} {st.role}", kept=False) for st in guide_solution.stages)
    return SimulatedGuess({"n": control}), stages


def _with_stages(
    solution: Solution, options: CollocationOptions, before: tuple[Stage, ...], coarse: Solution | None = None
) -> Solution:
    """``solution`` with the stages run ``before`` it (their iterations and seconds added) and its own options."""
    own = tuple(replace(st, role="fine") if st.role == "solve" else st for st in solution.stages)
    extra_wall = sum(st.solve_seconds for st in before)
    return replace(
        solution,
        options=options,
        iterations=sum(st.iterations for st in before) + solution.iterations,
        wall_time_s=extra_wall + solution.wall_time_s,
        build_time_s=solution.build_time_s + (coarse.build_time_s if coarse is not None else 0.0),
        guess=coarse.guess if coarse is not None else solution.guess,
        stages=(*before, *own),
    )


def tracking_guess(problem: OcpProblem) -> SimulatedGuess:
    """The guess: the model left passive from ``x0`` (every input 0); a simulation, so fine meshes continue from a
    coarse solve."""
    return SimulatedGuess({name: Passive() for name in problem.model.input_names})


def smoothness_of(solution: Solution) -> float:
    """The ``S`` a tracking solution was solved with (inverse of :func:`smoothness_regularization`)."""
    return smoothness_of_options(solution.options, solution.t_final)


def smoothness_of_options(options: CollocationOptions, duration: float) -> float:
    """The ``S`` of tracking options over ``duration`` [s] (inverse of :func:`smoothness_regularization`)."""
    return options.control_regularization * duration**2 / options.n_intervals


def effort_of(problem: OcpProblem) -> float:
    """The ``W`` of a tracking objective (0 when it has no effort term)."""
    terms = getattr(problem.objective, "terms", ())
    return float(terms[1][0]) if len(terms) > 1 else 0.0


def reference_of(problem: OcpProblem) -> tuple[np.ndarray, np.ndarray]:
    """The data a tracking problem follows: ``(t, phi)``."""
    ref = problem.objective.terms[0][1].reference  # type: ignore[attr-defined]
    return np.array(ref.t), np.array(ref.values)


@dataclass(frozen=True)
class FitErrors:
    """How far the fitted angle is from the data at the samples: RMS and largest [rad]."""

    rms: float
    max: float


def fit_errors(values: np.ndarray, phi: np.ndarray) -> FitErrors:
    """RMS and largest ``|values − phi|`` [rad]."""
    d = np.asarray(values) - np.asarray(phi)
    return FitErrors(float(np.sqrt(np.mean(d * d))), float(np.max(np.abs(d))))


def track(
    motion: Motion,
    model: str | Model = "minimal",
    params: KneeParameters | None = None,
    effort: float = DEFAULT_EFFORT,
    smoothness: float = DEFAULT_SMOOTHNESS,
    n_intervals: int | None = None,
    start: str = "rest",
    ipopt: IpoptSettings | None = None,
    method: str = "exact",
    **kw: Any,
) -> Solution:
    """Solve the tracking problem of ``motion`` (:func:`track_motion`, :func:`tracking_options` with ``method``
    and any other ``CollocationOptions`` field in ``kw``, :func:`solve_tracking`)."""
    problem = track_motion(model, motion.t, motion.phi, params, effort, start, description=_describe(motion, start))
    return solve_tracking(problem, tracking_options(problem, n_intervals, smoothness, ipopt, method, **kw))


def _describe(motion: Motion, start: str) -> str:
    source = f" of {motion.source}" if motion.source else ""
    return f"track {motion.n_samples} samples{source} over {motion.duration:g} s from {start}"


# --- synthetic data with a known excitation (the weight study and the recovery tests) ------------------------------

CASES = ("burst", "plateau", "two-bursts")
"""Known excitations: a full burst ``n = 1`` on 0.1–0.3 s; a sub-maximal plateau 0.3 (ramps of 50 ms) on
0.1–0.55 s; two bursts (0.8 on 0.1–0.2 s, 0.6 on 0.5–0.6 s, ramps of 20 ms). Each over 1 s from rest hanging."""


def known_excitation(case: str) -> Any:
    """The control of one of :data:`CASES`."""
    if case == "burst":
        return Burst(0.1, 0.3, 1.0)
    if case == "plateau":
        return PiecewiseLinear(np.array([0, 0.1, 0.15, 0.5, 0.55, 1.0]), np.array([0, 0, 0.3, 0.3, 0, 0]))
    if case == "two-bursts":
        t = np.array([0, 0.1, 0.12, 0.2, 0.22, 0.5, 0.52, 0.6, 0.62, 1.0])
        return PiecewiseLinear(t, np.array([0, 0, 0.8, 0.8, 0, 0, 0.6, 0.6, 0, 0]))
    raise ValueError(f"case must be one of {', '.join(CASES)}, got {case!r}")


@dataclass(frozen=True, eq=False)
class SyntheticMotion:
    """A simulated motion: the noisy samples (``motion``), the noise-free angle at the same times, the true
    excitation (a control) and its activation on a fine grid."""

    motion: Motion
    truth: np.ndarray
    excitation: Any
    fine_t: np.ndarray
    fine_n: np.ndarray
    fine_a: np.ndarray


def synthetic_motion(
    case: str,
    model: str = "minimal",
    rate: float = 200.0,
    noise: float = 0.005,
    seed: int = 0,
    duration: float = 1.0,
) -> SyntheticMotion:
    """Simulate ``model`` (exact, from rest hanging) under :func:`known_excitation`, sample at ``rate`` [Hz] and add
    Gaussian noise of standard deviation ``noise`` [rad] (seeded)."""
    m = get_model(model)
    control = known_excitation(case)
    traj = simulate(m, m.parameters_type(), {"n": control}, duration, rtol=1e-8)
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    truth = traj.state_at(t)[m.index("phi")]
    noisy = truth + noise * np.random.default_rng(seed).standard_normal(t.size)
    fine = np.linspace(0.0, duration, 4001)
    fine_n = np.array([control(float(x)) for x in fine])
    fine_a = traj.state_at(fine)[m.index("a")]
    motion = Motion(t=t, phi=noisy, source=f"synthetic {case} ({model}, {rate:g} Hz, noise {noise:g} rad)")
    return SyntheticMotion(motion, truth, control, fine, fine_n, fine_a)


ONSET_LEVEL = 0.05
"""An excitation's onset and offset are where it first rises above and last falls below 0.05 (for timing)."""


def onset_offset(t: np.ndarray, n: np.ndarray, level: float = ONSET_LEVEL) -> tuple[float, float]:
    """First and last time ``n > level``."""
    above = np.flatnonzero(n > level)
    if above.size == 0:
        return math.nan, math.nan
    return float(t[above[0]]), float(t[above[-1]])


def recovery(synth: SyntheticMotion, solution: Solution) -> dict[str, float]:
    """How well a tracking solution recovers a synthetic motion: RMS of the fit against the noise-free angle and
    against the data, ``∫n dt`` true and estimated (and the relative error), the onset and offset errors [s] and
    the RMS difference of the activations."""
    tt = synth.fine_t
    fit = solution.output("phi", synth.motion.t)
    n_est = solution.control(tt)[solution.model.input_index("n")]
    a_est = solution.output("a", tt)
    int_true = float(np.trapezoid(synth.fine_n, tt))
    int_est = float(np.trapezoid(n_est, tt))
    on_t, off_t = onset_offset(tt, synth.fine_n)
    on_e, off_e = onset_offset(tt, n_est)
    return {
        "rms_fit_truth": fit_errors(fit, synth.truth).rms,
        "rms_fit_data": fit_errors(fit, synth.motion.phi).rms,
        "rms_noise": fit_errors(synth.motion.phi, synth.truth).rms,
        "int_n_true": int_true,
        "int_n_est": int_est,
        "int_n_rel_error": (int_est - int_true) / int_true,
        "onset_error": on_e - on_t,
        "offset_error": off_e - off_t,
        "rms_activation": float(np.sqrt(np.mean((a_est - synth.fine_a) ** 2))),
    }
