"""`motionpath check FILE`: continuity at every knot and every limit, for people or machines."""

from __future__ import annotations

import argparse
import json

from motionpath.model.limits import with_suffix
from motionpath.model.timing import LOOP_EASE
from motionpath_cli.commands._common import (
    HelpFormatter,
    add_fastest_argument,
    add_path_argument,
    add_rate_argument,
    completes,
    plural,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check",
        help="report continuity (C0/C1/C2, G1/G2) and limits",
        description="For every interior knot and channel: the continuity class reached and the "
        "jumps in position, velocity and acceleration; for channel groups also the "
        "geometric class. For every limit in the file: the worst value and when. "
        "Peaks are exact on the curve, not only at samples; a step (a velocity jump where an "
        "acceleration limit is set, an acceleration jump where a jerk limit is, or a step "
        "from rest at an end) is refused whatever the rate. Exit 0 within limits, 1 when a "
        "limit is exceeded, 2 on invalid input. A device file (one with `driver:`) is validated "
        "as `stream` would, its settings and axis map by the driver, without opening it.",
        formatter_class=HelpFormatter,
        epilog="examples:\n  motionpath check configs/robot-joints.yaml\n"
        "  motionpath check configs/slider-pan-tilt.yaml --json | jq .ok\n"
        "  motionpath check configs/devices/sim-pan-tilt.yaml",
    )
    add_path_argument(p)
    add_rate_argument(p)
    device = p.add_argument(
        "--device",
        metavar="DEVICE.yaml",
        help="check against this device's limits too, and the samples it would be sent, exactly "
        "as `stream` does before it moves (default rate: the device file's)",
    )
    completes(device)
    p.add_argument("--json", action="store_true", help="machine-readable report on stdout")
    add_fastest_argument(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from motionpath.io.yaml_source import read_yaml_file
    from motionpath_cli.commands._common import load_preflight
    from motionpath_cli.commands.check_device import check_device_file, is_device_file
    from motionpath_cli.progress import Busy

    with Busy(f"reading {args.file}") as busy:  # a 10,000-key path takes seconds
        root = read_yaml_file(args.file)
        device_file = is_device_file(root)
        if not device_file:
            busy.stage(f"checking {args.file}")
            report = load_preflight(args, root=root)
    if device_file:
        return check_device_file(args.file, root, args.json)
    path, rate, limits, ok = report.path, report.rate_hz, list(report.limits), report.ok
    knots, groups, oriented = report.knots, report.groups, report.oriented
    rot_knots, jumps, timed = report.rotation_knots, report.stream_jumps, report.timed
    rebuilt = oriented.reconstruction(rate)  # a `space: world` path: FK(IK(pose)) on the samples
    ok = ok and (rebuilt is None or rebuilt.ok)
    if args.json:
        doc = {
            "ok": ok,
            "file": args.file,
            "rate_hz": rate,
            "interval_s": list(path.interval),
            "channels": list(path.channel_names),
            "knots": [k.as_dict() for k in knots],
            "groups": [g.as_dict() for g in groups],
            "produced": list(oriented.produced_names),
            "rotations": [k.as_dict() for k in rot_knots],
            "ends": [e.as_dict() for e in report.ends],
            "limits": [r.as_dict() for r in limits],
        }
        if report.curves.fits:
            doc["bezier"] = bezier_representation(report.curves)
        if rebuilt is not None:
            doc["reconstruction"] = rebuilt.as_dict()
        if jumps is not None:
            doc["timing"] = {"mode": timed.mode, "interval_s": list(timed.interval)}
            if timed.mode == "fastest":
                doc["timing"]["ends"] = list(report.law.ends)
            doc["stream_jumps"] = [j.as_dict() for j in jumps]
        if report.device is not None:
            doc["device"] = {"file": args.device, "name": report.device.name,
                             "link": _link_note(report)}  # fmt: skip
        print(json.dumps(doc, indent=2))
    else:
        text = render_text(args.file, path, rate, knots, groups, limits, ok, oriented, rot_knots)
        if jumps is None:
            text = _with_ends(text, report.ends, path)
        if jumps is not None:
            text = _with_timing(text, timed, jumps, path, report.law)
        if report.curves.fits:
            text = _with_bezier(text, report.curves)
        if rebuilt is not None:
            text = _with_reconstruction(text, rebuilt)
        if report.device is not None:
            text = text.replace(
                f"checked at {rate:g} Hz",
                f"checked at {rate:g} Hz with device {args.device} ({report.device.name})",
                1,
            )
        for r in report.failures:
            text += f"\n  {r.describe()}"
        note = _link_note(report) if report.device is not None else None
        if note:  # a warning: the samples keep the limits, the link cannot keep the rate
            text += f"\n\nlink (the device's own, before anything moves)\n  {note}"
        print(text)
    return 0 if ok else 1


def _link_note(report) -> str | None:
    """What the device's link says of streaming at the checked rate (`Device.cycle_note`: a
    Dynamixel bus's wire time per cycle), the same note `stream` gives before it opens."""
    from motionpath.devices.registry import create_device
    from motionpath.errors import MotionPathError

    try:
        driver = create_device(report.device)
    except (MotionPathError, ImportError):  # a driver that cannot be built here (its SDK
        return None  # missing, a setting only `stream` resolves) has no note to give
    return driver.cycle_note(report.rate_hz, report.device.feedback_every)


def _with_ends(text: str, ends, path) -> str:
    """Insert the steps from rest at the path's ends before the limits section."""
    units = {c.name: c.unit for c in path.channels}
    head = ["ends (the machine is at rest before the start and after the end)"]
    if not ends:
        head.append("  every channel starts and stops with zero velocity and acceleration")
    width = max(len(n) for n in units)
    for e in ends:
        if path.closed:
            remedy = f"a loop is streamed once, from rest: {LOOP_EASE}"
        elif e.kind == "velocity":
            remedy = "`ends: clamped` or `ends: rest` starts and stops at rest"
        else:
            remedy = "`ends: rest` starts and stops without one"
        head.append(
            f"  t={e.time_s:9.4f} s  {e.end:<5}  {e.channel:<{width}}  {e.kind} step "
            f"{e.size:+.6g} {with_suffix(units[e.channel], e.kind)} from rest; {remedy}"
        )
    marker = "limits (worst case of each)"
    i = text.index(marker)
    return text[:i] + "\n".join(head) + "\n\n" + text[i:]


def _with_reconstruction(text: str, r) -> str:
    """Insert the rig's round trip (FK of the produced joints vs the requested camera pose)
    before the limits section, and its verdict after the limits' when it fails."""
    head = [
        f"rig reconstruction (FK of the joints against the requested camera pose, on the "
        f"{plural(r.samples, 'sample')})",
        f"  {r.rig}: position error {r.position_error:.3g} {r.unit} at t={r.position_time_s:.4f}"
        f" s, angle error {r.angle_error_deg:.3g} deg at t={r.angle_time_s:.4f} s  "
        f"{'ok' if r.ok else 'EXCEEDED'} (tolerance {r.tolerance:g} {r.unit}, "
        f"{r.angle_tolerance_deg:g} deg)",
    ]
    marker = "limits (worst case of each)"
    i = text.index(marker)
    text = text[:i] + "\n".join(head) + "\n\n" + text[i:]
    if not r.ok:
        text = text.replace("result: within limits", "result: RIG MISSES THE CAMERA POSE")
    return text


def bezier_representation(curves) -> list[dict]:
    """Per bezier channel: the bound on |piecewise cubics - Bezier curve| (motionpath.splines.
    bezier_fit), absolute and relative to the channel's range, and the pieces used."""
    out = []
    for ch, fit in zip(curves.path.channels, curves.fits, strict=True):
        if fit is not None:
            out.append(
                {
                    "channel": ch.name,
                    "error_bound": fit.bound,
                    "relative_to_range": fit.relative,
                    "pieces": fit.pieces,
                    "exact_segments": fit.exact_segments,
                    "segments": int(fit.bezier.control.shape[0]),
                    "ok": fit.ok,
                }
            )
    return out


def _with_bezier(text: str, curves) -> str:
    """Insert the Bezier representation bounds before the limits section."""
    units = {c.name: c.unit for c in curves.path.channels}
    head = ["bezier channels (cubic pieces in time; bound on the error vs the Bezier curve)"]
    for r in bezier_representation(curves):
        head.append(
            f"  {r['channel']}  error <= {r['error_bound']:.3g} {units[r['channel']]} "
            f"({r['relative_to_range']:.2g} of its range; "
            f"{'within' if r['ok'] else 'ABOVE'} 1e-9), {r['segments']} segments as "
            f"{r['pieces']} pieces, {r['exact_segments']} exact"
        )
    marker = "limits (worst case of each)"
    i = text.index(marker)
    return text[:i] + "\n".join(head) + "\n\n" + text[i:]


#: Stream jumps listed in the text report (the JSON report has all of them).
MAX_LISTED_JUMPS = 20


def _rest_lines(timed, path) -> list[str]:
    """Where a fastest law with jerk limits comes to rest at a C1 key (its acceleration would
    step there moving), and why."""
    if timed.mode != "fastest":
        return []
    from motionpath.timing.fastest import jerk_rest_knots

    knots = jerk_rest_knots(timed.curves)
    if knots.size == 0:
        return []
    import numpy as np

    times = np.ravel(timed.time_at(knots))
    keys = np.asarray(path.keyframe_time_s)
    where = ", ".join(
        f"key {int(np.argmin(np.abs(keys - u)))} (t={t:.4f} s)"
        for u, t in zip(knots, times, strict=True)
    )
    return [f"  the law comes to rest at {where}: the acceleration of a jerk-limited channel "
            "(or of a look-at's pan or tilt, produced from the camera path) would step there "
            "(C1 keys); an interpolation that is C2 there (natural), or arc-length timing where "
            "the path is G2, passes them moving"]  # fmt: skip


def _with_timing(text: str, timed, jumps, path, law) -> str:
    """Insert the time law and the C2 inspection of the stream before the limits section."""
    lo, hi = timed.interval
    width = max(len(n) for n in path.channel_names)
    mode = timed.mode
    if mode == "fastest" and any(law.keyed_ends):
        keyed = [e for e, k in zip(("start", "end"), law.keyed_ends, strict=True) if k]
        mode += f" (its {' and '.join(keyed)} at the keyed velocity)"
    head = [
        f"time law: {mode}, {lo:g} to {hi:g} s ({hi - lo:.6g} s); limits below are "
        "physical values under it, on its samples",
        "",
        "C2 on the stream (steps of velocity or acceleration in time under the time law)",
    ]
    if not jumps:
        head.append("  none: velocity and acceleration are continuous in time")
    head += _jump_lines(jumps, path, width)
    head += _rest_lines(timed, path)
    head.append("")
    marker = "limits (worst case of each)"
    i = text.index(marker)
    return text[:i] + "\n".join(head) + "\n" + text[i:]


#: What switches where a jump is not at a knot of the path, by `StreamJump.cause`.
SWITCHES = {
    "law": "the fastest law's acceleration changes (piecewise constant without jerk limits)",
    "ease": "an ease's acceleration starts or stops",
}


def _jump_lines(jumps, path, width: int) -> list[str]:
    """The stream's steps in words: those at knots of the path one by one (the largest
    MAX_LISTED_JUMPS), those of the time law counted per channel with the largest and how it
    compares with the limit."""
    out = []
    at_knots = [j for j in jumps if j.cause == "knot"]
    shown = sorted(at_knots, key=lambda j: -abs(j.size))[:MAX_LISTED_JUMPS]
    for j in sorted(shown, key=lambda j: j.time_s):
        out.append(
            f"  t={j.time_s:9.4f} s (key time {j.keyframe_time_s:.4g} s)  {j.channel:<{width}}  "
            f"{j.kind} step {j.size:+.6g} {with_suffix(j.unit, j.kind)} at a knot; {j.remedy}"
        )
    if len(at_knots) > len(shown):
        out.append(
            f"  ... {plural(len(at_knots) - len(shown), 'smaller step')} at knots (see --json)"
        )
    groups: dict[tuple[str, str, str], list] = {}
    for j in jumps:
        if j.cause != "knot":
            groups.setdefault((j.cause, j.channel, j.kind), []).append(j)
    for (cause, channel, kind), found in sorted(
        groups.items(), key=lambda kv: (kv[0][0], path.index_of(kv[0][1]), kv[0][2])
    ):
        worst = max(found, key=lambda j: abs(j.size))
        limit = getattr(path.channels[path.index_of(channel)].limits, kind)
        share = f", {100 * abs(worst.size) / limit:.0f}% of its limit" if limit else ""
        out.append(
            f"  {channel:<{width}}  {kind} steps {len(found)} times where "
            f"{SWITCHES.get(cause, cause)}: the largest {worst.size:+.6g} "
            f"{with_suffix(worst.unit, kind)} at t={worst.time_s:.4f} s{share}; {worst.remedy}"
        )
    return out


def render_text(file, path, rate, knots, groups, limits, ok, oriented=None, rot_knots=()) -> str:
    lo, hi = path.interval
    units = {c.name: c.unit for c in path.channels}
    units.update(oriented.units() if oriented is not None else {})
    units.update({r.channel: r.unit for r in limits if r.channel not in units})
    width = max(len(n) for n in units)
    out = [
        f"{file}: {path.name}: {plural(len(path.channels), 'channel')}, "
        f"{plural(path.keyframe_time_s.size, 'keyframe')}, {lo:g} to {hi:g} s, "
        f"checked at {rate:g} Hz"
    ]
    out.append("")
    out.append("continuity (class at each interior knot; jumps are right minus left)")
    if not knots:
        out.append("  no interior knots")
    counts: dict[str, int] = {}
    for k in knots:
        counts[k.cls] = counts.get(k.cls, 0) + 1
        u = units[k.channel]
        jumps = ""
        if k.cls != "C2":
            kind = {"none": "position", "C0": "velocity", "C1": "acceleration"}[k.cls]
            jumps = f"  {kind} jump {k.jumps[kind]:+.6g} {with_suffix(u, kind)}"
        key = f" key {k.keyframe}" if k.keyframe is not None else ""
        out.append(f"  t={k.time_s:9.4f} s{key:>7}  {k.channel:<{width}}  {k.cls:<4}{jumps}")
    if knots:
        out.append("  summary: " + ", ".join(f"{n} {c}" for c, n in sorted(counts.items())))
    for g in groups:
        out.append(f"  group {g.group} at t={g.time_s:.4f} s: {g.parametric}, {g.geometric}")
    for k in rot_knots:  # rotations: C0 = angular velocity jumps, C1 = only acceleration does
        kind = {"C0": "angular_velocity", "C1": "angular_acceleration"}.get(k.cls)
        u = units[k.rotation]
        jump = f"  |{kind.replace('_', ' ')} jump| {k.jumps[kind]:.6g} {u}/s" if kind else ""
        jump += "^2" if kind == "angular_acceleration" else ""
        out.append(f"  rotation {k.rotation} at t={k.time_s:.4f} s key {k.keyframe}: {k.cls}{jump}")
    out.append("")
    out.append("limits (worst case of each)")
    if not limits:
        out.append("  no limits set in the file")
    for r in limits:
        lim = r.limit_text()
        verdict = "ok" if r.ok else "EXCEEDED"
        pct = "" if r.kind == "position" else f" ({100 * abs(r.value) / r.limit:.0f}%)"
        whose = f" ({r.source})" if r.source else ""
        note = f"  [{r.note}]" if r.note else ""
        if r.step:
            out.append(
                f"  {r.channel:<{width}}  {r.kind:<12} limit {lim:<22} "
                f"{r.step_text()}: unbounded  REFUSED{whose}{note}"
            )
            continue
        out.append(
            f"  {r.channel:<{width}}  {r.kind:<12} limit {lim:<22} worst {r.value:+.6g} "
            f"at t={r.time_s:.4f} s  {verdict}{pct}{whose}{note}"
        )
    if oriented is not None and not oriented.empty:
        out.append(
            "  (look-at channels and rotations: worst case on the samples at the check rate, "
            "look-at channels also by the samples' differences from rest, as a stream sends "
            "them; a step of angular velocity, at a key or from rest at an end, is refused "
            "where an angular acceleration limit is set)"
        )
    out.append("")
    out.append("result: within limits" if ok else "result: LIMITS EXCEEDED")
    return "\n".join(out)
