"""The thesis' Chapter VII simulation runs as data (spec "The thesis' simulation runs"; thesis Tables 7.1–7.4).

Runs 1–7 (Table 7.1) are passive: no neural input, started at full extension (``φ = 0``, ``lm = l0 − lts``), with
the joint damping ``Ep`` of the table. Runs 8–21 (Table 7.2) and 22–24 (Table 7.3) are active: a burst ``n = 1``
on ``[0, 0.2]`` s from rest hanging, ``Ep = 1.50`` unless the table says otherwise. Every run lasts 3 s. The table
values are copied exactly from the spec; they are the thesis' ``ode45`` output samples, not exact extrema, which is
why 1 % on Max V and Max Ft and 2 mrad on the extension is the bar (spec). Run 4 is not a target: without parallel
damping the complete model's muscle mass bounces on the tendon and its printed Max Ft (192 N) is a sample of an
erratic signal (about 143 N exact).

Runs 25–31 (Table 7.4, simplified complete model) lost their numbers in the OCR, and with them the run-by-run
settings. The settings below are *reconstructed* from the text of Section 7.4 and the captions of Figures 7.16–7.18,
and these runs have no table values:

* 25 — simplified complete, passive, ``lm0 = 0.0441`` (the usual passive start; "the passive runs use two different
  initial conditions for muscle length, .0441, and .0959"), ``Ep = 0.70``;
* 26 — simplified complete, active, compared with run 8 (Figure 7.17: "run 26, the corresponding active dynamics");
* 27 — not reconstructed: nothing in the text fixes its settings, so it is left out;
* 28 — simplified complete, passive with slack tendon ``lm0 = 0.0959``; 29 — the same for the complete model ("run 29
  is a simulation of the complete model"; Figure 7.16 "Tendon Length - 29"). The text says "in runs 29 and 30 the
  muscle is assumed to be at its slack length", and the spec repeats "runs 29–30", but run 30 is an active run in
  Figure 7.18, so we read the slack pair as 28 (SC) and 29 (complete);
* 30 — simplified complete, ``ρ = 1.0``, active, compared with run 22 (Figure 7.18 a, b: "22, 30");
* 31 — simplified complete, ``ρ = 0.2``, active, compared with run 24 (Figure 7.18 c, d: "24, 31").

Every run uses ``dynamics.simulate``'s default integrator (cvodes); why not LSODA, the earlier default, is in
docs/decisions.md (it stalls on runs 4, 6 and 22).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from dynamics import PASSIVE_EP, Burst, Control, KneeModel, KneeParameters, Passive, Trajectory, get_model, simulate

InitialKind = Literal["passive", "active", "passive_slack"]
"""``passive``: ``φ = 0``, ``lm = l0 − lts``; ``active``: rest hanging; ``passive_slack``: ``φ = 0``, ``lm = lms``."""

SLACK_LM0 = 0.0959
"""Initial fibre length of the slack-tendon passive runs 28–29 [m] (thesis Section 7.4, ``lm0 = lms``)."""

BURST = (0.0, 0.2)
"""The thesis' neural burst: ``n = 1`` for ``0 ≤ t ≤ 0.2`` s."""


def _frozen(d: Mapping[str, float]) -> Mapping[str, float]:
    return MappingProxyType(dict(d))


@dataclass(frozen=True)
class ThesisRun:
    """One Chapter VII run: model, parameter changes, input, initial state, duration and the table's values.

    ``changes`` are the table's parameter columns (``Ep``, ``Bm``, ``Mm``, ``rho``) applied to the thesis defaults;
    ``burst`` is ``(t_on, t_off)`` of ``n = 1`` or ``None`` (passive); ``values`` the table's numbers (empty for the
    reconstructed runs 25–31); ``target`` is False for run 4; ``compare_with`` names the run that a Table 7.4 run is
    compared with in the thesis' figures.
    """

    number: int
    model_name: str
    changes: Mapping[str, float]
    burst: tuple[float, float] | None
    initial: InitialKind
    table: str | None = None
    values: Mapping[str, float] = field(default_factory=lambda: _frozen({}))
    duration: float = 3.0
    target: bool = True
    compare_with: int | None = None
    note: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "changes", _frozen(self.changes))
        object.__setattr__(self, "values", _frozen(self.values))

    def __hash__(self) -> int:  # the read-only mappings are not hashable; the number identifies a run
        return hash(self.number)

    @property
    def model(self) -> KneeModel:
        return get_model(self.model_name)

    @property
    def params(self) -> KneeParameters:
        return KneeParameters().replace(**self.changes)

    @property
    def control(self) -> Control:
        return Passive() if self.burst is None else Burst(*self.burst)

    @property
    def input_label(self) -> str:
        return "passive" if self.burst is None else f"burst {self.burst[0]:g}-{self.burst[1]:g} s"

    @property
    def integrator(self) -> str:
        """The integrator this run uses: :func:`dynamics.simulate`'s default."""
        return default_method()

    @property
    def initial_label(self) -> str:
        return {
            "passive": "from full extension, lm0 = l0 - lts",
            "active": "from rest hanging",
            "passive_slack": f"from full extension, slack tendon lm0 = {SLACK_LM0:g}",
        }[self.initial]

    def x0(self, params: KneeParameters | None = None) -> np.ndarray:
        """Initial state of this run's kind for ``params`` (default: the run's own)."""
        p = self.params if params is None else params
        if self.initial == "active":
            return self.model.rest_state(p)
        return self.model.passive_state(p, SLACK_LM0 if self.initial == "passive_slack" else None)

    def describe(self) -> str:
        """One line: number, model, changes, input, initial state."""
        changes = ", ".join(f"{k}={v:g}" for k, v in self.changes.items())
        return f"run {self.number}: {self.model_name}, {changes}, {self.input_label} {self.initial_label}"


def _passive(number: int, model: str, Ep: float, Bm: float | None, *vals: float, **kw: Any) -> ThesisRun:
    """Table 7.1 row: ``max φ̇, at, max Ft, at``."""
    changes = {"Ep": Ep} if Bm is None else {"Bm": Bm, "Ep": Ep}
    keys = ("max_speed", "t_max_speed", "max_Ft", "t_max_Ft")
    return ThesisRun(number, model, changes, None, "passive", "7.1", dict(zip(keys, vals, strict=True)), **kw)


def _active(number: int, model: str, changes: dict[str, float], table: str, *vals: float, **kw: Any) -> ThesisRun:
    """Table 7.2/7.3 row: ``extension, at, max φ̇, max Ft``."""
    keys = ("extension", "t_extension", "max_speed", "max_Ft")
    return ThesisRun(number, model, changes, BURST, "active", table, dict(zip(keys, vals, strict=True)), **kw)


def _c(Mm: float = 0.95, Bm: float = 257.1, Ep: float = 1.50) -> dict[str, float]:
    """The complete model's columns of Table 7.2."""
    return {"Mm": Mm, "Bm": Bm, "Ep": Ep}


_RUN4 = "not a target (erratic, see spec): the muscle mass bounces on the tendon; Max Ft 192 N printed, ~143 N exact"
_RUNS: list[ThesisRun] = [
    # Table 7.1, passive (Ep = PASSIVE_EP = 0.70 unless changed).
    _passive(1, "complete", PASSIVE_EP, 257.1, 8.46, 0.1420, 71.86, 0.1366),
    _passive(2, "reduced", PASSIVE_EP, None, 9.42, 0.1601, 39.17, 0.3607),
    _passive(3, "minimal", PASSIVE_EP, 257.1, 8.47, 0.1391, 71.90, 0.1391),
    _passive(4, "complete", PASSIVE_EP, 0.0, 9.43, 0.1490, 192.18, 0.3767, target=False, note=_RUN4),
    _passive(5, "minimal", PASSIVE_EP, 0.0, 9.42, 0.1601, 41.55, 0.3705),
    _passive(6, "reduced", 0.94, None, 8.60, 0.1388, 21.45, 0.3837),
    _passive(7, "complete", 0.47, 257.1, 9.24, 0.1503, 78.47, 0.1460),
    # Table 7.2, active burst.
    _active(8, "complete", _c(), "7.2", 0.069, 0.2449, 8.81, 1556),
    _active(9, "reduced", {"Ep": 1.50}, "7.2", 0.030, 0.2403, 9.13, 1575),
    _active(10, "minimal", {"Bm": 257.1, "Ep": 1.50}, "7.2", 0.055, 0.2419, 8.56, 2188),
    _active(11, "complete", _c(Mm=0.10), "7.2", 0.069, 0.2447, 8.82, 1550),
    _active(12, "complete", _c(Mm=10.0), "7.2", 0.064, 0.2466, 8.73, 1647),
    _active(13, "complete", _c(Mm=100.0), "7.2", 0.021, 0.2671, 8.71, 1840),
    _active(14, "complete", _c(Mm=0.05), "7.2", 0.069, 0.2446, 8.82, 1550),
    _active(15, "complete", _c(Bm=500.0), "7.2", 0.104, 0.2480, 8.55, 1532),
    _active(16, "complete", _c(Bm=1500.0), "7.2", 0.238, 0.2553, 7.72, 1441),
    _active(17, "complete", _c(Bm=100.0), "7.2", 0.046, 0.2426, 8.99, 1572),
    _active(18, "complete", _c(Bm=10.0), "7.2", 0.032, 0.2413, 9.11, 1581),
    _active(19, "complete", _c(Bm=10.0, Ep=1.75), "7.2", 0.067, 0.2446, 8.79, 1583),
    _active(20, "reduced", {"Ep": 1.75}, "7.2", 0.065, 0.2435, 8.82, 1577),
    _active(21, "reduced", {"Ep": 1.80}, "7.2", 0.072, 0.2446, 8.76, 1576),
    # Table 7.3, series modulation (Ep = 1.50).
    _active(22, "complete", {**_c(), "rho": 1.0}, "7.3", 0.061, 0.2435, 8.63, 1846),
    _active(23, "reduced", {"Ep": 1.50, "rho": 1.0}, "7.3", 0.031, 0.2399, 8.95, 1845),
    _active(24, "complete", {**_c(), "rho": 0.2}, "7.3", 0.057, 0.2423, 8.56, 2307),
    # Table 7.4 (numbers lost in the OCR): settings reconstructed from Section 7.4 and Figures 7.16-7.18.
    ThesisRun(25, "simplified_complete", _c(Ep=PASSIVE_EP), None, "passive", "7.4"),
    ThesisRun(26, "simplified_complete", _c(), BURST, "active", "7.4", compare_with=8),
    ThesisRun(28, "simplified_complete", _c(Ep=PASSIVE_EP), None, "passive_slack", "7.4", compare_with=29),
    ThesisRun(29, "complete", _c(Ep=PASSIVE_EP), None, "passive_slack", "7.4", compare_with=28),
    ThesisRun(30, "simplified_complete", {**_c(), "rho": 1.0}, BURST, "active", "7.4", compare_with=22),
    ThesisRun(31, "simplified_complete", {**_c(), "rho": 0.2}, BURST, "active", "7.4", compare_with=24),
]

RUNS: Mapping[int, ThesisRun] = MappingProxyType({r.number: r for r in _RUNS})
"""Every run by number: 1–24 with table values, 25, 26, 28–31 reconstructed (no values)."""

TABLE_RUNS: tuple[int, ...] = tuple(n for n, r in RUNS.items() if r.values)
"""Runs with thesis table values (1–24)."""


def default_method() -> str:
    """:func:`dynamics.simulate`'s default integrator, read from its signature."""
    return str(inspect.signature(simulate).parameters["method"].default)


def get_run(number: int) -> ThesisRun:
    """The run with this number; ``KeyError`` naming the valid numbers otherwise."""
    try:
        return RUNS[number]
    except KeyError:
        known = ", ".join(str(n) for n in RUNS)
        raise KeyError(f"unknown thesis run {number}; runs: {known}") from None


def run_thesis(number: int, **simulate_options: Any) -> tuple[ThesisRun, Trajectory]:
    """Simulate thesis run ``number`` (options such as ``method=`` go to :func:`dynamics.simulate`)."""
    run = get_run(number)
    p = run.params
    traj = simulate(run.model, p, run.control, run.duration, run.x0(p), **simulate_options)
    return run, traj
