"""Re-run every study whose numbers `docs/README.md` quotes, writing the committed tables under `docs/`.

One command remakes them all (`python docs/regenerate.py`, from the repository root); `--list` prints the
commands without running them, `--only NAME ...` runs some of them. Each study is a `kneeocp` command (run as
`python -m problems ...` with this interpreter, so the checkout's code is used); its printed output goes to
`OUT/output.txt` as the committed folders hold it. The min-time comparison's inputs are also saved per model
(`docs/compare-min-time/MODEL.npz`, the same solve as the comparison's row) so that the switch times quoted in
`docs/README.md` have a table: `docs/compare-min-time/switch_times.csv`. `tests/test_docs_numbers.py` checks
the numbers quoted in `docs/README.md` against these tables, and that the command block there is this list.
The last four run `docs/certified/run.py` (the certification report of `docs/certified.md`), one part each, so that
one problem's rows can be re-run alone (``--only certified-max-force``). About 10 minutes on 2 cores, and about
20 more for the certification report.
"""

from __future__ import annotations

import argparse
import csv
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODELS = ("complete", "simplified-complete", "reduced", "minimal")


@dataclass(frozen=True)
class Study:
    """One `kneeocp` command behind a folder of `docs/` (``out``, relative to the repository root)."""

    name: str
    args: tuple[str, ...]
    out: str | None = None
    script: str | None = None
    """A Python script (relative to the repository root) run with ``args`` instead of ``kneeocp``; it writes its own
    files (``out`` is then ``None``)."""

    def command(self) -> str:
        """The command as `docs/README.md` shows it (``kneeocp ...``, or ``python SCRIPT ...``)."""
        return shlex.join(("python", self.script, *self.args) if self.script else ("kneeocp", *self.args))


STUDIES: tuple[Study, ...] = (
    Study("compare-min-time", ("compare", "min-time", "--out", "docs/compare-min-time"), "docs/compare-min-time"),
    Study(
        "compare-max-force",
        ("compare", "max-force", "--nodes", "60", "--out", "docs/compare-max-force"),
        "docs/compare-max-force",
    ),
    Study(
        "sweep-Mm",
        ("sweep", "min-time", "--model", "complete", "--vary", "Mm=0.05,0.1,0.95,10,100", "--workers", "2")
        + ("--out", "docs/sweep-Mm"),
        "docs/sweep-Mm",
    ),
    Study(
        "sweep-Bm-complete",
        ("sweep", "min-time", "--model", "complete", "--vary", "Bm=0,10,100,257.1,500", "--workers", "2")
        + ("--out", "docs/sweep-Bm-complete"),
        "docs/sweep-Bm-complete",
    ),
    Study(
        "sweep-Bm-minimal",
        ("sweep", "min-time", "--model", "minimal", "--vary", "Bm=0:1500:7", "--workers", "2")
        + ("--out", "docs/sweep-Bm-minimal"),
        "docs/sweep-Bm-minimal",
    ),
    Study(
        "convergence-minimal",
        ("convergence", "min-time", "--model", "minimal", "--meshes", "25", "50", "100", "200")
        + ("--out", "docs/convergence-minimal"),
        "docs/convergence-minimal",
    ),
    Study(
        "convergence-complete",
        ("convergence", "min-time", "--model", "complete", "--meshes", "25", "50", "100", "200")
        + ("--out", "docs/convergence-complete"),
        "docs/convergence-complete",
    ),
    *(
        Study(
            f"inputs-{model}",
            ("solve", "min-time", "--model", model, "--quiet", "--save", f"docs/compare-min-time/{model}.npz"),
        )
        for model in MODELS
    ),
    *(
        Study(f"certified-{part}", ("--only", part), script="docs/certified/run.py")
        for part in ("min-time", "max-force", "reproducible", "unreachable")
    ),
)
"""Every command, in the order `docs/README.md` lists them (the sweeps also get ``--overwrite --no-progress``
when run, so that a committed journal is replaced rather than refused)."""

SWITCH_TIMES = "docs/compare-min-time/switch_times.csv"
SWITCH_COLUMNS = ("model", "final_time", "full_until", "off_from", "intermediate_intervals", "intermediate_levels")


def run_args(study: Study) -> list[str]:
    """The arguments actually run: a sweep replaces the committed journal of its folder."""
    if study.script:
        return [sys.executable, study.script, *study.args]
    extra = ["--overwrite", "--no-progress"] if study.args[0] == "sweep" else []
    return [sys.executable, "-m", "problems", *study.args, *extra]


def switch_times(path: Path) -> dict[str, str]:
    """Where a saved min-time control switches: the end of the last interval with ``n ≥ 0.98`` (``full_until``),
    the start of the first interval after it with ``n ≤ 0.02`` (``off_from``), and the intervals between those
    levels (their count and values): the mesh's form of a switch that falls inside an interval."""
    sys.path.insert(0, str(ROOT))
    from ocp import Solution

    sol = Solution.load(str(path))
    t, n = sol.t, sol.inputs["n"]
    full = [k for k in range(len(n)) if n[k] >= 0.98]
    last_full = full[-1] if full else -1
    off = next((k for k in range(last_full + 1, len(n)) if n[k] <= 0.02), len(n))
    mid = [float(v) for v in n if 0.02 < v < 0.98]
    return {
        "model": path.stem.replace("-", "_"),
        "final_time": repr(float(sol.t_final)),
        "full_until": f"{t[last_full + 1]:.4f}",
        "off_from": f"{t[off]:.4f}",
        "intermediate_intervals": str(len(mid)),
        "intermediate_levels": ";".join(f"{v:.2f}" for v in mid),
    }


def write_switch_times() -> None:
    """`docs/compare-min-time/switch_times.csv` from the saved solves of every model."""
    rows = [switch_times(ROOT / "docs" / "compare-min-time" / f"{model}.npz") for model in MODELS]
    with open(ROOT / SWITCH_TIMES, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=SWITCH_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {SWITCH_TIMES}")


def run(study: Study) -> None:
    """Run one study from the repository root; its printed output goes to `OUT/output.txt` and the terminal, and a
    finished sweep's lock file is removed."""
    print(f"$ {study.command()}", flush=True)
    done = subprocess.run(run_args(study), cwd=ROOT, capture_output=True, text=True)
    sys.stderr.write(done.stderr)
    sys.stdout.write(done.stdout)
    if study.out is not None:
        (ROOT / study.out / "output.txt").write_text(done.stdout)
    if done.returncode != 0:
        raise SystemExit(f"{study.name} exited with status {done.returncode}")
    if study.args[0] == "sweep" and study.out is not None:  # the flock file stays after the sweep; not committed
        (ROOT / study.out / "sweep.lock").unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    """Parse the options; list or run the studies, then the switch-time table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--list", action="store_true", help="print the commands, run nothing")
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=[s.name for s in STUDIES], help="run these")
    args = parser.parse_args(argv)
    chosen = [s for s in STUDIES if not args.only or s.name in args.only]
    if args.list:
        for study in chosen:
            print(study.command())
        print(f"then: {SWITCH_TIMES} from docs/compare-min-time/*.npz")
        return 0
    for study in chosen:
        run(study)
    if all((ROOT / "docs" / "compare-min-time" / f"{model}.npz").exists() for model in MODELS):
        write_switch_times()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
