"""`RationalCurve`: a piecewise rational curve in time, the representation of NURBS channels.

A rational B-spline ("Spline Representations", section 13; L. Piegl and W. Tiller, *The NURBS
Book*, 2nd ed. 1997, ch. 4) is the quotient of two B-splines, x(t) = sum w_i p_i N_i(t) /
sum w_i N_i(t): on every knot span a polynomial vector over a polynomial. It is not a piecewise
polynomial in time, so it is no `PiecewiseCubic`; this class has the same interface (the
`breakpoints`, `interval`, `axes`, `segments`, `segment_index`, `__call__(time_s, nu)`,
`evaluate_sorted`, `one_sided`) and is accepted wherever a channel curve is.

Segment k covers [breakpoints[k], breakpoints[k+1]] and is ``N_k(x) / w_k(x)`` in the local
variable ``x = time_s - breakpoints[k]``: `numerator` (4, segments, axes) and `denominator`
(4, segments) hold the coefficients of x^3, x^2, x, 1 (scipy's `PPoly` row order, as
`PiecewiseCubic.coeffs`); every axis of one curve shares the denominator (the weights belong to
the control points, not to a channel). A polynomial segment is one with w = 1.

Derivatives are exact, by the quotient rule written as Leibniz's rule for N = w x:

    x = N / w,  x' = (N' - w' x) / w,  x'' = (N'' - 2 w' x' - w'' x) / w,
    x''' = (N''' - 3 w' x'' - 3 w'' x' - w''' x) / w.

`segment_extrema` gives the candidates of the exact limit checks: the nu-th derivative is
P_nu / w^(nu+1) with P_0 = N, P_k+1 = P_k' w - (k+1) P_k w' (polynomials), so its extremes on a
segment are at the segment's ends and at the real roots of P_nu+1 there.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import polynomial as P

from motionpath.errors import InputError
from motionpath.splines.interval import check_in_interval
from motionpath.splines.segmented import Segmented, check_nu, checked_breakpoints

#: Leibniz coefficients binom(nu, j) for the quotient rule, nu = 0..3.
_BINOM = {1: (1,), 2: (2, 1), 3: (3, 3, 1)}
#: Extra evenly spaced candidates per segment in `segment_extrema` (besides ends and roots): a
#: guard that makes the result never smaller than a dense evaluation on this grid.
GUARD_POINTS = 32


class RationalCurve(Segmented):
    """A piecewise rational curve in time: numerator (4, segments, axes) over a shared
    denominator (4, segments), power rows x^3..1 in x = t - breakpoints[k].

    Calling it never extrapolates: times outside the breakpoints raise `OutOfRangeError`. The
    denominator must be positive on every segment (it is, for positive weights)."""

    __slots__ = ("breakpoints", "numerator", "denominator")

    def __init__(self, breakpoints: np.ndarray, numerator: np.ndarray, denominator: np.ndarray):
        bp = checked_breakpoints(breakpoints)
        num = np.array(numerator, dtype=float)
        den = np.array(denominator, dtype=float)
        segs = bp.size - 1
        if num.ndim != 3 or num.shape[:2] != (4, segs):
            raise InputError(f"`numerator` must have shape (4, {segs}, axes), got {num.shape}")
        if den.shape != (4, segs):
            raise InputError(f"`denominator` must have shape (4, {segs}), got {den.shape}")
        if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))):
            raise InputError("`numerator` and `denominator` must be finite")
        h = np.diff(bp)
        ends = np.concatenate([den[3], _horner(den, h)])
        if not np.all(ends > 0):
            raise InputError("the denominator of a rational curve must be positive")
        for a in (bp, num, den):
            a.flags.writeable = False
        self.breakpoints = bp
        self.numerator = num
        self.denominator = den

    @property
    def axes(self) -> int:
        return self.numerator.shape[2]

    @property
    def segments(self) -> int:
        return self.numerator.shape[1]

    def __call__(self, time_s: np.ndarray | float, nu: int = 0) -> np.ndarray:
        """The nu-th time derivative (exact, quotient rule) at `time_s` (N,) -> (N, axes)."""
        t = self.checked_times(time_s, nu)
        k = self.segment_index(t)
        return self.evaluate_segments(k, t - self.breakpoints[k], nu)

    def evaluate_sorted(self, time_s: np.ndarray, nu: int = 0) -> np.ndarray:
        """As calling the curve, for non-decreasing times (the `PiecewiseCubic` interface);
        unsorted times raise `InputError`."""
        check_nu(nu)
        t = np.asarray(time_s, dtype=float)
        if t.ndim != 1:
            raise InputError(f"`time_s` must be 1-D, got shape {t.shape}")
        if t.size == 0:
            return np.empty((0, self.axes))
        check_in_interval(t, self.interval)
        if t.size > 1 and not np.all(t[1:] >= t[:-1]):
            raise InputError("`time_s` must be sorted (non-decreasing); call the curve itself")
        k = self.segment_index(t)
        return self.evaluate_segments(k, t - self.breakpoints[k], nu)

    def evaluate_segments(self, k: np.ndarray, x: np.ndarray, nu: int) -> np.ndarray:
        """The nu-th derivative at local times x (N,) of segments k (N,) -> (N, axes)."""
        num = self.numerator[:, k, :]  # (4, N, axes)
        den = self.denominator[:, k]  # (4, N)
        n = [_poly_derivative(num, j, x[:, None]) for j in range(nu + 1)]
        w = [_poly_derivative(den, j, x)[:, None] for j in range(nu + 1)]
        return quotient_derivatives(n, w)[nu]

    def one_sided(self, knot: int, nu: int, side: str) -> np.ndarray:
        """The nu-th derivative at breakpoint `knot` from `side` "left" or "right" -> (axes,)."""
        check_nu(nu)
        if side == "left":
            seg, x = knot - 1, self.breakpoints[knot] - self.breakpoints[knot - 1]
        else:
            seg, x = knot, 0.0
        return self.evaluate_segments(np.array([seg]), np.array([x]), nu)[0]

    def values_at_starts(self) -> np.ndarray:
        """The value at the start of every segment (segments, axes)."""
        return self.numerator[3] / self.denominator[3][:, None]

    def with_holds(self, interval: tuple[float, float]) -> RationalCurve:
        """The curve with constant segments prepended/appended to cover `interval`."""
        lo, hi = self.interval
        bp, num, den = self.breakpoints, self.numerator, self.denominator
        if interval[0] < lo:
            hold = np.zeros((4, 1, self.axes))
            hold[3, 0] = self(lo)[0]
            one = np.array([[0.0], [0.0], [0.0], [1.0]])
            bp, num, den = np.r_[interval[0], bp], np.concatenate([hold, num], 1), np.c_[one, den]
        if interval[1] > hi:
            hold = np.zeros((4, 1, self.axes))
            hold[3, 0] = self(hi)[0]
            one = np.array([[0.0], [0.0], [0.0], [1.0]])
            bp, num, den = np.r_[bp, interval[1]], np.concatenate([num, hold], 1), np.c_[den, one]
        return self if bp is self.breakpoints else RationalCurve(bp, num, den)

    def __repr__(self) -> str:
        lo, hi = self.interval
        return f"RationalCurve(segments={self.segments}, axes={self.axes}, interval=[{lo}, {hi}] s)"


def _horner(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Rows x^3..1 of c (4, ...) at x (broadcasting)."""
    return ((c[0] * x + c[1]) * x + c[2]) * x + c[3]


def _poly_derivative(c: np.ndarray, j: int, x: np.ndarray) -> np.ndarray:
    """The j-th derivative of the cubic with rows x^3..1 in c (4, ...) at x."""
    if j == 0:
        return _horner(c, x)
    if j == 1:
        return (3.0 * c[0] * x + 2.0 * c[1]) * x + c[2]
    if j == 2:
        return 6.0 * c[0] * x + 2.0 * c[1]
    return 6.0 * c[0] + 0.0 * x


def quotient_derivatives(n: list[np.ndarray], w: list[np.ndarray]) -> list[np.ndarray]:
    """x^(0..nu) of x = N / w from N^(j) and w^(j), j = 0..nu (Leibniz's rule on N = w x)."""
    out = [n[0] / w[0]]
    for k in range(1, len(n)):
        acc = n[k].copy()
        for j, b in enumerate(_BINOM[k], start=1):
            acc -= b * w[j] * out[k - j]
        out.append(acc / w[0])
    return out


def stack_rational(curves: list) -> RationalCurve:
    """Join rational curves with the same breakpoints and denominator, axes side by side."""
    first = curves[0]
    for c in curves[1:]:
        if not np.array_equal(c.breakpoints, first.breakpoints) or not np.array_equal(
            c.denominator, first.denominator
        ):
            raise InputError("rational curves to stack must have the same breakpoints and weights")
    return RationalCurve(
        first.breakpoints,
        np.concatenate([c.numerator for c in curves], axis=2),
        first.denominator,
    )


def _unit_polys(curve: RationalCurve, seg: int, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Segment seg's numerator (of `axis`) and denominator in s = x / h, ascending order."""
    h = curve.breakpoints[seg + 1] - curve.breakpoints[seg]
    scale = h ** np.arange(4)
    num = curve.numerator[::-1, seg, axis] * scale
    den = curve.denominator[::-1, seg] * scale
    return num, den


def derivative_numerators(num: np.ndarray, den: np.ndarray, order: int) -> list[np.ndarray]:
    """P_0..P_order (ascending coefficients in s) with d^k/ds^k (N/w) = P_k / w^(k+1):
    P_0 = N, P_k+1 = P_k' w - (k+1) P_k w'."""
    out = [np.asarray(num, dtype=float)]
    dw = P.polyder(den)
    for k in range(order):
        pk = out[-1]
        out.append(P.polysub(P.polymul(P.polyder(pk), den), (k + 1) * P.polymul(pk, dw)))
    return out


def _real_roots_in_unit(c: np.ndarray) -> np.ndarray:
    """Real roots in (0, 1) of the polynomial with ascending coefficients c."""
    c = np.asarray(c, dtype=float)
    top = float(np.max(np.abs(c))) if c.size else 0.0
    if top == 0.0:
        return np.zeros(0)
    keep = np.flatnonzero(np.abs(c) > 1e-13 * top)
    c = c[: keep[-1] + 1]
    if c.size < 2:
        return np.zeros(0)
    r = np.roots(c[::-1] / top)
    real = r.real[np.abs(r.imag) <= 1e-7 * np.maximum(1.0, np.abs(r.real))]
    return real[(real > 0.0) & (real < 1.0)]


def segment_extrema(curve: RationalCurve, nu: int) -> tuple[np.ndarray, np.ndarray]:
    """Candidate times (M,) and nu-th derivative values there (M, axes) containing every
    extremum of the nu-th derivative: per segment its ends (from both sides), the real roots of
    P_nu+1 (exact to rounding) and a guard grid of `GUARD_POINTS` (module docstring)."""
    check_nu(nu)
    bp = curve.breakpoints
    times, values = [], []
    grid = np.linspace(0.0, 1.0, GUARD_POINTS + 1)
    for seg in range(curve.segments):
        h = bp[seg + 1] - bp[seg]
        s_all = [grid]
        for axis in range(curve.axes):
            num, den = _unit_polys(curve, seg, axis)
            s_all.append(_real_roots_in_unit(derivative_numerators(num, den, nu + 1)[nu + 1]))
        s = np.unique(np.concatenate(s_all))
        x = s * h
        x[-1] = h  # the end from the left, exactly
        seg_idx = np.full(s.size, seg)
        times.append(bp[seg] + x)
        values.append(curve.evaluate_segments(seg_idx, x, nu))
    return np.concatenate(times), np.concatenate(values)
