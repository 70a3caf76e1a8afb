"""`motionpath stream PATH --rig RIG.yaml`: several devices playing one move in lockstep."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from motionpath_cli.commands._common import plural


def parse_rig_faults(items: list[str] | None) -> dict[str, str]:
    """--faults DEVICE:SPEC (repeatable) -> {device: spec}."""
    from motionpath.errors import InputError

    out: dict[str, str] = {}
    for item in items or ():
        name, sep, spec = item.partition(":")
        if not sep or not name.strip():
            raise InputError(f"--faults {item!r}: with --rig give DEVICE:SPEC (e.g. head:drop=0.1)")
        name = name.strip()
        out[name] = f"{out[name]},{spec}" if name in out else spec
    return out


def run_rig(args: argparse.Namespace, path, status) -> int:
    from motionpath.devices.rig import stream_rig
    from motionpath.errors import InputError
    from motionpath.io.rigfile import load_rig_file
    from motionpath_cli.commands._common import law_of
    from motionpath_cli.commands.stream import realtime_option
    from motionpath_cli.status import ExitStatus

    if args.port:
        raise InputError("--port names one device's port: with --rig set each in the rig file")
    if args.from_frame and not args.frames:
        raise InputError("--from-frame goes with --frames")
    rig = load_rig_file(args.rig)
    meta = {"path": args.file, "rig_file": args.rig}
    try:
        done = stream_rig(
            path, rig, rate_hz=args.rate, law=law_of(args, path), dry_run=args.dry_run,
            log_path=args.log, log_meta=meta, faults=parse_rig_faults(args.faults),
            on_status=status, notify=lambda text: print(text, file=sys.stderr),
            frames=args.frames, from_frame=args.from_frame, frame_hook=args.frame_hook,
            realtime=realtime_option(args),
        )  # fmt: skip
    finally:
        status.close()
    result = done.result
    log_note = f"; log: {args.log}" if args.log else ""
    if args.frames:
        dry = " (dry run: nothing moved, no frame shot)" if done.dry_run else ""
        verb = "planned" if done.dry_run else "shot"
        count = done.plan.members[0].plan.frame.size
        print(f"{result.outcome}: {plural(result.frames_shot, 'frame')} {verb} on "
              f"{plural(len(done.plan.members), 'device')}, next frame {result.next_frame} of "
              f"{count}{dry}{log_note}", file=sys.stderr)  # fmt: skip
        return ExitStatus.OK if result.outcome == "completed" else ExitStatus.LIMITS_EXCEEDED
    for part in done.plan.members:
        s = result.stats[part.name].summary()
        units = dict(zip(part.plan.channels, part.plan.units, strict=True))
        sent, total = result.path_samples_sent[part.name], part.plan.time_s.size
        print(f"  {part.name}: {sent} of {total} samples at {part.plan.rate_hz:g} Hz"
              f"{result.stats[part.name].rejoin_text(sent, total)}, "
              f"{plural(s['missed_deadlines'], 'missed deadline')}, "
              f"{s['reads']} position reads, "
              f"{result.stats[part.name].following_text(units)}, "
              f"{plural(s['comm_errors'], 'comm error')}",
              file=sys.stderr)  # fmt: skip
    spread = np.array(result.send_spread_s)
    spread_text = (
        f"; sends of one deadline spread p99 {1e3 * np.percentile(spread, 99):.3f} ms"
        if spread.size
        else ""
    )
    late = np.array(result.lateness_s)
    print(
        f"{result.outcome}" + (f" ({result.reason})" if result.reason else "")
        + f": rig {done.plan.rig.name}, {plural(len(done.plan.members), 'device')} on one clock"
        + (f", lateness p99 {1e3 * np.percentile(late, 99):.3f} ms" if late.size else "")
        + spread_text + log_note,
        file=sys.stderr,
    )  # fmt: skip
    return ExitStatus.OK if result.outcome == "completed" else ExitStatus.LIMITS_EXCEEDED
