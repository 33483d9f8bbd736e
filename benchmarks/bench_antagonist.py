"""Two-input minimum-time extension (quadriceps and a free hamstrings antagonist) against the single-input solve of
the same model, timed in the same run (issue 14: "a two-input min-time solve at N = 100 in under 2 s on every
model").

Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_antagonist.py [--models minimal complete] [--nodes 100] [--repeats 3]
        [--out benchmarks/results/antagonist.txt]

Each model is solved at the target it can reach with the antagonist: full extension (``φ(T) = 0``) on the minimal model,
``φ(T) = 0.05`` rad on the others (with the passive hamstrings no full-activation burst brings them within 1e-4 rad of
0: docs/antagonist.md). The single-input solve uses the same target, so the ratio compares like with like. Both use the
defaults of ``kneeocp solve min-time`` (LGR-3, L-BFGS, adapted mesh, the guard), from the plain simulated guess
(``ocp.solve``'s own default; ``kneeocp solve``'s default guess for two inputs is the brake guess since 2026-12-16, the
``brake`` row). ``wall_s`` is the whole ``ocp.solve`` call (transcription, guess, IPOPT, guard replay), ``ipopt_s``
IPOPT's own seconds (every stage); both are medians of ``--repeats`` solves. A solve that fails is timed once and
reported with IPOPT's status (not repeated). Nothing is tuned to meet the 2 s figure. The row ``brake`` is the two-input
solve from :class:`problems.min_time.BrakeGuess` (quadriceps burst, then the hamstrings) instead of the plain simulated
guess, same options.
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass
from typing import Any

from dynamics import KneeParameters
from ocp import CollocationOptions, IpoptSettings, SolveFailed, solve
from ocp.atomic import write_text_atomic
from problems.min_time import BrakeGuess
from problems.registry import get_problem
from problems.settings import ProblemSettings

MODELS = ("complete", "simplified_complete", "reduced", "minimal")
TARGETS = {"minimal": 0.0, "complete": 0.05, "simplified_complete": 0.05, "reduced": 0.05}
"""[rad] The target each model reaches with the antagonist (see the module docstring)."""

GOAL_S = 2.0
"""[s] The issue's figure for a two-input solve at N = 100."""


@dataclass(frozen=True)
class Timing:
    """Median wall and IPOPT seconds of the repeats, the optimum's ``T`` and iterations, or the failure."""

    wall_s: float
    ipopt_s: float
    T: float
    iterations: int
    status: str
    success: bool


def time_solve(model: str, target: float, nodes: int, repeats: int, guess: Any = None) -> Timing:
    """``repeats`` min-time solves of ``model`` (a ``+hamstrings`` name for the antagonist) to ``φ(T) = target`` from
    ``guess`` (default: the default simulated guess)."""
    entry = get_problem("min-time")
    problem = entry.build(model, KneeParameters(), "", None, ProblemSettings(target_angle=target))
    options = CollocationOptions(n_intervals=nodes, ipopt=IpoptSettings(print_level=0))
    walls: list[float] = []
    ipopts: list[float] = []
    sol = None
    for _ in range(repeats):
        started = time.perf_counter()
        try:
            sol = solve(problem, options, guess)
        except SolveFailed as exc:
            return Timing(
                time.perf_counter() - started, exc.wall_time_s, float("nan"), exc.iterations, exc.status, False
            )
        walls.append(time.perf_counter() - started)
        ipopts.append(sol.wall_time_s)
    assert sol is not None
    return Timing(statistics.median(walls), statistics.median(ipopts), sol.t_final, sol.iterations, sol.status, True)


def describe(label: str, t: Timing) -> str:
    if not t.success:
        return f"  {label:<8} FAILED {t.status} after {t.iterations} iterations, {t.wall_s:.2f} s wall (timed once)"
    return f"  {label:<8} T={t.T:.6f} s iter={t.iterations} wall={t.wall_s:.3f} s ipopt={t.ipopt_s:.3f} s ({t.status})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="benchmarks/results/antagonist.txt")
    args = ap.parse_args()
    lines = [f"min-time, N = {args.nodes}, median of {args.repeats}; ratio = two-input wall / single-input wall"]
    for model in args.models:
        target = TARGETS[model]
        single = time_solve(model, target, args.nodes, args.repeats)
        double = time_solve(f"{model}+hamstrings", target, args.nodes, args.repeats)
        brake = time_solve(f"{model}+hamstrings", target, args.nodes, args.repeats, BrakeGuess())
        ratio = double.wall_s / single.wall_s if single.success and double.success else float("nan")
        under = "yes" if double.success and double.wall_s < GOAL_S else "no"
        block = [
            f"{model}, target phi(T) = {target:g} rad:",
            describe("single", single),
            describe("two", double),
            describe("brake", brake),
            f"  ratio {ratio:.2f}; two-input under {GOAL_S:g} s: {under}"
            + (f" (from the brake guess: {'yes' if brake.success and brake.wall_s < GOAL_S else 'no'})"),
        ]
        print("\n".join(block), flush=True)
        lines += block
    written = write_text_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {written}")


if __name__ == "__main__":
    main()
