"""The time law of a path: `timed_curve(path, curves, rate_hz, law)` is what every command samples.

The law (`motionpath.model.timing.TimeLaw`, the path file's `timing:` unless the caller names
another) is one of

* keyframes: the keyed times; the curves themselves are the time curve.
* arclength: constant speed (or a duration) along a channel group's curve with eases (see
  `motionpath.timing.profiles`); checked against every channel's limits on the samples at
  rate_hz, and refused with `LimitExceededError` (channel, where, fastest feasible value) when
  exceeded.
* fastest: the fastest law within every limit (see `motionpath.timing.fastest`).

docs/timing.md states what each law guarantees.
"""

from __future__ import annotations

import numpy as np

from motionpath.curves.build import PathCurves
from motionpath.errors import InputError, LimitExceededError
from motionpath.model.limits import DERIVATIVE_ORDER, KINDS, LimitReport, with_suffix
from motionpath.model.path import Path
from motionpath.model.timing import DEFAULT_RATE_HZ, TimeLaw
from motionpath.sampling.samples import TimeCurve
from motionpath.splines.arclength import ArcLengthTable, arc_length_table
from motionpath.timing.profiles import speed_profile
from motionpath.timing.retime import ArcLengthLaw, RetimedCurve, dense_peaks

#: Samples per try when searching for the fastest feasible speed.
SEARCH_SAMPLES = 200_000


def group_name(path: Path, requested: str | None = None) -> str:
    """The group to measure arc length along: `requested`, else the only one, else `position`."""
    if requested is not None:
        if requested not in path.groups:
            known = ", ".join(path.groups) or "none"
            where = path.source or "the path"
            raise InputError(f"no channel group {requested!r} in {where} (groups: {known})")
        return requested
    if len(path.groups) == 1:
        return next(iter(path.groups))
    if "position" in path.groups:
        return "position"
    if not path.groups:
        raise InputError("arc length needs a channel group, e.g. `groups: {position: [x, y, z]}`")
    raise InputError(
        f"the path has several groups ({', '.join(path.groups)}); name one with `group:`/--group"
    )


def group_table(curves: PathCurves, group: str) -> ArcLengthTable:
    return arc_length_table(curves.group(group))


def timed_curve(
    path: Path,
    curves: PathCurves,
    rate_hz: float | None = None,
    law: TimeLaw | None = None,
) -> TimeCurve:
    """The path's channels under `law` (default: the path file's `timing:`).

    rate_hz is the rate the result will be sampled and sent at; limits are verified there.
    Keyframe timing returns `curves` itself.
    """
    law = law or path.timing
    rate = float(rate_hz or path.rate_hz or DEFAULT_RATE_HZ)
    if law.mode == "keyframes":
        return curves
    if law.mode == "fastest":
        from motionpath.timing.fastest import fastest_curve

        return fastest_curve(curves, rate, law.keyed_ends)
    return arclength_curve(path, curves, law, rate)


def _profile(length: float, law: TimeLaw, speed: float | None, duration: float | None, start):
    return speed_profile(
        length,
        speed=speed,
        duration_s=duration,
        ease_in_s=law.ease.in_s,
        ease_out_s=law.ease.out_s,
        shape=law.ease.shape,
        start_s=start,
    )


def arclength_curve(path: Path, curves: PathCurves, law: TimeLaw, rate_hz: float) -> RetimedCurve:
    """Constant speed along the group curve with eases; raises `LimitExceededError` when a
    channel's limit is exceeded on the samples at rate_hz, naming the fastest feasible value."""
    group = group_name(path, law.group)
    table = group_table(curves, group)
    _check_holds(path, curves, table, group)
    start = path.interval[0]
    speed, duration = law.speed, law.duration_s

    def build(v: float | None, d: float | None) -> RetimedCurve:
        profile = _profile(table.length, law, v, d, start)
        return RetimedCurve(curves, ArcLengthLaw(table, profile, group), "arclength")

    curve = build(speed, duration)
    _check_rest_points(path, curve)
    bad = [r for r in dense_limit_reports(path, curve, rate_hz) if not r.ok]
    if not bad:
        return curve
    _check_eases(path, curve, law, group, bad, rate_hz)
    # the requested speed is too fast: find the fastest one that keeps every limit
    requested = speed if speed is not None else _speed_of(curve)
    v_ok = _fastest_speed(lambda v: build(v, None), path, rate_hz, requested)
    worst = max(bad, key=lambda r: r.ratio)
    where = describe_time(curve, worst.time_s)
    unit = path.channels[path.index_of(path.groups[group][0])].unit
    half = 0.5 * (law.ease.in_s + law.ease.out_s)
    fix = (
        "no constant speed keeps it (the group curve has a point of infinite curvature there, "
        "e.g. a clamped end or a zero tangent, or a kink): add an ease there or use timing "
        "mode fastest"
        if v_ok == 0.0
        else f"the fastest feasible speed is {v_ok:.6g} {unit}/s"
        if speed is not None
        else f"the shortest feasible duration is {table.length / v_ok + half:.6g} s"
        f" ({v_ok:.6g} {unit}/s)"
    )
    asked = f"speed {speed:g} {unit}/s" if speed is not None else f"duration {duration:g} s"
    raise LimitExceededError(
        f"timing {asked} along group {group!r}: channel {worst.channel!r} {worst.kind} "
        f"{worst.value:+.6g} {with_suffix(worst.unit, worst.kind)} exceeds its limit "
        f"{worst.limit:g} {with_suffix(worst.unit, worst.kind)} at {where}; {fix}"
    )


def _check_eases(path: Path, curve: RetimedCurve, law: TimeLaw, group: str, bad, rate_hz: float):
    """A worst acceleration (or jerk) at an end without an ease is no matter of speed: the move
    leaves (or meets) rest at full speed, a velocity step. Raise naming that and the ease that
    keeps the acceleration limits (the shape's peak acceleration is k speed / ease, k = 2 for an
    s-curve, 1 for a trapezoid), else return."""
    worst = max(bad, key=lambda r: r.ratio)
    if worst.kind not in ("acceleration", "jerk"):
        return
    lo, hi = curve.interval
    near = 2.0 / rate_hz
    sides = (("in", lo, law.ease.in_s), ("out", hi, law.ease.out_s))
    if not any(ease == 0 and abs(worst.time_s - at) <= near for _, at, ease in sides):
        return
    ends = [side for side, _, ease in sides if ease == 0]  # each un-eased end is a step
    speed = _speed_of(curve)
    members = [path.channels[path.index_of(n)] for n in path.groups[group]]
    acc = [c.limits.acceleration for c in members if c.limits.acceleration]
    k = 2.0 if law.ease.shape == "s-curve" else 1.0
    ease_s = float(f"{k * speed / min(acc):.2g}") if acc else 0.5
    unit = members[0].unit
    what = {"in": "starts from rest", "out": "comes to rest"}
    said = " and ".join(what[e] for e in ends)
    fix = ", ".join(f"{e}: {ease_s:g}" for e in ends)
    raise LimitExceededError(
        f"timing along group {group!r} {said} at full speed ({speed:.6g} {unit}/s) with no "
        f"ease: a step of velocity, which no speed keeps within the acceleration limits "
        f"(channel {worst.channel!r} {worst.kind} {worst.value:+.6g} "
        f"{with_suffix(worst.unit, worst.kind)} at {describe_time(curve, worst.time_s)}); "
        f"add `ease: {{{fix}}}` (s), long enough for the {law.ease.shape} ease to keep the "
        "acceleration limits at this speed"
    )


def _speed_of(curve: RetimedCurve) -> float:
    law: ArcLengthLaw = curve.law
    return float(np.max(law.profile(law.profile.breakpoints, 1)))


def _fastest_speed(build, path: Path, rate_hz: float, requested: float) -> float:
    """The largest speed below `requested` whose samples keep every limit, or 0.0 if even
    2^-30 of it does not. Searched (halving, then bisection to 1e-4 relative) on samples as dense
    in space as those at the requested speed and at most SEARCH_SAMPLES of them, so each try
    costs the same and long paths stay quick; then confirmed on the samples at rate_hz
    themselves (slowing by the worst sample's ratio until they pass)."""

    def ok(v: float, rate: float) -> bool:
        try:
            return all(r.ok for r in dense_limit_reports(path, build(v), rate))
        except InputError:
            return False

    duration = build(requested).interval[1] - path.interval[0]

    def search_rate(v: float) -> float:
        # as dense in space as the requested speed's samples, at most SEARCH_SAMPLES in all
        return min(rate_hz * min(1.0, v / requested), SEARCH_SAMPLES / duration * v / requested)

    hi, lo = requested, requested / 2
    for _ in range(30):
        if ok(lo, search_rate(lo)):
            break
        hi, lo = lo, lo / 2
    else:
        return 0.0
    while hi - lo > 1e-4 * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid, search_rate(mid)) else (lo, mid)
    v = float(f"{lo:.5g}")
    for _ in range(20):
        try:
            reports = dense_limit_reports(path, build(v), rate_hz)
        except InputError:
            reports = None
        if reports is not None and all(r.ok for r in reports):
            return v
        # slow down by what the worst sample asks: derivative nu grows about like speed^nu
        factor = 0.995
        for r in reports or []:
            if not r.ok and r.kind != "position":
                factor = min(factor, 0.999 * r.ratio ** (-1.0 / DERIVATIVE_ORDER[r.kind]))
        v = float(f"{v * factor:.5g}")
    return 0.0


def _check_rest_points(path: Path, curve: RetimedCurve) -> None:
    """Refuse moving at speed through a knot where the group's spline is at rest in u (clamped
    ends, zero tangents) and turns: there the path's curvature is infinite (the direction turns
    like sqrt(s)), so the acceleration would be unbounded. Only when a limit could be broken."""
    if not any(c.limits.acceleration or c.limits.jerk for c in path.channels):
        return
    law: ArcLengthLaw = curve.law
    g = law.curve
    top = law.top_speed
    for k in range(g.segments + 1):
        for side in ("left", "right"):
            if (k == 0 and side == "left") or (k == g.segments and side == "right"):
                continue
            if np.linalg.norm(g.one_sided(k, 1, side)) > 1e-9 * top:
                continue
            c2, c3 = g.one_sided(k, 2, side), g.one_sided(k, 3, side)
            n2 = np.linalg.norm(c2)
            turn = c3 - (np.dot(c3, c2) / n2**2) * c2 if n2 > 0 else c3
            if np.linalg.norm(turn) <= 1e-9 * max(np.linalg.norm(c3), 1e-300):
                continue  # starts straight: the curvature stays finite
            u = float(g.breakpoints[k])
            t = float(curve.time_at(np.array([u]))[0])
            v = float(law.profile(t, 1)[0, 0])
            if v <= 1e-9 * _speed_of(curve):
                continue  # the time law is at rest there too (an ease)
            raise LimitExceededError(
                f"timing along group {law.group!r} passes keyframe time {u:g} s at speed "
                f"{v:.6g}, but the group's spline is at rest there (a clamped end or a zero "
                "tangent) and turns: the path's curvature is infinite there, so no speed keeps "
                "the acceleration bounded. Ease in/out over it, use `ends: natural`, or use "
                "timing mode fastest"
            )


def _check_holds(path: Path, curves: PathCurves, table: ArcLengthTable, group: str) -> None:
    """Refuse a group standing still while another channel moves: at constant speed along the
    group that stretch takes no time, so the other channel would jump."""
    widths = np.diff(table.node_s)
    flat = widths <= 1e-12 * max(table.length, 1e-300)
    if not flat.any():
        return
    members = set(path.groups[group])
    others = [i for i, c in enumerate(path.channels) if c.name not in members]
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flat.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        u0, u1 = table.node_u[a], table.node_u[b]
        if not others:
            continue
        span = np.linspace(u0, u1, 9)
        values = curves.evaluate(span, 0)[:, others]
        moved = np.ptp(values, axis=0)
        if moved.max() > 1e-9 * (1 + np.abs(values).max()):
            ch = path.channels[others[int(np.argmax(moved))]].name
            raise InputError(
                f"group {group!r} stands still from keyframe time {u0:g} s to {u1:g} s while "
                f"channel {ch!r} moves; at constant speed along the group that stretch takes no "
                "time, so it would jump. Use timing mode `fastest` or `keyframes`, or move the "
                "group there"
            )


def describe_time(curve: TimeCurve, time_s: float) -> str:
    """'t=1.23 s (keyframe time 2.5 s, 120 mm along group position)' for messages."""
    text = f"t={time_s:.6g} s"
    if isinstance(curve, RetimedCurve):
        u = float(curve.parameter(np.array([time_s]))[0])
        text += f" (keyframe time {u:.6g} s"
        if isinstance(curve.law, ArcLengthLaw):
            s = float(curve.law.arc_length(np.array([time_s]))[0])
            path = curve.path
            unit = path.channels[path.index_of(path.groups[curve.law.group][0])].unit
            text += f", {s:.6g} {unit} along group {curve.law.group!r}".replace("  ", " ")
        text += ")"
    return text


def dense_limit_reports(path: Path, curve: TimeCurve, rate_hz: float) -> list[LimitReport]:
    """Every limit of every channel on the samples of `curve` at rate_hz (chunked, so any
    length fits in memory); same order and tolerance as `motionpath.checks.limits.check_limits`."""
    peaks = dense_peaks(curve, rate_hz, order=3)
    reports = []
    for i, ch in enumerate(path.channels):
        for kind in KINDS:
            limit = ch.limits.by_kind()[kind]
            if limit is None:
                continue
            lo, t_lo, hi, t_hi = peaks[(DERIVATIVE_ORDER[kind], i)]
            if kind == "position":
                below, above = limit[0] - lo, hi - limit[1]
                value, t = (lo, t_lo) if below > above else (hi, t_hi)
                span = limit[1] - limit[0]
                ok = limit[0] - 1e-12 * span <= value <= limit[1] + 1e-12 * span
            else:
                value, t = (lo, t_lo) if abs(lo) > abs(hi) else (hi, t_hi)
                ok = abs(value) <= limit * (1 + 1e-12)
            reports.append(LimitReport(ch.name, kind, limit, value, t, ok, ch.unit))
    return reports
