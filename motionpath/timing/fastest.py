"""The fastest time law u(t) along a path such that every channel keeps its limits.

Method (time-optimal path parameterization, reachability form):

1. A grid u_0..u_N over the path's curve parameter (keyframe time): every knot of every channel
   and at least `PER_SEGMENT` points per piece. With x = u'^2, a channel's velocity is
   q_u sqrt(x) and its acceleration q_uu x + q_u u'', where u'' = dx/du / 2 is constant on each
   grid interval (x linear in u). Velocity limits bound x; acceleration limits bound u'' by
   affine functions of x, collocated at each interval's start.
2. A backward pass (largest x from which the path can still stop at the end) and a forward
   pass (largest reachable x from rest) give the bang-bang profile. The path starts and ends at
   rest, and stops at knots where a channel's velocity jumps (a C0 kink cannot be passed moving).
3. u(t) is then piecewise quadratic in time. Where a channel has a jerk limit, u is smoothed by
   a moving average of width w in time (exactly, as a piecewise cubic), which makes u'' continuous
   and u''' bounded; several w are tried and the shortest result kept.
4. Tightening and verification: on times that scale with the law (16 per sample period and both
   sides of every breakpoint) every velocity/acceleration/jerk is compared with its limit and
   the whole law is scaled in time by lambda = max(r_v, r_a^(1/2), r_j^(1/3)) (derivative nu
   scales by lambda^-nu), so the continuous worst case meets its limit; then the samples at the
   stream's rate, which are what is sent, are checked and the law slowed further until none
   exceeds. The collocation error between grid points is thereby removed, not ignored, and at
   least one limit is reached.
"""

from __future__ import annotations

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.errors import InputError
from motionpath.model.limits import DERIVATIVE_ORDER, with_suffix
from motionpath.model.path import nothing_to_time_by
from motionpath.model.timing import MAX_SAMPLES
from motionpath.splines import PiecewiseCubic
from motionpath.timing.retime import ParameterLaw, RetimedCurve, dense_peaks

#: Minimum grid points per interval between knots, and the grid size aimed at.
PER_SEGMENT = 8
GRID_POINTS = 3000


def _grid(curves: PathCurves) -> tuple[np.ndarray, np.ndarray]:
    """Grid (N+1,) over the path and the indices of the knots in it."""
    lo, hi = curves.interval
    knots = np.unique(np.concatenate([c.breakpoints for c in curves.channels]))
    knots = knots[(knots >= lo) & (knots <= hi)]
    per = max(PER_SEGMENT, int(np.ceil(GRID_POINTS / max(knots.size - 1, 1))))
    frac = np.arange(per) / per
    inner = (knots[:-1, None] + np.diff(knots)[:, None] * frac[None, :]).ravel()
    grid = np.concatenate([inner, [knots[-1]]])
    return grid, np.arange(0, grid.size, per)


def _stop_knots(curves: PathCurves, grid: np.ndarray, knot_idx: np.ndarray) -> np.ndarray:
    """Grid indices of knots where some channel's velocity jumps (the path must stop there)."""
    stops = []
    for c in curves.channels:
        for k in range(1, c.segments):
            left, right = c.one_sided(k, 1, "left")[0], c.one_sided(k, 1, "right")[0]
            if abs(right - left) > 1e-9 * max(abs(left), abs(right), 1e-300):
                stops.append(int(np.argmin(np.abs(grid - c.breakpoints[k]))))
    return np.array(sorted(set(stops)), dtype=int)


def _bounds(curves: PathCurves, grid: np.ndarray):
    """Per grid point: x cap (N+1,), and the affine u'' bounds a (N+1, C), B (N+1, C) with
    a x - B <= u'' <= a x + B for the channels that constrain u'' (B = inf elsewhere)."""
    path = curves.path
    q1 = curves.evaluate(grid, 1)
    q2 = curves.evaluate(grid, 2)
    n, chans = q1.shape
    span = curves.interval[1] - curves.interval[0]
    cap = np.full(n, (1e6 * span) ** 2)  # nothing moves: pass in (almost) no time
    a = np.zeros((n, chans))
    b = np.full((n, chans), np.inf)
    scale = np.max(np.abs(q1), axis=0) + 1e-300
    for i, ch in enumerate(path.channels):
        lim = ch.limits
        moving = np.abs(q1[:, i]) > 1e-12 * scale[i]
        if lim.velocity is not None:
            with np.errstate(divide="ignore"):
                v_cap = np.where(moving, (lim.velocity / np.abs(q1[:, i])) ** 2, np.inf)
            cap = np.minimum(cap, v_cap)
        if lim.acceleration is not None:
            acc = lim.acceleration
            with np.errstate(divide="ignore", invalid="ignore"):
                a[:, i] = np.where(moving, -q2[:, i] / q1[:, i], 0.0)
                b[:, i] = np.where(moving, acc / np.abs(q1[:, i]), np.inf)
                still_cap = np.where(~moving & (q2[:, i] != 0), acc / np.abs(q2[:, i]), np.inf)
            cap = np.minimum(cap, still_cap)
    # x where the u'' interval is non-empty: a_i x - B_i <= a_j x + B_j for every pair
    diff = a[:, :, None] - a[:, None, :]
    summ = b[:, :, None] + b[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        pair = np.where(diff > 0, summ / diff, np.inf)
    cap = np.minimum(cap, pair.reshape(n, -1).min(axis=1))
    return cap, a, b


def _passes(grid: np.ndarray, cap: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = u'^2 (N+1,) of the fastest profile from rest to rest under the bounds.

    On interval k, u'' = (x[k+1] - x[k]) / (2 du) must satisfy the acceleration bounds at both
    of its ends (collocating at one end only lets a channel whose q_u vanishes there escape).

    Each pass is a recurrence over the grid. The coefficients of every bound are computed for the
    whole grid at once (a bound that does not apply becomes +inf, which no minimum takes), so the
    loop only takes minima of a few floats: the same operations on the same numbers as bound by
    bound, hence the same x, without numpy's per-call cost on arrays of a few channels."""
    n = grid.size
    inf = np.inf
    two = (2 * np.diff(grid))[:, None]  # (N, 1): 2 du of interval k
    fin0, fin1 = np.isfinite(b[:-1]), np.isfinite(b[1:])  # the bounds at k and at k+1
    with np.errstate(invalid="ignore", over="ignore"):
        slope0 = 1 + two * a[:-1]  # lower bound at k: x (1 + 2du a_k) <= x1 + 2du B_k
        tb0 = two * b[:-1]
        slope1 = 1 - two * a[1:]  # bounds at k+1: x1 (1 - 2du a') <= x + 2du B' (and below)
        tb1 = two * b[1:]
    use0 = fin0 & (slope0 > 0)
    use1 = fin1 & (slope1 > 0)
    # backward: the largest x from which the path can still stop at the end
    lower0 = list(
        zip(np.where(use0, tb0, inf).tolist(), np.where(use0, slope0, 1.0).tolist(), strict=True)
    )
    lower1 = list(
        zip(np.where(fin1, slope1, 1.0).tolist(), np.where(fin1, tb1, inf).tolist(), strict=True)
    )
    back = cap.tolist()
    back[-1] = 0.0
    for k in range(n - 2, -1, -1):
        nxt = back[k + 1]
        (tb, s), (f, tc) = lower0[k], lower1[k]
        best = min(back[k], min([(nxt + t) / d for t, d in zip(tb, s, strict=True)]))
        best = min(best, min([nxt * g + t for g, t in zip(f, tc, strict=True)]))
        back[k] = max(best, 0.0)
    # forward: the largest x reachable from rest
    upper0 = list(
        zip(np.where(fin0, a[:-1], 0.0).tolist(), np.where(fin0, b[:-1], inf).tolist(), strict=True)
    )
    upper1 = list(
        zip(np.where(use1, tb1, inf).tolist(), np.where(use1, slope1, 1.0).tolist(), strict=True)
    )
    two_l = two[:, 0].tolist()
    x = [0.0] * n
    for k in range(n - 1):
        xk = x[k]
        (ak, bk), (tb, s) = upper0[k], upper1[k]
        reach = min(
            back[k + 1], xk + two_l[k] * min([p * xk + q for p, q in zip(ak, bk, strict=True)])
        )
        reach = min(reach, min([(xk + t) / d for t, d in zip(tb, s, strict=True)]))
        x[k + 1] = max(0.0, reach)
    return np.array(x)


def _law_from_profile(grid: np.ndarray, x: np.ndarray, start_s: float) -> PiecewiseCubic:
    """u(t) piecewise quadratic in time from x = u'^2 on the grid (u'' constant per interval)."""
    rate = np.sqrt(np.maximum(x, 0.0))
    du = np.diff(grid)
    speed_sum = rate[:-1] + rate[1:]
    keep = speed_sum > 0
    dt = np.where(keep, 2 * du / np.where(keep, speed_sum, 1.0), 0.0)
    accel = np.where(keep, (x[1:] - x[:-1]) / (2 * np.where(keep, du, 1.0)), 0.0)
    keep &= dt > 0
    bp = start_s + np.concatenate([[0.0], np.cumsum(dt[keep])])
    coeffs = np.zeros((4, int(keep.sum()), 1))
    coeffs[1, :, 0] = accel[keep] / 2
    coeffs[2, :, 0] = rate[:-1][keep]
    coeffs[3, :, 0] = grid[:-1][keep]
    return PiecewiseCubic(bp, coeffs)


def scale_time(law: PiecewiseCubic, factor: float) -> PiecewiseCubic:
    """u(t0 + (t - t0) / factor): the same law `factor` times slower (derivative nu / factor^nu)."""
    t0 = law.breakpoints[0]
    bp = t0 + (law.breakpoints - t0) * factor
    powers = np.array([3.0, 2.0, 1.0, 0.0])[:, None, None]
    return PiecewiseCubic(bp, law.coeffs / factor**powers)


def _taylor(curve: PiecewiseCubic, seg: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Power coefficients (4, M) of segment seg's cubic re-expanded about times t (M,)."""
    c = curve.coeffs[:, seg, 0]
    x = t - curve.breakpoints[seg]
    return np.stack(
        [
            c[0],
            3 * c[0] * x + c[1],
            (3 * c[0] * x + 2 * c[1]) * x + c[2],
            ((c[0] * x + c[1]) * x + c[2]) * x + c[3],
        ]
    )


def moving_average(law: PiecewiseCubic, width_s: float) -> PiecewiseCubic:
    """(1/w) * integral of u over [t - w/2, t + w/2], u held at its end values outside, shifted to
    start at the law's start: C2 when u is C1 piecewise quadratic; lasts w longer."""
    t0, t1 = law.interval
    w = width_s
    u_lo, u_hi = law(t0)[0, 0], law(t1)[0, 0]
    # the integral U of u, padded by holds of length w on both sides (u is quadratic: U cubic)
    bp = np.concatenate([[t0 - w], law.breakpoints, [t1 + w]])
    c = law.coeffs[:, :, 0]
    quad = np.zeros((4, law.segments + 2))
    quad[1, 1:-1], quad[2, 1:-1], quad[3, 1:-1] = c[1], c[2], c[3]
    quad[3, 0], quad[3, -1] = u_lo, u_hi
    h = np.diff(bp)
    big = np.zeros((4, quad.shape[1], 1))
    big[0, :, 0], big[1, :, 0], big[2, :, 0] = quad[1] / 3, quad[2] / 2, quad[3]
    seg_int = ((big[0, :, 0] * h + big[1, :, 0]) * h + big[2, :, 0]) * h
    big[3, :, 0] = np.concatenate([[0.0], np.cumsum(seg_int)[:-1]])
    integral = PiecewiseCubic(bp, big)
    lo, hi = t0 - w / 2, t1 + w / 2
    nodes = np.unique(np.concatenate([bp - w / 2, bp + w / 2, [lo, hi]]))
    nodes = nodes[(nodes >= lo) & (nodes <= hi)]
    gap = np.diff(nodes) > 1e-12 * (hi - lo)
    nodes = np.concatenate([nodes[:-1][gap], [hi]])
    mid = 0.5 * (nodes[:-1] + nodes[1:])
    plus = _taylor(integral, integral.segment_index(mid + w / 2), nodes[:-1] + w / 2)
    minus = _taylor(integral, integral.segment_index(mid - w / 2), nodes[:-1] - w / 2)
    coeffs = ((plus - minus) / w)[:, :, None]
    return PiecewiseCubic(nodes + w / 2, coeffs)


def _worst_ratio(path, curve: RetimedCurve, times: np.ndarray | None, rate_hz: float):
    """(max ratio to a limit, time-scale factor that brings it to 1) over `times`, or over the
    samples at rate_hz when times is None."""
    if times is None:
        dense = dense_peaks(curve, rate_hz, order=3)
        peaks = {
            nu: np.array(
                [max(-dense[(nu, i)][0], dense[(nu, i)][2]) for i in range(len(path.channels))]
            )
            for nu in (1, 2, 3)
        }
    else:
        peaks = _peaks_at(curve, times)
    worst, factor = 0.0, 0.0
    for i, ch in enumerate(path.channels):
        for kind, nu in DERIVATIVE_ORDER.items():
            if nu == 0:
                continue
            limit = getattr(ch.limits, kind)
            if limit is None:
                continue
            r = peaks[nu][i] / limit
            worst = max(worst, r)
            factor = max(factor, r ** (1.0 / nu))
    return worst, factor


def _peaks_at(curve: RetimedCurve, times: np.ndarray, chunk: int = 50_000) -> dict:
    """max |d^nu q / dt^nu| per channel (C,) for nu = 1..3 over `times`."""
    out = {nu: 0.0 for nu in (1, 2, 3)}
    for start in range(0, times.size, chunk):
        t = times[start : start + chunk]
        for nu in (1, 2, 3):
            out[nu] = np.maximum(out[nu], np.max(np.abs(curve.evaluate(t, nu)), axis=0))
    return out


def _fine_times(law: PiecewiseCubic, rate_hz: float) -> np.ndarray:
    """Times that scale with the law: a grid 16 times finer than the rate (at most 2e6 points)
    plus both sides of every breakpoint, where one-sided peaks of a piecewise law sit."""
    t0, t1 = law.interval
    n = int(min(max(16 * rate_hz * (t1 - t0), 20_000), 2_000_000))
    eps = 1e-9 * (t1 - t0)
    bp = law.breakpoints
    t = np.concatenate([np.linspace(t0, t1, n), bp, np.clip(bp - eps, t0, t1)])
    return np.unique(t)


def _timing_key(path) -> str:
    return "timing" if path.timing.mode == "fastest" else ""


def _check_samples(curves, law: PiecewiseCubic, rate_hz: float, fine: np.ndarray, factor):
    """Refuse a fastest law too long to sample at rate_hz, naming the limits that make it so."""
    t0, t1 = law.interval
    if (t1 - t0) * rate_hz < MAX_SAMPLES:
        return
    path = curves.path
    scaled = RetimedCurve(curves, ParameterLaw(law, curves.interval), "fastest")
    peaks = _peaks_at(scaled, t0 + (fine - fine[0]) * factor)
    binding, key = [], _timing_key(path)
    for i, ch in enumerate(path.channels):
        for kind, nu in DERIVATIVE_ORDER.items():
            limit = getattr(ch.limits, kind) if nu else None
            if limit is not None and peaks[nu][i] >= 0.99 * limit:
                binding.append(f"{ch.name} {kind} {limit:g} {with_suffix(ch.unit, kind)}")
                key = key or f"channels.{ch.name}"
    raise path.error(
        key,
        f"fastest timing: within the limits the path takes {t1 - t0:.6g} s, more than "
        f"{MAX_SAMPLES:,} samples at {rate_hz:g} Hz"
        + (f"; the limits that hold it back: {', '.join(binding)}" if binding else ""),
    )


def fastest_curve(curves: PathCurves, rate_hz: float) -> RetimedCurve:
    """The fastest retimed path within every channel's velocity, acceleration and jerk limits,
    verified on its samples at `rate_hz` (see the module docstring)."""
    path = curves.path
    why = nothing_to_time_by(path.channels)
    if why:
        raise path.error(_timing_key(path), f"fastest timing: {why}")
    grid, knot_idx = _grid(curves)
    cap, a, b = _bounds(curves, grid)
    cap[0] = cap[-1] = 0.0
    cap[_stop_knots(curves, grid, knot_idx)] = 0.0
    x = _passes(grid, cap, a, b)
    base = _law_from_profile(grid, x, curves.interval[0])
    u_interval = curves.interval
    jerks = [
        (c.limits.acceleration or np.inf, c.limits.jerk)
        for c in path.channels
        if c.limits.jerk is not None
    ]
    candidates = [base]
    if jerks:
        peak = max(float(np.max(np.abs(base.coeffs[1]))) * 2, 1e-300)  # max |u''|
        q1 = np.max(np.abs(curves.evaluate(grid, 1)), axis=0)
        ramp = max(
            2 * peak * q1[path.index_of(c.name)] / c.limits.jerk
            for c in path.channels
            if c.limits.jerk is not None
        )
        ramp = max(ramp, 1e-6 * (base.interval[1] - base.interval[0]))
        candidates = [moving_average(base, ramp * f) for f in (0.25, 0.5, 1.0, 2.0)]
    best = None
    for law in candidates:
        # one exact scaling on times that scale with the law, then verify on the real samples
        curve = RetimedCurve(curves, ParameterLaw(law, u_interval), "fastest")
        fine = _fine_times(law, rate_hz)
        _, factor = _worst_ratio(path, curve, fine, rate_hz)
        law = scale_time(law, factor)
        _check_samples(curves, law, rate_hz, fine, factor)
        for _ in range(20):
            curve = RetimedCurve(curves, ParameterLaw(law, u_interval), "fastest")
            worst, factor = _worst_ratio(path, curve, None, rate_hz)
            if worst <= 1.0:
                break
            law = scale_time(law, factor * (1 + 1e-10))
        else:
            continue
        duration = law.interval[1] - law.interval[0]
        if best is None or duration < best[0]:
            best = (duration, curve)
    if best is None:  # pragma: no cover - the scaling converges in a few steps
        raise InputError("the fastest time law did not converge within the limits")
    return best[1]
