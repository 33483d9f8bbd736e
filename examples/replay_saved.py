"""Save a solution, load it back and replay it on the exact model: what `kneeocp replay FILE` does.

python examples/replay_saved.py [--nodes 60] [--out out/examples]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ocp import CollocationOptions, IpoptSettings, Solution, replay, solve
from problems.min_time import min_time_extension
from problems.plots.solutions import plot_solution


def main(nodes: int = 60, out: str = "out/examples") -> Path:
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "reduced_min_time.npz"
    solve(
        min_time_extension("reduced"), CollocationOptions(n_intervals=nodes, ipopt=IpoptSettings(print_level=0))
    ).save(str(path))
    loaded = Solution.load(str(path))
    report = replay(loaded)
    print(f"{path}: T = {loaded.t_final:.4f} s; the replay ends {report.final_angle:.1e} rad from extension")
    return plot_solution(loaded, report, folder / "replay_saved.png")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=60, help="mesh intervals (default 60)")
    ap.add_argument("--out", default="out/examples", help="folder of the files (default out/examples)")
    args = ap.parse_args()
    print(f"wrote {main(args.nodes, args.out)}")
