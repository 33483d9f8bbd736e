"""Model parameters: one frozen dataclass with the thesis values (spec, Tables 2.1, 3.1, 4.1).

Constants that exist only to make a curve continuous are derived, never typed twice:
``Ftc = (kt - kti)/kte`` (makes Kt continuous, 3.2), ``ltc = lt(Ftc)`` (makes Ft(lt) continuous, 4.23; the
printed 0.3185 m would leave a 1.27 N jump, we use the continuous 0.318498 m), ``Fmc = Fp(lmc)`` (3.3) and
``kadj`` (5.16). They are properties, written with CasADi-compatible operations so that the same formulas hold
for a :class:`SymbolicParameters` vector inside an optimiser.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca

from . import components as C


def _f(default: float, unit: str, source: str, doc: str, low: float = 0.0, strict: bool = True) -> Any:
    """A parameter field carrying its unit, source and allowed range in its metadata."""
    return field(
        default=default,
        metadata={"unit": unit, "source": source, "doc": doc, "low": low, "strict": strict},
    )


class _Derived:
    """Continuity constants derived from the free parameters (shared by numeric and symbolic parameters)."""

    Fmax: Any
    kte: Any
    kti: Any
    kt: Any
    lts: Any
    kmi: Any
    kme: Any
    lmc: Any
    lms: Any

    @property
    def Ftc(self) -> Any:
        """Force where the tendon becomes linear [N]: ``kte·Ftc + kti = kt`` (spec 3.2)."""
        return (self.kt - self.kti) / self.kte

    @property
    def ltc(self) -> Any:
        """Length where the tendon becomes linear [m]: ``Ft(ltc) = Ftc`` (spec 4.23, continuous value)."""
        return self.lts + C.tendon_toe_stretch(self.Ftc, self)

    @property
    def Fmc(self) -> Any:
        """Parallel elastic force at ``lmc`` [N] (spec 3.3, makes Fp continuous)."""
        return C.parallel_exponential(self.lmc - self.lms, self)

    @property
    def kadj(self) -> Any:
        """Offset making ``lt(Ft)`` continuous at ``Ftc`` [m] (spec 5.16, ≈ 0.000683)."""
        return self.ltc - self.lts - self.Ftc / self.kt


@dataclass(frozen=True)
class KneeParameters(_Derived):
    """All parameters of the four knee models, SI units, thesis values as defaults.

    ``rho = inf`` switches series-elastic modulation off (``exp(a/ρ) = 1``, spec 7.1).
    Validation names the field and its allowed range.
    """

    Fmax: float = _f(3913.0, "N", "Table 2.1", "maximum isometric force (quadriceps average)")
    w: float = _f(0.643, "-", "Appendix", "width of the force-length curve")
    lmopt: float = _f(0.0959, "m", "Table 2.1", "optimal fibre length")
    Vmax: float = _f(0.5179, "m/s", "Table 2.1", "maximum shortening velocity")
    tau_act: float = _f(0.0012, "s", "Table 2.1", "activation time constant")
    tau_deact: float = _f(0.012, "s", "Table 2.1", "deactivation time constant")
    kte: float = _f(3022.0, "1/m", "Table 3.1", "tendon exponential shape")
    kti: float = _f(31140.0, "N/m", "Table 3.1", "tendon spring constant (toe region)")
    kt: float = _f(635540.0, "N/m", "Table 3.1", "tendon spring constant (linear region)")
    lts: float = _f(0.3175, "m", "Table 3.1", "tendon slack length")
    kc: float = _f(5.0, "N/m", "Table 3.1", "tendon resistance to compression (complete model)")
    kmi: float = _f(487.5, "N/m", "Table 3.1", "parallel spring constant (exponential region)")
    kme: float = _f(90.4, "1/m", "Table 3.1", "parallel exponential shape")
    km: float = _f(5000.0, "N/m", "Table 3.1", "parallel spring constant (linear region)")
    lms: float = _f(0.0959, "m", "Table 3.1", "passive muscle slack length")
    lmc: float = _f(0.125, "m", "Table 3.1", "length where the parallel spring becomes linear")
    Bm: float = _f(257.1, "N*s/m", "Table 3.1", "parallel damping", strict=False)
    k1: float = _f(10.5, "N*m", "Table 3.1", "joint torque near extension", strict=False)
    k2: float = _f(5.9, "1/rad", "Table 3.1", "joint torque shape near extension", strict=False)
    k3: float = _f(3.1, "N*m", "Table 3.1", "joint torque in deep flexion", strict=False)
    k4: float = _f(11.8, "1/rad", "Table 3.1", "joint torque shape in deep flexion", strict=False)
    phi1: float = _f(0.09, "rad", "Table 3.1", "angle where the extension torque begins to rise", low=-math.inf)
    phi2: float = _f(2.5, "rad", "Table 3.1", "angle where the flexion torque begins to rise", low=-math.inf)
    Ep: float = _f(1.50, "N*m*s/rad", "Table 3.1", "joint damping (thesis passive runs: 0.70)", strict=False)
    Mm: float = _f(0.95, "kg", "Table 4.1", "quadriceps mass")
    m: float = _f(4.88, "kg", "Table 4.1", "lower-leg mass")
    rcm: float = _f(0.264, "m", "Table 4.1", "joint axis to centre of mass")
    rp: float = _f(0.033, "m", "Table 4.1", "patella pulley radius")
    l0: float = _f(0.3616, "m", "Table 4.1", "path length at full extension")
    J: float = _f(0.1832, "kg*m^2", "Table 4.1", "lower-leg moment of inertia")
    g: float = _f(9.8, "m/s^2", "Table 4.1", "gravity", strict=False)
    c: float = _f(0.01, "-", "Section 5", "reduced model's activation threshold for the passive branch")
    rho: float = _f(math.inf, "-", "Section 7.3", "series-elastic modulation rho (both tendons); inf = off")
    # the hamstrings (the antagonist, off unless a model is built with antagonist=True): lumped from OpenSim's
    # gait2392 (Delp et al. 1990), Ward et al. 2009 and the quadriceps' curves normalised by Fmax and lengths
    Fmax_h: float = _f(2333.0, "N", "gait2392 H:Q ratio x Fmax", "hamstrings maximum isometric force")
    w_h: float = _f(0.643, "-", "as the quadriceps", "hamstrings width of the force-length curve")
    lmopt_h: float = _f(0.1243, "m", "gait2392", "hamstrings optimal fibre length")
    Vmax_h: float = _f(0.671, "m/s", "Winters & Stark rule", "hamstrings maximum shortening velocity")
    tau_act_h: float = _f(0.0012, "s", "as the quadriceps", "hamstrings activation time constant")
    tau_deact_h: float = _f(0.012, "s", "as the quadriceps", "hamstrings deactivation time constant")
    kte_h: float = _f(3503.0, "1/m", "normalised quadriceps tendon", "hamstrings tendon exponential shape")
    kti_h: float = _f(21523.0, "N/m", "normalised quadriceps tendon", "hamstrings tendon spring (toe region)")
    kt_h: float = _f(439258.0, "N/m", "normalised quadriceps tendon", "hamstrings tendon spring (linear region)")
    lts_h: float = _f(0.2739, "m", "gait2392", "hamstrings tendon slack length")
    kc_h: float = _f(5.0, "N/m", "as the quadriceps", "hamstrings tendon resistance to compression")
    kmi_h: float = _f(224.3, "N/m", "normalised quadriceps spring", "hamstrings parallel spring (exponential)")
    kme_h: float = _f(69.75, "1/m", "normalised quadriceps spring", "hamstrings parallel exponential shape")
    km_h: float = _f(2300.0, "N/m", "normalised quadriceps spring", "hamstrings parallel spring (linear)")
    lms_h: float = _f(0.1243, "m", "lms_h = lmopt_h", "hamstrings passive muscle slack length")
    lmc_h: float = _f(0.1620, "m", "quadriceps' lmc/lmopt", "hamstrings length where the parallel spring is linear")
    Bm_h: float = _f(118.3, "N*s/m", "Bm*Vmax/Fmax held", "hamstrings parallel damping", strict=False)
    Mm_h: float = _f(0.43, "kg", "Ward et al. 2009", "hamstrings mass")
    r_h: float = _f(0.0342, "m", "gait2392 seated, mean 0-90 deg", "hamstrings moment arm (flexing)")
    l0_h: float = _f(0.4519, "m", "l0_h - r_h*pi/2 = lmopt_h + lts_h", "hamstrings path length at full extension")

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise TypeError(f"KneeParameters.{f.name} must be a number, got {value!r}")
            value = float(value)
            object.__setattr__(self, f.name, value)
            low, strict, unit = f.metadata["low"], f.metadata["strict"], f.metadata["unit"]
            if math.isnan(value) or (value == math.inf and f.name != "rho") or value == -math.inf:
                raise ValueError(f"KneeParameters.{f.name} must be finite, got {value}")
            if strict and not value > low:
                raise ValueError(f"KneeParameters.{f.name} must be > {low:g} {unit}, got {value:g}")
            if not strict and not value >= low:
                raise ValueError(f"KneeParameters.{f.name} must be >= {low:g} {unit}, got {value:g}")
        if not self.lmc > self.lms:
            raise ValueError(f"KneeParameters.lmc must be > lms = {self.lms:g} m, got {self.lmc:g}")
        if not self.phi2 > self.phi1:
            raise ValueError(f"KneeParameters.phi2 must be > phi1 = {self.phi1:g} rad, got {self.phi2:g}")
        if not self.kt > self.kti:
            raise ValueError(f"KneeParameters.kt must be > kti = {self.kti:g} N/m, got {self.kt:g}")
        if not self.c < 1.0:
            raise ValueError(f"KneeParameters.c must be in (0, 1), got {self.c:g}")
        if not self.lmc_h > self.lms_h:
            raise ValueError(f"KneeParameters.lmc_h must be > lms_h = {self.lms_h:g} m, got {self.lmc_h:g}")
        if not self.kt_h > self.kti_h:
            raise ValueError(f"KneeParameters.kt_h must be > kti_h = {self.kti_h:g} N/m, got {self.kt_h:g}")

    # --- conveniences -------------------------------------------------------------------------------
    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Field names in declaration order (the order of :meth:`vector`)."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def unit(cls, name: str) -> str:
        """Unit of a parameter, e.g. ``KneeParameters.unit("Bm") == "N*s/m"``."""
        for f in dataclasses.fields(cls):
            if f.name == name:
                return f.metadata["unit"]
        raise KeyError(f"unknown parameter {name!r}; known: {', '.join(cls.names())}")

    @staticmethod
    def symbolic(kind: type = ca.SX) -> tuple[Any, SymbolicParameters]:
        """A CasADi symbol vector of the parameters and the same names bound to its entries."""
        return SymbolicParameters.symbol(kind)

    def vector(self) -> list[float]:
        """Values in field order, for the parametric CasADi functions."""
        return [getattr(self, n) for n in self.names()]

    def replace(self, **changes: float) -> KneeParameters:
        """A copy with some fields changed (validated); unknown names raise ``KeyError``."""
        unknown = sorted(set(changes) - set(self.names()))
        if unknown:
            raise KeyError(f"unknown parameter {unknown[0]!r}; known: {', '.join(self.names())}")
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float]:
        return {n: getattr(self, n) for n in self.names()}

    def changes(self) -> dict[str, float]:
        """Fields that differ from the thesis defaults."""
        base = KneeParameters()
        return {n: v for n, v in self.as_dict().items() if v != getattr(base, n)}


PASSIVE_EP = 0.70
"""Joint damping of the thesis' passive runs [N·m·s/rad] (Table 7.1)."""


HAMSTRINGS_NAMES = (
    "Fmax", "w", "lmopt", "Vmax", "tau_act", "tau_deact", "kte", "kti", "kt", "lts", "kc",
    "kmi", "kme", "km", "lms", "lmc", "Bm", "Mm", "l0",
)  # fmt: skip
"""The quadriceps parameters that have a hamstrings counterpart ``<name>_h`` (plus ``rp``, whose counterpart is the
flexing moment arm ``r_h``)."""


class Hamstrings(_Derived):
    """The parameters seen by the hamstrings: each muscle and tendon name reads its ``_h`` value, ``rp`` reads
    ``−r_h`` (the hamstrings' path ``l0_h − r_h·φ`` shortens as the knee flexes) and every other name (joint, ``c``,
    ``rho``) the shared value; the derived constants follow by the same continuity rules. So the hamstrings are the
    quadriceps' component equations with other numbers, never a second copy of an equation."""

    def __init__(self, p: Any) -> None:
        self._p = p

    def __getattr__(self, name: str) -> Any:
        if name in HAMSTRINGS_NAMES:
            return getattr(self._p, f"{name}_h")
        if name == "rp":
            return -self._p.r_h
        return getattr(self._p, name)


class SymbolicParameters(_Derived):
    """The same parameter names bound to entries of a CasADi symbol vector (for parametric functions)."""

    def __init__(self, vector: ca.SX | ca.MX) -> None:
        for i, name in enumerate(KneeParameters.names()):
            setattr(self, name, vector[i])

    @staticmethod
    def symbol(kind: type = ca.SX) -> tuple[Any, SymbolicParameters]:
        vec = kind.sym("p", len(KneeParameters.names()))
        return vec, SymbolicParameters(vec)
