"""The reduced model's free antagonist (docs/antagonist.md#the-reduced-models-free-antagonist): the diagnosis and
the one combination that converged. Run from the repository root:

    python docs/antagonist-reduced-free/recipe.py diagnose [ITERATIONS]   # where the iterates go (default 100)
    python docs/antagonist-reduced-free/recipe.py solve [--save F.npz]     # the converging combination

``diagnose`` solves the default problem (target 0.05 rad, N = 100, default options) from the brake guess with
IPOPT's warm-start settings (the start closest to the optimum: violation 1e-8 after 8 iterations, 0.6 after the
9th) for ITERATIONS iterations and prints, per mesh node where the hamstrings' defects are violated by more than
1e-3 (scaled), the state there: the iterates hold the hamstrings active (``a_h ≥ c``) with their tendon force
near 0, in places below their parallel spring's force (``Ft_h < Fp_h``: a contractile element that pushes), with
violated defects.

``solve`` is an experiment, not a default: it changes the reduced model in this process only (the active branch's
fibre velocity saturated at ``±Vmax``, the inverse of ``Fv`` held at 0 and 2, with the quadriceps' velocity
smoothing; an output ``Fce = Ft − Fp``), bounds ``Fce_h ≥ −1 N`` at every point and ``Ft_h ≥ 0`` at every point,
starts from :class:`problems.min_time.BrakeGuess` with IPOPT's warm-start settings (``mu_init``, ``bound_push``,
``bound_frac`` 1e-5, ``bound_mult_init_method = mu-based``) and ``theta_max_fact = 0.1``. The optimum is replayed
on the unchanged exact model (the saturation is never reached by the replayed motion). ``--save`` writes the
solution without the ``Fce_h`` bound, so that it loads (and replays) with the unchanged model.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import casadi as ca
import numpy as np


def _saturate_reduced_model() -> None:
    """Patch the reduced model's muscle (this process only): active-branch velocity ``Vmax·clip((Fv − 1)³, −1, 1)``
    and an output ``Fce = Ft − Fp``. The model's own ``muscle`` runs with ``components.force_velocity_inverse``
    swapped for the saturated inverse, so no equation is copied here."""
    from dynamics import base as B
    from dynamics import components as C
    from dynamics import reduced as R

    original = R.Reduced.muscle
    inverse = C.force_velocity_inverse

    def muscle(self, xm, phi, phi_dot, n, p, s):  # the reduced model's muscle with the saturated inverse
        width = None if s is None else s.velocity
        C.force_velocity_inverse = lambda Fv, q: q.Vmax * C.clip((Fv - 1.0) ** 3, -1.0, 1.0, width)
        try:
            rates, Ft, out = original(self, xm, phi, phi_dot, n, p, s)
        finally:
            C.force_velocity_inverse = inverse
        out["Fce"] = Ft - out["Fp"]
        return rates, Ft, out

    B.OUTPUT_ORDER = (*B.OUTPUT_ORDER, "Fce")
    B.UNITS = {**B.UNITS, "Fce": "N", "Fce_h": "N"}
    R.Reduced.muscle_outputs = (*R.Reduced.muscle_outputs, "Fce")
    R.Reduced.muscle = muscle


def diagnose(iterations: int) -> None:
    from dynamics import outputs_function
    from ocp import CollocationOptions, IpoptSettings
    from ocp.collocation import transcribe
    from ocp.solve import NLPSOL_OPTIONS, WARM_IPOPT, mesh_layout
    from problems.min_time import BrakeGuess, min_time_extension

    prob = min_time_extension("reduced+hamstrings", target_phi=0.05)
    ipopt = IpoptSettings(print_level=0, max_iter=iterations, extra=WARM_IPOPT)
    opts = CollocationOptions(continuation=False, ipopt=ipopt)
    guess = BrakeGuess()
    layout, run = mesh_layout(prob, opts, guess)
    trans = transcribe(prob, opts, layout)
    g0 = guess.make(trans, run)
    solver = ca.nlpsol("diag", "ipopt", trans.nlp, {**NLPSOL_OPTIONS, "ipopt": opts.ipopt.options()})
    res = solver(x0=trans.pack(g0.X, g0.U, g0.T), lbx=trans.lbx, ubx=trans.ubx, lbg=trans.lbg, ubg=trans.ubg)
    w = np.asarray(res["x"]).ravel()
    X, U, T = trans.unpack(w)
    g = np.asarray(ca.Function("g", [trans.nlp["x"]], [trans.nlp["g"]])(w)).ravel()
    ns, m, N = prob.model.n_states, trans.scheme.m, trans.n_intervals
    viol = np.maximum(g - trans.ubg, trans.lbg - g)[: N * m * ns].reshape(N, m, ns).max(axis=1)
    names = prob.model.state_names
    t = trans.point_times(T)[::m]
    fo = outputs_function(prob.model, prob.smoothing)
    i_fp = prob.model.output_names.index("Fp_h")
    Fp_h = [float(fo(X[:, k * m], U[:, k], prob.params.vector())[i_fp]) for k in range(N)]
    print(f"after {iterations} iterations: {solver.stats()['return_status']}, T = {T:.6f} s")
    print("node  t [s]   phi    Ft_h [N] Fp_h [N] a_h     n_h    defect Ft_h (scaled)")
    for k in range(N):
        if viol[k, names.index("Ft_h")] > 1e-3:
            x = X[:, k * m]
            print(
                f"{k:4d} {t[k]:.4f} {x[0]:6.3f} {x[names.index('Ft_h')]:8.2f} {Fp_h[k]:8.2f}"
                f" {x[names.index('a_h')]:.4f} {U[1, k]:.4f} {viol[k, names.index('Ft_h')]:.3f}"
            )


def solve_recipe(save: str | None) -> None:
    _saturate_reduced_model()
    from ocp import CollocationOptions, IpoptSettings, replay, solve
    from problems.min_time import BrakeGuess, min_time_extension

    prob = min_time_extension("reduced+hamstrings", target_phi=0.05)
    prob = replace(prob, bounds={**prob.bounds, "Fce_h": (-1.0, None), "Ft_h": (0.0, None)})
    warm = (
        ("mu_init", 1e-5),
        ("bound_push", 1e-5),
        ("bound_frac", 1e-5),
        ("bound_mult_init_method", "mu-based"),
        ("theta_max_fact", 0.1),
    )
    started = time.perf_counter()
    sol = solve(prob, CollocationOptions(ipopt=IpoptSettings(print_level=0, extra=warm)), BrakeGuess())
    rep = replay(sol)
    print(
        f"T = {sol.t_final!r} s, {sol.iterations} iterations, {sol.status}, {time.perf_counter() - started:.1f} s; "
        f"replay phi(T) - target {rep.final_state_error['phi']:+.2e} rad, min phi {rep.min_phi:.6f} rad"
    )
    if save:  # without the Fce_h bound, which the unchanged model (the one a saved file is loaded with) lacks
        bounds = {k: v for k, v in sol.problem.bounds.items() if k != "Fce_h"}
        replace(sol, problem=replace(sol.problem, bounds=bounds)).save(save)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("diagnose", "solve"))
    ap.add_argument("iterations", nargs="?", type=int, default=100)
    ap.add_argument("--save")
    args = ap.parse_args()
    diagnose(args.iterations) if args.what == "diagnose" else solve_recipe(args.save)
