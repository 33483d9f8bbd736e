"""The thesis' Chapter VII figures (7.2, 7.3, 7.4-7.6, 7.12, 7.16, 7.17-7.18) from simulated runs."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from dynamics import Trajectory

from ..thesis.runs import RUNS, ThesisRun
from .style import cli_name, label
from .trajectories import Panel, plot_panels

FIGURES = (
    "fig7_2_phase_portraits.png",
    "fig7_3_tendon_force.png",
    "fig7_4_run8_states.png",
    "fig7_12_modulation.png",
    "fig7_16_slack_tendon.png",
    "fig7_17_18_simplified_complete.png",
)
"""Files :func:`thesis_figures` writes into ``out_dir``, in its order."""


def _label(run: ThesisRun) -> str:
    return f"{run.number} ({cli_name(run.model_name)})"


def thesis_figures(trajs: Mapping[int, Trajectory], out_dir: Path) -> list[Path]:
    """The thesis' Figures 7.2, 7.3, 7.4–7.6, 7.12, 7.16, 7.17–7.18 from the simulated runs (failed runs left out)."""

    def curves(*numbers: int) -> list[tuple[str, Trajectory]]:
        return [(_label(RUNS[n]), trajs[n]) for n in numbers if n in trajs]

    groups = [("(a)", (1, 2, 3)), ("(b)", (4, 2, 5)), ("(c)", (7, 2, 5)), ("(d)", (1, 6, 3))]
    paths = [
        plot_panels(
            [Panel(f"{tag} runs {', '.join(map(str, g))}", curves(*g), "phase") for tag, g in groups],
            out_dir / FIGURES[0],
            "Figure 7.2: phase portraits of the passive runs",
        ),
        plot_panels(
            [Panel(f"{tag} runs {', '.join(map(str, g))}", curves(*g), "Ft", 1.0) for tag, g in groups],
            out_dir / FIGURES[1],
            "Figure 7.3: tendon force of the passive runs",
        ),
        plot_panels(
            [Panel(label(name), curves(8), name, 1.0) for name in ("phi", "phi_dot", "Ft", "lm", "lm_dot", "a")],
            out_dir / FIGURES[2],
            "Figures 7.4-7.6: run 8, complete model, burst 0-0.2 s",
        ),
        plot_panels(
            [
                Panel("(a) runs 8, 22 (ρ = 1), 24 (ρ = 0.2)", curves(8, 22, 24), "phase"),
                Panel("(b) tendon force", curves(8, 22, 24), "Ft", 0.25),
            ],
            out_dir / FIGURES[3],
            "Figure 7.12: complete model, series elasticity modulated by activation",
        ),
        plot_panels(
            [
                Panel("(a) phase portrait", curves(29, 28), "phase"),
                Panel("(b) tendon force", curves(29, 28), "Ft", 1.5),
                Panel("(c) tendon length", curves(29, 28), "lt", 3.0),
                Panel("(d) muscle length", curves(29, 28), "lm", 3.0),
            ],
            out_dir / FIGURES[4],
            "Figures 7.15-7.16: passive with slack tendon (lm0 = 0.0959): complete (29) vs simplified complete (28)",
        ),
        plot_panels(
            [
                Panel("runs 8, 26", curves(8, 26), "phase"),
                Panel("runs 8, 26", curves(8, 26), "Ft", 0.25),
                Panel("runs 22, 30 (ρ = 1)", curves(22, 30), "phase"),
                Panel("runs 22, 30 (ρ = 1)", curves(22, 30), "Ft", 0.25),
                Panel("runs 24, 31 (ρ = 0.2)", curves(24, 31), "phase"),
                Panel("runs 24, 31 (ρ = 0.2)", curves(24, 31), "Ft", 0.25),
            ],
            out_dir / FIGURES[5],
            "Figures 7.17-7.18: complete vs simplified complete, active",
        ),
    ]
    return paths
