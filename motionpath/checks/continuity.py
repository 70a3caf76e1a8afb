"""Continuity at knots ("Spline Representations", sections 2-3): the parametric class C0/C1/C2 of
every channel at every
interior knot, with the jumps, and the geometric class G1/G2 of channel groups."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.checks.limits import keys_at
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


def _classes(jumps: np.ndarray, scale: np.ndarray, left: np.ndarray, right: np.ndarray):
    """Per knot the highest order nu (K,) such that orders 0..nu have no jump (-1: the
    position jumps); jumps, left, right (3, K, axes), scale (3,)."""
    size = np.maximum(np.abs(left).max(axis=2), np.abs(right).max(axis=2))
    tol = RELATIVE_TOLERANCE * np.maximum(scale[:, None], size)
    ok = np.abs(jumps).max(axis=2) <= tol  # (3, K)
    return np.where(ok[0], np.where(ok[1], np.where(ok[2], 2, 1), 0), -1)


def _sides(curve: PiecewiseCubic, knots: np.ndarray):
    """Left and right limits (3, K, axes) of position, velocity, acceleration at knots (K,)
    (knot 0: the seam of a closed curve, the end of the last segment -> the start of the
    first; a closed path may advance by a constant per loop, as a turntable, so the seam's
    position counts as continuous)."""
    k = np.asarray(knots, dtype=int)
    inner = k[k > 0]
    sides = [curve.knot_sides(nu, inner) for nu in range(3)]
    left = np.stack([s[0] for s in sides])
    right = np.stack([s[1] for s in sides])
    if k.size and k[0] == 0:
        last = curve.segments
        seam_l = np.stack([curve.one_sided(last, nu, "left") for nu in range(3)])[:, None]
        seam_r = np.stack([curve.one_sided(0, nu, "right") for nu in range(3)])[:, None]
        seam_l[0] = seam_r[0]
        left = np.concatenate([seam_l, left], axis=1)
        right = np.concatenate([seam_r, right], axis=1)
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
    found = []  # (time, channel index, report) to sort
    for c, (ch, curve) in enumerate(zip(path.channels, curves.channels, strict=True)):
        knots = np.array(_knots(curve, path.closed, curves.internal_s((ch.name,))), dtype=int)
        if knots.size == 0:
            continue
        left, right = _sides(curve, knots)
        jumps = right - left
        classes = _classes(jumps, _scales(curve, hi - lo), left, right)
        times = curve.breakpoints[knots]
        keys = keys_at(path.keyframe_time_s, times)
        for j in range(knots.size):
            found.append(
                (float(times[j]), c, KnotReport(
                    index=int(knots[j]), time_s=float(times[j]), channel=ch.name,
                    keyframe=None if keys[j] < 0 else int(keys[j]),
                    cls=CLASSES[classes[j] + 1],
                    jumps={kind: float(jumps[nu, j, 0]) for nu, kind in enumerate(KINDS)},
                ))
            )  # fmt: skip
    found.sort(key=lambda item: item[:2])
    return [r for _, _, r in found]


@dataclass(frozen=True)
class EndStep(DictRecord):
    """A channel leaving rest with a step at an end of a path (a closed one too: a stream
    plays a loop once): `size` of `kind` (velocity or acceleration, unit/s^nu) as right minus
    left, the machine at rest outside."""

    channel: str
    end: str  # "start" or "end"
    time_s: float
    kind: str
    size: float


def end_steps(curves: PathCurves) -> list[EndStep]:
    """The velocity and acceleration steps from rest at both ends of every channel of the path
    (a loop's too: its seam is smooth, but a stream starts and ends at rest), above the
    tolerance of the knots' classes."""
    path = curves.path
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
        knots = np.array(_knots(curve, path.closed, curves.internal_s(path.groups[name])), int)
        if knots.size == 0:
            continue
        left, right = _sides(curve, knots)
        orders = _classes(right - left, scale, left, right)
        geometric = _geometric_classes(left, right, orders, scale)
        times = curve.breakpoints[knots]
        for j, knot in enumerate(knots):
            reports.append(
                GroupKnotReport(
                    name, int(knot), float(times[j]), CLASSES[orders[j] + 1], str(geometric[j])
                )
            )
    return reports


def _geometric_classes(
    left: np.ndarray, right: np.ndarray, orders: np.ndarray, scale: np.ndarray
) -> np.ndarray:
    """G0/G1/G2 (or "none" where the position jumps) per knot (K,) from the unit tangents and
    curvature vectors on both sides; left, right (3, K, axes), orders (K,) the parametric
    classes (`_classes`)."""
    norm = np.linalg.norm
    v_l, v_r = left[1], right[1]
    speed_l, speed_r = norm(v_l, axis=1), norm(v_r, axis=1)
    tiny = RELATIVE_TOLERANCE * scale[1]
    stop = (speed_l <= tiny) | (speed_r <= tiny)  # direction undefined: judged parametrically
    with np.errstate(divide="ignore", invalid="ignore"):
        tan_l, tan_r = v_l / speed_l[:, None], v_r / speed_r[:, None]
        turns = norm(tan_l - tan_r, axis=1) > 1e-7
        kappa_l = (left[2] - np.sum(left[2] * tan_l, axis=1)[:, None] * tan_l) / speed_l[
            :, None
        ] ** 2
        kappa_r = (right[2] - np.sum(right[2] * tan_r, axis=1)[:, None] * tan_r) / speed_r[
            :, None
        ] ** 2
        # relative to the curvatures and to |acceleration| / speed^2, the scale of the rounding
        # in kappa: two straight pieces meeting (both kappa ~ 0, a beta-spline's tension
        # joint) are G2
        size = np.maximum.reduce([
            norm(kappa_l, axis=1), norm(kappa_r, axis=1), norm(left[2], axis=1) / speed_l**2,
            norm(right[2], axis=1) / speed_r**2, np.full(orders.shape, 1e-12),
        ])  # fmt: skip
        same_curvature = norm(kappa_l - kappa_r, axis=1) <= 1e-7 * size
    moving = np.where(turns, "G0", np.where(same_curvature, "G2", "G1"))
    parametric = np.array(["G0", "G1", "G2"])[np.clip(orders, 0, 2)]
    return np.where(orders < 0, "none", np.where(stop, parametric, moving))
