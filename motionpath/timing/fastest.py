"""The fastest time law u(t) along a path such that every channel keeps its limits.

Velocity and acceleration (time-optimal path parameterization, reachability form):

1. A grid u_0..u_N over the path's curve parameter (keyframe time): every knot of every channel
   and at least `PER_SEGMENT` points per piece (`GRID_POINTS` in all). With x = u'^2 linear in
   u on each grid interval (so u'' is constant there), a channel's squared velocity q_u^2 x and
   its acceleration q_uu x + q_u u'' are polynomials on the interval whose Bernstein
   coefficients are linear in (x_k, x_{k+1}) (`topp_bounds`): bounding the coefficients bounds
   the whole interval, not only its ends, conservatively by O(h^2) only.
2. A backward pass (largest x from which the path can still stop at the end, exact for the
   2-variable problem of each interval) and a forward pass (largest reachable x from rest) give
   the bang-bang profile (`topp_passes`: numpy reduces the bounds of each interval to the few
   lines that matter, the passes are a plain loop over floats). The path starts and ends at
   rest, and stops at knots where a channel's velocity jumps (a C0 kink cannot be passed moving).
3. The profile is checked against every bound of every interval; where one is exceeded the caps
   at that interval's ends are lowered and the passes run again (a local repair, not a global
   slowing; in practice the first profile is clean). u(t) is then piecewise quadratic in time
   and within every velocity and acceleration limit on the whole path, not only at its samples,
   to a relative margin of `topp_bounds.MARGIN` (1e-9) for rounding. Its duration converges to
   the optimum as O(h): 0.9998-1.0036x a 10,000-point toppra (scaled to fit) on 3-6 axes and
   10-100 keys (bench/RESULTS.md). Channels that are not piecewise cubics (NURBS) are checked
   and scaled as in step 5 instead, the bounds being exact for cubics only.

With jerk limits:

4. A straight line (every channel affine in u: linear interpolation between two keys, or
   collinear keys at one rate) gets the time-optimal 7-segment profile with the per-axis limits
   folded into u's (`jerk_line`): optimal, exact between samples too, a few milliseconds.
5. Any other path: the sequential linear program of `jerk_slp` (Consolini, Locatelli and
   Minari's scheme: the jerk constraint's convex right-hand side replaced by its tangent plane,
   so every iterate keeps the discretized limits, the travel time never grows) on a coarser
   grid, from the profile of 1-3 scaled down until it keeps the discretized jerk; its C2 law
   (`jerk_slp.c2_law`) is checked on fine times and repaired where its jerk exceeds (those
   intervals' bounds tightened, solved again), then scaled by lambda = max(r_v, r_a^(1/2),
   r_j^(1/3)) (derivative nu scales by lambda^-nu) and `FINE_MARGIN` on its fine times and
   checked on the samples at the stream's rate, which are what is sent, slowed further until
   none exceeds. 1.08-1.21x the velocity + acceleration optimum on random curved paths (a lower
   bound; bench/RESULTS.md). Where an LP cannot be solved, the profile of 1-3 smoothed by a
   moving average of width w in time (`SMOOTHING_WIDTHS`) is fitted instead, as it is for
   rational (NURBS) channels. A C1 key (a jump of q_uu) of a jerk-limited channel is a stop
   (`jerk_slp.acceleration_stops`): passing it moving would step its acceleration.
6. Produced channels (a look-at's pan and tilt, a world path's joints) and rotation groups are
   not in the bounds above (not polynomial in u): the law of 1-5 is slowed as a whole until
   they keep their limits on its samples (`_fit_produced`), a fit rather than an optimum. A
   produced channel with a jerk limit, or a produced or rotation acceleration limit where no
   moving channel limits its own, makes the law that of 5 with them in its LP, repair and fine
   fit (`_WithProduced`; a produced jerk limit's C1 keys are stops, `jerk_rest_knots`); any
   other produced or rotation acceleration limit gets both laws, the shorter kept.

Keyed ends (`timing: {mode: fastest, ends: keyed}`, `keyed_ends_curve`): an end is met at
u' = 1, the velocity keyframe timing has there, instead of at rest: the caps of step 2 at that
end are x = 1, and the passes give the fastest profile from and to it, exact as in 1-3 (a
keyed velocity over a limit, or one the path cannot slow from or reach in time, is refused).
A jerk-limited straight line takes the 7-segment law between the two speeds (`jerk_line`,
ruckig's optimum with those target velocities). The laws that are fitted by uniform time
scaling (5, 6, NURBS) would lose the end velocity: there keyed ends are refused, not
approximated.
"""

from __future__ import annotations

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.curves.oriented import OrientedCurve
from motionpath.errors import InputError
from motionpath.model.limits import DERIVATIVE_ORDER, with_suffix
from motionpath.model.path import nothing_to_time_by
from motionpath.model.timing import MAX_SAMPLES
from motionpath.sampling.differences import sent_differences
from motionpath.sampling.samples import sample_times
from motionpath.splines import PiecewiseCubic
from motionpath.timing.jerk_line import constant_rates, folded_limits, line_law
from motionpath.timing.jerk_slp import (
    NodeAccelerations,
    acceleration_step_knots,
    acceleration_stops,
    c2_law,
    jerk_profile,
    jerk_ratio,
    slp_grid,
)
from motionpath.timing.retime import ParameterLaw, RetimedCurve, dense_peaks
from motionpath.timing.topp_bounds import interval_halfplanes
from motionpath.timing.topp_passes import reach

#: Grid points: at least PER_SEGMENT per interval between knots, and about
#: clip(POINTS_PER_SEGMENT * intervals, MIN_GRID_POINTS, GRID_POINTS) in all. The law's
#: duration is within O(h) of the optimum: 0.0-0.4 % at 26 points per interval.
PER_SEGMENT = 8
POINTS_PER_SEGMENT = 26
MIN_GRID_POINTS = 1500
GRID_POINTS = 3000
#: Widths of the moving average tried on a jerk-limited law, in units of the longest time a
#: channel's jerk limit needs to reverse its acceleration.
SMOOTHING_WIDTHS = (0.125, 0.25, 0.5, 1.0, 2.0)
#: Rounds of local repair before a profile is divided by its worst ratio, and the excess over
#: a bound that is repaired: rounding on the smallest grid intervals reaches 3e-11, inside the
#: bounds' own margin (`topp_bounds.MARGIN`, 1e-9), so it is left alone.
MAX_REPAIRS = 30
REPAIR_TOLERANCE = 1e-10
#: The limit kind of each derivative order.
NU_KIND = {1: "velocity", 2: "acceleration", 3: "jerk"}
#: Rounds of local repair of the jerk-limited law (`_jerk_law`), and the excess over a jerk
#: limit between grid points it leaves to the final fit.
JERK_REPAIRS = 3
JERK_REPAIR_TOLERANCE = 1e-3
REPAIR_ITERATIONS = 4
#: Extra slowing (relative, in time) of a law checked on fine times only (the jerk-limited
#: laws): peaks between fine times were seen up to 9e-6 above them (jerk, near a stop of the
#: sequential-LP law), which this covers three times (jerk scales as the cube).
FINE_MARGIN = 1e-5


def _grid(curves: PathCurves, cosine: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Grid (N+1,) over the path and the indices of the knots in it: per interval between knots
    `per` points, spaced as a cosine (denser towards the knots, where q's third derivative jumps
    and the bounds change fastest: a smaller error than even spacing for the same points) or
    evenly. A law to be smoothed for jerk takes even spacing: where the path is at rest in u
    (an end with zero tangents) the cosine's tiny last intervals let u'' spike (q_u ~ 0 there),
    and the moving average turns that spike into jerk."""
    lo, hi = curves.interval
    knots = np.unique(np.concatenate([c.breakpoints for c in curves.channels]))
    knots = knots[(knots >= lo) & (knots <= hi)]
    pieces = max(knots.size - 1, 1)
    total = min(max(POINTS_PER_SEGMENT * pieces, MIN_GRID_POINTS), GRID_POINTS)
    per = max(PER_SEGMENT, int(np.ceil(total / pieces)))
    frac = np.arange(per) / per
    if cosine:
        frac = (1 - np.cos(np.pi * frac)) / 2
    inner = (knots[:-1, None] + np.diff(knots)[:, None] * frac[None, :]).ravel()
    grid = np.concatenate([inner, [knots[-1]]])
    return grid, np.arange(0, grid.size, per)


def _stop_knots(curves: PathCurves, grid: np.ndarray) -> np.ndarray:
    """Grid indices of knots where some channel's velocity jumps (the path must stop there)."""
    stops = []
    for c in curves.channels:
        if c.segments < 2:
            continue
        if type(c) is PiecewiseCubic:  # one-sided rates at every inner knot at once
            co, h = c.coeffs[:, :-1, 0], np.diff(c.breakpoints)[:-1]
            left = (3 * co[0] * h + 2 * co[1]) * h + co[2]
            right = c.coeffs[2, 1:, 0]
        else:
            ks = range(1, c.segments)
            left = np.array([c.one_sided(k, 1, "left")[0] for k in ks])
            right = np.array([c.one_sided(k, 1, "right")[0] for k in ks])
        jump = np.abs(right - left) > 1e-9 * np.maximum(np.maximum(abs(left), abs(right)), 1e-300)
        for b in c.breakpoints[1:-1][jump]:
            stops.append(int(np.argmin(np.abs(grid - b))))
    return np.array(sorted(set(stops)), dtype=int)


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


def _check_samples(curves, law: PiecewiseCubic, rate_hz: float):
    """Refuse a fastest law too long to sample at rate_hz, naming the limits that make it so."""
    t0, t1 = law.interval
    if (t1 - t0) * rate_hz < MAX_SAMPLES:
        return
    path = curves.path
    scaled = RetimedCurve(curves, ParameterLaw(law, curves.interval), "fastest")
    peaks = _peaks_at(scaled, _fine_times(law, rate_hz))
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


def exact_bounds(curves: PathCurves) -> bool:
    """Whether `topp_bounds` is exact for these curves (every channel piecewise cubic)."""
    return all(type(c) is PiecewiseCubic for c in curves.channels)


def velocity_acceleration_profile(curves: PathCurves, grid: np.ndarray, cap: np.ndarray):
    """x = u'^2 (N+1,) of the fastest profile whose velocity and acceleration keep every limit
    on the whole of every grid interval (`topp_bounds`), and how many repairs it took.

    The passes are exact for the bounds, so a profile that exceeds one (by the ratio r > 1 on
    interval k) is a matter of rounding or of a degenerate interval: then the caps at both ends
    of k are lowered to x / r, which keeps that bound, and the passes run again, so a violation
    is repaired where it happens. The bounds are homogeneous in x: a profile still outside after
    MAX_REPAIRS rounds is divided by its worst ratio."""
    planes = interval_halfplanes(curves, grid)
    cap = cap.copy()
    for repairs in range(MAX_REPAIRS):
        x = reach(planes, cap)
        ratio = planes.ratio(x)
        bad = np.flatnonzero(ratio > 1.0 + REPAIR_TOLERANCE)
        if bad.size == 0:
            return x, repairs
        np.minimum.at(cap, bad, x[bad] / ratio[bad])
        np.minimum.at(cap, bad + 1, x[bad + 1] / ratio[bad])
    return x / max(float(ratio.max()), 1.0), MAX_REPAIRS


def _scaled_to_fit(
    curves: PathCurves, law: PiecewiseCubic, rate_hz: float, fine: bool, produced: bool = False
):
    """The law slowed (uniformly in time) until it keeps every limit: first on times that scale
    with it (`fine`; the produced channels' limits too where `produced`), then on its samples at
    rate_hz; None if that does not converge."""
    path, u_interval = curves.path, curves.interval
    if fine:
        curve = RetimedCurve(curves, ParameterLaw(law, u_interval), "fastest")
        times = _fine_times(law, rate_hz)
        _, factor = _worst_ratio(path, curve, times, rate_hz)
        if produced:
            factor = max(factor, _produced_factor(OrientedCurve(curves, curve), times))
        law = scale_time(law, factor * (1 + FINE_MARGIN))
    _check_samples(curves, law, rate_hz)
    for _ in range(20):
        curve = RetimedCurve(curves, ParameterLaw(law, u_interval), "fastest")
        worst, factor = _worst_ratio(path, curve, None, rate_hz)
        if worst <= 1.0:
            return curve
        law = scale_time(law, factor * (1 + 1e-10))
    return None  # pragma: no cover - the scaling converges in a few steps


def fastest_curve(
    curves: PathCurves, rate_hz: float, keyed: tuple[bool, bool] = (False, False)
) -> RetimedCurve:
    """The fastest retimed path within every channel's velocity, acceleration and jerk limits,
    verified on its samples at `rate_hz` (see the module docstring); then slowed as a whole
    where a produced channel (a look-at's pan and tilt, a world path's joints) or a rotation
    group's angular velocity or acceleration would exceed its limit (`_fit_produced`).

    Where a produced channel or a rotation group limits the acceleration but need not be in
    the law (`_produced_in_law`), both laws are made, the channels' fitted to it and the one
    with it in the LP, and the shorter kept: the first is the optimum where the channels'
    limits bind, the second where the produced one's does (a camera whose pan's acceleration
    limit binds: 105 s against 1,443 s on the path of `tests/test_fastest_jerk.py`).

    `keyed` (start, end): meet that end at the velocity keyframe timing has there, not at rest
    (`keyed_ends_curve`)."""
    if any(keyed):
        return keyed_ends_curve(curves, rate_hz, keyed)
    must, may = _produced_in_law(curves)
    first = _fit_produced(curves, _fastest_channels(curves, rate_hz, must), rate_hz)
    if must or not may:
        return first
    other = _fit_produced(curves, _fastest_channels(curves, rate_hz, True), rate_hz)
    return other if _duration(other) < _duration(first) else first


def keyed_ends_curve(curves: PathCurves, rate_hz: float, keyed: tuple[bool, bool]) -> RetimedCurve:
    """The fastest law within the velocity and acceleration limits that meets the ends marked in
    `keyed` (start, end) at u' = 1, the keyed velocity (a path cut in moving: a shot that starts
    or ends mid-move), the others at rest: steps 1-3 of the module docstring with the end caps
    x = u'^2 = 1 instead of 0, exact on the whole path as there. The law's acceleration at a
    keyed end is whatever the bound allows (u'' is not held at 0). Refused, at the path's
    `timing.ends`: a keyed velocity over a limit, or one the path cannot slow from (or reach)
    in time; and where the law could not keep it exactly: jerk limits, produced channels'
    or rotations' limits, NURBS channels (their laws are fitted by uniform time scaling, which
    changes the end velocity)."""
    path = curves.path
    key = "timing.ends"
    why = nothing_to_time_by(path.channels)
    if why:
        raise path.error(_timing_key(path), f"fastest timing: {why}")
    jerked = [c.name for c in path.channels if c.limits.jerk is not None]
    rate = constant_rates(curves) if jerked else None
    if rate is not None:
        jerked = []  # a straight line: the 7-segment law joins any two speeds (`_keyed_line`)
    produced = [p.name for p in OrientedCurve(curves).produced
                if any(getattr(p.limits, k) is not None for k in NU_KIND.values())]  # fmt: skip
    turning = [r.name for r in curves.rotations
               if r.group.limits.angular_velocity is not None
               or r.group.limits.angular_acceleration is not None]  # fmt: skip
    rational = [ch.name for ch, c in zip(path.channels, curves.channels, strict=True)
                if type(c) is not PiecewiseCubic]  # fmt: skip

    unbuilt = [
        f"{', '.join(names)} {one if len(names) == 1 else many}"
        for names, one, many in (  # fmt: skip
            (jerked, "has a jerk limit off a straight line",
             "have jerk limits off a straight line"),
            (produced, "(produced) has limits", "(produced) have limits"),
            (turning, "(a rotation) has limits", "(rotations) have limits"),
            (rational, "is NURBS (rational)", "are NURBS (rational)"),
        )
        if names
    ]
    if unbuilt:
        raise path.error(key, (
            "fastest timing with keyed ends is built for the velocity and acceleration limits of "
            f"keyed polynomial channels; {'; '.join(unbuilt)}: use `ends: rest`"
        ))  # fmt: skip
    if rate is not None:
        return _keyed_line(curves, rate_hz, keyed, rate)
    u0, u1 = curves.interval
    grid, _ = _grid(curves)
    cap = np.full(grid.size, (1e6 * (u1 - u0)) ** 2)
    cap[_stop_knots(curves, grid)] = 0.0
    cap[0], cap[-1] = (1.0 if k else 0.0 for k in keyed)
    x, _ = velocity_acceleration_profile(curves, grid, cap)
    for end, (k, i) in enumerate(zip(keyed, (0, -1), strict=True)):
        if not k:
            continue
        if x[i] < 1.0 - 1e-9:
            raise path.error(key, _keyed_end_refusal(curves, grid[i], end, float(x[i])))
        x[i] = 1.0
    law = _law_from_profile(grid, x, u0)
    _check_samples(curves, law, rate_hz)
    return RetimedCurve(curves, ParameterLaw(law, curves.interval), "fastest")


def _keyed_line(
    curves: PathCurves, rate_hz: float, keyed: tuple[bool, bool], rate: np.ndarray
) -> RetimedCurve:
    """`keyed_ends_curve` of a jerk-limited straight line: the 7-segment law from u' = 1 (or
    rest) to u' = 1 (or rest), u'' = 0 at both ends (`jerk_line.double_s`): time-optimal, as
    ruckig's with those target velocities, and exact between samples."""
    path = curves.path
    ends_u = tuple(1.0 if k else 0.0 for k in keyed)
    v = folded_limits(curves, rate)[0]
    for end, k in enumerate(keyed):
        if k and v < 1.0:
            u = curves.interval[end]
            raise path.error("timing.ends", _keyed_end_refusal(curves, u, end, v * v))
    law = line_law(curves, rate, ends_u)
    if law is None:
        what = (
            "change speed from its keyed velocity at the start to its keyed velocity at the end"
            if all(keyed) else "slow down from its keyed velocity at the start" if keyed[0]
            else "reach its keyed velocity at the end"
        )  # fmt: skip
        raise path.error("timing.ends", (
            f"fastest timing: within the acceleration and jerk limits the straight path is too "
            f"short to {what} without going back along it; use `ends: rest`, or key the path "
            "slower there"
        ))  # fmt: skip
    _check_samples(curves, law, rate_hz)
    curve = RetimedCurve(curves, ParameterLaw(law, curves.interval), "fastest")
    worst, _ = _worst_ratio(path, curve, None, rate_hz)
    if worst > 1.0:  # pragma: no cover - the folded limits keep every channel's exactly
        raise InputError(f"the keyed-ends line law exceeds a limit by {worst - 1:.3g}")
    return curve


def _keyed_end_refusal(curves: PathCurves, u: float, end: int, x: float) -> str:
    """Why the fastest law cannot meet the path's start (end 0) or end (1) at its keyed
    velocity: a channel's keyed velocity over its limit, else what follows (or leads up to)
    it; x the largest u'^2 the limits allow there."""
    where = ("start", "end")[end]
    q1 = np.atleast_1d(curves.evaluate(np.array([u]), 1)[0])
    for ch, v in zip(curves.path.channels, q1, strict=True):
        lim = ch.limits.velocity
        if lim is not None and abs(v) > lim * (1 + 1e-9):
            return (
                f"fastest timing: {ch.name}'s keyed velocity at the {where}, {v:+g} "
                f"{with_suffix(ch.unit, 'velocity')}, exceeds its limit {lim:g}; use "
                "`ends: rest`, or key the path slower there"
            )
    # at u' = 1 a channel's acceleration is q_uu + q_u u'': can any u'' keep them all?
    q2 = np.atleast_1d(curves.evaluate(np.array([u]), 2)[0])
    lo, hi, worst = -np.inf, np.inf, None
    for ch, d1, d2 in zip(curves.path.channels, q1, q2, strict=True):
        lim = ch.limits.acceleration
        if lim is None:
            continue
        if abs(d1) <= 1e-12 * max(abs(d2), 1.0):
            if abs(d2) > lim:
                lo, hi, worst = np.inf, -np.inf, (ch, d2, lim)
            continue
        a, b = sorted(((-lim - d2) / d1, (lim - d2) / d1))
        lo, hi = max(lo, a), min(hi, b)
        if lo > hi and worst is None:
            worst = (ch, d2, lim)
    if lo > hi:
        named = ""
        if worst is not None:
            ch, d2, lim = worst
            unit = with_suffix(ch.unit, "acceleration")
            named = f" ({ch.name}'s at u'' = 0 is {d2:+.4g} {unit}, its limit {lim:g})"
        return (
            f"fastest timing: at its keyed velocity at the {where} no change of speed keeps every "
            f"channel's acceleration within its limit{named}; use "
            "`ends: rest`, or key the path slower there"
        )
    how = "slow down from" if end == 0 else "reach"
    return (
        f"fastest timing: within the acceleration limits the path cannot {how} its keyed "
        f"velocity at the {where} in time (at most {np.sqrt(max(x, 0.0)):.4g} of it there); "
        "use `ends: rest`, or key the path slower there"
    )


def _duration(curve: RetimedCurve) -> float:
    return curve.interval[1] - curve.interval[0]


def _fit_produced(curves: PathCurves, curve: RetimedCurve, rate_hz: float) -> RetimedCurve:
    """`curve` slowed uniformly in time (derivative nu by lambda^-nu) until every produced
    channel and rotation limit holds on its samples at rate_hz, with the channels' own checked
    again. The law's shape stays that of the channels: a look-at's limits are not in its TOPP
    bounds (they are not polynomial in u), so this is a fit, not an optimum."""
    from motionpath.curves.oriented import OrientedCurve

    path = curves.path
    if OrientedCurve(curves, curve).empty:
        return curve
    law = curve.law.u_of_t
    boost = 1.0
    for _ in range(20):
        oriented = OrientedCurve(curves, curve)
        times = sample_times(curve.interval, rate_hz)
        factor = max(1.0, _produced_factor(oriented, times, sent=True))
        for r in oriented.rotation_limit_reports(rate_hz):
            if not r.step and r.value > r.limit:  # a step no slowing removes: the check says
                nu = 1 if r.kind == "angular_velocity" else 2
                factor = max(factor, (r.value / r.limit) ** (1.0 / nu))
        worst, own = _worst_ratio(path, curve, None, rate_hz)
        if worst > 1.0:
            factor = max(factor, own)
        if factor <= 1.0:
            return curve
        # a step from rest seen by the samples' differences shrinks more slowly than the
        # law's derivatives (the samples stay where they are): each round that is not enough
        # overshoots by more, so that it converges in a few rounds, not in tens of 0.1 % steps
        law = scale_time(law, factor**boost * (1 + 1e-9))
        boost = min(2 * boost, 16.0)
        curve = RetimedCurve(curves, ParameterLaw(law, curves.interval), "fastest")
    raise InputError(  # pragma: no cover - it converges in a few rounds
        "the fastest time law did not converge within the produced channels' limits"
    )


def _fastest_channels(curves: PathCurves, rate_hz: float, produced: bool) -> RetimedCurve:
    """`fastest_curve` of the channels alone, with the produced channels and rotation groups in
    the law where `produced` (of the produced ones where only they have limits:
    `_produced_law`)."""
    path = curves.path
    why = nothing_to_time_by(path.channels)
    if why:
        curve = _produced_law(curves, rate_hz)
        if curve is None:
            raise path.error(_timing_key(path), f"fastest timing: {why}")
        return curve
    u_interval = curves.interval
    jerked = [c for c in path.channels if c.limits.jerk is not None]
    smooth = bool(jerked) or produced
    rate = constant_rates(curves) if jerked and not produced else None
    line = line_law(curves, rate) if rate is not None else None
    if line is not None:  # a straight line: the 7-segment profile is optimal
        curve = _scaled_to_fit(curves, line, rate_hz, fine=False)
        if curve is not None:
            return curve
    grid, _ = _grid(curves, cosine=not smooth)
    cap = np.full(grid.size, (1e6 * (u_interval[1] - u_interval[0])) ** 2)
    cap[0] = cap[-1] = 0.0
    cap[_stop_knots(curves, grid)] = 0.0
    x, _ = velocity_acceleration_profile(curves, grid, cap)
    base = _law_from_profile(grid, x, u_interval[0])
    if not smooth:
        if exact_bounds(curves):  # within every limit everywhere by construction
            _check_samples(curves, base, rate_hz)
            return RetimedCurve(curves, ParameterLaw(base, u_interval), "fastest")
        candidates = [base]
    else:
        # rational (NURBS) channels: their knots' jumps of q_uu are often only of speed along
        # the curve (an orbit), which the C2 law cannot pass without stopping: smoothed law
        law = _jerk_law(curves, rate_hz, produced) if exact_bounds(curves) else None
        if law is not None:  # already fitted on its fine times
            curve = _scaled_to_fit(curves, law, rate_hz, fine=False)
            if curve is not None:
                return curve
        # the SLP failed (an LP the solver could not take): the smoothed bang-bang law
        # the time each channel's jerk needs to reverse its acceleration q_u u'' where it is
        u_acc = np.abs(np.diff(x)) / (2 * np.diff(grid))
        view = _WithProduced(curves) if produced else curves
        q1 = np.abs(view.evaluate(grid[:-1], 1))
        ramp = max(
            (
                2 * float(np.max(q1[:, c] * u_acc)) / ch.limits.jerk
                for c, ch in enumerate(view.path.channels)
                if ch.limits.jerk is not None
            ),
            default=0.0,
        )
        ramp = max(ramp, 1e-6 * (base.interval[1] - base.interval[0]))
        candidates = [moving_average(base, ramp * f) for f in SMOOTHING_WIDTHS]
    if len(candidates) > 1:
        candidates.sort(key=lambda law: _estimated_duration(curves, law, rate_hz))
    for law in candidates:
        curve = _scaled_to_fit(curves, law, rate_hz, fine=True, produced=produced)
        if curve is not None:
            return curve
    raise InputError(  # pragma: no cover - the scaling converges in a few steps
        "the fastest time law did not converge within the limits"
    )


class _WithProduced:
    """`curves` seen with their produced channels (a world path's joints, a look-at's pan and
    tilt) as channels of their own, derivatives in the curve parameter u: what `jerk_slp`
    needs of a path (its channels' limits, `evaluate`, the knots). A rotation group with an
    angular velocity or acceleration limit adds three channels, its angular velocity's
    components in u (omega_u, and alpha_u = d omega_u / du as their second derivative: the
    angular acceleration is alpha_u u'^2 + omega_u u'', as a channel's), each limited to
    1/sqrt(3) of the group's limit so that the magnitude keeps it (conservative by up to
    sqrt(3) where the vector lies along one axis)."""

    def __init__(self, curves: PathCurves) -> None:
        from types import SimpleNamespace

        from motionpath.model.limits import Limits

        self.base = curves
        self.oriented = OrientedCurve(curves)  # keyframe timing: t is u
        self.channels = curves.channels
        self.interval = curves.interval
        self.rotations = [r for r in curves.rotations
                          if r.group.limits.angular_velocity is not None
                          or r.group.limits.angular_acceleration is not None]  # fmt: skip
        spin = []
        for r in self.rotations:
            lim = r.group.limits
            part = Limits(
                velocity=None if lim.angular_velocity is None else lim.angular_velocity / 3**0.5,
                acceleration=(None if lim.angular_acceleration is None
                              else lim.angular_acceleration / 3**0.5),
            )  # fmt: skip
            spin += [SimpleNamespace(name=f"{r.name}.w{a}", limits=part) for a in "xyz"]
        self.spin = tuple(spin)
        self.path = SimpleNamespace(
            channels=(*curves.path.channels, *self.oriented.produced, *self.spin)
        )

    def evaluate(self, u: np.ndarray, nu: int = 0) -> np.ndarray:
        u = np.atleast_1d(np.asarray(u, dtype=float))
        parts = [self.base.evaluate(u, nu), self.oriented.evaluate_produced(u, nu)]
        for r in self.rotations:
            if nu in (1, 2):
                rate = r.rates(u)[nu - 1]
                parts.append(np.degrees(rate) if r.group.degrees else rate)
            else:  # no angle of their own: the LP asks only for nu = 1, 2
                parts.append(np.zeros((u.size, 3)))
        return np.hstack(parts)


def _produced_law(curves: PathCurves, rate_hz: float) -> RetimedCurve | None:
    """The law of a path whose only limits are its produced channels' (a world-space path's
    joints): the law of `_jerk_law` with them in its LP (velocity bounds per node, accelerations
    and jerks as there), fitted to them on fine times; `_fit_produced` then fits it on its
    samples. None when no produced channel has a velocity or acceleration limit, or no law
    comes out."""
    produced = OrientedCurve(curves).produced
    if not any(p.limits.velocity or p.limits.acceleration for p in produced):
        return None
    law = _jerk_law(curves, rate_hz, produced=True)  # fitted on its fine times
    return None if law is None else _scaled_to_fit(curves, law, rate_hz, fine=False)


def _feasible_start(nodes: NodeAccelerations, upper: np.ndarray, accelerations: bool) -> np.ndarray:
    """The profile `upper` (u'^2 at the grid nodes) scaled down until its node jerks hold (they
    scale as b^(3/2)), and its accelerations (as b) when `accelerations`: a feasible start for
    `jerk_profile`."""
    factor = max(jerk_ratio(nodes, upper), 1e-300) ** (-2 / 3)
    if accelerations:
        factor = min(factor, _acceleration_ratio(nodes, upper) ** -1.0)
    return upper * min(1.0, factor)


def _forwards(law: PiecewiseCubic, times_s: np.ndarray, span_u: float) -> bool:
    """Whether the law's u never goes backwards at `times_s` (a spline through a profile can
    dip below zero rate between its nodes)."""
    return bool(law(times_s, 1).min() >= -1e-9 * span_u)


def _acceleration_ratio(nodes: NodeAccelerations, b: np.ndarray) -> float:
    """The largest |a| / A at the nodes of profile b (both sides of each node)."""
    worst = 1e-300
    for ch, (after, before) in zip(nodes.curves.path.channels, nodes(b <= 0), strict=True):
        if ch.limits.acceleration is not None:
            a = max(float(np.abs(after @ b).max()), float(np.abs(before @ b).max()))
            worst = max(worst, a / ch.limits.acceleration)
    return worst


def jerk_rest_knots(curves: PathCurves) -> np.ndarray:
    """Inner knots (u) where the jerk-limited fastest law comes to rest: where a jerk-limited
    channel's acceleration, or a jerk-limited produced channel's (a look-at's pan), would step
    passing them moving (`jerk_slp.acceleration_step_knots`)."""
    return acceleration_step_knots(_jerk_view(curves))


def _produced_limits(curves: PathCurves) -> tuple[bool, bool, bool]:
    """(a produced channel has a jerk limit, a produced channel or a rotation group limits an
    acceleration, a channel that moves limits its own acceleration)."""
    produced = OrientedCurve(curves).produced
    jerk = any(p.limits.jerk is not None for p in produced)
    accelerated = any(p.limits.acceleration is not None for p in produced) or any(
        r.group.limits.angular_acceleration is not None for r in curves.rotations
    )
    own = any(c.limits.acceleration is not None and c.moves for c in curves.path.channels)
    return jerk, accelerated, own


def _produced_in_law(curves: PathCurves) -> tuple[bool, bool]:
    """(must, may): whether the produced channels (and rotation groups) must be in the law's
    own construction (`_jerk_law` with `_WithProduced`), not only fitted afterwards, and
    whether they may be. Must: one has a jerk limit (the law must be C2 on it: the channels'
    bang-bang law steps u'' from rest), or one limits an acceleration while no channel that
    moves does (the channels' law would step its velocity, and so theirs, at the start: a
    velocity step no slowing removes). May: one limits an acceleration or a jerk."""
    jerk, accelerated, own = _produced_limits(curves)
    return jerk or (accelerated and not own), jerk or accelerated


def _jerk_view(curves: PathCurves):
    """`curves`, seen with their produced channels where one of them has a jerk limit."""
    return _WithProduced(curves) if _produced_limits(curves)[0] else curves


def _jerk_stop_caps(curves: PathCurves, grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cap (N+1,) on u'^2 for `velocity_acceleration_profile`, the grid indices where it is 0):
    a jerk-limited law stops at both ends, where a velocity jumps and where a jerk-limited
    channel's acceleration would step (`acceleration_stops`); elsewhere no cap."""
    stops = np.unique(np.concatenate([[0, grid.size - 1], _stop_knots(curves, grid),
                                      acceleration_stops(curves, grid)])).astype(int)  # fmt: skip
    u0, u1 = curves.interval
    cap = np.full(grid.size, (1e6 * (u1 - u0)) ** 2)
    cap[stops] = 0.0
    return cap, stops


def _jerk_law(curves: PathCurves, rate_hz: float, produced: bool = False) -> PiecewiseCubic | None:
    """The jerk-limited law of `jerk_slp` on any path, repaired where its continuous jerk
    exceeds a limit: the jerk bounds of the intervals it exceeds on (and their neighbours) are
    tightened by that ratio and the profile solved again, up to JERK_REPAIRS times; the round
    whose law, scaled to fit its fine times, is shortest is kept, and returned so scaled (with
    `FINE_MARGIN`). `produced`: with the produced channels (`_WithProduced`) in the LP, the
    repair and the fit. None if no law comes out (a failed LP, or a spline law not monotone in
    time)."""
    path = curves.path
    u0, u1 = curves.interval
    grid = slp_grid(curves)
    view = _WithProduced(curves) if produced else curves
    # the velocity + acceleration profile bounds any jerk-limited one from above
    cap, stops = _jerk_stop_caps(view, grid)
    upper, _ = velocity_acceleration_profile(curves, grid, cap)
    if np.count_nonzero(upper <= 0.0) > stops.size:
        # the coarse grid's conservative interval bounds pinched it to rest between stops:
        # computed on the usual fine grid instead and read off at the nodes (it is linear in u
        # between its own)
        fine, _ = _grid(curves, cosine=False)
        fine_cap, _ = _jerk_stop_caps(view, fine)
        upper = np.interp(grid, fine, velocity_acceleration_profile(curves, fine, fine_cap)[0])
        upper[stops] = 0.0
    q1 = np.abs(view.evaluate(grid, 1))
    if produced:
        upper = np.minimum(upper, _velocity_bounds(view, q1))
    nodes = NodeAccelerations(view, grid)
    b, _ = jerk_profile(nodes, upper, _feasible_start(nodes, upper, produced))
    limits = np.array([c.limits.jerk if c.limits.jerk is not None else np.inf
                       for c in view.path.channels])  # fmt: skip
    scale = np.ones(grid.size - 1)
    moving = nodes.moving  # where some channel moves with u, a stop needs u'' = 0 too
    best, best_s, best_factor = None, np.inf, 1.0
    for _ in range(JERK_REPAIRS + 1):
        if not np.all(np.isfinite(b)) or b.max() <= 0:
            break
        law = c2_law(grid, b, u0, moving)
        times = _fine_times(law, rate_hz)
        if not _forwards(law, times, u1 - u0):
            break  # the spline through the profile went backwards somewhere
        curve = RetimedCurve(curves, ParameterLaw(law, curves.interval), "fastest")
        _, factor = _worst_ratio(path, curve, times, rate_hz)
        jerks = curve.evaluate(times, 3)
        if produced:  # one OrientedCurve: a rig's joints are shared by every derivative
            oriented = OrientedCurve(curves, curve)
            factor = max(factor, _produced_factor(oriented, times))
            spin = np.zeros((times.size, len(view.spin)))  # rotations: no jerk limit
            jerks = np.hstack([jerks, oriented.evaluate_produced(times, 3), spin])
        fitted_s = (law.interval[1] - law.interval[0]) * max(factor, 1.0)
        if fitted_s < best_s:
            best, best_s, best_factor = law, fitted_s, factor
        jerk = np.max(np.abs(jerks) / limits, axis=1)
        worst = float(jerk.max())
        if worst <= 1.0 + JERK_REPAIR_TOLERANCE:
            break
        where = np.clip(np.searchsorted(grid, law(times)[:, 0], side="right") - 1, 0,
                        grid.size - 2)  # fmt: skip
        over = np.ones(grid.size - 1)
        np.maximum.at(over, where, jerk)
        over = np.maximum(over, np.maximum(np.r_[over[1:], 1.0], np.r_[1.0, over[:-1]]))
        scale /= over
        # still feasible under the tighter bounds: the jerk scales as b^(3/2)
        b, _ = jerk_profile(nodes, upper, b * worst ** (-2 / 3), scale,
                            max_iterations=REPAIR_ITERATIONS)  # fmt: skip
    if best is None or best_factor <= 0.0:
        return None
    return scale_time(best, best_factor * (1 + FINE_MARGIN))


def _velocity_bounds(view, q1: np.ndarray) -> np.ndarray:
    """The largest u'^2 (N+1,) at each node keeping every channel of `view` within its velocity
    limit, from |q_u| (N+1, channels)."""
    upper = np.full(q1.shape[0], np.inf)
    for c, ch in enumerate(view.path.channels):
        if ch.limits.velocity is not None:
            bound = np.full(q1.shape[0], np.inf)
            np.divide(ch.limits.velocity**2, q1[:, c] ** 2, out=bound, where=q1[:, c] > 1e-150)
            upper = np.minimum(upper, bound)
    return upper


def _produced_factor(oriented: OrientedCurve, times_s: np.ndarray, sent: bool = False) -> float:
    """The time-scale factor that brings every produced channel of `oriented` (a path under a
    law) within its limits at times_s, and `sent`: by their finite differences from rest too,
    what a stream sends (a secant's velocity between two samples can exceed the velocity at
    both)."""
    diffs = sent_differences(times_s, oriented.evaluate_produced(times_s, 0))[0] if sent else []
    factor = 0.0
    for nu in (1, 2, 3):
        values = np.max(np.abs(oriented.evaluate_produced(times_s, nu)), axis=0, initial=0.0)
        if len(diffs) >= nu:
            values = np.maximum(values, np.max(np.abs(diffs[nu - 1]), axis=0, initial=0.0))
        for p, value in zip(oriented.produced, np.atleast_1d(values), strict=False):
            limit = getattr(p.limits, NU_KIND[nu])
            if limit is not None:
                factor = max(factor, (value / limit) ** (1.0 / nu))
    return factor


def _estimated_duration(curves: PathCurves, law: PiecewiseCubic, rate_hz: float) -> float:
    """The law's duration once scaled to fit, estimated on a quarter of its fine times (to
    rank the candidate smoothings; only the best one is fitted on all of them)."""
    curve = RetimedCurve(curves, ParameterLaw(law, curves.interval), "fastest")
    _, factor = _worst_ratio(curves.path, curve, _fine_times(law, rate_hz)[::4], rate_hz)
    return (law.interval[1] - law.interval[0]) * factor
