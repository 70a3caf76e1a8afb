"""C2 inspection of what is sent: velocity and acceleration jumps of a retimed path in time.

A C1 spline's acceleration jumps at its knots; under a time law that moves through a knot the
commanded acceleration jumps too (along an arc-length law by the curvature jump times speed^2
for group channels). A trapezoid ease makes the acceleration along the path jump at its phase
boundaries, and the fastest law without jerk limits switches acceleration bang-bang. Each such
place is measured from both sides in time and reported with a remedy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.model.record import DictRecord
from motionpath.timing.retime import ArcLengthLaw, ParameterLaw, RetimedCurve


@dataclass(frozen=True)
class StreamJump(DictRecord):
    """A jump of `kind` on `channel` at time_s (right minus left, unit/s^nu)."""

    time_s: float
    keyframe_time_s: float
    channel: str
    kind: str
    size: float
    unit: str
    cause: str  # "knot", "ease" or "law"
    remedy: str


def _candidates(curve: RetimedCurve) -> list[tuple[np.ndarray, str]]:
    curves: PathCurves = curve.curves
    knots = np.unique(np.concatenate([c.breakpoints[1:-1] for c in curves.channels]))
    out = [(curve.time_at(knots) if knots.size else knots, "knot")]
    law = curve.law
    if isinstance(law, ArcLengthLaw):
        out.append((law.profile.breakpoints[1:-1], "ease"))
    elif isinstance(law, ParameterLaw):
        out.append((law.u_of_t.breakpoints[1:-1], "law"))
    return out


def stream_jumps(curve: RetimedCurve, relative: float = 1e-6) -> list[StreamJump]:
    """Velocity and acceleration jumps above `relative` of each channel's scale (its limit,
    else its largest value there), in time order."""
    path = curve.path
    lo, hi = curve.interval
    eps = 1e-8 * max(hi - lo, 1e-300)
    group = getattr(curve.law, "group", None)
    members = set(path.groups.get(group, ())) if group else set()
    found = []
    # rounding of a derivative scales with the channel's values, not only with its travel: a
    # channel that keeps 1000 mm (a jib's camera height) has derivatives of 1e-13 from rounding
    values = curve.curves.evaluate(np.linspace(*curve.curves.interval, 257), 0)
    span = np.ptp(values, axis=0) + np.max(np.abs(values), axis=0)
    floor = [1e-9 * (span + 1e-300) / (hi - lo) ** nu for nu in (1, 2)]
    for times, cause in _candidates(curve):
        times = times[(times > lo + 2 * eps) & (times < hi - 2 * eps)]
        if times.size == 0:
            continue
        before, after = times - eps, times + eps
        u = curve.parameter(times)
        for nu, kind in ((1, "velocity"), (2, "acceleration")):
            left, right = curve.evaluate(before, nu), curve.evaluate(after, nu)
            # what the smooth part changes over 2 eps, bounded by the next derivative each side
            drift = (
                2
                * eps
                * (np.abs(curve.evaluate(before, nu + 1)) + np.abs(curve.evaluate(after, nu + 1)))
            )
            for i, ch in enumerate(path.channels):
                limit = getattr(ch.limits, kind)
                # the channel's scale of this derivative: its limit, else its largest value here
                scale = (
                    limit
                    if limit is not None
                    else float(
                        max(np.abs(left[:, i]).max(), np.abs(right[:, i]).max(), floor[nu - 1][i])
                    )
                )
                jump = right[:, i] - left[:, i]
                big = np.abs(jump) > relative * scale + 4 * drift[:, i] + floor[nu - 1][i]
                for j in np.flatnonzero(big):
                    found.append(
                        StreamJump(
                            float(times[j]),
                            float(u[j]),
                            ch.name,
                            kind,
                            float(jump[j]),
                            ch.unit,
                            cause,
                            _remedy(kind, cause, ch.name, ch.name in members),
                        )
                    )
    found.sort(key=lambda r: (r.time_s, path.index_of(r.channel), r.cause != "knot"))
    unique: list[StreamJump] = []  # a knot is also a breakpoint of the law: report it once
    for r in found:
        prev = unique[-1] if unique else None
        if (
            prev is not None
            and (prev.channel, prev.kind) == (r.channel, r.kind)
            and abs(prev.time_s - r.time_s) <= 4 * eps
        ):
            continue
        unique.append(r)
    return unique


def _remedy(kind: str, cause: str, channel: str, in_group: bool) -> str:
    if kind == "velocity":
        return (
            "a kink (continuity != 0) cannot be passed moving: set continuity 0 there, or use "
            "timing mode fastest, which stops at kinks"
        )
    if cause == "ease":
        return "use ease shape s-curve (continuous acceleration)"
    if cause == "law":
        return "give jerk limits: the fastest law is then smoothed to continuous acceleration"
    if in_group:
        return (
            "the path's curvature jumps at this knot (spline only C1/G1): use natural "
            "interpolation (C2), or lower the speed (the jump grows with speed^2)"
        )
    return f"use natural interpolation (C2) for {channel!r}, or lower the speed"
