"""Continuity at knots ("Spline Representations", sections 2-3): the parametric class C0/C1/C2 of
every channel at every
interior knot, with the jumps, and the geometric class G1/G2 of channel groups."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.checks.limits import key_at
from motionpath.curves.build import PathCurves
from motionpath.model.record import DictRecord
from motionpath.splines import PiecewiseCubic
from motionpath.splines.rational import RationalCurve

#: A jump counts as zero below this fraction of the derivative's scale.
RELATIVE_TOLERANCE = 1e-8

KINDS = ("position", "velocity", "acceleration")
CLASSES = ("none", "C0", "C1", "C2")


@dataclass(frozen=True)
class KnotReport(DictRecord):
    """One channel at one knot; `jumps[kind]` = right limit - left limit (unit/s^nu)."""

    DICT_KEYS = {"cls": "class"}

    index: int  # knot index in the channel's curve (1..segments-1; 0 for a closed path's seam)
    time_s: float
    channel: str
    keyframe: int | None
    cls: str
    jumps: dict[str, float]


@dataclass(frozen=True)
class GroupKnotReport(DictRecord):
    """A channel group at one knot: parametric class of the whole curve and geometric class."""

    group: str
    index: int
    time_s: float
    parametric: str
    geometric: str


def _scales(curve: PiecewiseCubic, duration_s: float) -> np.ndarray:
    """A magnitude per derivative order (3,) that a jump is compared to."""
    starts = curve.values_at_starts() if isinstance(curve, RationalCurve) else curve.coeffs[3]
    span = float(np.ptp(starts)) + float(np.max(np.abs(starts))) * 1e-3 + 1e-12
    return np.array([span, span / duration_s, span / duration_s**2])


def _class_of(jumps: np.ndarray, scale: np.ndarray, left: np.ndarray, right: np.ndarray) -> int:
    """Highest order nu such that orders 0..nu have no jump; -1 if the position jumps."""
    order = -1
    for nu in range(3):
        tol = RELATIVE_TOLERANCE * max(
            scale[nu], np.max(np.abs(left[nu])), np.max(np.abs(right[nu]))
        )
        if np.max(np.abs(jumps[nu])) > tol:
            break
        order = nu
    return order


def _one_sided(curve: PiecewiseCubic, knot: int, closed: bool):
    """Left and right limits (3, axes) of position, velocity, acceleration at a knot."""
    if knot == 0:  # the seam of a closed curve: end of the last segment -> start of the first
        last = curve.segments
        left = np.stack([curve.one_sided(last, nu, "left") for nu in range(3)])
        right = np.stack([curve.one_sided(0, nu, "right") for nu in range(3)])
        left[0] = right[0]  # a closed path may advance by a constant per loop (a turntable)
        return left, right
    left = np.stack([curve.one_sided(knot, nu, "left") for nu in range(3)])
    right = np.stack([curve.one_sided(knot, nu, "right") for nu in range(3)])
    return left, right


def _knots(curve: PiecewiseCubic, closed: bool, internal: np.ndarray | None = None) -> list[int]:
    """Knot indices: every interior breakpoint (and a closed curve's seam) but those at the
    `internal` times, which only subdivide a Bezier segment (`PathCurves.internal_s`)."""
    knots = range(0 if closed else 1, curve.segments)
    if internal is None or internal.size == 0:
        return list(knots)
    idx = np.arange(knots.start, knots.stop)
    return [int(k) for k in idx[~np.isin(curve.breakpoints[idx], internal)]]


def analyze_channels(curves: PathCurves) -> list[KnotReport]:
    """Every interior knot (and a closed path's seam) of every channel, in time order."""
    path = curves.path
    lo, hi = path.interval
    reports = []
    for ch, curve in zip(path.channels, curves.channels, strict=True):
        scale = _scales(curve, hi - lo)
        for knot in _knots(curve, path.closed, curves.internal_s((ch.name,))):
            left, right = _one_sided(curve, knot, path.closed)
            jumps = right - left
            cls = CLASSES[_class_of(jumps, scale, left, right) + 1]
            t = float(curve.breakpoints[knot])
            reports.append(
                KnotReport(
                    index=knot,
                    time_s=t,
                    channel=ch.name,
                    keyframe=key_at(path.keyframe_time_s, t),
                    cls=cls,
                    jumps={kind: float(jumps[nu, 0]) for nu, kind in enumerate(KINDS)},
                )
            )
    reports.sort(key=lambda r: (r.time_s, path.index_of(r.channel)))
    return reports


@dataclass(frozen=True)
class EndStep(DictRecord):
    """A channel leaving rest with a step at an end of an open path: `size` of `kind`
    (velocity or acceleration, unit/s^nu) as right minus left, the machine at rest outside."""

    channel: str
    end: str  # "start" or "end"
    time_s: float
    kind: str
    size: float


def end_steps(curves: PathCurves) -> list[EndStep]:
    """The velocity and acceleration steps from rest at both ends of every channel of an open
    path (none for a closed one), above the tolerance of the knots' classes."""
    path = curves.path
    if path.closed:
        return []
    lo, hi = path.interval
    found = []
    for ch, curve in zip(path.channels, curves.channels, strict=True):
        scale = _scales(curve, hi - lo)
        for end, knot, side, sign in (
            ("start", 0, "right", 1.0),
            ("end", curve.segments, "left", -1.0),
        ):
            for nu, kind in ((1, "velocity"), (2, "acceleration")):
                value = float(curve.one_sided(knot, nu, side)[0])
                if abs(value) > RELATIVE_TOLERANCE * scale[nu]:
                    t = float(curve.breakpoints[knot])
                    found.append(EndStep(ch.name, end, t, kind, sign * value))
    found.sort(key=lambda e: (e.time_s, path.index_of(e.channel)))
    return found


def analyze_groups(curves: PathCurves) -> list[GroupKnotReport]:
    """Parametric and geometric class of each group curve at each of its knots."""
    path = curves.path
    lo, hi = path.interval
    reports = []
    for name in path.groups:
        curve = curves.group(name)
        scale = _scales(curve, hi - lo)
        for knot in _knots(curve, path.closed, curves.internal_s(path.groups[name])):
            left, right = _one_sided(curve, knot, path.closed)
            order = _class_of(right - left, scale, left, right)
            reports.append(
                GroupKnotReport(
                    name,
                    knot,
                    float(curve.breakpoints[knot]),
                    CLASSES[order + 1],
                    _geometric_class(left, right, order, scale),
                )
            )
    return reports


def _geometric_class(left: np.ndarray, right: np.ndarray, order: int, scale: np.ndarray) -> str:
    """G0/G1/G2 from the unit tangents and curvature vectors on both sides."""
    if order < 0:
        return "none"
    v_l, v_r = left[1], right[1]
    speed_l, speed_r = np.linalg.norm(v_l), np.linalg.norm(v_r)
    tiny = RELATIVE_TOLERANCE * scale[1]
    if speed_l <= tiny or speed_r <= tiny:  # a stop: direction undefined, judge parametrically
        return {0: "G0", 1: "G1", 2: "G2"}[order]
    tan_l, tan_r = v_l / speed_l, v_r / speed_r
    if np.linalg.norm(tan_l - tan_r) > 1e-7:
        return "G0"
    kappa_l = (left[2] - np.dot(left[2], tan_l) * tan_l) / speed_l**2
    kappa_r = (right[2] - np.dot(right[2], tan_r) * tan_r) / speed_r**2
    # relative to the curvatures and to |acceleration| / speed^2, the scale of the rounding in
    # kappa: two straight pieces meeting (both kappa ~ 0, a beta-spline's tension joint) are G2
    size = max(
        np.linalg.norm(kappa_l),
        np.linalg.norm(kappa_r),
        np.linalg.norm(left[2]) / speed_l**2,
        np.linalg.norm(right[2]) / speed_r**2,
        1e-12,
    )
    return "G2" if np.linalg.norm(kappa_l - kappa_r) <= 1e-7 * size else "G1"
