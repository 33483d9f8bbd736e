"""Minimum-time extension on all four models, overlaid in one figure.

python examples/compare_models.py [--nodes 100] [--out out/examples]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dynamics import MODELS
from ocp import CollocationOptions, IpoptSettings, solve
from problems.min_time import min_time_extension
from problems.plots.solutions import plot_comparison


def main(nodes: int = 100, out: str = "out/examples") -> Path:
    options = CollocationOptions(n_intervals=nodes, ipopt=IpoptSettings(print_level=0))
    solutions = []
    for name, model in MODELS.items():
        sol = solve(min_time_extension(name), options)
        print(f"{model.label:32s} reaches full extension in {sol.t_final:.4f} s")
        solutions.append((model.label, sol))
    return plot_comparison(solutions, Path(out) / "compare_models.png")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=100, help="mesh intervals (default 100)")
    ap.add_argument("--out", default="out/examples", help="folder of the figure (default out/examples)")
    args = ap.parse_args()
    print(f"wrote {main(args.nodes, args.out)}")
