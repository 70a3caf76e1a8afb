"""NURBS curves in time ("Spline Representations", section 13: rational splines) of degree 1 to 3,
converted exactly to a `RationalCurve`, and the exact circle and arc of an orbit.

A non-uniform rational B-spline of degree p with control points p_i, weights w_i > 0 and knots
u_0 <= ... <= u_n+p+1 is (L. Piegl and W. Tiller, *The NURBS Book*, 2nd ed. 1997, Eq. 4.1)

    x(t) = sum_i w_i p_i N_i,p(t) / sum_i w_i N_i,p(t),   t in [u_p, u_n+1],

the projection of the polynomial B-spline of the homogeneous points (w_i p_i, w_i) (Eq. 4.2 to
4.5). `nurbs_piecewise` runs the Cox-de Boor recursion (Eq. 2.5, as `splines.bspline` does for
cubics) on polynomials for the numerator and the denominator of every knot span; `de_boor` is
de Boor's algorithm in homogeneous coordinates (Algorithm A4.1 with A3.1), the pointwise
cross-check. With every weight 1 a NURBS is the B-spline of its control points. For positive
weights the curve keeps the B-spline's convex-hull property (each span lies in the convex hull of
its p+1 control points; Piegl and Tiller, property P4.5) and its local control; a weight above 1
pulls the curve towards its point, below 1 pushes it away.

**Circles.** `circle_arc` is Piegl and Tiller's Algorithm A7.1 (MakeNurbsCircle, section 7.5):
an arc of sweep theta is split into n = 1..4 equal arcs of at most 90 degrees; each is a
quadratic rational Bezier arc whose end points lie on the circle with weight 1 and whose middle
point is the intersection of the end tangents, at distance R / cos(dtheta/2) from the centre, with
weight cos(dtheta/2) (section 7.3, the circular arc as a conic); the interior knots are double,
so each arc is one knot span. Every point of it lies on the circle exactly (to rounding).

**Time.** Knots are times in seconds. A control point's keyframe time is its Greville abscissa
(the average of its p knots u_i+1..u_i+p: where it pulls hardest): for an orbit the on-circle
points are at the arcs' end times (each arc takes an equal share of the duration) and the
middle points halfway between. Within each arc time runs linearly in the Bezier parameter, which
does **not** move at constant angular speed: for w = cos(a/2) the angle is
a/2 + 2 atan((2u - 1) tan(a/4)) on an arc of sweep a, so the speed is lowest at the arc's ends and
highest in its middle (by 1 / cos^2(a/4): 17 % for 90-degree arcs) and the acceleration jumps at
the joints (C1, G2). `timing: {mode: arclength}` runs it at constant speed.
"""

from __future__ import annotations

import math

import numpy as np

from motionpath.errors import InputError
from motionpath.splines.bspline import de_boor_points, times_linear
from motionpath.splines.rational import RationalCurve

DEGREES = (1, 2, 3)
#: How `keyframe_knots` spaces the knots when no explicit knot vector is given.
KNOT_RULES = ("keyframes", "uniform")
#: Weights are positive and within this range (beyond it a span's denominator loses precision).
WEIGHT_RANGE = (1e-6, 1e6)


def _check(knots, control, weights, degree: int):
    u = np.asarray(knots, dtype=float)
    p = np.asarray(control, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    w = np.asarray(weights, dtype=float)
    if degree not in DEGREES:
        raise InputError(f"`degree` must be one of {DEGREES}, got {degree!r}")
    if u.ndim != 1 or p.ndim != 2 or w.shape != (p.shape[0],):
        raise InputError(
            f"`knots` must be 1-D, `control` (points, axes) and `weights` (points,), got "
            f"{u.shape}, {p.shape} and {w.shape}"
        )
    if p.shape[0] < degree + 1:
        raise InputError(
            f"a degree-{degree} NURBS needs at least {degree + 1} control points, got {p.shape[0]}"
        )
    if u.size != p.shape[0] + degree + 1:
        raise InputError(
            f"a degree-{degree} NURBS with {p.shape[0]} control points needs "
            f"{p.shape[0] + degree + 1} knots, got {u.size}"
        )
    if not np.all(np.isfinite(u)) or np.any(np.diff(u) < 0):
        raise InputError("`knots` must be finite and non-decreasing")
    if not u[degree] < u[-degree - 1]:
        raise InputError(f"`knots` give an empty domain [u_{degree}, u_n+1]")
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InputError("`weights` must be positive")
    return u, p, w


def span_basis(knots: np.ndarray, spans: np.ndarray, degree: int) -> np.ndarray:
    """The p+1 non-zero blending functions N_j-p..j,p on each knot span j (spans (S,) with
    u_j < u_j+1), by the Cox-de Boor recursion on polynomials in x = t - u_j.

    Returns (S, p+1 functions, 4 coefficients), ascending powers [1, x, x^2, x^3]."""
    u = np.asarray(knots, dtype=float)
    j = np.asarray(spans, dtype=int)
    basis = np.zeros((j.size, 1, 4))
    basis[:, 0, 0] = 1.0
    for d in range(1, degree + 1):
        nxt = np.zeros((j.size, d + 1, 4))
        for r in range(d + 1):  # N_i,d with i = j - d + r
            i = j - d + r
            if r > 0:
                nxt[:, r] += times_linear(basis[:, r - 1], u[j] - u[i], u[i + d] - u[i])
            if r < d:
                width = u[i + d + 1] - u[i + 1]
                nxt[:, r] -= times_linear(basis[:, r], u[j] - u[i + d + 1], width)
        basis = nxt
    return basis


def spans_of(knots: np.ndarray, count: int, degree: int) -> np.ndarray:
    """Indices j of the knot spans [u_j, u_j+1) of positive width in the domain."""
    u = np.asarray(knots, dtype=float)
    spans = np.arange(degree, count)
    return spans[u[spans + 1] > u[spans]]


def nurbs_piecewise(
    knots: np.ndarray, control: np.ndarray, weights: np.ndarray, degree: int = 3
) -> RationalCurve:
    """The NURBS with `knots` (n+p+2,) s, control points (n+1, axes) and weights (n+1,) as an
    exact `RationalCurve` over its domain [u_p, u_n+1], one segment per knot span."""
    u, p, w = _check(knots, control, weights, degree)
    spans = spans_of(u, p.shape[0], degree)
    basis = span_basis(u, spans, degree)  # (S, p+1, 4 ascending)
    idx = spans[:, None] + np.arange(-degree, 1)[None, :]
    num = np.einsum("sfc,sfa->csa", basis, (w[:, None] * p)[idx])  # (4 ascending, S, axes)
    den = np.einsum("sfc,sf->cs", basis, w[idx])
    bp = np.append(u[spans], u[spans[-1] + 1])
    return RationalCurve(bp, num[::-1], den[::-1])


def de_boor(
    knots: np.ndarray, control: np.ndarray, weights: np.ndarray, degree: int, time_s: np.ndarray
) -> np.ndarray:
    """The NURBS at times time_s (N,) in its domain -> (N, axes), by de Boor's algorithm on the
    homogeneous points (w p, w) and a division at the end."""
    u, p, w = _check(knots, control, weights, degree)
    out = de_boor_points(u, np.column_stack([w[:, None] * p, w]), degree, time_s, "NURBS")
    return out[:, :-1] / out[:, -1:]


def keyframe_knots(
    time_s: np.ndarray, degree: int = 3, closed: bool = False, rule: str = "keyframes"
) -> np.ndarray:
    """The knot vector of a path channel's NURBS from its keyframe times t_0..t_n (s).

    Clamped (open): t_0 and t_n p+1 times each, and n-p interior knots: for "keyframes" the
    averages of p consecutive interior times (t_j + ... + t_j+p-1) / p, j = 1..n-p (Piegl and
    Tiller, Eq. 9.8; for p = 3 the B-spline's rule), for "uniform" evenly spaced on [t_0, t_n].
    Closed (periodic; the last keyframe repeats the first): the keyframe times themselves (or
    evenly spaced), continued periodically p knots beyond each end (`keyframe_control`)."""
    t = np.asarray(time_s, dtype=float)
    if rule not in KNOT_RULES:
        raise InputError(f"`knots` must be one of {', '.join(KNOT_RULES)}, got {rule!r}")
    n = t.size - 1
    p = degree
    if closed:
        if n < p:
            raise InputError(
                f"a closed degree-{p} NURBS needs at least {p + 1} keys (the last closes the "
                f"loop), got {t.size}"
            )
        base = t if rule == "keyframes" else np.linspace(t[0], t[-1], n + 1)
        period = base[-1] - base[0]
        return np.concatenate([base[n - p : n] - period, base, base[1 : p + 1] + period])
    if t.size < p + 1:
        raise InputError(
            f"a clamped degree-{p} NURBS needs at least {p + 1} control points, got {t.size}"
        )
    if rule == "uniform":
        interior = np.linspace(t[0], t[-1], n - p + 2)[1:-1]
    else:
        interior = np.array([t[j : j + p].mean() for j in range(1, n - p + 1)])
    return np.concatenate([np.full(p + 1, t[0]), interior, np.full(p + 1, t[-1])])


def keyframe_control(
    values: np.ndarray, weights: np.ndarray, degree: int = 3, closed: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Control points and weights that go with `keyframe_knots`: the keys as they are when open;
    when closed the n distinct ones wrapped round (one before, p-1 after) with the loop's offset
    p_n - p_0 (0 for a loop, 360 deg for a turntable), their weights wrapped alike."""
    v = np.asarray(values, dtype=float)
    w = np.asarray(weights, dtype=float)
    if not closed:
        return v, w
    n = v.shape[0] - 1
    offset = v[n] - v[0]
    after = np.arange(degree - 1) % n
    control = np.concatenate([v[n - 1 : n] - offset, v[:n], v[after] + offset])
    return control, np.concatenate([w[n - 1 : n], w[:n], w[after]])


def check_knot_vector(knots, time_s: np.ndarray, degree: int) -> np.ndarray:
    """An explicit knot vector (s) for keys at time_s (K,): K + p + 1 non-decreasing knots whose
    domain [u_p, u_K] is the keys' [t_0, t_K-1], no interior knot more than p times."""
    u = np.asarray(knots, dtype=float)
    t = np.asarray(time_s, dtype=float)
    k = t.size
    if u.ndim != 1 or u.size != k + degree + 1:
        raise InputError(
            f"a degree-{degree} NURBS with {k} control points needs {k + degree + 1} knots, "
            f"got {u.size}"
        )
    if not np.all(np.isfinite(u)) or np.any(np.diff(u) < 0):
        raise InputError("knots must be finite and non-decreasing")
    slack = 1e-9 * max(abs(t[-1] - t[0]), 1.0)
    if abs(u[degree] - t[0]) > slack or abs(u[k] - t[-1]) > slack:
        raise InputError(
            f"the knots' domain [u_{degree}, u_{k}] = [{u[degree]:g}, {u[k]:g}] s must be the "
            f"keys' times [{t[0]:g}, {t[-1]:g}] s"
        )
    inner = u[degree + 1 : k]
    if inner.size:
        _, counts = np.unique(inner, return_counts=True)
        if counts.max() > degree:
            raise InputError(
                f"an interior knot is repeated {counts.max()} times; at most {degree} (the "
                "degree), or the curve breaks"
            )
    return u


def nurbs_curve(
    time_s: np.ndarray,
    values: np.ndarray,
    weights: np.ndarray | float = 1.0,
    degree: int = 3,
    closed: bool = False,
    knots: str | tuple | np.ndarray = "keyframes",
) -> RationalCurve:
    """The NURBS of a path channel or group: keyframe values (K, axes) are its control points,
    `weights` (K,) theirs; knots by `keyframe_knots`, or an explicit knot vector in seconds
    (then `closed` is in the knots, and the keys are not wrapped). Spans [t_0, t_K-1]."""
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    v = v[:, None] if v.ndim == 1 else v
    w = np.broadcast_to(np.asarray(weights, dtype=float), (t.size,)).copy()
    lo, hi = WEIGHT_RANGE
    if not np.all(np.isfinite(w)) or np.any((w < lo) | (w > hi)):
        raise InputError(f"NURBS weights must be within [{lo:g}, {hi:g}]")
    if not isinstance(knots, str):
        u = check_knot_vector(knots, t, degree)
        return nurbs_piecewise(u, v, w, degree)
    u = keyframe_knots(t, degree, closed, knots)
    control, cw = keyframe_control(v, w, degree, closed)
    return nurbs_piecewise(u, control, cw, degree)


def span_control_points(
    time_s: np.ndarray,
    values: np.ndarray,
    degree: int = 3,
    closed: bool = False,
    knots: str | tuple | np.ndarray = "keyframes",
) -> tuple[np.ndarray, list[np.ndarray]]:
    """(intervals (S, 2) s, control points) of every segment (knot span) of `nurbs_curve` with
    the same arguments, in time order: segment k over intervals[k] lies in the convex hull of
    its p+1 control points (p+1, axes)."""
    t = np.asarray(time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    v = v[:, None] if v.ndim == 1 else v
    if isinstance(knots, str):
        u = keyframe_knots(t, degree, closed, knots)
        control, _ = keyframe_control(v, np.ones(t.size), degree, closed)
    else:
        u, control = check_knot_vector(knots, t, degree), v
    spans = spans_of(u, control.shape[0], degree)
    intervals = np.column_stack([u[spans], u[spans + 1]])
    return intervals, [control[j - degree : j + 1] for j in spans]


def circle_arc(
    centre: np.ndarray,
    radius: float,
    x_axis: np.ndarray,
    y_axis: np.ndarray,
    start_deg: float,
    sweep_deg: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Piegl and Tiller's Algorithm A7.1: the degree-2 NURBS of the arc of `radius` about
    `centre` in the plane of the orthonormal x_axis, y_axis (axes,), from start_deg (measured
    from x_axis towards y_axis) through sweep_deg (negative: the other way; |sweep| <= 360).

    Returns control points (2n+1, axes), weights (2n+1,) and knots (2n+4,) on [0, 1], with n =
    1..4 arcs of equal sweep (at most 90 degrees each) and double interior knots."""
    o = np.asarray(centre, dtype=float)
    ex, ey = np.asarray(x_axis, dtype=float), np.asarray(y_axis, dtype=float)
    if not 0 < abs(sweep_deg) <= 360:
        raise InputError(
            f"an arc's sweep must be non-zero and at most 360 degrees, got {sweep_deg}"
        )
    if not radius > 0:
        raise InputError(f"an arc's radius must be positive, got {radius}")
    narcs = min(4, max(1, math.ceil(abs(sweep_deg) / 90.0 - 1e-12)))
    dtheta = math.radians(sweep_deg) / narcs
    w1 = math.cos(dtheta / 2)
    start = math.radians(start_deg)
    angles = start + dtheta * np.arange(narcs + 1)
    ends = o + radius * (np.cos(angles)[:, None] * ex + np.sin(angles)[:, None] * ey)
    mids = 0.5 * (angles[:-1] + angles[1:])
    far = radius / w1  # the tangents at the arc's ends meet at R / cos(dtheta/2)
    middles = o + far * (np.cos(mids)[:, None] * ex + np.sin(mids)[:, None] * ey)
    control = np.empty((2 * narcs + 1, o.size))
    control[0::2] = ends
    control[1::2] = middles
    weights = np.ones(2 * narcs + 1)
    weights[1::2] = w1
    inner = np.repeat(np.arange(1, narcs) / narcs, 2)
    knots = np.concatenate([[0.0, 0.0, 0.0], inner, [1.0, 1.0, 1.0]])
    return control, weights, knots


def greville(knots: np.ndarray, degree: int) -> np.ndarray:
    """The Greville abscissae (u_i+1 + ... + u_i+p) / p of every control point."""
    u = np.asarray(knots, dtype=float)
    count = u.size - degree - 1
    return np.array([u[i + 1 : i + degree + 1].mean() for i in range(count)])


def plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal (x_axis, y_axis) of the plane with `normal` (3,), right-handed about it:
    x_axis is the first coordinate axis projected into the plane (the second one when the
    normal is within 45 degrees of the first), y_axis = normal x x_axis."""
    n = np.asarray(normal, dtype=float)
    size = float(np.linalg.norm(n))
    if not size > 0:
        raise InputError("an orbit's normal must not be zero")
    n = n / size
    ref = np.eye(3)[0] if abs(n[0]) < math.sqrt(0.5) else np.eye(3)[1]
    ex = ref - np.dot(ref, n) * n
    ex /= np.linalg.norm(ex)
    return ex, np.cross(n, ex)


def orbit_keys(
    centre: np.ndarray,
    radius: float,
    x_axis: np.ndarray,
    y_axis: np.ndarray,
    start_deg: float,
    sweep_deg: float,
    start_s: float,
    end_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """An orbit as keys of a degree-2 NURBS: (times (K,) s, control points (K, axes), weights
    (K,), knots (K+3,) s), the arc of `circle_arc` run from start_s to end_s, each of its arcs in
    an equal share of the time; a key's time is its Greville abscissa (module docstring)."""
    if not end_s > start_s:
        raise InputError(f"an orbit must end after it starts, got [{start_s:g}, {end_s:g}] s")
    control, weights, unit = circle_arc(centre, radius, x_axis, y_axis, start_deg, sweep_deg)
    knots = start_s + unit * (end_s - start_s)
    knots[-3:] = end_s
    return greville(knots, 2), control, weights, knots
