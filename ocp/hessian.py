"""The exact Hessian of a transcription's Lagrangian assembled point by point (``IpoptSettings.hessian =
"exact-structured"``).

The Lagrangian of a fixed-final-time transcription whose only constraints are the collocation defects is

    L(w) = σ·J(w) + λᵀ·vec((X·A − (F·B) ∘ H) / S),

with ``F`` the dynamics at the collocation points (:mod:`ocp.collocation`). ``X·A`` is linear and ``H`` constant, so
its curvature is ``σ·∇²J − Σ_c ∇²(ν_cᵀ f(x_c, u_c))`` with ``ν = (Λ ∘ H / S)·Bᵀ`` (``Λ`` the multipliers as a
matrix): one small Hessian of ``νᵀ f`` per point. That Hessian is built once in SX for one point and mapped, and a
constant sparse matrix adds the points' entries (scaled to the NLP's variables) into the NLP's upper triangle;
CasADi's own exact Hessian differentiates the whole expanded NLP instead, whose build took 2 s at ``N = 200``
(docs/decisions.md#tracking-speed). Same Hessian, to rounding.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sps

from dynamics import ode_function

from .collocation import Transcription, _sparse


def applies(trans: Transcription) -> bool:
    """Whether :func:`lagrangian_hessian` handles ``trans``: a fixed final time and the defects as the only
    constraints (no free-time links, path or terminal constraints)."""
    n_dyn = trans.g_blocks["dynamics"].stop
    return trans.step_index is None and n_dyn == trans.lbg.size


def _point_hessian(trans: Transcription) -> tuple[ca.Function, np.ndarray, np.ndarray]:
    """``(x, u, ν) -> upper-triangle nonzeros of ∇²_z(νᵀ f(x, u))``, ``z = (x, u)``, and their local rows and
    columns in ``z``."""
    model, problem = trans.problem.model, trans.problem
    ns, nu = model.n_states, model.n_inputs
    f = ode_function(model, problem.smoothing)
    x, u, nu_ = ca.SX.sym("x", ns), ca.SX.sym("u", nu), ca.SX.sym("nu", ns)
    z = ca.vertcat(x, u)
    h = ca.triu(ca.hessian(ca.dot(nu_, f(x, u, ca.DM(problem.params.vector()))), z)[0])
    sp = h.sparsity()
    rows, cols = (np.array(v, dtype=int) for v in sp.get_triplet())
    return ca.Function("point_hessian", [x, u, nu_], [h.nz[:]]), rows, cols


def lagrangian_hessian(trans: Transcription) -> ca.Function:
    """The Hessian of ``trans``' Lagrangian, upper triangle, as the ``hess_lag`` function of CasADi's IPOPT
    interface (inputs ``x``, ``p``, ``lam_f``, ``lam_g``); ``trans`` must satisfy :func:`applies`."""
    if not applies(trans):
        raise ValueError("the point-by-point Hessian needs a fixed final time and defects as the only constraints")
    problem, model = trans.problem, trans.problem.model
    ns, nu = model.n_states, model.n_inputs
    N = trans.n_intervals
    w = trans.nlp["x"]
    n_w = int(w.numel())
    lam_f, lam_g, p = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", trans.lbg.size), ca.MX.sym("p", 0)
    cols, ks, _, B, def_k = trans.scheme.defect_matrices(N)
    steps = float(problem.final_time) * trans.layout.array()
    scale = model.state_scale
    # ν = M·Bᵀ with M = −Λ ∘ h_{k(d)} / S (the dynamics enter the defects with a minus sign)
    weights = -np.outer(1.0 / scale, steps[def_k])
    Lam = ca.reshape(lam_g, ns, int(def_k.size))
    Bt = sps.csc_matrix(sps.csc_matrix(B).T)
    Nu = ca.mtimes(Lam * ca.DM(weights), _sparse(Bt))
    # the points' states and inputs in physical units
    wx = w[trans.state_index[:, cols].T.ravel().tolist()]
    X = ca.reshape(wx, ns, int(cols.size)) * ca.repmat(ca.DM(scale), 1, int(cols.size))
    wu = w[trans.control_index[:, ks].T.ravel().tolist()]
    U = ca.reshape(wu, nu, int(cols.size)) * ca.repmat(ca.DM(trans.input_scale[ks]).T, nu, 1)
    hf, lr, lc = _point_hessian(trans)
    blocks = hf.map(int(cols.size), "serial")(X, U, Nu)  # (nnz_local, n_points)
    # where each local entry goes in w, and its scale d_a·d_b (w = z / d)
    n_local = lr.size
    index = np.vstack([trans.state_index[:, cols], trans.control_index[:, ks]])  # (ns + nu, n_points)
    d = np.vstack([np.repeat(scale[:, None], cols.size, axis=1), np.repeat(trans.input_scale[ks][None, :], nu, 0)])
    ga, gb = index[lr, :], index[lc, :]
    coef = d[lr, :] * d[lc, :]
    rows, colsg = np.minimum(ga, gb).T.ravel(), np.maximum(ga, gb).T.ravel()
    # the objective's own curvature, symbolic in w (the NLP's scaled objective)
    hj = ca.triu(ca.hessian(trans.nlp["f"], w)[0])
    hj_rows, hj_cols = (np.array(v, dtype=int) for v in hj.sparsity().get_triplet())
    all_rows = np.concatenate([rows, hj_rows])
    all_cols = np.concatenate([colsg, hj_cols])
    keys = all_cols * n_w + all_rows  # column-major order, CasADi's
    unique, position = np.unique(keys, return_inverse=True)
    sparsity = ca.Sparsity.triplet(n_w, n_w, (unique % n_w).tolist(), (unique // n_w).tolist())
    n_points = cols.size
    P = sps.csc_matrix(
        (coef.T.ravel(), (position[: rows.size], np.arange(n_local * n_points))),
        shape=(unique.size, n_local * n_points),
    )
    Q = sps.csc_matrix(
        (np.ones(hj_rows.size), (position[rows.size :], np.arange(hj_rows.size))), shape=(unique.size, hj_rows.size)
    )
    nz = ca.mtimes(_sparse(P), ca.vec(blocks)) + lam_f * ca.mtimes(_sparse(Q), hj.nz[:])
    H = ca.MX(sparsity, nz)
    return ca.Function("nlp_hess_l", [w, p, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])


def hessian_options(trans: Transcription, hessian: str) -> dict[str, Any]:
    """The ``nlpsol`` options of ``hessian``: ``{"hess_lag": ...}`` for ``exact-structured`` when it applies,
    nothing otherwise (CasADi's own exact Hessian, or L-BFGS)."""
    if hessian == "exact-structured" and applies(trans):
        return {"hess_lag": lagrangian_hessian(trans)}
    return {}
