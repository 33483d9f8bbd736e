"""Whether to trust a solve's answer, and by which certificate: the last line of ``solve`` and ``certified`` in its
JSON (docs/decisions.md#shot-certificate).

Three certificates, tried in order. The **replay**: the mesh's optimal control replayed on the exact model meets
the terminal conditions (and, with ``--refine``, follows the optimiser within ``--accuracy``); a problem without
terminal conditions solved without ``--refine`` has nothing its replay could miss, and the verdict says so. The **exact
shooting**: the answer is bang-bang and its shooting on the exact model (:mod:`ocp.switching`) converged and meets
the terminal conditions, ``φ ≥ 0`` and the path bounds; the answer is then the exact switch times and ``T``. The
**exact optimum**: when settling re-posed the problem (the max-force peak's timing) and the re-posed problem's
shooting does not certify it, the problem as posed shot on the exact model may (its maximum and switch times).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ocp.switching import ExactSwitching

TERMINAL_MET = "meets the terminal conditions"
"""What a replay that misses nothing was checked for on a problem with terminal conditions, unrefined."""


@dataclass(frozen=True)
class Verdict:
    """Which certificate holds (``by``: ``"replay"``, ``"exact shooting"``, ``"exact optimum"``, or ``None``) and
    what each one misses, in words: the mesh trajectory's replay (``trajectory``), the answer's exact shot
    (``shot``; ``None`` without one) and the posed problem's exact optimum (``optimum``; ``None`` without one)."""

    by: str | None
    trajectory: tuple[str, ...]
    shot: tuple[str, ...] | None
    optimum: tuple[str, ...] | None
    met: str = TERMINAL_MET
    """What the replay was checked for, in words (:func:`replay_checks`)."""

    @property
    def certified(self) -> bool:
        return self.by is not None

    @property
    def _mesh(self) -> str:
        return "; ".join(self.trajectory)

    @property
    def _timing(self) -> str:
        return "; ".join(self.shot or ())

    def words(self) -> str:
        """The JSON's ``certification``: what certifies the answer, or every reason it is not."""
        mesh = self._mesh
        if self.by == "replay":
            return f"the replay {self.met}"
        if self.by == "exact shooting":
            return f"the exact shooting of the bang-bang answer meets them; the mesh's own trajectory: {mesh}"
        if self.by == "exact optimum":
            return (
                f"the exact optimum of the problem as posed holds; the answer's shooting: {self._timing}; "
                f"the mesh's own trajectory: {mesh}"
            )
        return "; ".join((*self.trajectory, *(self.shot or ())))

    def line(self) -> str:
        """The last line of ``solve``."""
        mesh = self._mesh
        if self.by == "replay":
            return f"certified: the exact-model replay {self.met}"
        if self.by == "exact shooting":
            return (
                "certified by the exact shooting: the bang-bang excitation at the exact switch times, simulated on the "
                "exact model, meets the terminal conditions and bounds without hyperextension; read the switch times "
                f"and T from the exact line, not the mesh's trajectory, whose replay {mesh}"
            )
        if self.by == "exact optimum":
            return (
                "certified by the exact optimum of the problem as posed: its bang-bang excitation, simulated on the "
                "exact model, is a converged maximum without hyperextension within the bounds; read the answer from "
                f"the exact optimum line, not the mesh's trajectory, whose replay {mesh}, nor the timing, whose "
                f"shooting {self._timing}"
            )
        also = f"; {self._timing}" if self.shot else ""
        return f"uncertified: the exact-model replay {mesh}{also}"

    def describe(self) -> dict[str, Any]:
        return {
            "certified": self.certified,
            "certified_by": self.by,
            "trajectory_misses": list(self.trajectory),
            "certification": self.words(),
        }


def replay_checks(terminal: bool, refined: bool) -> str:
    """What a replay that misses nothing was checked for: the terminal conditions (when the problem has any) and,
    after ``--refine``, the accuracy over the whole trajectory. A problem with neither (the max-force extension or
    impulse, unrefined) has nothing its replay could miss, and the words say so."""
    if terminal and refined:
        return f"{TERMINAL_MET} and follows the optimiser within the accuracy asked for"
    if terminal:
        return TERMINAL_MET
    if refined:
        return "follows the optimiser within the accuracy asked for"
    return "has no terminal condition to meet (--refine checks that it follows the optimiser)"


def verdict(
    trajectory: list[str],
    switching: ExactSwitching | None,
    optimum: ExactSwitching | None,
    model: Any,
    met: str = TERMINAL_MET,
) -> Verdict:
    """The :class:`Verdict` of a solve whose replay misses ``trajectory`` (empty: none), with the answer's exact shot
    ``switching`` and the posed problem's exact optimum ``optimum`` (each ``None`` when not shot); ``met`` says what
    the replay was checked for (:func:`replay_checks`)."""
    shot = tuple(switching.misses(model)) if switching is not None else None
    best = tuple(optimum.misses(model)) if optimum is not None else None
    if not trajectory:
        by = "replay"
    elif shot is not None and not shot:
        by = "exact shooting"
    elif best is not None and not best:
        by = "exact optimum"
    else:
        by = None
    return Verdict(by, tuple(trajectory), shot, best, met)
