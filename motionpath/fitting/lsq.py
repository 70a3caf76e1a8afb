"""The least-squares cubic spline on a given knot vector (Dierckx 1993, ch. 4; de Boor 1978,
ch. XIV): the coefficients c of s(t) = sum_i c_i N_i,3(t) minimising

    sum_k w_k (y_k - s(t_k))^2  +  lambda * ||D2 c||^2

over the samples (t_k, y_k) with weights w_k (0 leaves a sample out: a dropped value, an
outlier). The B-spline basis N_i,3 is the Cox-de Boor one of `motionpath.splines.bspline`, on a
clamped knot vector [a, a, a, a, interior..., b, b, b, b]; each sample touches four basis
functions, so the normal equations B^T W B c = B^T W y are banded (half bandwidth 3) and are
solved by a banded Cholesky factorization in O(coefficients). lambda is tiny (RIDGE of the
matrix's mean diagonal, on second differences of the coefficients, as in Eilers and Marx's
P-splines, 1996): it changes nothing where samples are, keeps the system definite and bridges a
stretch without samples (a dropped stretch of the take) with the smoothest curve.

`rest=True` brings both ends to rest, with zero velocity and zero acceleration: c_0 = c_1 = c_2
and c_n-3 = c_n-2 = c_n-1. For a clamped cubic s'(a) = 3 (c_1 - c_0) / (u_4 - u_1) and s''(a) is
a combination of c_2 - c_1 and c_1 - c_0 (Piegl and Tiller, Eq. 3.7-3.9), so both vanish (and
likewise at b); it is solved in the n - 4 reduced coefficients. It needs two interior knots.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.bspline import DEGREE, bspline_piecewise, span_polynomials
from motionpath.splines.piecewise import PiecewiseCubic

#: The smoothing weight lambda, relative to the mean diagonal of B^T W B.
RIDGE = 1e-9
BANDWIDTH = DEGREE  # half bandwidth of the normal equations


def clamped_knots(a: float, b: float, interior: np.ndarray) -> np.ndarray:
    """[a]*4 + interior + [b]*4: the clamped cubic knot vector on [a, b]."""
    inner = np.asarray(interior, dtype=float)
    if inner.size and not (inner[0] > a and inner[-1] < b and np.all(np.diff(inner) > 0)):
        raise InputError("interior knots must be strictly increasing inside (a, b)")
    return np.concatenate([np.full(DEGREE + 1, float(a)), inner, np.full(DEGREE + 1, float(b))])


@dataclass(frozen=True, eq=False)
class Collocation:
    """The cubic B-spline basis at sample times: sample k touches coefficients
    first[k] .. first[k] + 3 with values basis[k] (4,)."""

    knots: np.ndarray
    first: np.ndarray  # (N,) int
    basis: np.ndarray  # (N, 4)

    @property
    def coefficients(self) -> int:
        return self.knots.size - DEGREE - 1

    def evaluate(self, coef: np.ndarray) -> np.ndarray:
        """s(t_k) for coefficients (n, C) -> (N, C)."""
        idx = self.first[:, None] + np.arange(DEGREE + 1)[None, :]
        return np.einsum("kf,kfc->kc", self.basis, coef[idx])


def collocation(knots: np.ndarray, time_s: np.ndarray) -> Collocation:
    """The basis values at times time_s (N,) inside [knots[3], knots[-4]]."""
    u = np.asarray(knots, dtype=float)
    t = np.asarray(time_s, dtype=float)
    n = u.size - DEGREE - 1
    if np.any(t < u[DEGREE]) or np.any(t > u[n]):
        raise InputError("sample times must lie within the knots' domain")
    span = np.clip(np.searchsorted(u, t, side="right") - 1, DEGREE, n - 1)
    spans, inverse = np.unique(span, return_inverse=True)
    polys = span_polynomials(u, spans)  # (S, 4 functions, 4 ascending coefficients)
    x = t - u[span]
    powers = np.stack([np.ones_like(x), x, x * x, x * x * x], axis=1)  # (N, 4)
    basis = np.einsum("kfc,kc->kf", polys[inverse], powers)
    return Collocation(u, span - DEGREE, basis)


#: Interior knots a spline at rest at both ends needs (c_0 = c_1 = c_2 and its mirror).
REST_MIN_INTERIOR = 2


def reduced_index(index: np.ndarray, n: int, rest: bool) -> np.ndarray:
    """The unknown each coefficient index stands for: itself, or with `rest` the merged ends
    (c_0 = c_1 = c_2 -> unknown 0, c_n-3 = c_n-2 = c_n-1 -> unknown n-5)."""
    return np.clip(index - 2, 0, n - 5) if rest else index


def solve(
    col: Collocation, values: np.ndarray, weights: np.ndarray, rest: bool = False
) -> np.ndarray:
    """The least-squares coefficients (n, C) of values (N, C) with weights (N, C) (0: left out);
    see the module docstring. Channels with the same weights share one factorization."""
    n = col.coefficients
    if rest and n < DEGREE + 1 + REST_MIN_INTERIOR:
        raise InputError("a spline at rest at both ends needs at least two interior knots")
    unknown = reduced_index(np.arange(n), n, rest)
    return solve_mapped(col, values, weights, unknown, np.zeros((n, np.shape(values)[-1])))


def solve_mapped(
    col: Collocation,
    values: np.ndarray,
    weights: np.ndarray,
    unknown: np.ndarray,
    fixed: np.ndarray,
) -> np.ndarray:
    """Least squares in some of the coefficients: coefficient i is unknown `unknown[i]` (equal
    numbers: tied coefficients, non-decreasing along i), or -1 and held at `fixed[i]` (n, C).
    Returns all n coefficients (n, C). A fit with the outer coefficients held is a spline on
    the same knots too: what a local refit (`knots.KnotSelection.remove`) solves."""
    y = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float)
    if y.ndim == 1:
        y, w = y[:, None], w.reshape(-1, 1)
    unknown = np.asarray(unknown, dtype=int)
    free = unknown >= 0
    m = int(unknown.max()) + 1 if free.any() else 0
    coef = np.array(fixed, dtype=float, copy=True).reshape(col.coefficients, y.shape[1])
    if m == 0:
        return coef
    idx = col.first[:, None] + np.arange(DEGREE + 1)[None, :]
    red = unknown[idx]  # (N, 4): the unknown of each of a sample's four coefficients, or -1
    held = np.einsum("kf,kfc->kc", col.basis * (red < 0), coef[idx])  # the held part of s(t_k)
    groups: dict[bytes, list[int]] = {}
    for c in range(y.shape[1]):
        groups.setdefault(np.ascontiguousarray(w[:, c]).tobytes(), []).append(c)
    for members in groups.values():
        wc = w[:, members[0]]
        band = _normal_band(col.basis, red, wc, m)
        yw = np.where(wc[:, None] > 0, y[:, members] - held[:, members], 0.0) * wc[:, None]
        rhs = np.zeros((m, len(members)))
        for f in range(DEGREE + 1):
            on = red[:, f] >= 0
            for j in range(len(members)):
                rhs[:, j] += np.bincount(red[on, f], col.basis[on, f] * yw[on, j], minlength=m)
        _add_ridge(band, m)
        solution = band_solve(band, rhs)
        coef[np.ix_(free, members)] = solution[unknown[free]]
    return coef


def _normal_band(basis: np.ndarray, red: np.ndarray, w: np.ndarray, m: int) -> np.ndarray:
    """B^T W B over the unknowns in lower band storage: band[d, i] = A[i, i - d], d = 0..3
    (red (N, 4): each sample's four unknowns, -1 for a held coefficient)."""
    band = np.zeros((BANDWIDTH + 1, m))
    for f in range(DEGREE + 1):
        for g in range(DEGREE + 1):
            i, j = red[:, f], red[:, g]
            keep = (i >= j) & (j >= 0)
            d = (i - j)[keep]
            flat = np.bincount(d * m + i[keep], (w * basis[:, f] * basis[:, g])[keep],
                               minlength=(BANDWIDTH + 1) * m)  # fmt: skip
            band += flat.reshape(BANDWIDTH + 1, m)
    return band


def _add_ridge(band: np.ndarray, m: int) -> None:
    """+ lambda D^T D, D the second differences of the m unknowns (see the module doc)."""
    scale = RIDGE * max(float(np.mean(band[0])), 1e-300)
    if m < 3:
        band[0] += scale
        return
    rows = np.arange(m - 2)
    stencil = np.array([1.0, -2.0, 1.0])
    for a in range(3):  # row r of D touches unknowns r, r+1, r+2
        for b in range(a + 1):
            np.add.at(band[a - b], rows + a, scale * stencil[a] * stencil[b])


def band_solve(band: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve A x = rhs for a symmetric positive definite A in lower band storage (band[d, i] =
    A[i, i - d]) by its Cholesky factor L (same storage), forward and back substitution."""
    p, m = band.shape[0] - 1, band.shape[1]
    low = np.zeros_like(band)
    a = band.tolist()
    lo = [[0.0] * m for _ in range(p + 1)]
    for i in range(m):
        for j in range(max(0, i - p), i + 1):
            s = a[i - j][i]
            for k in range(max(0, i - p), j):
                s -= lo[i - k][i] * lo[j - k][j]
            if i == j:
                if not s > 0:
                    raise InputError("the least-squares system is singular (too few samples)")
                lo[0][i] = s**0.5
            else:
                lo[i - j][i] = s / lo[0][j]
    low[:] = lo
    x = np.array(rhs, dtype=float)
    for i in range(m):  # L z = rhs
        for d in range(1, min(p, i) + 1):
            x[i] -= low[d, i] * x[i - d]
        x[i] /= low[0, i]
    for i in range(m - 1, -1, -1):  # L^T x = z
        for d in range(1, min(p, m - 1 - i) + 1):
            x[i] -= low[d, i + d] * x[i + d]
        x[i] /= low[0, i]
    return x


def spline_curve(knots: np.ndarray, coef: np.ndarray) -> PiecewiseCubic:
    """The fitted spline as the `PiecewiseCubic` every curve of motionpath is (exact)."""
    return bspline_piecewise(knots, coef)
