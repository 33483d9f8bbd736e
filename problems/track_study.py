"""The tracking weight study (docs/tracking.md#weights): synthetic motions with a known excitation tracked with a
grid of effort and smoothness weights; one CSV row per solve.

Re-measure: ``python -m problems.track_study --out docs/tracking-weights/study.csv`` (about 36 solves).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence

from ocp import IpoptSettings, SolveFailed

from .files import write_table
from .track import CASES, recovery, synthetic_motion, track

EFFORTS = (0.0, 1e-4, 1e-3)
SMOOTHNESS = (0.0, 1e-7, 1e-6, 1e-5)
COLUMNS = (
    "model",
    "case",
    "rate_hz",
    "effort",
    "smoothness",
    "status",
    "iterations",
    "seconds",
    "rms_noise",
    "rms_fit_truth",
    "rms_fit_data",
    "int_n_true",
    "int_n_est",
    "int_n_rel_error",
    "onset_error",
    "offset_error",
    "rms_activation",
)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m problems.track_study")
    ap.add_argument("--model", default="minimal")
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--efforts", type=float, nargs="+", default=list(EFFORTS))
    ap.add_argument("--smoothness", type=float, nargs="+", default=list(SMOOTHNESS))
    ap.add_argument("--cases", nargs="+", default=list(CASES))
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    rows = []
    for case in args.cases:
        synth = synthetic_motion(case, args.model, rate=args.rate)
        for w in args.efforts:
            for s in args.smoothness:
                row = {"model": args.model, "case": case, "rate_hz": args.rate, "effort": w, "smoothness": s}
                started = time.perf_counter()
                try:
                    sol = track(synth.motion, args.model, effort=w, smoothness=s, ipopt=IpoptSettings(print_level=0))
                except SolveFailed as exc:
                    row.update(status=exc.status, iterations=exc.iterations)
                else:
                    row.update(status=sol.status, iterations=sol.iterations, **recovery(synth, sol))
                row["seconds"] = time.perf_counter() - started
                rows.append(row)
                print(" ".join(f"{k}={row.get(k)!s:.8}" for k in COLUMNS), flush=True)
                write_table(args.out, COLUMNS, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
