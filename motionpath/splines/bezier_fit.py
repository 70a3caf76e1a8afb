"""A Bezier channel as a `PiecewiseCubic` in time, with a bound on the representation error.

A Bezier segment is a cubic in the curve parameter u for both time x(u) and value y(u); as a
function of time it is y(x^-1(t)), a cubic only when x(u) is linear (time handles at 1/3 and
2/3 of the segment). Such a segment becomes one exact cubic. Any other segment is split at
parameters u_0 < u_1 < ... (bisection in u, adaptively), and each piece [x(u_j), x(u_j+1)]
becomes the cubic Hermite fit H matching the value y and the exact velocity y'/x' at both
ends; neighbouring pieces share those numbers, so the curve is C1 wherever the Bezier curve is,
and the keys are hit exactly (their times and values are the segment's end control points).

The error bound. On a piece, with u = u_a + (u_b - u_a) w, the error as a function of w,
E(w) = y(w) - H(x(w) - x(0)), is a polynomial of degree 9 (H cubic, x cubic). Because x is
increasing, max over the piece's times of |y(x^-1(t)) - H(t)| equals max over w in [0, 1] of
|E(w)|, and by the convex-hull property of the Bernstein basis that is at most the largest
absolute Bernstein coefficient of E on [0, 1]. That number, plus an allowance for the
rounding in forming E (16 eps times the sum of the magnitudes of the terms, times 10), is the
piece's bound; a piece is split until its bound is at most `RELATIVE_TOLERANCE` of the
channel's range. The fit's `bound` is the largest piece bound: a rigorous bound on
|representation - Blender-style curve| in exact arithmetic on the same control points.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from motionpath.errors import InputError
from motionpath.model.bezier import BezierHandles
from motionpath.splines.bezier_keys import BezierChannel, power_rows
from motionpath.splines.piecewise import PiecewiseCubic

#: Target of the bound, as a fraction of the channel's range (the promise is 1e-9).
RELATIVE_TOLERANCE = 4e-10
#: The promise the bound is checked against (`BezierFit.ok`).
PROMISED_RELATIVE = 1e-9
#: Bisections of one segment at most (a piece then spans 2**-MAX_DEPTH of u).
MAX_DEPTH = 40
#: Time handles within this fraction of the segment of 1/3 and 2/3: the segment is a cubic.
EXACT_TOLERANCE = 1e-13

_EPS = np.finfo(float).eps
# power (ascending, degree 9) -> Bernstein coefficients on [0, 1]: b_j = sum_i C(j,i)/C(9,i) a_i
_TO_BERNSTEIN = np.array(
    [[comb(j, i) / comb(9, i) if i <= j else 0.0 for i in range(10)] for j in range(10)]
)


@dataclass(frozen=True, eq=False)
class BezierFit:
    """A Bezier channel's representation: `curve` (a `PiecewiseCubic`), `bound` the largest
    representation error (unit), `range` the channel's range it is compared to, `pieces` the
    segments of `curve`, `exact_segments` the Bezier segments that are exact cubics, and
    `internal_s` the breakpoints that only subdivide a segment (no knots)."""

    curve: PiecewiseCubic
    bound: float
    range: float
    pieces: int
    exact_segments: int
    internal_s: np.ndarray
    bezier: BezierChannel

    @property
    def relative(self) -> float:
        """The bound as a fraction of the range (0 for a constant channel)."""
        return self.bound / self.range if self.range > 0 else 0.0

    @property
    def ok(self) -> bool:
        return self.bound <= PROMISED_RELATIVE * self.range or self.bound == 0.0


def fit_bezier(
    time_s: np.ndarray,
    values: np.ndarray,
    handles: BezierHandles | None = None,
    frames_per_s: float = 1.0,
    smoothing: str = "none",
) -> BezierFit:
    """The piecewise-cubic representation of Bezier keys time_s (K,), values (K,) with
    `handles` (default: auto-clamped on every key). Raises `InputError` where the handles
    give a vertical tangent (infinite velocity) or the bound cannot be reached."""
    t = np.asarray(time_s, dtype=float)
    if handles is None:
        handles = BezierHandles.uniform(t.size)
    bez = BezierChannel.from_keys(t, values, handles, frames_per_s, smoothing)
    control = bez.control
    ys = control[:, :, 1]
    span = float(np.ptp(bez.key[:, 1])) or float(np.ptp(ys))
    scale = float(np.max(np.abs(ys)))
    tol = max(RELATIVE_TOLERANCE * span, 64 * _EPS * scale)
    bps, coeffs, internal, worst, exact = [], [], [], 0.0, 0
    for s in range(control.shape[0]):
        c = control[s]
        _check_vertical(c, s)
        h = c[3, 0] - c[0, 0]
        linear = (
            abs(3 * (c[1, 0] - c[0, 0]) - h) <= 3 * EXACT_TOLERANCE * h
            and abs(3 * (c[3, 0] - c[2, 0]) - h) <= 3 * EXACT_TOLERANCE * h
        )
        if np.ptp(c[:, 1]) == 0.0 or linear:
            u = np.array([0.0, 1.0])
            exact += 1
        else:
            u = _subdivide(c, tol, s)
        seg_t, seg_c, bounds = _hermite_pieces(c, u[:-1], u[1:])
        worst = max(worst, float(bounds.max()))
        bps.append(seg_t[0])
        coeffs.append(seg_c)
        internal.append(seg_t[0, 1:])
    breakpoints = np.concatenate([*bps, [control[-1, 3, 0]]])
    curve = PiecewiseCubic(breakpoints, np.concatenate(coeffs, axis=1)[:, :, None])
    return BezierFit(curve, worst, span, curve.segments, exact, np.concatenate(internal), bez)


def _check_vertical(c: np.ndarray, s: int) -> None:
    """Refuse a segment whose time stops while its value moves (dx/du = 0, dy/du != 0)."""
    cx, cy = power_rows(c[:, 0]), power_rows(c[:, 1])
    h = c[3, 0] - c[0, 0]
    tiny = 1e-12 * h
    vtiny = 1e-12 * (float(np.ptp(c[:, 1])) + 1e-300)
    for u, where in ((0.0, "its start"), (1.0, "its end")):
        dx, dy = _d(cx, u), _d(cy, u)
        if dx <= tiny and abs(dy) > vtiny:
            raise InputError(
                f"Bezier segment {s} ({c[0, 0]:g} to {c[3, 0]:g} s): a handle of zero length in "
                f"time but not in value at {where} makes a vertical tangent (infinite velocity); "
                "give the handle a time offset"
            )
    # interior minimum of the quadratic dx/du: only when both handles span the whole segment
    a2, a1 = 3 * cx[3], 2 * cx[2]
    if a2 > 0:
        um = -a1 / (2 * a2)
        if 0.0 < um < 1.0 and _d(cx, um) <= tiny:
            raise InputError(
                f"Bezier segment {s} ({c[0, 0]:g} to {c[3, 0]:g} s): both handles reach the other "
                "key's time, so time stands still mid-segment while the value moves (a vertical "
                "tangent, infinite velocity); shorten a handle in time"
            )


def _d(rows: np.ndarray, u: float) -> float:
    return float(rows[1] + 2 * rows[2] * u + 3 * rows[3] * u * u)


def _velocity(c: np.ndarray, u: np.ndarray) -> np.ndarray:
    """dy/dt (n,) at parameters u (n,): y'/x', or by l'Hopital where both vanish (a handle of
    zero length at a key)."""
    cx, cy = power_rows(c[:, 0]), power_rows(c[:, 1])
    tiny = 1e-14 * (c[3, 0] - c[0, 0])
    out = np.zeros_like(u)
    todo = np.ones(u.shape, dtype=bool)
    for order in (1, 2, 3):
        dx = np.polynomial.polynomial.polyval(u, np.polynomial.polynomial.polyder(cx, order))
        dy = np.polynomial.polynomial.polyval(u, np.polynomial.polynomial.polyder(cy, order))
        use = todo & (dx > tiny)
        out[use] = dy[use] / dx[use]
        todo &= ~use
    return out


def _subdivide(c: np.ndarray, tol: float, s: int) -> np.ndarray:
    """Parameters 0 = u_0 < ... < u_n = 1 whose Hermite pieces each meet `tol`: every piece
    over it is halved, all pieces of one depth at once."""
    kept = [np.array([0.0, 1.0])]
    a, b = np.array([0.0]), np.array([1.0])
    for depth in range(MAX_DEPTH + 1):
        _, _, bounds = _hermite_pieces(c, a, b)
        bad = bounds > tol
        if not bad.any():
            return np.unique(np.concatenate(kept))
        if depth == MAX_DEPTH:
            break
        a, b = a[bad], b[bad]
        m = 0.5 * (a + b)
        kept.append(m)
        a, b = np.concatenate([a, m]), np.concatenate([m, b])
    raise InputError(
        f"Bezier segment {s} ({c[0, 0]:g} to {c[3, 0]:g} s): could not represent it by "
        f"cubics within {tol:.3g} (a near-vertical tangent?); shorten its handles in time"
    )


def _hermite_pieces(
    c: np.ndarray, a: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (2, n) at both ends, coefficients (4, n) (rows x^3, x^2, x, 1 in local time) and
    error bounds (n,) of the Hermite pieces of segment control points c (4, 2) between
    parameters a (n,) and b (n,)."""
    cx, cy = power_rows(c[:, 0]), power_rows(c[:, 1])
    ends = []
    for u in (a, b):
        t = np.polynomial.polynomial.polyval(u, cx)
        y = np.polynomial.polynomial.polyval(u, cy)
        for at, row in ((0.0, 0), (1.0, 3)):  # the keys, exactly
            t = np.where(u == at, c[row, 0], t)
            y = np.where(u == at, c[row, 1], y)
        ends.append((t, y, _velocity(c, u)))
    (ta, v0, m0), (tb, v1, m1) = ends
    h = tb - ta
    if not np.all(h > 0):
        raise InputError("Bezier subdivision produced pieces too short in time")
    slope = (v1 - v0) / h
    c2 = (3 * slope - 2 * m0 - m1) / h
    c3 = (m0 + m1 - 2 * slope) / h**2
    coeffs = np.stack([c3, c2, m0, v0])
    # E(w) = Y(w) - H(T(w)), T(w) = X(w) - X(0), on each piece, as degree-9 power series in w
    X, Y = _shift(cx, a, b - a), _shift(cy, a, b - a)  # (n, 4) ascending in w
    T = X.copy()
    T[:, 0] = 0.0
    T2 = _conv(T, T)
    T3 = _conv(T2, T)
    E = np.zeros((len(a), 10))
    E[:, :4] += Y
    E[:, 0] -= v0
    E[:, :4] -= m0[:, None] * T
    E[:, :7] -= c2[:, None] * T2
    E -= c3[:, None] * T3
    bern = E @ _TO_BERNSTEIN.T
    size = (
        np.abs(Y).sum(1)
        + np.abs(v0)
        + np.abs(m0) * np.abs(T).sum(1)
        + np.abs(c2) * np.abs(T2).sum(1)
        + np.abs(c3) * np.abs(T3).sum(1)
    )
    bounds = np.abs(bern).max(axis=1) + 160 * _EPS * size
    return np.stack([ta, tb]), coeffs, bounds


def _shift(rows: np.ndarray, a: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Ascending power rows (4,) of p(u) -> rows (n, 4) of p(a + d w) in w."""
    out = np.zeros((len(a), 4))
    for k in range(4):  # p = sum_k r_k (a + d w)^k = sum_k r_k sum_j C(k,j) a^(k-j) d^j w^j
        for j in range(k + 1):
            out[:, j] += rows[k] * comb(k, j) * a ** (k - j) * d**j
    return out


def _conv(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Row-wise product of ascending power series (n, i), (n, j) -> (n, i + j - 1)."""
    out = np.zeros((p.shape[0], p.shape[1] + q.shape[1] - 1))
    for i in range(p.shape[1]):
        out[:, i : i + q.shape[1]] += p[:, i : i + 1] * q
    return out


def refine(curve: PiecewiseCubic, times: np.ndarray) -> PiecewiseCubic:
    """The same curve with breakpoints also at `times` (inside its interval): each split
    segment's cubic re-expanded about the new breakpoint (a Taylor shift, exact to rounding)."""
    bp = np.union1d(curve.breakpoints, np.asarray(times, dtype=float))
    bp = bp[(bp >= curve.breakpoints[0]) & (bp <= curve.breakpoints[-1])]
    if bp.size == curve.breakpoints.size:
        return curve
    left = bp[:-1]
    k = curve.segment_index(left)
    x = (left - curve.breakpoints[k])[:, None]
    c = curve.coeffs[:, k, :]  # rows x^3, x^2, x, 1
    shifted = np.stack(
        [c[0], 3 * c[0] * x + c[1], (3 * c[0] * x + 2 * c[1]) * x + c[2], curve(left)]
    )
    return PiecewiseCubic(bp, shifted)


def merge_axes(curves: list[PiecewiseCubic]) -> PiecewiseCubic:
    """One curve with the axes of `curves` (same interval) side by side, each refined to the
    union of their breakpoints."""
    if len(curves) == 1:
        return curves[0]
    union = np.unique(np.concatenate([c.breakpoints for c in curves]))
    parts = [refine(c, union) for c in curves]
    return PiecewiseCubic(union, np.concatenate([c.coeffs for c in parts], axis=2))
