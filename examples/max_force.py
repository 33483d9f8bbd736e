"""Maximum tendon force (peak variant) on the minimal model from its default starts: the eccentric countermovement.

python examples/max_force.py [--nodes 60] [--out out/examples]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ocp import CollocationOptions, GradedMesh, IpoptSettings, replay
from ocp.multistart import solve_multistart
from problems.max_force import guess_controls, max_tendon_force
from problems.plots.solutions import plot_solution


def main(nodes: int = 60, out: str = "out/examples") -> Path:
    problem = max_tendon_force("minimal", variant="peak")
    options = CollocationOptions(n_intervals=nodes, mesh=GradedMesh(10.0), ipopt=IpoptSettings(print_level=0))
    result = solve_multistart(problem, options, list(guess_controls("peak")))
    best = result.best
    peak, t_peak = best.peak("Ft")
    print(
        f"The largest tendon force is {peak:.0f} N at t = {t_peak:.3f} s ({result.n_converged} of "
        f"{len(result.attempts)} starts converged)."
    )
    return plot_solution(best, replay(best), Path(out) / "max_force.png")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=60, help="mesh intervals (default 60)")
    ap.add_argument("--out", default="out/examples", help="folder of the figure (default out/examples)")
    args = ap.parse_args()
    print(f"wrote {main(args.nodes, args.out)}")
