"""A certified solve (``--refine``) against the plain solve of the same problem, both timed as whole commands in the
same run (issue 13, "Speed": a certified min-time solve at most 2x the uncertified one on every model; a certified
max-force solve under 10 s on every model).

Run from the repository root::

    PYTHONPATH=. python benchmarks/bench_certified.py [--models complete minimal] [--problems min-time]
        [--repeats 3] [--out FILE]   # default: benchmarks/results/certified_<problems>.txt

Each row runs ``python -m problems solve PROBLEM --model M --quiet --json F`` (the plain solve) and the same with
``--refine`` (the certified one), ``--repeats`` times each, and reports the median wall seconds of the
whole process (interpreter start, imports, build, IPOPT, replays, the exact-switching shooting, the JSON), their ratio,
whether the refined solve is certified and its answer. Both commands pay the same start-up, so the ratio is what a
user waits extra for the certificate. ``max-force`` is the peak variant (the default). Nothing is tuned to the
figures; the machine is shared, so only the ratios compare across runs.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

from ocp.atomic import write_text_atomic

MODELS = ("complete", "simplified-complete", "reduced", "minimal")
PROBLEMS = ("min-time", "max-force")
MIN_TIME_RATIO = 2.0
"""The issue's bound on a certified min-time solve, as a multiple of the plain one."""
MAX_FORCE_SECONDS = 10.0
"""[s] The issue's bound on a certified max-force solve."""


@dataclass(frozen=True)
class Run:
    """Median wall seconds of the repeats and the last run's JSON record (``None`` if the command wrote none)."""

    wall_s: float
    record: dict | None


def run(problem: str, model: str, refine: bool, repeats: int) -> Run:
    """``repeats`` runs of ``kneeocp solve problem --model model --quiet [--refine]`` as separate processes."""
    walls: list[float] = []
    record = None
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "solution.json")
        command = [sys.executable, "-m", "problems", "solve", problem, "--model", model, "--quiet", "--json", out]
        if refine:
            command.append("--refine")
        for _ in range(repeats):
            started = time.perf_counter()
            subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
            walls.append(time.perf_counter() - started)
        if os.path.exists(out):
            with open(out) as handle:
                record = json.load(handle)
    return Run(statistics.median(walls), record)


def answer(problem: str, record: dict | None) -> str:
    """The solve's answer in words (``T`` or the peak ``Ft``), or why there is none."""
    if record is None:
        return "no result written"
    if problem == "min-time":
        return f"T={record['final_time']:.9f} s"
    return f"peak Ft={record['peak_tendon_force']:.1f} N"


def describe(problem: str, model: str, plain: Run, certified: Run) -> str:
    rec = certified.record or {}
    ratio = certified.wall_s / plain.wall_s
    rounds = rec.get("refinement", {}).get("rounds", [])
    nodes = " -> ".join(str(r["n_intervals"]) for r in rounds) or "-"
    if problem == "min-time":
        goal = f"ratio {ratio:.2f} (goal <= {MIN_TIME_RATIO:g}: {'yes' if ratio <= MIN_TIME_RATIO else 'no'})"
    else:
        within = certified.wall_s < MAX_FORCE_SECONDS
        goal = f"ratio {ratio:.2f}; certified under {MAX_FORCE_SECONDS:g} s: {'yes' if within else 'no'}"
    return (
        f"{problem:<9} {model:<19} plain {plain.wall_s:6.2f} s ({answer(problem, plain.record)})  "
        f"certified {certified.wall_s:6.2f} s ({answer(problem, certified.record)}, "
        f"{'certified' if rec.get('certified') else 'UNCERTIFIED'}, N {nodes})  {goal}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    ap.add_argument("--problems", nargs="+", default=list(PROBLEMS), choices=PROBLEMS)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=None, help="default: benchmarks/results/certified_<problems>.txt")
    args = ap.parse_args()
    out = args.out or f"benchmarks/results/certified_{'_'.join(p.replace('-', '_') for p in args.problems)}.txt"
    lines = [f"whole commands, median of {args.repeats}; ratio = certified (--refine) wall / plain wall"]
    for problem in args.problems:
        for model in args.models:
            plain = run(problem, model, False, args.repeats)
            certified = run(problem, model, True, args.repeats)
            line = describe(problem, model, plain, certified)
            print(line, flush=True)
            lines.append(line)
    lines.append(f"load average at the end: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
    written = write_text_atomic(out, "\n".join(lines) + "\n")
    print(f"wrote {written}")


if __name__ == "__main__":
    main()
