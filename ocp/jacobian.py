"""The NLP functions of a transcription, built once and reused by any later solve of the same NLP.

Building the constraint Jacobian's expression graph is most of a solver's set-up (about 0.5 of 0.65 s on the
complete model at N = 100). The guard's re-solve, and each refinement round's guard, transcribe an NLP with the same
expressions as the solve before them, only with other bounds (``φ ≥ δ`` is a variable bound), so the NLP function
and its Jacobian built for the first are handed to CasADi's IPOPT interface for the second (the oracle, and its
``jac_g`` option). Both are CasADi's own constructions (the expanded NLP and its ``jac:g:x`` factory), so the
iterates are the same to the last bit (docs/decisions.md#jacobian-reuse).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from typing import Any

import casadi as ca

CACHE_SIZE = 2
"""NLPs whose functions are kept: the last solve's and the one before (a solve and its guard re-solve need one)."""

_cache: OrderedDict[tuple[str, bool], tuple[ca.Function, ca.Function]] = OrderedDict()


def nlp_functions(nlp: dict[str, Any], expand: bool) -> tuple[ca.Function, ca.Function]:
    """The NLP ``nlp`` (``x``, ``f``, ``g``) as CasADi's ``nlpsol`` builds it: its oracle (inputs ``x``, ``p``;
    outputs ``f``, ``g``; expanded to SX when ``expand``) and the oracle's ``nlp_jac_g`` (outputs ``g`` and
    ``jac:g:x``); taken from the cache when an NLP with the same expressions (the same serialised graph) was built
    before."""
    x = nlp["x"]
    fun = ca.Function("nlp", [x, type(x)(0, 1)], [nlp["f"], nlp["g"]], ["x", "p"], ["f", "g"])
    key = (hashlib.sha256(fun.serialize().encode()).hexdigest(), expand)
    built = _cache.get(key)
    if built is None:
        oracle = fun.expand() if expand else fun
        built = oracle, oracle.factory("nlp_jac_g", ["x", "p"], ["g", "jac:g:x"])
        _cache[key] = built
        while len(_cache) > CACHE_SIZE:
            _cache.popitem(last=False)
    else:
        _cache.move_to_end(key)
    return built
