"""Switch times of saved min-time solutions (docs/antagonist.md): until when the quadriceps' input ``n`` is above 0.5,
the intervals where it is neither on nor off, when the hamstrings' ``n_h`` is above 0.01 and 0.5, and the peak
hamstrings force. Run from the repository root: ``python docs/antagonist-inputs/switch_times.py FILE.npz ...``."""

from __future__ import annotations

import sys

import numpy as np

from ocp import Solution


def above(t: np.ndarray, v: np.ndarray, level: float) -> tuple[float, float] | None:
    """Start of the first and end of the last mesh interval where ``v > level``, or ``None``."""
    idx = np.nonzero(v > level)[0]
    return (float(t[idx[0]]), float(t[idx[-1] + 1])) if idx.size else None


def describe(path: str) -> str:
    sol = Solution.load(path)
    t, u = sol.t, sol.inputs
    on = above(t, u["n"], 0.5)
    line = f"{path.rsplit('/', 1)[-1]:<36} T={sol.t_final:.6f} it={sol.iterations:4d} n>0.5 until {on[1]:.4f}"
    mid = np.nonzero((u["n"] > 0.02) & (u["n"] < 0.98))[0]
    if mid.size:
        line += f" (n in (0.02,0.98) on {mid.size} intervals, {t[mid[0]]:.4f}-{t[mid[-1] + 1]:.4f})"
    if "n_h" in u:
        line += f" | n_h max {u['n_h'].max():.3f}"
        for level in (0.01, 0.5):
            span = above(t, u["n_h"], level)
            if span is not None:
                line += f", n_h>{level:g} {span[0]:.4f}-{span[1]:.4f}"
        tt = sol.dense_times()
        fth = sol.output("Ft_h", tt)
        k = int(np.argmax(fth))
        line += f", peak Ft_h {fth[k]:.1f} N at {tt[k]:.4f}"
    return line


if __name__ == "__main__":
    for name in sys.argv[1:]:
        print(describe(name))
