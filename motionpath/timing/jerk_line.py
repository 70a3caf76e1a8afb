"""The time-optimal jerk-limited law along a straight line: the 7-segment ("double S") profile.

When every channel is affine in the curve parameter u over the whole path (linear
interpolation between two keys, or collinear keys at one constant rate), q(u) = q(u0) + q_u
(u - u0) with q_u (C,) constant, and each derivative of every channel is q_u times u's own:
|q_u,i| |u^(n)| <= L_i^(n) for all i is |u^(n)| <= min_i L_i^(n) / |q_u,i|. The problem is then
the 1-D rest-to-rest move over the distance u1 - u0 under velocity, acceleration and jerk
limits, whose time-optimal solution is the 7-segment profile of jerk +J, 0, -J, 0, -J, 0, +J
(Biagiotti & Melchiorri, *Trajectory Planning for Automatic Machines and Robots*, Springer
2008, section 3.4; the same as Ruckig's (Berscheid & Kroeger, RSS 2021) phase-synchronized
rest-to-rest answer, a straight line in joint space). Guarantee: time-optimal for that case,
every derivative within its limit (up to `topp_bounds.MARGIN`), u(t) exactly piecewise cubic.
"""

from __future__ import annotations

import math

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.splines import PiecewiseCubic
from motionpath.timing.topp_bounds import MARGIN


def constant_rates(curves: PathCurves) -> np.ndarray | None:
    """q_u (C,) when every channel is affine in u over the whole path, else None."""
    rates = []
    for c in curves.channels:
        if type(c) is not PiecewiseCubic:
            return None
        co = c.coeffs[:, :, 0]
        scale = max(float(np.max(np.abs(co[2]))), 1e-300)
        if np.max(np.abs(co[:2])) * (c.breakpoints[-1] - c.breakpoints[0]) > 1e-10 * scale:
            return None
        if np.ptp(co[2]) > 1e-10 * scale:
            return None
        rates.append(float(co[2, 0]))
    return np.array(rates)


def folded_limits(curves: PathCurves, rate: np.ndarray) -> tuple[float, float, float]:
    """(v, a, j) limits on u (u/s, u/s^2, u/s^3, inf when none) of the channels moving at q_u."""
    out = []
    for kind in ("velocity", "acceleration", "jerk"):
        lim = math.inf
        for ch, qu in zip(curves.path.channels, rate, strict=True):
            value = getattr(ch.limits, kind)
            if value is not None and qu != 0:
                lim = min(lim, value * (1 - MARGIN) / abs(qu))
        out.append(lim)
    return out[0], out[1], out[2]


def _phase(w: float, a: float, j: float) -> tuple[float, float]:
    """(jerk time, constant-acceleration time) of the fastest rise from rest to speed w."""
    if w * j >= a * a:
        return a / j, w / a - a / j
    return math.sqrt(w / j), 0.0


def _ramp_distance(vs: float, w: float, a: float, j: float) -> float:
    """Distance of the fastest change of speed between vs and w (at zero acceleration at both
    ends): the ramp is symmetric, so its mean speed is (vs + w) / 2."""
    tj, ta = _phase(abs(w - vs), a, j)
    return (vs + w) / 2 * (2 * tj + ta)


def double_s(
    distance: float, v: float, a: float, j: float, v0: float = 0.0, v1: float = 0.0
) -> list[tuple[float, float, float]] | None:
    """(duration s, start acceleration, jerk) of the 7 segments (zero-length ones dropped) of
    the time-optimal move over `distance` > 0 within v, a, j (any may be inf, not both a and
    j), from speed v0 to speed v1 (0 <= v0, v1 <= v), at zero acceleration at both ends: a ramp
    from v0 up to the peak speed w, a cruise at w, a ramp down to v1, with w the largest that
    fits in the distance (Biagiotti & Melchiorri section 3.4.2; from rest to rest w has a closed
    form, otherwise it is found by bisection: the ramps' distance grows with w). None when no
    move within the limits gets from v0 to v1 in the distance (it is too short to change speed
    by |v1 - v0|)."""
    low = max(v0, v1)
    need = _ramp_distance(min(v0, v1), low, a, j) if v0 != v1 else 0.0
    if need > distance * (1 + 1e-12):
        return None
    tj, ta = _phase(v, a, j) if math.isfinite(v) else (math.inf, math.inf)
    if v0 == 0.0 and v1 == 0.0:
        if math.isfinite(v) and v * (2 * tj + ta) <= distance:
            w = v
        elif math.isinf(a) or distance < 2 * a**3 / j**2:
            w = (distance * math.sqrt(j) / 2) ** (2 / 3)
        else:
            r = a / j
            w = a / 2 * (-r + math.sqrt(r * r + 4 * distance / a))
    else:

        def ramps(w: float) -> float:
            return _ramp_distance(v0, w, a, j) + _ramp_distance(v1, w, a, j)

        if math.isfinite(v) and ramps(v) <= distance:
            w = v
        else:
            lo, hi = low, v if math.isfinite(v) else max(2 * low, 1.0)
            while not math.isfinite(v) and ramps(hi) <= distance:
                lo, hi = hi, 2 * hi
            for _ in range(200):  # to the last bit: lo keeps ramps(lo) <= distance
                mid = 0.5 * (lo + hi)
                if mid in (lo, hi):
                    break
                lo, hi = (mid, hi) if ramps(mid) <= distance else (lo, mid)
            w = lo
    up, down = _phase(w - v0, a, j), _phase(w - v1, a, j)
    cruise = distance - _ramp_distance(v0, w, a, j) - _ramp_distance(v1, w, a, j)
    tv = cruise / w if cruise > 1e-12 * distance else 0.0  # else the ramps meet (rounding)
    rise = (w - v0) / (up[0] + up[1]) if w > v0 else 0.0
    fall = (w - v1) / (down[0] + down[1]) if w > v1 else 0.0
    plan = [
        (up[0], 0.0, j),
        (up[1], rise, 0.0),
        (up[0], rise, -j),
        (tv, 0.0, 0.0),
        (down[0], 0.0, -j),
        (down[1], -fall, 0.0),
        (down[0], -fall, j),
    ]
    return [seg for seg in plan if seg[0] > 0]


def line_law(
    curves: PathCurves, rate: np.ndarray, ends_u: tuple[float, float] = (0.0, 0.0)
) -> PiecewiseCubic | None:
    """u(t) (1 axis) of the time-optimal move along the straight path from u' = ends_u[0] to
    u' = ends_u[1] (u/s; 0: at rest), or None when the folded acceleration and jerk are both
    unlimited (nothing bounds the rise to speed) or no move within the limits joins those
    speeds over the path (see `double_s`)."""
    v, a, j = folded_limits(curves, rate)
    if math.isinf(a) and math.isinf(j):
        return None
    u0, u1 = curves.interval
    plan = double_s(u1 - u0, v, a, j, *ends_u)
    if plan is None:
        return None
    coeffs = np.zeros((4, len(plan), 1))
    bp = [u0]  # the law starts at the path's start time
    pos, speed = u0, float(ends_u[0])
    for i, (dt, acc, jerk) in enumerate(plan):
        coeffs[:, i, 0] = (jerk / 6, acc / 2, speed, pos)
        pos += ((jerk / 6 * dt + acc / 2) * dt + speed) * dt
        speed += (jerk / 2 * dt + acc) * dt
        bp.append(bp[-1] + dt)
    return PiecewiseCubic(np.array(bp), coeffs)
