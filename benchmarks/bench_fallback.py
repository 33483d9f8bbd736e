"""Benchmark: the input segments on which CVODES' BDF method fails, finished by CVODES' Adams method at a thousandth
of the tolerances (the retry ``simulate`` makes first) against scipy's Radau (the fallback after it), side by side.

Cases: bursts of 0.3 to 3 s (sustained activation), the max-force peak's bang-bang shape (on, off, on again) at a
grid of switch times, and seeded random piecewise-constant inputs, on every model, simulated from rest for
``--t-final`` seconds at the nominal tolerances ``--rtol`` (atol a tenth of it, of the state scales). Each case is
walked segment by segment as ``simulate`` does; where BDF fails, the segment is integrated by the Adams retry, by
Radau, and by a Radau reference at a hundredth of the tolerances, and the case goes on from the reference's end.
Printed per model: the failed segments, how many the Adams retry finished, the total seconds of each and their
ratio, the largest end-state error of each against the reference (in units of the state scales), and the spectral
radius of ``∂f/∂x`` at the start of the segments Adams finished (largest) and failed on (smallest) [1/s], against
``dynamics.simulate.ADAMS_MAX_STIFFNESS``, above which ``simulate`` does not try Adams.

Not a test: run it as ``PYTHONPATH=. python benchmarks/bench_fallback.py [--rtol 1e-10] [--models complete]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field

import numpy as np

from dynamics import Burst, PiecewiseConstant, SimulationFailed, get_model
from dynamics.controls import as_inputs
from dynamics.integrators import cvodes_piece, scipy_piece
from dynamics.simulate import ADAMS_MAX_STIFFNESS, _segment_times, stiffness

MODELS = ("complete", "simplified_complete", "reduced", "minimal")


@dataclass
class Tally:
    failed: int = 0
    adams_ok: int = 0
    adams_s: float = 0.0
    radau_s: float = 0.0
    adams_err: float = 0.0
    radau_err: float = 0.0
    rho_ok: float = 0.0
    rho_failed: float = float("inf")
    where: list[str] = field(default_factory=list)


def cases(t_final: float, seed: int) -> list[tuple[str, object]]:
    """Every input tried: bursts, the peak's on-off-on shape, random piecewise-constant inputs."""
    out: list[tuple[str, object]] = [(f"burst 0-{d:g} s", Burst(0.0, d)) for d in (0.3, 0.5, 1.0, 2.0, 3.0)]
    for a in (0.02, 0.1, 0.25):
        for b in (0.35, 0.38, 0.4):
            t = np.array([0.0, a, b, t_final])
            out.append((f"on-off-on {a:g}/{b:g} s", PiecewiseConstant(t, np.array([1.0, 0.0, 1.0]))))
    rng = np.random.default_rng(seed)
    for k in range(10):
        t = np.linspace(0.0, t_final, 21)
        out.append((f"random #{k}", PiecewiseConstant(t, rng.uniform(0.0, 1.0, 20))))
    return out


def run_case(model, control, t_final: float, rtol: float, tally: Tally, label: str) -> None:
    inputs = as_inputs(model.input_names, control)
    p = model.parameters_type()
    pv = np.array(p.vector())
    scale = model.state_scale
    x = model.rest_state(p)
    atol_scale = 0.1 * rtol
    bounds = _segment_times(inputs, 0.0, t_final)
    for ta, tb in zip(bounds[:-1], bounds[1:], strict=True):
        nfun = inputs.on_segment(ta, tb)
        try:
            x = cvodes_piece(model, None, x, pv, nfun, ta, tb, rtol, atol_scale, np.inf).y[:, -1]
            continue
        except SimulationFailed:
            tally.failed += 1
            tally.where.append(f"{label} [{ta:.3g}, {tb:.3g}] s")
        ref = scipy_piece(model, None, x, pv, nfun, ta, tb, "Radau", 1e-2 * rtol, 1e-2 * atol_scale * scale, np.inf)
        rho = stiffness(model, None, x, nfun(ta), pv)
        started = time.perf_counter()
        try:
            adams = cvodes_piece(model, None, x, pv, nfun, ta, tb, rtol, atol_scale, np.inf, adams=True)
            tally.adams_ok += 1
            tally.adams_err = max(tally.adams_err, float(np.max(np.abs(adams.y[:, -1] - ref.y[:, -1]) / scale)))
            tally.rho_ok = max(tally.rho_ok, rho)
        except SimulationFailed:
            tally.rho_failed = min(tally.rho_failed, rho)
        tally.adams_s += time.perf_counter() - started
        started = time.perf_counter()
        radau = scipy_piece(model, None, x, pv, nfun, ta, tb, "Radau", rtol, atol_scale * scale, np.inf)
        tally.radau_s += time.perf_counter() - started
        tally.radau_err = max(tally.radau_err, float(np.max(np.abs(radau.y[:, -1] - ref.y[:, -1]) / scale)))
        x = ref.y[:, -1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS, help="default: all four")
    parser.add_argument("--rtol", type=float, default=1e-10, help="nominal relative tolerance (default: 1e-10)")
    parser.add_argument("--t-final", type=float, default=1.0, help="horizon [s] (default: 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random inputs (default: 0)")
    args = parser.parse_args()
    print(
        f"CVODES BDF failures: Adams retry vs Radau, rtol {args.rtol:g}, horizon {args.t_final:g} s; Adams is tried "
        f"below a spectral radius of {ADAMS_MAX_STIFFNESS:g} 1/s"
    )
    print(
        f"{'model':<22}{'failed':>7}{'Adams ok':>9}{'Adams s':>9}{'Radau s':>9}{'ratio':>8}"
        f"{'Adams err':>11}{'Radau err':>11}{'rho ok max':>12}{'rho fail min':>14}"
    )
    for name in args.models:
        model = get_model(name)
        tally = Tally()
        for label, control in cases(args.t_final, args.seed):
            run_case(model, control, args.t_final, args.rtol, tally, label)
        ratio = tally.radau_s / tally.adams_s if tally.adams_s > 0 else float("nan")
        print(
            f"{name:<22}{tally.failed:>7}{tally.adams_ok:>9}{tally.adams_s:>9.2f}{tally.radau_s:>9.2f}{ratio:>8.1f}"
            f"{tally.adams_err:>11.1e}{tally.radau_err:>11.1e}{tally.rho_ok:>12.3g}{tally.rho_failed:>14.3g}"
        )
        for w in tally.where:
            print(f"    {w}")


if __name__ == "__main__":
    main()
