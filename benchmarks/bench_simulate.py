"""Benchmark: forward simulation of every thesis Chapter VII run, cvodes vs LSODA vs BDF vs Radau side by side.

For each run and integrator: the median wall time of ``--repeats`` simulations (CasADi functions and the cvodes
integrators built beforehand by one untimed simulation, so only integration is timed; with ``--with-measure`` also
the extraction of the table's quantities from dense output, which for cvodes includes building its lazy Hermite
splines), integrator steps and right-hand-side evaluations, and the ratio to LSODA. cvodes runs with
``fallback=None``, so a CVODES failure shows as ``fail`` instead of a silent Radau re-integration. A simulation that
has not finished after ``--timeout`` seconds is reported as ``stall`` (LSODA freezes its step size on runs 4, 6 and
22, see docs/decisions.md); one that raises ``SimulationFailed`` as ``fail``. The last columns
give the largest spread between the integrators that finished, of Max V and Max Ft (relative) and of the extension
``min φ`` (mrad), and the integrator ``problems.thesis.runs`` uses for the run.

Not a test: run it as ``PYTHONPATH=. python benchmarks/bench_simulate.py [--repeats 5] [--runs 8 14]``.
"""

from __future__ import annotations

import argparse
import math
import signal
import statistics
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

from dynamics import SimulationFailed, jacobian_function, ode_function, outputs_function
from problems.thesis import RUNS, measure, run_thesis

METHODS = ("cvodes", "LSODA", "BDF", "Radau")
QUANTITIES = ("max_speed", "max_Ft", "extension")


class Stalled(Exception):
    """The simulation did not finish within the time limit."""


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    """Raise :class:`Stalled` inside the integrator's callbacks after ``seconds`` (POSIX main thread only).

    The alarm repeats every 0.2 s until it lands: raised inside a callback from LSODA's Fortran code the exception
    can be swallowed (measured on run 6: LSODA kept stalling, and growing by about 1 GB a minute, after one alarm).
    """

    def expire(signum: int, frame: object) -> None:
        raise Stalled

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds, 0.2)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


@dataclass(frozen=True)
class Timing:
    """Median wall time [s] of one run with one integrator, or why there is none."""

    status: str  # "ok", "stall", "fail"
    seconds: float = float("nan")
    steps: int = 0
    nfev: int = 0
    values: dict[str, float] = field(default_factory=dict)

    def cell(self, reference: Timing | None) -> str:
        if self.status != "ok":
            return f"{self.status:>9} {'':>6} {'':>6}"
        ratio = ""
        if reference is not None and reference.status == "ok" and reference is not self:
            ratio = f"{self.seconds / reference.seconds:.2f}x"
        return f"{1000 * self.seconds:>7.1f}ms {self.nfev:>6} {ratio:>6}"


def time_run(number: int, method: str, repeats: int, timeout: float, with_measure: bool = False) -> Timing:
    """Median over ``repeats`` simulations of thesis run ``number`` with ``method``."""
    options: dict[str, object] = {"method": method}
    if method == "cvodes":
        options["fallback"] = None
    seconds = []
    traj = None
    for _ in range(repeats):
        try:
            with time_limit(timeout):
                started = time.perf_counter()
                _, traj = run_thesis(number, **options)
                if with_measure:
                    measure(traj)
                seconds.append(time.perf_counter() - started)
        except Stalled:
            return Timing("stall")
        except SystemError as exc:  # the alarm went off inside a CasADi call made from LSODA's Fortran callback
            if isinstance(exc.__cause__ or exc.__context__, Stalled):
                return Timing("stall")
            raise
        except SimulationFailed:
            return Timing("fail")
    assert traj is not None
    values = measure(traj)
    return Timing("ok", statistics.median(seconds), traj.n_steps, traj.nfev, {q: values[q] for q in QUANTITIES})


def spreads(timings: Sequence[Timing]) -> tuple[float, float, float]:
    """Largest difference between finished integrators: Max V and Max Ft relative, extension in mrad."""
    ok = [t.values for t in timings if t.status == "ok"]
    if len(ok) < 2:
        return (math.nan, math.nan, math.nan)
    rel = [max(v[q] for v in ok) / min(v[q] for v in ok) - 1.0 for q in ("max_speed", "max_Ft")]
    ext = 1000 * (max(v["extension"] for v in ok) - min(v["extension"] for v in ok))
    return rel[0], rel[1], ext


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="simulations per run and integrator (median)")
    parser.add_argument("--runs", type=int, nargs="*", default=list(RUNS), help="thesis run numbers (default all)")
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS)
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds before a simulation counts as stalled")
    parser.add_argument("--with-measure", action="store_true", help="time the table quantities' extraction too")
    args = parser.parse_args(argv)

    for model in {RUNS[n].model for n in args.runs}:
        ode_function(model), jacobian_function(model), outputs_function(model)
    if "cvodes" in args.methods:  # build the cvodes integrators (one per model, smoothing and grid size)
        for n in args.runs:
            try:
                run_thesis(n, method="cvodes", fallback=None)
            except SimulationFailed:
                pass

    ref = "LSODA" if "LSODA" in args.methods else args.methods[0]
    head = " ".join(f"{m + ' (time  nfev  /' + ref + ')':>24}" for m in args.methods)
    what = "integration and table quantities" if args.with_measure else "integration only"
    print(f"median of {args.repeats}; timed: {what}; stall = no result after {args.timeout:g} s")
    print(f"run model               {head}   spread: Max V   Max Ft  ext mrad  used")
    totals = dict.fromkeys(args.methods, 0.0)
    complete = dict.fromkeys(args.methods, True)
    used_total = 0.0
    started = time.perf_counter()
    for n in args.runs:
        run = RUNS[n]
        timings = {m: time_run(n, m, args.repeats, args.timeout, args.with_measure) for m in args.methods}
        dv, df, de = spreads(list(timings.values()))
        used = run.integrator
        cells = " ".join(f"{timings[m].cell(timings.get(ref)):>24}" for m in args.methods)
        print(f"{n:>3} {run.model_name:<20}{cells}   {dv:>12.1e} {df:>8.1e} {de:>9.1e}  {used}")
        for m, t in timings.items():
            if t.status == "ok":
                totals[m] += t.seconds
            else:
                complete[m] = False
        if used in timings and timings[used].status == "ok":
            used_total += timings[used].seconds
    print(
        "total (over the runs it finished): "
        + ", ".join(f"{m} {s:.2f} s{'' if complete[m] else ' (some runs missing)'}" for m, s in totals.items())
    )
    if ref in totals and totals[ref] > 0:
        print("ratios to " + ref + ": " + ", ".join(f"{m} {s / totals[ref]:.2f}x" for m, s in totals.items()))
    print(f"all runs with the integrator problems.thesis.runs uses: {used_total:.2f} s")
    print(f"benchmark wall time {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
