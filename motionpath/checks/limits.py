"""Limit checks: the worst value of position, |velocity|, |acceleration| and |jerk| per channel.

On piecewise cubics the peaks are exact (endpoints and the roots of the next derivative of each
segment), so nothing between samples escapes; on rational (NURBS) curves too, from the real roots
of the next derivative's numerator polynomial (`splines.rational.segment_extrema`). A jump at a
knot happens within one sample period: a velocity jump (C0 knot) counts as an acceleration of
|jump| * rate, an acceleration jump (C1 knot) as a jerk of |jump| * rate, a position jump (step)
as a velocity. An open path
starts and ends at rest: a velocity (or acceleration) at its ends is a jump from rest.
"""

from __future__ import annotations

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.model.limits import DERIVATIVE_ORDER, KINDS, LimitReport, Limits, within
from motionpath.model.path import Path
from motionpath.sampling.samples import TimeCurve, sample
from motionpath.splines import PiecewiseCubic, rational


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
    """Times and |jump| of the nu-th derivative at the interior knots of a 1-axis curve; with
    `from_rest` (nu >= 1) also at both ends, where the machine is at rest outside the path."""
    knots = np.arange(1, curve.segments)
    left = np.array([curve.one_sided(k, nu, "left")[0] for k in knots])
    right = np.array([curve.one_sided(k, nu, "right")[0] for k in knots])
    times, jumps = curve.breakpoints[knots], np.abs(right - left)
    if from_rest and nu >= 1:
        start = abs(curve.one_sided(0, nu, "right")[0])
        end = abs(curve.one_sided(curve.segments, nu, "left")[0])
        times = np.r_[curve.breakpoints[0], times, curve.breakpoints[-1]]
        jumps = np.r_[start, jumps, end]
    return times, jumps


def check_limits(path: Path, curve: TimeCurve, rate_hz: float) -> list[LimitReport]:
    """Every limit of every channel, worst case first per channel in the order of KINDS.

    Exact on `PathCurves`; on any other time curve (a retimed path) on its samples at `rate_hz`.
    """
    reports = []
    dense = (
        None
        if isinstance(curve, PathCurves)
        else sample(curve, path.channel_names, rate_hz, derivatives=3)
    )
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
            if nu > 0 and dense is None:
                # a jump of the (nu-1)-th derivative happens within one sample period
                kt, jumps = knot_jumps(curve.channels[i], nu - 1, not path.closed)
                j = int(np.argmax(jumps)) if jumps.size else 0
                if jumps.size and jumps[j] * rate_hz > abs(value):
                    value, time_s = float(jumps[j] * rate_hz), float(kt[j])
            reports.append(
                LimitReport(
                    ch.name, kind, limit, value, time_s, within(kind, limit, value), ch.unit
                )
            )
    return reports
