"""The opty benchmark's CasADi-to-SymPy converter reproduces every model's ``ode_function``.

The converter lives in ``benchmarks/`` beside the script that uses it, which imports it by its bare name from
its own directory; this file puts that directory on ``sys.path`` so the module is imported under the same name,
without turning ``benchmarks`` into an installed package. SymPy is the benchmark's optional extra: skipped
without it.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
import pytest

from dynamics import MODELS, KneeParameters, Smoothing, ode_function

sm = pytest.importorskip("sympy")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from casadi_to_sympy import COVERED_OPS, UnsupportedOperation, casadi_to_sympy  # noqa: E402

REL_TOL = 1e-12
"""Both sides are double-precision evaluations of the same expression graph; they differ only by rounding where
SymPy's canonical form reorders a sum or product or folds constants differently. Relative to each component's
largest magnitude over the sample points: pointwise, a component that crosses zero has no relative error (the
reduced model's ``Ft_dot`` is 0 or 3e-6 N/s at points near rest, where its terms are ~1e3)."""

SAMPLES = 20


def symbolic_inputs(f: ca.Function, p: KneeParameters) -> tuple[list[Any], list[Any]]:
    """The converter's inputs for ``f(x, <input vector>, p)``, read by name and size from ``f``: SymPy symbols for
    the states and the input vector, the parameters as numbers; and the symbols alone (for lambdify)."""
    values, symbols = [], []
    for i in range(f.n_in()):
        name = f.name_in(i)
        if name == "p":
            values.append(p.vector())
            continue
        syms = list(sm.symbols(f"{name}_0:{f.size1_in(i)}", real=True))
        values.append(syms)
        symbols.append(syms)
    return values, symbols


def sample_points(f: ca.Function, x_rest: np.ndarray, rng: np.random.Generator) -> list[np.ndarray]:
    """``SAMPLES`` columns per non-parameter input: states at rest plus normal perturbations of 1 % of
    ``max(1, |x|)`` (they reach into the smoothing windows around rest), inputs uniform in [0, 1]."""
    out = []
    for i in range(f.n_in()):
        if f.name_in(i) == "p":
            continue
        if f.name_in(i) == "x":
            spread = 0.01 * np.maximum(1.0, np.abs(x_rest))
            out.append(x_rest[:, None] + spread[:, None] * rng.standard_normal((x_rest.size, SAMPLES)))
        else:
            out.append(rng.uniform(0.0, 1.0, (f.size1_in(i), SAMPLES)))
    return out


@pytest.mark.parametrize("smoothed", [True, False], ids=["smoothed", "exact"])
@pytest.mark.parametrize("model_name", sorted(MODELS))
def test_converted_model_matches_casadi(model_name: str, smoothed: bool) -> None:
    """At 20 random points near rest the SymPy right-hand side (lambdified with numpy) equals ``ode_function``."""
    model, p = MODELS[model_name], KneeParameters()
    f = ode_function(model, Smoothing() if smoothed else None)
    values, symbols = symbolic_inputs(f, p)
    (xdot,) = casadi_to_sympy(f, values)
    g = sm.lambdify(symbols, list(xdot), "numpy", cse=True)
    points = sample_points(f, np.asarray(model.rest_state(p), dtype=float), np.random.default_rng(12))
    ref = np.asarray(f.map(SAMPLES)(*points, p.vector()))
    with np.errstate(all="ignore"):  # numpy's select evaluates the unselected pieces too
        got = np.array([np.broadcast_to(np.asarray(v, dtype=float), (SAMPLES,)) for v in g(*points)])
    assert np.all(np.isfinite(ref))
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    assert np.all(np.abs(got - ref) <= REL_TOL * scale), np.max(np.abs(got - ref) / scale)


def _all_ops() -> tuple[ca.Function, list[str]]:
    """One SX function whose instructions use every covered operation, on arguments inside their domains."""
    x, y = ca.SX.sym("x"), ca.SX.sym("y")  # evaluated at x in (0.2, 0.8), y in (1.2, 1.8)
    c = ca.sin(x) < y  # a comparison used as a number and as a condition
    exprs = [
        x + y, x - y, x * y, x / y, -x, ca.exp(x), ca.log(y), y**x, ca.constpow(x, 2.5), ca.sqrt(y), x * x, 2 * x,
        1 / y,
        ca.fabs(x - y), ca.sign(x - y), ca.fmin(x, y), ca.fmax(x, y), ca.if_else(x < 0.5, x, y), x <= y, x == y,
        x != y, ca.logic_not(x < 0.5), ca.logic_and(x < 0.5, y > 1.5), ca.logic_or(x < 0.5, y > 1.5), c * x,
        ca.sin(x), ca.cos(x), ca.tan(x), ca.asin(x), ca.acos(x), ca.atan(x), ca.sinh(x), ca.cosh(x), ca.tanh(x),
        ca.asinh(x), ca.acosh(y), ca.atanh(x), ca.erf(x), ca.atan2(x, y), ca.hypot(x, y), ca.log1p(x),
        ca.expm1(x),
    ]  # fmt: skip
    f = ca.Function("all_ops", [x, y], [ca.vertcat(*exprs)])
    used = {name for name in dir(ca) if name.startswith("OP_")}
    used = {n for n in used if any(f.instruction_id(k) == getattr(ca, n) for k in range(f.n_instructions()))}
    return f, sorted(used)


def test_every_covered_operation_is_translated() -> None:
    """Each covered operation, symbolic and folded from numbers, evaluates as CasADi does (``REL_TOL`` pointwise:
    no cancellation here)."""
    f, used = _all_ops()
    assert set(COVERED_OPS) - set(used) == {"OP_ASSIGN"}, sorted(set(COVERED_OPS) - set(used))  # CasADi emits
    # OP_ASSIGN only in some copies of a value; its translation is the identity
    xs, ys = sm.Symbol("x", real=True), sm.Symbol("y", real=True)
    (sym,) = casadi_to_sympy(f, [[xs], [ys]])
    g = sm.lambdify([xs, ys], list(sym), ["scipy", "numpy"])
    for x, y in np.random.default_rng(3).uniform([0.2, 1.2], [0.8, 1.8], (SAMPLES, 2)):
        ref = np.asarray(f(x, y)).ravel()
        got = np.array([float(v) for v in g(x, y)])
        (folded,) = casadi_to_sympy(f, [[x], [y]])  # every operand a number: folded in double precision
        assert np.all(np.abs(got - ref) <= REL_TOL * np.abs(ref)), np.abs(got - ref)
        folded_values = np.array([float(v) for v in folded])
        assert np.all(np.abs(folded_values - ref) <= REL_TOL * np.abs(ref)), np.abs(folded_values - ref)


def test_mx_function_is_expanded() -> None:
    """An MX function is expanded to SX before the walk: ``sin(x)·y`` comes back as that expression."""
    x, y = ca.MX.sym("x"), ca.MX.sym("y")
    f = ca.Function("f", [x, y], [ca.sin(x) * y])
    xs, ys = sm.symbols("x y", real=True)
    (out,) = casadi_to_sympy(f, [[xs], [ys]])
    assert sm.simplify(out[0] - sm.sin(xs) * ys) == 0


def test_uncovered_operation_is_named() -> None:
    """``floor`` has no translation: the error names CasADi's operation."""
    x = ca.SX.sym("x")
    with pytest.raises(UnsupportedOperation, match="OP_FLOOR"):
        casadi_to_sympy(ca.Function("f", [x], [ca.floor(x) + math.pi]), [[sm.Symbol("x")]])
