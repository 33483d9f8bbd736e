"""KneeParameters: validation names the field and its range; derived continuity constants (spec tables)."""

import dataclasses
import math

import casadi as ca
import pytest

from dynamics import KneeParameters
from dynamics.parameters import SymbolicParameters

FIELDS = [f for f in dataclasses.fields(KneeParameters)]
STRICT = [f.name for f in FIELDS if f.metadata["strict"] and f.metadata["low"] == 0.0]
NON_NEGATIVE = [f.name for f in FIELDS if not f.metadata["strict"]]
ALL = [f.name for f in FIELDS]


def test_field_classes_are_as_documented():
    # The >= 0 fields are the ones that may be switched off; phi1, phi2 are unbounded angles.
    assert sorted(NON_NEGATIVE) == sorted(["Bm", "Ep", "k1", "k2", "k3", "k4", "g", "Bm_h"])
    assert set(ALL) - set(STRICT) - set(NON_NEGATIVE) == {"phi1", "phi2"}
    assert len(ALL) == 33 + 20  # the thesis' 33 and the hamstrings' 20 (spec antagonist.md)


@pytest.mark.parametrize("name", STRICT)
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_strictly_positive_fields_reject_zero_and_negative(name, value):
    with pytest.raises(ValueError, match=rf"KneeParameters\.{name} must be > 0 .*got {value:g}"):
        KneeParameters(**{name: value})


@pytest.mark.parametrize("name", NON_NEGATIVE)
def test_non_negative_fields_reject_negative_and_accept_zero(name):
    with pytest.raises(ValueError, match=rf"KneeParameters\.{name} must be >= 0 .*got -0\.5"):
        KneeParameters(**{name: -0.5})
    assert getattr(KneeParameters(**{name: 0.0}), name) == 0.0


@pytest.mark.parametrize("name", ALL)
def test_nan_is_rejected(name):
    with pytest.raises(ValueError, match=rf"KneeParameters\.{name} must be finite"):
        KneeParameters(**{name: math.nan})


@pytest.mark.parametrize("name", [n for n in ALL if n != "rho"])
@pytest.mark.parametrize("value", [math.inf, -math.inf])
def test_infinity_is_rejected_except_rho(name, value):
    with pytest.raises(ValueError, match=rf"KneeParameters\.{name} must be finite"):
        KneeParameters(**{name: value})


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("value", ["1.0", None, True, [1.0]])
def test_non_number_raises_type_error(name, value):
    with pytest.raises(TypeError, match=rf"KneeParameters\.{name} must be a number"):
        KneeParameters(**{name: value})


def test_integers_are_stored_as_floats():
    p = KneeParameters(Fmax=4000, Bm=0)
    assert type(p.Fmax) is float and p.Fmax == 4000.0
    assert type(p.Bm) is float and p.Bm == 0.0


@pytest.mark.parametrize("lmc", [0.0959, 0.09])
def test_lmc_must_exceed_lms(lmc):
    with pytest.raises(ValueError, match=r"KneeParameters\.lmc must be > lms = 0\.0959 m"):
        KneeParameters(lmc=lmc)


@pytest.mark.parametrize("c", [1.0, 1.5])
def test_c_must_be_below_one(c):
    with pytest.raises(ValueError, match=r"KneeParameters\.c must be in \(0, 1\)"):
        KneeParameters(c=c)


def test_phi2_must_exceed_phi1():
    with pytest.raises(ValueError, match=r"KneeParameters\.phi2 must be > phi1"):
        KneeParameters(phi2=0.09)
    assert KneeParameters(phi1=-0.5).phi1 == -0.5  # angles may be negative


def test_kt_must_exceed_kti():
    with pytest.raises(ValueError, match=r"KneeParameters\.kt must be > kti"):
        KneeParameters(kt=31140.0)


# --- derived constants (spec: Ftc 200 N, ltc 0.318498 m continuous value, Fmc 69.4723 N, kadj ≈ 0.000683 m) ---


def test_ftc_makes_tendon_stiffness_continuous(params):
    assert params.Ftc == 200.0
    assert params.kte * params.Ftc + params.kti == pytest.approx(params.kt, rel=1e-15)


def test_ltc_is_the_continuous_value(params):
    assert params.ltc == pytest.approx(0.318498, abs=5e-7)
    # The exponential branch at the printed 0.3185 m overshoots Ftc by the spec's 1.27 N jump.
    overshoot = params.kti / params.kte * (math.exp(params.kte * (0.3185 - params.lts)) - 1.0) - params.Ftc
    assert overshoot == pytest.approx(1.27, abs=0.01)


def test_fmc_and_kadj(params):
    assert params.Fmc == pytest.approx(69.4723, abs=5e-5)
    assert params.kadj == pytest.approx(0.000683, abs=5e-7)


def test_derived_constants_follow_the_free_parameters():
    p = KneeParameters(kt=2 * 635540.0 - 31140.0)  # kt - kti doubles, so Ftc doubles
    assert p.Ftc == pytest.approx(400.0, rel=1e-14)


def test_symbolic_parameters_give_the_same_derived_constants(params):
    vec, sp = SymbolicParameters.symbol(ca.SX)
    f = ca.Function("derived", [vec], [sp.Ftc, sp.ltc, sp.Fmc, sp.kadj])
    got = [float(v) for v in f(params.vector())]
    assert got == pytest.approx([params.Ftc, params.ltc, params.Fmc, params.kadj], rel=1e-14)


# --- conveniences ---


def test_rho_defaults_to_inf_meaning_off(params):
    assert params.rho == math.inf
    assert KneeParameters(rho=0.2).rho == 0.2


def test_replace_unknown_name_raises_key_error(params):
    with pytest.raises(KeyError, match="unknown parameter 'Bmm'"):
        params.replace(Bmm=1.0)


def test_replace_validates_and_copies(params):
    q = params.replace(Bm=0.0, Ep=0.7)
    assert (q.Bm, q.Ep, params.Bm, params.Ep) == (0.0, 0.7, 257.1, 1.5)
    assert q.changes() == {"Bm": 0.0, "Ep": 0.7}
    assert params.changes() == {}
    with pytest.raises(ValueError, match=r"KneeParameters\.Fmax must be > 0"):
        params.replace(Fmax=-1.0)


def test_vector_follows_names_and_units(params):
    assert len(params.vector()) == len(KneeParameters.names())
    assert params.vector()[KneeParameters.names().index("Fmax")] == 3913.0
    assert KneeParameters.unit("Bm") == "N*s/m"
    with pytest.raises(KeyError):
        KneeParameters.unit("nope")
