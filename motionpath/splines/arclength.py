"""Arc length of a group curve and its inverse, vectorized over all targets.

The curve is a `PiecewiseCubic` in keyframe time u (its axes are the group's channels, e.g. x, y,
z in mm). Its speed |c'(u)| is the square root of a quartic per segment: smooth, except where it
touches zero (a cusp, or a Kochanek-Bartels kink whose tangent vanishes), where it behaves like
|u - u0|. `ArcLengthTable` integrates it per segment by Gauss-Legendre quadrature with adaptive
bisection until every sub-interval agrees with its two halves within its share of the tolerance;
sub-intervals never straddle a knot, so jumps of the speed at knots cost nothing.

The inverse s -> u brackets every target in one sub-interval and runs a safeguarded Newton
iteration (a step that leaves the bracket, or meets a zero speed, bisects instead). The exact end
s = length maps to the last breakpoint; stretches where the curve stands still (repeated keys)
have zero length and s maps to their end.

A rational (NURBS) curve has no speed polynomial: its speed |N' w - N w'| / w^2 is evaluated
from the exact derivative (`RationalSpeed`), smooth on each segment, and integrated the same way;
a circle's length comes out as 2 pi R to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.errors import InputError
from motionpath.splines import PiecewiseCubic
from motionpath.splines.interval import check_in_interval
from motionpath.splines.rational import RationalCurve

#: Gauss-Legendre order of the table (and of partial integrals inside one sub-interval).
GL_ORDER = 10
#: Default relative tolerance of the total length.
RELATIVE_TOLERANCE = 1e-14
#: Sub-intervals per segment before adaptive bisection.
PIECES = 8
_MAX_DEPTH = 48
_MAX_PENDING = 1_000_000
_EPS = float(np.finfo(float).eps)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(GL_ORDER)


@dataclass(frozen=True, eq=False)
class SpeedPolynomial:
    """|c'(x)|^2 per segment as a quartic in local x, `q` (5, S) rows x^4 .. x^0, with the
    derivative's own coefficients `d` (3, S, axes) and each segment's top of |c'|^2 `top` (S,).

    The quartic is fast but cancels where the speed nears zero (its noise is ~eps * top, so
    the speed's is ~sqrt(eps) * sqrt(top)); there, below `RECHECK` * top, the speed is taken
    from the derivative vector itself."""

    q: np.ndarray
    d: np.ndarray
    top: np.ndarray


#: Below this fraction of a segment's top |c'|^2 the speed is recomputed from c'(x) itself.
RECHECK = 1e-6


@dataclass(frozen=True, eq=False)
class RationalSpeed:
    """The speed of a `RationalCurve`, from its exact first derivative; `top` (S,) as in
    `SpeedPolynomial` (sampled |c'|^2 per segment)."""

    curve: RationalCurve
    top: np.ndarray


def speed_squared_coefficients(curve: PiecewiseCubic) -> SpeedPolynomial:
    """The `SpeedPolynomial` of a curve (a `RationalSpeed` for a rational curve)."""
    if isinstance(curve, RationalCurve):
        x = np.linspace(0.0, 1.0, 17)[:, None] * np.diff(curve.breakpoints)[None, :]  # (17, S)
        seg = np.broadcast_to(np.arange(curve.segments)[None, :], x.shape)
        d = curve.evaluate_segments(seg.ravel(), x.ravel(), 1)
        top = np.einsum("ni,ni->n", d, d).reshape(x.shape).max(axis=0)
        top.flags.writeable = False
        return RationalSpeed(curve, top)
    a, b, c = 3.0 * curve.coeffs[0], 2.0 * curve.coeffs[1], curve.coeffs[2]  # (S, axes)
    q = np.stack([a * a, 2 * a * b, b * b + 2 * a * c, 2 * b * c, c * c]).sum(axis=2)
    x = np.linspace(0.0, 1.0, 17)[:, None] * np.diff(curve.breakpoints)[None, :]  # (17, S)
    d = (a[None] * x[..., None] + b[None]) * x[..., None] + c[None]
    top = np.einsum("ksi,ksi->s", d, d)
    poly = SpeedPolynomial(q, np.stack([a, b, c]), top)
    for arr in (poly.q, poly.d, poly.top):
        arr.flags.writeable = False
    return poly


def _speed(quartic: SpeedPolynomial, seg: np.ndarray, x: np.ndarray) -> np.ndarray:
    """|c'(u)| at local times x (M,) or (M, n) of segments seg (M,)."""
    if isinstance(quartic, RationalSpeed):
        segs = np.broadcast_to(seg[:, None] if x.ndim == 2 else seg, x.shape)
        d = quartic.curve.evaluate_segments(segs.ravel(), x.ravel(), 1)
        return np.sqrt(np.einsum("ni,ni->n", d, d)).reshape(x.shape)
    q = quartic.q[:, seg]
    top = quartic.top[seg]
    if x.ndim == 2:
        q = q[:, :, None]
        top = top[:, None]
    out = q[0] * x
    for row in q[1:4]:
        out += row
        out *= x
    out += q[4]
    low = out < RECHECK * top
    if low.any():
        idx = np.nonzero(low)
        s = seg[idx[0]]
        xl = x[idx][:, None]
        d = (quartic.d[0, s] * xl + quartic.d[1, s]) * xl + quartic.d[2, s]
        out[idx] = np.einsum("ij,ij->i", d, d)
    return np.sqrt(np.maximum(out, 0.0))


def _gauss(quartic: np.ndarray, seg: np.ndarray, x0: np.ndarray, x1: np.ndarray) -> np.ndarray:
    """Integral of the speed over local [x0, x1] (M,) of segments seg (M,) -> (M,)."""
    half = 0.5 * (x1 - x0)
    mid = 0.5 * (x1 + x0)
    x = mid[:, None] + half[:, None] * _GL_X[None, :]
    return half * (_speed(quartic, seg, x) @ _GL_W)


@dataclass(frozen=True, eq=False)
class ArcLengthTable:
    """Cumulative arc length of `curve` at sub-interval nodes.

    node_u (M+1,) curve parameter (s) of the nodes, node_s (M+1,) arc length there (unit of the
    axes), seg (M,) the segment of each sub-interval; `tolerance` is the absolute bound the
    subdivision aimed at for the whole length.
    """

    curve: PiecewiseCubic
    node_u: np.ndarray
    node_s: np.ndarray
    seg: np.ndarray
    tolerance: float
    quartic: SpeedPolynomial

    @property
    def length(self) -> float:
        return float(self.node_s[-1])

    def arc_length(self, u: np.ndarray | float) -> np.ndarray:
        """Arc length s (N,) from the start to curve parameter u (N,)."""
        u = self._check_u(u)
        i = self._interval_of_u(u)
        return self._s_at(i, u)

    def speed(self, u: np.ndarray) -> np.ndarray:
        """|c'(u)| (N,) in unit per second of curve parameter."""
        u = self._check_u(u)
        k = self.curve.segment_index(u)
        return _speed(self.quartic, k, u - self.curve.breakpoints[k])

    def parameter_at(self, s: np.ndarray | float, tolerance: float | None = None) -> np.ndarray:
        """Curve parameter u (N,) where the arc length is s (N,), 0 <= s <= length.

        Solved to |s(u) - s| <= tolerance (default: 1e-3 of the table's own tolerance, floored at
        a few ulps of the length) or a bracket of a few ulps of u.
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if s.ndim != 1:
            raise InputError(f"`s` must be a scalar or 1-D, got shape {s.shape}")
        total = self.length
        slack = 1e-12 * max(total, 1e-300)
        check_in_interval(s, (0.0, total), name="arc length", unit="", where="", slack=slack)
        s = np.clip(s, 0.0, total)
        tol = tolerance if tolerance is not None else max(1e-3 * self.tolerance, 4e-16 * total)
        i = np.clip(np.searchsorted(self.node_s, s, side="right") - 1, 0, self.seg.size - 1)
        lo, hi = self.node_u[i].copy(), self.node_u[i + 1].copy()
        s_lo, s_hi = self.node_s[i], self.node_s[i + 1]
        width = s_hi - s_lo
        frac = np.where(width > 0, (s - s_lo) / np.where(width > 0, width, 1.0), 1.0)
        u = self._first_guess(i, frac, width)
        out = u.copy()
        at_end = s >= s_hi  # only the exact end (or a flat last stretch): take the node itself
        out[at_end] = hi[at_end]
        active = np.flatnonzero(~at_end & (width > 0))
        offset = s - s_lo
        bp = self.curve.breakpoints
        for _it in range(200):
            if active.size == 0:
                break
            ia, ua = i[active], u[active]
            f = self._partial(ia, ua) - offset[active]
            k = self.seg[ia]
            v = _speed(self.quartic, k, ua - bp[k])
            done = np.abs(f) <= tol
            neg = f < 0
            lo[active] = np.where(neg, ua, lo[active])
            hi[active] = np.where(neg, hi[active], ua)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = ua - f / v
            la, ha = lo[active], hi[active]
            bad = ~np.isfinite(step) | (step <= la) | (step >= ha)
            new = np.where(bad, 0.5 * (la + ha), step)
            tight = (ha - la) <= 4 * np.spacing(np.maximum(np.abs(la), np.abs(ha)))
            finished = done | tight
            out[active] = np.where(finished, ua, new)
            u[active] = new
            active = active[~finished]
        return out

    def _first_guess(self, i: np.ndarray, frac: np.ndarray, width: np.ndarray) -> np.ndarray:
        """Cubic Hermite guess of u inside sub-interval i from the node slopes du/ds = 1/speed;
        linear where a node speed is (nearly) zero."""
        u0, u1 = self.node_u[i], self.node_u[i + 1]
        k = self.seg[i]
        bp = self.curve.breakpoints[k]
        h = u1 - u0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            d0 = width / _speed(self.quartic, k, u0 - bp)
            d1 = width / _speed(self.quartic, k, u1 - bp)
        sane = np.isfinite(d0) & np.isfinite(d1) & (d0 < 3 * h) & (d1 < 3 * h)
        d0, d1 = np.where(sane, d0, 0.0), np.where(sane, d1, 0.0)
        f, f2 = frac, frac * frac
        f3 = f2 * f
        cubic = (
            (2 * f3 - 3 * f2 + 1) * u0
            + (f3 - 2 * f2 + f) * d0
            + (-2 * f3 + 3 * f2) * u1
            + (f3 - f2) * d1
        )
        linear = u0 + frac * h
        return np.clip(np.where(sane, cubic, linear), u0, u1)

    def _check_u(self, u) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        check_in_interval(u, self.curve.interval, name="curve parameter")
        return u

    def _interval_of_u(self, u: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.node_u, u, side="right") - 1, 0, self.seg.size - 1)

    def _s_at(self, i: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Arc length at u inside sub-interval i: the node's value plus a partial quadrature."""
        return self.node_s[i] + self._partial(i, u)

    def _partial(self, i: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Arc length from node i to u inside sub-interval i."""
        k = self.seg[i]
        bp = self.curve.breakpoints[k]
        return _gauss(self.quartic, k, self.node_u[i] - bp, u - bp)


def arc_length_table(
    curve: PiecewiseCubic, relative_tolerance: float = RELATIVE_TOLERANCE
) -> ArcLengthTable:
    """Build the cumulative table of `curve` (any number of axes) to the relative tolerance.

    Each accepted sub-interval [a, b] satisfies |I(a,b) - I(a,m) - I(m,b)| <= tol * (b-a)/span,
    so the errors add up to about tol = relative_tolerance * (estimated length) for the whole.
    """
    if not 0 < relative_tolerance < 1:
        raise InputError(f"`relative_tolerance` must be in (0, 1), got {relative_tolerance!r}")
    coeffs, bp = speed_squared_coefficients(curve), curve.breakpoints
    h = np.diff(bp)
    seg = np.arange(curve.segments)
    first = _gauss(coeffs, seg, np.zeros_like(h), h)
    span = bp[-1] - bp[0]
    scale = float(first.sum())
    tol = relative_tolerance * max(scale, 1e-300)
    # pending sub-intervals: segment, local start, local end; start from PIECES per segment so
    # the inverse's first guess (a cubic through the nodes) is already close
    frac = np.arange(PIECES) / PIECES
    p_seg = np.repeat(seg, PIECES)
    p_a = np.repeat(h, PIECES) * np.tile(frac, seg.size)
    p_b = np.repeat(h, PIECES) * np.tile(frac + 1.0 / PIECES, seg.size)
    p_val = _gauss(coeffs, p_seg, p_a, p_b)
    acc_seg, acc_a, acc_b, acc_val = [], [], [], []
    for depth in range(_MAX_DEPTH + 1):
        m = 0.5 * (p_a + p_b)
        left = _gauss(coeffs, p_seg, p_a, m)
        right = _gauss(coeffs, p_seg, m, p_b)
        err = np.abs(p_val - left - right)
        # the last clauses: agreement to roundoff (of the sum, and of the quartic's cancellation,
        # ~eps * top speed * width), beyond which halving cannot help; and a hard budget
        ok = (err <= tol * (p_b - p_a) / span) | (depth == _MAX_DEPTH)
        ok |= err <= 64 * _EPS * np.abs(p_val)
        ok |= err <= 1024 * _EPS * np.sqrt(coeffs.top[p_seg]) * (p_b - p_a)
        if 2 * np.count_nonzero(~ok) > _MAX_PENDING:
            ok[:] = True
        ok |= (p_b - p_a) <= 8 * np.spacing(np.abs(bp[p_seg]) + p_b)
        acc_seg.append(p_seg[ok])
        acc_a.append(p_a[ok])
        acc_b.append(p_b[ok])
        acc_val.append(p_val[ok])
        keep = ~ok
        if not keep.any():
            break
        p_seg = np.concatenate([p_seg[keep], p_seg[keep]])
        p_a, p_b = np.concatenate([p_a[keep], m[keep]]), np.concatenate([m[keep], p_b[keep]])
        p_val = np.concatenate([left[keep], right[keep]])
    sg, a, b, val = (np.concatenate(x) for x in (acc_seg, acc_a, acc_b, acc_val))
    order = np.lexsort((a, sg))
    sg, a, b, val = sg[order], a[order], b[order], val[order]
    node_u = np.concatenate([bp[sg] + a, [bp[-1]]])
    node_s = np.concatenate([[0.0], np.cumsum(val)])
    for arr in (node_u, node_s, sg):
        arr.flags.writeable = False
    return ArcLengthTable(curve, node_u, node_s, sg, tol, coeffs)


_CHECK_X, _CHECK_W = np.polynomial.legendre.leggauss(16)


def step_lengths(curve: PiecewiseCubic, u: np.ndarray) -> np.ndarray:
    """Arc length between consecutive parameters u (N,) -> (N-1,), computed independently of
    any table: pieces split at the knots and the samples, each by 16-point Gauss-Legendre,
    halved where the halves disagree with the whole (a speed touching zero) to 1e-15 relative."""
    u = np.asarray(u, dtype=float)
    knots = curve.breakpoints[1:-1]
    inner = knots[(knots > u[0]) & (knots < u[-1])]
    pts = np.concatenate([u, inner])
    owner = np.concatenate([np.arange(u.size), np.searchsorted(u, inner, side="right") - 1])
    order = np.argsort(pts, kind="stable")
    pts, owner = pts[order], owner[order]
    a, b, own = pts[:-1], pts[1:], owner[:-1]
    k = curve.segment_index(0.5 * (a + b))
    quartic = speed_squared_coefficients(curve)
    bp = curve.breakpoints

    def gauss16(seg, lo, hi):
        half = 0.5 * (hi - lo)
        x = (0.5 * (hi + lo) - bp[seg])[:, None] + half[:, None] * _CHECK_X[None, :]
        return half * (_speed(quartic, seg, x) @ _CHECK_W)

    total = np.zeros(u.size)
    whole = gauss16(k, a, b)
    scale = max(float(np.abs(whole).sum()), 1e-300) / max(u.size, 1)
    for depth in range(40):
        m = 0.5 * (a + b)
        left, right = gauss16(k, a, m), gauss16(k, m, b)
        done = np.abs(left + right - whole) <= 1e-15 * scale + 64 * _EPS * np.abs(whole)
        done |= depth == 39
        np.add.at(total, own[done], (left + right)[done])
        keep = ~done
        if not keep.any():
            break
        a, b = np.concatenate([a[keep], m[keep]]), np.concatenate([m[keep], b[keep]])
        k, own = np.concatenate([k[keep], k[keep]]), np.concatenate([own[keep], own[keep]])
        whole = np.concatenate([left[keep], right[keep]])
    return total[: u.size - 1]
