"""Benchmark: forward simulation of every thesis Chapter VII run, LSODA vs BDF vs Radau side by side.

For each run and integrator: the median wall time of ``--repeats`` simulations (CasADi functions built beforehand,
so only integration and output evaluation are timed), accepted steps and right-hand-side evaluations, and the
ratio to LSODA. A simulation that has not finished after ``--timeout`` seconds is reported as ``stall`` (LSODA
freezes its step size on runs 4, 6 and 22, see ``problems.thesis_runs.STALL_METHOD``); one that raises
``SimulationFailed`` as ``fail``. The last columns give the largest relative spread of Max Ft between the
integrators that finished, and the integrator ``problems.thesis_runs`` uses for the run.

Not a test: run it as ``PYTHONPATH=. python benchmarks/bench_simulate.py [--repeats 3] [--runs 8 14]``.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import statistics
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

from dynamics import SimulationFailed, jacobian_function, ode_function, outputs_function
from problems.thesis_runs import RUNS, measure, run_thesis

_SIMULATE = importlib.import_module("dynamics.simulate")  # the module; ``dynamics.simulate`` is the function
METHODS: tuple[str, ...] = tuple(getattr(_SIMULATE, "METHODS", ("LSODA", "BDF", "Radau")))
"""Every integrator ``dynamics.simulate`` offers (LSODA, BDF, Radau; more if the dynamics layer adds them)."""


class Stalled(Exception):
    """The simulation did not finish within the time limit."""


@dataclass
class Limit:
    expired: bool = False


@contextmanager
def time_limit(seconds: float) -> Iterator[Limit]:
    """Raise :class:`Stalled` in the integrator's callbacks after ``seconds``, then every 0.5 s (POSIX main thread).

    Raised inside CasADi's C code the exception may come out as a ``SystemError`` (or be lost, hence the repeats);
    callers test ``limit.expired`` rather than the exception's type.
    """
    limit = Limit()

    def expire(signum: int, frame: object) -> None:
        limit.expired = True
        raise Stalled

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds, 0.5)
    try:
        yield limit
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
    max_Ft: float = float("nan")

    def cell(self, reference: Timing | None) -> str:
        if self.status != "ok":
            return f"{self.status:>9} {'':>6} {'':>6}"
        ratio = ""
        if reference is not None and reference.status == "ok" and reference is not self:
            ratio = f"{self.seconds / reference.seconds:.2f}x"
        return f"{1000 * self.seconds:>7.0f}ms {self.nfev:>6} {ratio:>6}"


def time_run(number: int, method: str, repeats: int, timeout: float) -> Timing:
    """Median over ``repeats`` simulations of thesis run ``number`` with ``method``."""
    seconds = []
    traj = None
    for _ in range(repeats):
        started = time.perf_counter()
        try:
            with time_limit(timeout) as limit:
                _, traj = run_thesis(number, method=method)
        except Exception as exc:
            if limit.expired:
                return Timing("stall")
            if isinstance(exc, SimulationFailed):
                return Timing("fail")
            raise
        seconds.append(time.perf_counter() - started)
    assert traj is not None
    return Timing("ok", statistics.median(seconds), traj.n_steps, traj.nfev, measure(traj)["max_Ft"])


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="simulations per run and integrator (median)")
    parser.add_argument("--runs", type=int, nargs="*", default=list(RUNS), help="thesis run numbers (default all)")
    parser.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS)
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds before a simulation counts as stalled")
    args = parser.parse_args(argv)

    for model in {RUNS[n].model for n in args.runs}:  # build the CasADi functions outside the timings
        for build in (ode_function, jacobian_function, outputs_function):
            build(model)

    ref = "LSODA" if "LSODA" in args.methods else args.methods[0]
    head = " ".join(f"{m + ' (time  nfev  /' + ref + ')':>24}" for m in args.methods)
    print(f"median of {args.repeats}; times include output evaluation; stall = no result after {args.timeout:g} s")
    print(f"run model               {head}   Max Ft spread  used")
    totals = dict.fromkeys(args.methods, 0.0)
    used_total, all_ok = 0.0, True
    started = time.perf_counter()
    for n in args.runs:
        run = RUNS[n]
        timings = {m: time_run(n, m, args.repeats, args.timeout) for m in args.methods}
        ok = [t for t in timings.values() if t.status == "ok"]
        spread = (max(t.max_Ft for t in ok) / min(t.max_Ft for t in ok) - 1.0) if len(ok) > 1 else float("nan")
        used = run.integrator
        cells = " ".join(f"{timings[m].cell(timings.get(ref)):>24}" for m in args.methods)
        print(f"{n:>3} {run.model_name:<20}{cells}   {spread:>12.1e}  {used}")
        if all(t.status == "ok" for t in timings.values()):
            for m, t in timings.items():
                totals[m] += t.seconds
        else:
            all_ok = False
        if used in timings and timings[used].status == "ok":
            used_total += timings[used].seconds
    note = "" if all_ok else " (runs where every integrator finished)"
    print("total" + note + ": " + ", ".join(f"{m} {s:.2f} s" for m, s in totals.items()))
    if ref in totals and totals[ref] > 0:
        print("ratios to " + ref + ": " + ", ".join(f"{m} {s / totals[ref]:.2f}x" for m, s in totals.items()))
    print(f"all runs with the integrator problems.thesis_runs uses: {used_total:.2f} s")
    print(f"benchmark wall time {time.perf_counter() - started:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
