"""Collocation schemes: the points of one mesh interval, its defects, quadrature, order and interpolant.

Every scheme places its points in normalised interval time ``τ ∈ [0, 1]``; the first point is the interval's start
(shared with the previous interval's end), the last its end. The transcription asks a scheme where to evaluate the
dynamics and how defects combine states and derivatives (:meth:`Scheme.defect_matrices`); a solution asks it how to
interpolate between the points (:meth:`Scheme.interpolate`). Add a scheme by subclassing :class:`Scheme` and
registering it in :data:`SCHEMES`.
"""

from __future__ import annotations

import abc
import functools
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, ClassVar

import casadi as ca
import numpy as np
import scipy.sparse as sps

Defects = tuple[np.ndarray, np.ndarray, sps.csc_matrix, sps.csc_matrix, np.ndarray]
"""``(cols, ks, A, B, def_k)``: the dynamics are evaluated at point ``cols[e]`` with interval ``ks[e]``'s input;
defect ``d`` (of interval ``def_k[d]``) is ``Σ_c X[:, c]·A[c, d] − h·Σ_e F[:, e]·B[e, d]``. ``A`` and ``B`` are
sparse (a few nonzeros per column): dense, they would take ``O(N²)`` memory (42 GB at ``N = 10^5``)."""


def sparse_columns(
    shape: tuple[int, int], rows: list[np.ndarray], cols: list[np.ndarray], values: list[np.ndarray]
) -> sps.csc_matrix:
    """A sparse matrix of the given entries (each position once), without explicit zeros, indices sorted."""
    r, c, v = (np.concatenate(parts) for parts in (rows, cols, values))
    a = sps.csc_matrix((v.astype(float), (r.astype(int), c.astype(int))), shape=shape)
    a.eliminate_zeros()
    a.sort_indices()
    return a


def lagrange_basis(tau: np.ndarray) -> list[np.poly1d]:
    """The Lagrange polynomials through the points ``tau`` (built once per set of points: every interpolation of a
    solution asks for them, and building them took 0.4 s of a 3 s refinement; docs/decisions.md#refine-speed)."""
    return list(_lagrange_basis(tuple(float(v) for v in np.asarray(tau, dtype=float))))


@functools.lru_cache(maxsize=32)
def _lagrange_basis(tau: tuple[float, ...]) -> tuple[np.poly1d, ...]:
    basis = []
    for r in range(len(tau)):
        poly = np.poly1d([1.0])
        for s in range(len(tau)):
            if s != r:
                poly *= np.poly1d([1.0, -tau[s]]) / (tau[r] - tau[s])
        basis.append(poly)
    return tuple(basis)


class Scheme(abc.ABC):
    """One collocation scheme (a frozen dataclass in each subclass, so schemes compare and hash by value)."""

    name: ClassVar[str]

    @property
    @abc.abstractmethod
    def tau(self) -> np.ndarray:
        """Points in [0, 1]; the first is the interval's start, the last its end."""

    @property
    @abc.abstractmethod
    def quadrature(self) -> np.ndarray:
        """Weights of ``∫₀¹ g dτ ≈ Σ w_j g(τ_j)`` over all points."""

    @property
    @abc.abstractmethod
    def order(self) -> int:
        """Declared order of accuracy of the state at the mesh nodes."""

    @abc.abstractmethod
    def defect_matrices(self, N: int) -> Defects:
        """Where the dynamics are evaluated and how the defects of ``N`` intervals combine them (:data:`Defects`)."""

    @property
    def m(self) -> int:
        """Number of new points per interval (all but the shared start)."""
        return self.tau.size - 1

    def interpolate(
        self, points: np.ndarray, s: np.ndarray, h: np.ndarray, slope: Callable[[np.ndarray], np.ndarray]
    ) -> np.ndarray:
        """States at normalised times ``s`` inside their intervals, from each interval's ``points``
        ``(n_states, K, m + 1)``; ``h`` the intervals' lengths, ``slope(x)`` the dynamics at states ``(n_states, K)``
        with each interval's input (used by schemes whose interpolant needs derivatives). Default: the polynomial
        through the points."""
        weights = np.stack([b(s) for b in lagrange_basis(self.tau)], axis=1)  # (K, m + 1)
        return np.einsum("nij,ij->ni", points, weights)

    @classmethod
    def create(cls, degree: int | None = None) -> Scheme:
        """The scheme with the command line's ``--degree`` (only schemes of variable degree use it)."""
        return cls()

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description; :func:`scheme_from_description` reads it back."""
        return {"name": self.name}

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class LGR(Scheme):
    """Legendre–Gauss–Radau of degree ``d``: points ``0, τ₁ … τ_d = 1``, collocation at ``τ₁ … τ_d`` (Radau IIA,
    order ``2d − 1``)."""

    degree: int = 3
    name: ClassVar[str] = "lgr"

    def __post_init__(self) -> None:
        if not isinstance(self.degree, int) or isinstance(self.degree, bool) or not 1 <= self.degree <= 9:
            raise ValueError(f"LGR degree must be an integer in [1, 9], got {self.degree!r}")

    @classmethod
    def create(cls, degree: int | None = None) -> Scheme:
        return cls(3 if degree is None else degree)

    @cached_property
    def _tau(self) -> np.ndarray:
        return np.array([0.0, *ca.collocation_points(self.degree, "radau")])

    @property
    def tau(self) -> np.ndarray:
        return self._tau

    @cached_property
    def _quadrature(self) -> np.ndarray:
        return np.array([b.integ()(1.0) for b in lagrange_basis(self.tau)])

    @property
    def quadrature(self) -> np.ndarray:
        return self._quadrature

    @cached_property
    def derivative(self) -> np.ndarray:
        """``C[r, j] = dℓ_r/dτ(τ_j)`` for the Lagrange basis ``ℓ_r`` through the points."""
        basis = lagrange_basis(self.tau)
        return np.array([[basis[r].deriv()(self.tau[j]) for j in range(self.tau.size)] for r in range(self.tau.size)])

    @property
    def order(self) -> int:
        return 2 * self.degree - 1

    def defect_matrices(self, N: int) -> Defects:
        m = self.m
        cols = (np.arange(N)[:, None] * m + np.arange(1, m + 1)[None, :]).ravel()
        ks = np.repeat(np.arange(N), m)
        # column k·m + j − 1 holds dℓ_r/dτ(τ_j) at rows k·m + r, r = 0 … m
        r = np.arange(m + 1)
        rows = [k * m + r for k in range(N) for j in range(1, m + 1)]
        columns = [np.full(m + 1, k * m + j - 1) for k in range(N) for j in range(1, m + 1)]
        values = [self.derivative[:, j] for _ in range(N) for j in range(1, m + 1)]
        A = sparse_columns((N * m + 1, N * m), rows, columns, values)
        return cols, ks, A, sps.identity(N * m, format="csc"), ks.copy()

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "degree": self.degree}

    def __str__(self) -> str:
        return f"LGR-{self.degree}"


def _all_points(N: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Every point of every interval, each with its own interval's input (the schemes that evaluate at both ends)."""
    cols = (np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]).ravel()
    return cols, np.repeat(np.arange(N), m + 1)


@dataclass(frozen=True)
class HermiteSimpson(Scheme):
    """Hermite–Simpson, separated form: points ``0, ½, 1``, the midpoint state a variable, order 4."""

    name: ClassVar[str] = "hermite-simpson"

    @property
    def tau(self) -> np.ndarray:
        return np.array([0.0, 0.5, 1.0])

    @property
    def quadrature(self) -> np.ndarray:
        return np.array([1.0, 4.0, 1.0]) / 6.0

    @property
    def order(self) -> int:
        return 4

    def defect_matrices(self, N: int) -> Defects:
        cols, ks = _all_points(N, 2)
        ar, ac, av, br, bc, bv = [], [], [], [], [], []
        for k in range(N):
            c0 = 2 * k
            ar += [np.array([c0, c0 + 1, c0 + 2]), np.array([c0, c0 + 2])]
            ac += [np.full(3, 2 * k), np.full(2, 2 * k + 1)]
            av += [np.array([-0.5, 1.0, -0.5]), np.array([-1.0, 1.0])]  # x_m − (x0 + x1)/2; x1 − x0
            br += [np.array([3 * k, 3 * k + 2]), np.array([3 * k, 3 * k + 1, 3 * k + 2])]
            bc += [np.full(2, 2 * k), np.full(3, 2 * k + 1)]
            bv += [
                np.array([1.0 / 8.0, -1.0 / 8.0]),
                np.array([1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0]),
            ]  # h/8·(f0 − f1); h/6·(f0 + 4 f_m + f1)
        A = sparse_columns((2 * N + 1, 2 * N), ar, ac, av)
        B = sparse_columns((3 * N, 2 * N), br, bc, bv)
        return cols, ks, A, B, np.repeat(np.arange(N), 2)

    def interpolate(
        self, points: np.ndarray, s: np.ndarray, h: np.ndarray, slope: Callable[[np.ndarray], np.ndarray]
    ) -> np.ndarray:
        """The cubic Hermite polynomial through the interval's end states with the dynamics' slopes there."""
        x0, x1 = points[:, :, 0], points[:, :, 2]
        f0, f1 = slope(x0) * h, slope(x1) * h
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * x0 + h10 * f0 + h01 * x1 + h11 * f1


@dataclass(frozen=True)
class Trapezoidal(Scheme):
    """The trapezoidal rule: points ``0, 1``, order 2."""

    name: ClassVar[str] = "trapezoidal"

    @property
    def tau(self) -> np.ndarray:
        return np.array([0.0, 1.0])

    @property
    def quadrature(self) -> np.ndarray:
        return np.array([0.5, 0.5])

    @property
    def order(self) -> int:
        return 2

    def defect_matrices(self, N: int) -> Defects:
        cols, ks = _all_points(N, 1)
        k = np.arange(N)
        A = sparse_columns((N + 1, N), [k, k + 1], [k, k], [np.full(N, -1.0), np.full(N, 1.0)])  # x1 − x0
        B = sparse_columns((2 * N, N), [2 * k, 2 * k + 1], [k, k], [np.full(N, 0.5), np.full(N, 0.5)])  # h/2·(f0 + f1)
        return cols, ks, A, B, np.arange(N)


SCHEMES: dict[str, type[Scheme]] = {cls.name: cls for cls in (LGR, HermiteSimpson, Trapezoidal)}
"""Every scheme by name (the command line's ``--scheme`` choices)."""


def scheme_from_name(name: str, degree: int | None = None) -> Scheme:
    """The scheme called ``name``; ``degree`` applies to LGR only (default 3). An unknown name is an error."""
    if name not in SCHEMES:
        raise ValueError(f"unknown collocation scheme {name!r}; choose one of: {', '.join(SCHEMES)}")
    return SCHEMES[name].create(degree)


def scheme_from_description(d: dict[str, Any]) -> Scheme:
    """The scheme :meth:`Scheme.describe` described."""
    return scheme_from_name(d["name"], d.get("degree"))
