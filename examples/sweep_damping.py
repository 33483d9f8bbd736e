"""How the minimal model's minimum extension time depends on the parallel damping Bm: a small sweep, one figure.

python examples/sweep_damping.py [--nodes 50] [--out out/examples]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from matplotlib.figure import Figure

from dynamics import KneeParameters
from ocp import CollocationOptions, IpoptSettings, solve
from problems.min_time import min_time_extension
from problems.plots.save import save_figure

DAMPING = (0.0, 250.0, 500.0, 1000.0)
"""[N·s/m] The values of Bm swept (the thesis' is 257.1)."""


def main(nodes: int = 50, out: str = "out/examples") -> Path:
    options = CollocationOptions(n_intervals=nodes, ipopt=IpoptSettings(print_level=0))
    times = []
    for bm in DAMPING:
        sol = solve(min_time_extension("minimal", KneeParameters(Bm=bm)), options)
        times.append(sol.t_final)
        print(f"Bm = {bm:6.1f} N*s/m: full extension in {sol.t_final:.4f} s")
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    ax.plot(DAMPING, times, "o-")
    ax.set_xlabel("parallel damping Bm [N·s/m]")
    ax.set_ylabel("minimum extension time T [s]")
    ax.set_title(f"Minimal model, minimum-time extension (LGR-3, N = {nodes})")
    ax.grid(alpha=0.3)
    return save_figure(fig, Path(out) / "sweep_damping.png")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nodes", type=int, default=50, help="mesh intervals (default 50)")
    ap.add_argument("--out", default="out/examples", help="folder of the figure (default out/examples)")
    args = ap.parse_args()
    print(f"wrote {main(args.nodes, args.out)}")
