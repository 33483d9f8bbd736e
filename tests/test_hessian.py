"""The point-by-point exact Hessian (ocp.hessian) equals CasADi's Hessian of the same Lagrangian, and applies only
to fixed-final-time transcriptions constrained by their defects alone."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ocp import CollocationOptions, UniformMesh
from ocp.collocation import transcribe
from ocp.hessian import applies, lagrangian_hessian
from problems.min_time import min_time_extension
from problems.track import synthetic_motion, track_motion, tracking_guess, tracking_options


@pytest.mark.parametrize(
    ("model", "scheme"), [("minimal", "lgr"), ("complete", "hermite-simpson"), ("reduced", "trapezoidal")]
)
def test_point_hessian_is_casadis(model: str, scheme: str) -> None:
    synth = synthetic_motion("plateau", model, rate=100.0, duration=0.3)
    problem = track_motion(model, synth.motion.t, synth.motion.phi)
    trans = transcribe(problem, tracking_options(problem, 12, scheme=scheme))
    assert applies(trans)
    w = trans.nlp["x"]
    sigma, lam = ca.MX.sym("sigma"), ca.MX.sym("lam", trans.lbg.size)
    lagrangian = sigma * trans.nlp["f"] + ca.dot(lam, trans.nlp["g"])
    reference = ca.Function("h", [w, sigma, lam], [ca.triu(ca.hessian(lagrangian, w)[0])])
    rng = np.random.default_rng(0)
    g0 = tracking_guess(problem).make(trans, None)
    x = trans.pack(g0.X, g0.U, g0.T) + 1e-3 * rng.standard_normal(trans.lbx.size)
    lam_g = rng.standard_normal(trans.lbg.size)
    got = np.array(ca.densify(lagrangian_hessian(trans)(x, ca.DM(0, 1), 2.5, lam_g)))
    want = np.array(ca.densify(reference(x, 2.5, lam_g)))
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))  # measured 2e-16 relative


def test_free_final_time_keeps_casadis_hessian() -> None:
    trans = transcribe(min_time_extension("minimal"), CollocationOptions(n_intervals=10, mesh=UniformMesh()))
    assert not applies(trans)
    with pytest.raises(ValueError, match="fixed final time"):
        lagrangian_hessian(trans)
