"""The tracking studies of docs/tracking.md, one CSV row per solve.

``--study weights`` (docs/tracking.md#weights): synthetic motions with a known excitation tracked with a grid of
effort and smoothness weights. Re-measure: ``python -m problems.track_study --out docs/tracking-weights/study.csv``
(36 solves).

``--study models`` (docs/tracking.md#models): the same synthetic motions made with one model (``--data-model``,
default complete) tracked with each of ``--models`` (default all four) at the default weights, the model-choice
question asked of data. Re-measure: ``python -m problems.track_study --study models --out
docs/tracking-models/study.csv`` (12 solves). With ``--own-data`` each model tracks data made by itself (the
recovery accuracy per model, docs/tracking.md#recovery): ``python -m problems.track_study --study models --own-data
--out docs/tracking-models/own-data.csv``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from typing import Any

from dynamics import MODELS
from ocp import IpoptSettings, SolveFailed

from .files import write_table
from .track import CASES, DEFAULT_EFFORT, DEFAULT_SMOOTHNESS, SyntheticMotion, recovery, synthetic_motion, track

STUDIES = ("weights", "models")
EFFORTS = (0.0, 1e-4, 1e-3)
SMOOTHNESS = (0.0, 1e-7, 1e-6, 1e-5)
SINGLE_INPUT_MODELS = tuple(name for name, m in MODELS.items() if m.n_inputs == 1)
"""The four models of the thesis (the two-input variants with the hamstrings excluded)."""
RESULTS = (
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
COLUMNS = ("model", "case", "rate_hz", "effort", "smoothness", *RESULTS)
MODEL_COLUMNS = ("data_model", "model", "case", "rate_hz", "effort", "smoothness", *RESULTS)


def tracked(synth: SyntheticMotion, model: str, row: dict[str, Any], **kw: Any) -> dict[str, Any]:
    """``row`` with the solve's status, iterations, seconds and :func:`~problems.track.recovery` (only the status
    and iterations when IPOPT fails)."""
    started = time.perf_counter()
    try:
        sol = track(synth.motion, model, ipopt=IpoptSettings(print_level=0), **kw)
    except SolveFailed as exc:
        row.update(status=exc.status, iterations=exc.iterations)
    else:
        row.update(status=sol.status, iterations=sol.iterations, **recovery(synth, sol))
    row["seconds"] = time.perf_counter() - started
    return row


def weight_study(args: argparse.Namespace) -> None:
    rows = []
    for case in args.cases:
        synth = synthetic_motion(case, args.model, rate=args.rate)
        for w in args.efforts:
            for s in args.smoothness:
                row = {"model": args.model, "case": case, "rate_hz": args.rate, "effort": w, "smoothness": s}
                rows.append(tracked(synth, args.model, row, effort=w, smoothness=s))
                print(" ".join(f"{k}={row.get(k)!s:.8}" for k in COLUMNS), flush=True)
                write_table(args.out, COLUMNS, rows)


def model_study(args: argparse.Namespace) -> None:
    rows = []
    for case in args.cases:
        shared = None if args.own_data else synthetic_motion(case, args.data_model, rate=args.rate)
        for model in args.models:
            synth = shared or synthetic_motion(case, model, rate=args.rate)
            row = {
                "data_model": model if args.own_data else args.data_model,
                "model": model,
                "case": case,
                "rate_hz": args.rate,
                "effort": DEFAULT_EFFORT,
                "smoothness": DEFAULT_SMOOTHNESS,
            }
            rows.append(tracked(synth, model, row))
            print(" ".join(f"{k}={row.get(k)!s:.8}" for k in MODEL_COLUMNS), flush=True)
            write_table(args.out, MODEL_COLUMNS, rows)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m problems.track_study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", choices=STUDIES, default="weights")
    ap.add_argument("--model", default="minimal", help="weights: the model that makes and tracks the data")
    ap.add_argument("--data-model", default="complete", choices=SINGLE_INPUT_MODELS, help="models: makes the data")
    ap.add_argument("--own-data", action="store_true", help="models: each model tracks data made by itself")
    ap.add_argument("--models", nargs="+", default=list(SINGLE_INPUT_MODELS), choices=SINGLE_INPUT_MODELS)
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--efforts", type=float, nargs="+", default=list(EFFORTS))
    ap.add_argument("--smoothness", type=float, nargs="+", default=list(SMOOTHNESS))
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    (weight_study if args.study == "weights" else model_study)(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
