"""Cubic B-spline curves in time ("Spline Representations", section 10), converted exactly to a
`PiecewiseCubic`.

A B-spline approximates its control points: the curve does not pass through them (except the
first and last of a clamped curve). It is C2 where its knots are simple, each control point moves
only the four segments around it (local control), and on every segment the curve is a convex
combination of that segment's four control points (the convex-hull property).

The blending functions are the Cox-de Boor recursion (section 10; C. de Boor, "A Practical Guide
to Splines" (1978); L. Piegl and W. Tiller, "The NURBS Book" (1997), Eq. 2.5)

    N_i,0(t) = 1 on [u_i, u_i+1), else 0
    N_i,d(t) = (t - u_i) / (u_i+d - u_i) N_i,d-1(t) + (u_i+d+1 - t) / (u_i+d+1 - u_i+1) N_i+1,d-1(t)

(0/0 taken as 0), and x(t) = sum_i p_i N_i,3(t). `bspline_piecewise` runs the recursion on
polynomials (the exact cubic of every knot span, in x = t - u_j); `de_boor` is de Boor's
algorithm at given times (Piegl and Tiller, Algorithm A3.1 in its triangular form), kept as the
pointwise evaluator and the cross-check.

Knots are times in seconds. `keyframe_knots` says how a path's keyframe times become knots.
"""

from __future__ import annotations

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.piecewise import PiecewiseCubic

DEGREE = 3
#: How `keyframe_knots` spaces the knots: from the keyframe times, or evenly between the ends.
KNOT_RULES = ("keyframes", "uniform")
#: A clamped cubic B-spline needs at least this many control points (one Bezier segment).
MIN_CONTROL_POINTS = 4
#: A closed (periodic) one needs this many distinct control points (the closing key repeats).
MIN_CLOSED_CONTROL_POINTS = 3


def _check_control(knots: np.ndarray, control: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    u = np.asarray(knots, dtype=float)
    p = np.asarray(control, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    if u.ndim != 1 or p.ndim != 2:
        raise InputError(
            f"`knots` must be 1-D and `control` (points, axes), got {u.shape} and {p.shape}"
        )
    if u.size != p.shape[0] + DEGREE + 1:
        raise InputError(
            f"a cubic B-spline with {p.shape[0]} control points needs {p.shape[0] + 4} knots, "
            f"got {u.size}"
        )
    if p.shape[0] < DEGREE + 1:
        raise InputError(f"a cubic B-spline needs at least 4 control points, got {p.shape[0]}")
    if not np.all(np.isfinite(u)) or np.any(np.diff(u) < 0):
        raise InputError("`knots` must be finite and non-decreasing")
    if not u[DEGREE] < u[-DEGREE - 1]:
        raise InputError("`knots` give an empty domain [u_3, u_n+1]")
    return u, p


def span_polynomials(knots: np.ndarray, spans: np.ndarray) -> np.ndarray:
    """The four non-zero cubic blending functions N_j-3..j,3 on each knot span j (spans (S,)
    indices with u_j < u_j+1), by the Cox-de Boor recursion on polynomials in x = t - u_j.

    Returns (S, 4 functions, 4 coefficients), coefficients in ascending powers [1, x, x^2, x^3].
    """
    u = np.asarray(knots, dtype=float)
    j = np.asarray(spans, dtype=int)
    basis = np.zeros((j.size, 1, 4))
    basis[:, 0, 0] = 1.0  # N_j,0 = 1 on its span
    for d in range(1, DEGREE + 1):
        nxt = np.zeros((j.size, d + 1, 4))
        for r in range(d + 1):  # N_i,d with i = j - d + r
            i = j - d + r
            if r > 0:  # (t - u_i) / (u_i+d - u_i) * N_i,d-1, with t - u_i = x + (u_j - u_i)
                nxt[:, r] += times_linear(basis[:, r - 1], u[j] - u[i], u[i + d] - u[i])
            if r < d:  # (u_i+d+1 - t) / (u_i+d+1 - u_i+1) * N_i+1,d-1
                width = u[i + d + 1] - u[i + 1]
                nxt[:, r] -= times_linear(basis[:, r], u[j] - u[i + d + 1], width)
        basis = nxt
    return basis


def times_linear(poly: np.ndarray, offset: np.ndarray, width: np.ndarray) -> np.ndarray:
    """poly(x) * (x + offset) / width for polynomials (S, 4) ascending; 0 where width is 0."""
    safe = np.where(width > 0, width, 1.0)
    out = np.zeros_like(poly)
    out[:, 1:] = poly[:, :-1]
    out += poly * offset[:, None]
    return np.where((width > 0)[:, None], out / safe[:, None], 0.0)


def bspline_piecewise(knots: np.ndarray, control: np.ndarray) -> PiecewiseCubic:
    """The cubic B-spline with `knots` (n+5,) in seconds and control points `control` (n+1,
    axes) as an exact `PiecewiseCubic` over its domain [u_3, u_n+1], one segment per knot span
    of positive width."""
    u, p = _check_control(knots, control)
    n1 = p.shape[0]
    spans = np.arange(DEGREE, n1)
    spans = spans[u[spans + 1] > u[spans]]
    basis = span_polynomials(u, spans)  # (S, 4, 4 ascending)
    idx = spans[:, None] + np.arange(-DEGREE, 1)[None, :]  # control points p_j-3..p_j
    ascending = np.einsum("sfc,sfa->csa", basis, p[idx])  # (4 ascending, S, axes)
    bp = np.append(u[spans], u[spans[-1] + 1])
    return PiecewiseCubic(bp, ascending[::-1])


def de_boor(knots: np.ndarray, control: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    """The cubic B-spline at times time_s (N,) in its domain -> (N, axes), by de Boor's
    algorithm (repeated convex combinations of the four control points of each time's span)."""
    u, p = _check_control(knots, control)
    return de_boor_points(u, p, DEGREE, time_s, "B-spline")


def de_boor_points(
    u: np.ndarray, p: np.ndarray, degree: int, time_s: np.ndarray, what: str
) -> np.ndarray:
    """de Boor's algorithm on checked knots u and points p (n+1, D) of `degree` at times
    time_s (N,) in the domain [u_degree, u_(-degree-1)] -> (N, D); `what` names the curve."""
    t = np.atleast_1d(np.asarray(time_s, dtype=float))
    lo, hi = u[degree], u[-degree - 1]
    if np.any((t < lo) | (t > hi)):
        raise InputError(f"`time_s` must lie in the {what}'s domain [{lo:g}, {hi:g}] s")
    k = np.clip(np.searchsorted(u, t, side="right") - 1, degree, p.shape[0] - 1)
    d = [p[k - degree + r].copy() for r in range(degree + 1)]
    for r in range(1, degree + 1):
        for jj in range(degree, r - 1, -1):
            left = u[jj + k - degree]
            right = u[jj + 1 + k - r]
            alpha = ((t - left) / (right - left))[:, None]
            d[jj] = (1.0 - alpha) * d[jj - 1] + alpha * d[jj]
    return d[degree]


def keyframe_knots(time_s: np.ndarray, closed: bool, rule: str = "keyframes") -> np.ndarray:
    """The knot vector of a path channel's B-spline from its keyframe times t_0..t_n (s).

    Clamped (open), n+1 control points, n+5 knots: t_0 four times, the interior knots, t_n four
    times, so the curve starts at the first control point at t_0 and ends at the last at t_n.
    The n-3 interior knots are, for `rule` "keyframes", the averages of three consecutive
    interior times (t_j + t_j+1 + t_j+2) / 3, j = 1..n-3 (Piegl and Tiller, Eq. 9.8; with evenly
    spaced keyframes these are the keyframe times t_2..t_n-2), and for "uniform" evenly spaced
    on [t_0, t_n] (n-2 equal spans; only t_0 and t_n enter).

    Closed (periodic; the last keyframe repeats the first): knots at the keyframe times
    themselves ("keyframes") or evenly spaced on [t_0, t_n] ("uniform"), continued periodically
    with period T = t_n - t_0 three knots beyond each end: n+7 knots for the n+3 control points
    p_n-1 - offset, p_0, ..., p_n-1, p_0 + offset, p_1 + offset (see `bspline_curve`).
    """
    t = np.asarray(time_s, dtype=float)
    if rule not in KNOT_RULES:
        raise InputError(f"`knots` must be one of {', '.join(KNOT_RULES)}, got {rule!r}")
    n = t.size - 1
    if closed:
        if n < MIN_CLOSED_CONTROL_POINTS:
            raise InputError(
                f"a closed B-spline needs at least {MIN_CLOSED_CONTROL_POINTS + 1} keys "
                f"(the last closes the loop), got {t.size}"
            )
        base = t if rule == "keyframes" else np.linspace(t[0], t[-1], n + 1)
        period = base[-1] - base[0]
        return np.concatenate([base[n - 3 : n] - period, base, base[1:4] + period])
    if t.size < MIN_CONTROL_POINTS:
        raise InputError(
            f"a clamped cubic B-spline needs at least {MIN_CONTROL_POINTS} control points, "
            f"got {t.size}"
        )
    if rule == "uniform":
        interior = np.linspace(t[0], t[-1], n - 1)[1:-1]
    else:
        interior = (t[1 : n - 2] + t[2 : n - 1] + t[3:n]) / 3.0
    return np.concatenate([np.full(4, t[0]), interior, np.full(4, t[-1])])


def keyframe_control(values: np.ndarray, closed: bool) -> np.ndarray:
    """The control points (rows) that go with `keyframe_knots`: the keyframe values (K, axes)
    as they are when open; when closed, the K-1 distinct ones wrapped round with the loop's
    offset p_n - p_0 (0 for a loop, 360 deg for a turntable that keeps turning)."""
    p = np.asarray(values, dtype=float)
    if not closed:
        return p
    n = p.shape[0] - 1
    offset = p[n] - p[0]
    return np.concatenate([p[n - 1 : n] - offset, p[:n], p[:2] + offset])


def bspline_curve(
    time_s: np.ndarray, values: np.ndarray, closed: bool = False, knots: str = "keyframes"
) -> PiecewiseCubic:
    """The cubic B-spline of a path channel: keyframe values (K, axes) are its control points,
    keyframe times (K,) s give its knots (`keyframe_knots`). The curve spans [t_0, t_K-1]."""
    t = np.asarray(time_s, dtype=float)
    return bspline_piecewise(keyframe_knots(t, closed, knots), keyframe_control(values, closed))
