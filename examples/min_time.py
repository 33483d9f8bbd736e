"""Minimum-time knee extension on the minimal model: solve, replay on the exact model, plot.

python examples/min_time.py [--nodes 100] [--out out/examples]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ocp import CollocationOptions, IpoptSettings, replay, solve
from problems.min_time import min_time_extension
from problems.plots.solutions import plot_solution


def main(nodes: int = 100, out: str = "out/examples") -> Path:
    problem = min_time_extension("minimal")
    solution = solve(problem, CollocationOptions(n_intervals=nodes, ipopt=IpoptSettings(print_level=0)))
    report = replay(solution)
    print(f"The leg reaches full extension in {solution.t_final:.4f} s ({solution.status}, {solution.iterations} it);")
    print(f"replayed on the exact model it ends {report.final_angle:.1e} rad short of extension.")
    return plot_solution(solution, report, Path(out) / "min_time.png")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=100, help="mesh intervals (default 100)")
    ap.add_argument("--out", default="out/examples", help="folder of the figure (default out/examples)")
    args = ap.parse_args()
    print(f"wrote {main(args.nodes, args.out)}")
