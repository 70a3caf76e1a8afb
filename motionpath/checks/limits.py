"""Limit checks: the worst value of position, |velocity|, |acceleration| and |jerk| per channel.

On piecewise cubics the peaks are exact (endpoints and the roots of the next derivative of each
segment), so nothing between samples escapes; on rational (NURBS) curves too, from the real roots
of the next derivative's numerator polynomial (`splines.rational.segment_extrema`). A jump at a
knot is a step: a velocity step (a C0 knot) makes the acceleration unbounded there, an
acceleration step (a C1 knot) the jerk, a position step the velocity, whatever the rate the path is
sampled at; and every derivative above it (a velocity step makes the jerk unbounded too). Where
the limit of any derivative above is set, a step is refused and reported as what it is: its size,
time and key (`LimitReport.step`, the lowest derivative that steps). Rounding is no step (below
`STEP_TOLERANCE` of the derivative's scale). Every path starts and ends at rest, a closed one too
(a stream plays a loop once, from rest to rest): a velocity (or acceleration) at its ends is a
step from rest.
"""

from __future__ import annotations

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.model.limits import DERIVATIVE_ORDER, KINDS, LimitReport, Limits, within
from motionpath.model.path import Path
from motionpath.model.timing import LOOP_EASE
from motionpath.sampling.samples import TimeCurve, sample
from motionpath.splines import PiecewiseCubic, rational

#: A jump counts as a step above this fraction of the derivative's scale (as continuity counts it).
STEP_TOLERANCE = 1e-8


def segment_extrema(curve: PiecewiseCubic, nu: int) -> tuple[np.ndarray, np.ndarray]:
    """Candidate times (M, axes) and nu-th derivative values there (M, axes) containing every
    extremum of the nu-th derivative: segment ends (from both sides) and interior roots."""
    if isinstance(curve, rational.RationalCurve):
        times, vals = rational.segment_extrema(curve, nu)
        return np.broadcast_to(times[:, None], vals.shape), vals
    bp, c = curve.breakpoints, curve.coeffs
    h = np.diff(bp)
    segs, axes = c.shape[1], c.shape[2]
    # the nu-th derivative's coefficients, padded to a cubic in x: rows x^3, x^2, x, 1
    deriv = np.zeros_like(c)
    factors = {0: [1, 1, 1, 1], 1: [3, 2, 1], 2: [6, 2], 3: [6]}[nu]
    deriv[nu:] = c[: 4 - nu] * np.array(factors, dtype=float)[:, None, None]
    # roots of its derivative in (0, h): a quadratic 3A x^2 + 2B x + C = 0
    a3, b2, c1 = 3 * deriv[0], 2 * deriv[1], deriv[2]
    x_cand = [np.zeros((segs, axes)), np.broadcast_to(h[:, None], (segs, axes))]
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.maximum(b2**2 - 4 * a3 * c1, 0.0))
        quad = np.abs(a3) > 1e-300
        r1 = np.where(quad, (-b2 + disc) / (2 * a3), -c1 / b2)
        r2 = np.where(quad, (-b2 - disc) / (2 * a3), np.nan)
    for r in (r1, r2):
        ok = np.isfinite(r) & (r > 0) & (r < h[:, None])
        x_cand.append(np.where(ok, r, 0.0))
    x = np.stack(x_cand, axis=1)  # (S, 4, axes)
    vals = ((deriv[0][:, None] * x + deriv[1][:, None]) * x + deriv[2][:, None]) * x
    vals += deriv[3][:, None]
    times = bp[:-1, None, None] + x
    return times.reshape(-1, axes), vals.reshape(-1, axes)


def _extreme(times: np.ndarray, vals: np.ndarray, kind: str, limit) -> tuple[float, float]:
    """(value, time) of the worst candidate for this kind of limit."""
    if kind == "position":
        lo, hi = limit
        i_min, i_max = int(np.argmin(vals)), int(np.argmax(vals))
        below, above = lo - vals[i_min], vals[i_max] - hi
        i = i_min if below > above else i_max
    else:
        i = int(np.argmax(np.abs(vals)))
    return float(vals[i]), float(times[i])


def knot_jumps(curve: PiecewiseCubic, nu: int, from_rest: bool) -> tuple[np.ndarray, np.ndarray]:
    """Times and signed jump (right - left) of the nu-th derivative at the interior knots of a
    1-axis curve; with `from_rest` (nu >= 1) also at both ends, where the machine is at rest
    outside the path."""
    knots = np.arange(1, curve.segments)
    left, right = curve.knot_sides(nu, knots)
    times, jumps = curve.breakpoints[knots], (right - left)[:, 0]
    if from_rest and nu >= 1:
        start = curve.one_sided(0, nu, "right")[0]
        end = -curve.one_sided(curve.segments, nu, "left")[0]
        times = np.r_[curve.breakpoints[0], times, curve.breakpoints[-1]]
        jumps = np.r_[start, jumps, end]
    return times, jumps


def steps(curve: PiecewiseCubic, nu: int, from_rest: bool, duration_s: float):
    """(times, signed sizes) of the steps of the nu-th derivative (see `knot_jumps`): the jumps
    above STEP_TOLERANCE of the derivative's scale (its range over the curve per second^nu)."""
    times, jumps = knot_jumps(curve, nu, from_rest)
    if jumps.size == 0:
        return times, jumps
    t2, v2 = segment_extrema(curve, nu)
    scale = float(np.max(np.abs(v2))) if v2.size else 0.0
    rat = isinstance(curve, rational.RationalCurve)
    starts = curve.values_at_starts() if rat else curve.coeffs[3]
    # as continuity's scale: the range, and a thousandth of the size of the values (rounding)
    size = float(np.ptp(starts)) + 1e-3 * float(np.max(np.abs(starts)))
    scale = max(scale, size / duration_s**nu, 1e-300)
    big = np.abs(jumps) > STEP_TOLERANCE * scale
    return times[big], jumps[big]


def check_limits(path: Path, curve: TimeCurve, rate_hz: float) -> list[LimitReport]:
    """Every limit of every channel, worst case first per channel in the order of KINDS.

    Exact on `PathCurves` (a step of the derivative below a limit is refused whatever the rate:
    `LimitReport.step`); on any other time curve (a retimed path) on its samples at `rate_hz`.
    """
    reports = []
    dense = (
        None
        if isinstance(curve, PathCurves)
        else sample(curve, path.channel_names, rate_hz, derivatives=3)
    )
    lo, hi = path.interval
    for i, ch in enumerate(path.channels):
        limits: Limits = ch.limits
        for kind in KINDS:
            limit = limits.by_kind()[kind]
            if limit is None:
                continue
            nu = DERIVATIVE_ORDER[kind]
            if dense is not None:
                times, vals = dense.time_s, dense.values[nu][:, i]
            else:
                t2, v2 = segment_extrema(curve.channels[i], nu)
                times, vals = t2[:, 0], v2[:, 0]
            value, time_s = _extreme(times, vals, kind, limit)
            step, order = 0.0, nu - 1
            # a step of any lower derivative makes this one unbounded: the lowest that steps
            for order in range(nu) if dense is None else ():
                kt, sizes = steps(curve.channels[i], order, True, hi - lo)
                if sizes.size:
                    j = int(np.argmax(np.abs(sizes)))
                    step, time_s = float(sizes[j]), float(kt[j])
                    value = float(np.copysign(np.inf, step))
                    break
            reports.append(
                LimitReport(
                    ch.name,
                    kind,
                    limit,
                    value,
                    time_s,
                    not step and within(kind, limit, value),
                    ch.unit,
                    note=step_cause(ch, order, time_s, (lo, hi), path.closed) if step else "",
                    step=step,
                    key=key_at(path.keyframe_time_s, time_s) if step else None,
                    step_order=order if step and order != nu - 1 else None,
                )  # fmt: skip
            )
    return reports


def step_cause(
    channel, nu: int, time_s: float, interval: tuple[float, float], closed: bool = False
) -> str:
    """Why the nu-th derivative of `channel` steps at time_s, and the change that removes it
    (`closed`: the channel's path is a loop)."""
    interp = channel.interpolation
    k = channel.keys
    span = interval[1] - interval[0]
    at_end = min(abs(time_s - interval[0]), abs(time_s - interval[1])) <= 1e-9 * span
    if at_end:
        side = "starts" if abs(time_s - interval[0]) <= 1e-9 * span else "stops"
        if closed and nu in (1, 2):
            what = "moving" if nu == 1 else "accelerating"
            return (f"it {side} {what} where the machine is at rest (a loop is streamed once, "
                    f"from rest to rest): {LOOP_EASE}")  # fmt: skip
        if nu == 1:
            return (
                f"it {side} moving where the machine is at rest: `ends: clamped` or "
                "`ends: rest` starts and stops at rest"
            )
        if nu == 2:
            return (
                f"it {side} with an acceleration from rest: `ends: rest` starts and stops "
                "with zero velocity and acceleration"
            )
        return f"it {side} away from rest"
    near = np.flatnonzero(np.abs(k.time_s - time_s) <= 1e-9 * span)
    i = int(near[0]) if near.size else None
    if interp.type == "step" or nu == 0:
        return "a step of position: a `step` interpolation or keys at the same time"
    if nu == 1 and i is not None:
        if (
            np.isfinite(k.velocity_in[i])
            and np.isfinite(k.velocity_out[i])
            and (k.velocity_in[i] != k.velocity_out[i])
        ):
            return "its in_tangent and out_tangent differ: give one `tangent`"
        if interp.type == "kochanek-bartels" and k.continuity[i] != 0:
            return (
                f"its `continuity: {k.continuity[i]:g}`: continuity 0 makes the velocity continuous"
            )
        if interp.type == "linear":
            return "a corner of linear interpolation: a smooth family (natural) has none"
    if nu == 2:
        return (
            f"the {interp.type} family is C1 here: `natural` (C2) or a B-spline has no "
            "acceleration step"
        )
    return ""


def key_at(key_times: np.ndarray, time_s: float) -> int | None:
    """The index of the keyframe at time_s (to 1e-6 of the path's span), or None."""
    i = int(keys_at(key_times, np.array([time_s]))[0])
    return None if i < 0 else i


def keys_at(key_times: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """Per time (N,) the index of the keyframe there (to 1e-6 of the path's span), else -1;
    key_times (K,) increasing."""
    key_times = np.asarray(key_times, dtype=float)
    t = np.asarray(times_s, dtype=float)
    hi = np.clip(np.searchsorted(key_times, t), 0, key_times.size - 1)
    lo = np.clip(hi - 1, 0, key_times.size - 1)
    nearest = np.where(np.abs(key_times[lo] - t) <= np.abs(key_times[hi] - t), lo, hi)
    span = key_times[-1] - key_times[0]
    return np.where(np.abs(key_times[nearest] - t) <= 1e-6 * span, nearest, -1)
