"""`motionpath stream FILE --device DEVICE.yaml`: check, approach, stream, log, stop safely."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from motionpath_cli.commands._common import (
    HelpFormatter,
    add_fastest_argument,
    add_path_argument,
    completes,
    plural,
    positive_float,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "stream",
        help="stream a path to a device (checked first; Ctrl-C decelerates to rest)",
        description="Sample the path at the device rate and check every sample against the "
        "path's and the device's limits; then move from where the machine is to the first "
        "sample (approach), stream one sample per deadline with feedback and following-error "
        "checks, and come to rest. Ctrl-C or SIGTERM decelerates to rest within the "
        "acceleration limits; a device fault stops at once as the device file says (on_fault). "
        "Exit 0 when the whole path was streamed, 1 on a limit, a fault or an early stop, "
        "2 on invalid input. The device-file format and the log format are in docs/devices.md.",
        formatter_class=HelpFormatter,
        epilog="examples:\n"
        "  motionpath stream configs/pan-tilt-head.yaml --device configs/devices/sim-pan-tilt.yaml"
        " --log run.csv\n"
        "  motionpath stream configs/pan-tilt-head.yaml --device configs/devices/sim-pan-tilt.yaml"
        " --dry-run\n"
        "  motionpath stream configs/slider-head-focus.yaml"
        " --rig configs/rigs/slider-head-focus.yaml --dry-run\n"
        "on your own rig, a device file with its driver, and the port named there or here:\n"
        "  --port /dev/ttyUSB0, --port dynamixel:///dev/ttyUSB0?baud=1000000 (docs/devices.md)",
    )
    add_path_argument(p)
    completes(p.add_argument("--device", metavar="DEVICE.yaml", help="device file"))
    completes(
        p.add_argument(
            "--rig",
            metavar="RIG.yaml",
            help="instead of --device: a rig file, several devices playing the move in lockstep "
            "(one clock, one pre-flight, one stop; docs/devices.md)",
        )
    )
    p.add_argument(
        "--rate",
        type=positive_float,
        metavar="HZ",
        help="stream rate (default: the device file's `rate:`, else the path's, else 100)",
    )
    completes(
        p.add_argument("--log", metavar="OUT.csv", help="write every command and measurement here")
    )
    p.add_argument("--port", help="override the device file's port (e.g. a pty from `sim`)")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="do everything but move: check, plan the approach, pace (without waiting) and log, "
        "against an in-memory loopback device",
    )
    p.add_argument("--faults", action="append",
                   help="with port sim:NAME: the simulator's fault spec; with --rig: "
                   "DEVICE:SPEC, once per device")  # fmt: skip
    p.add_argument(
        "--realtime",
        action="store_true",
        help="run the pacing loop under SCHED_FIFO, with memory locked, pinned to a CPU away "
        "from the simulator, where the OS allows each (as `realtime: true` in the device file)",
    )
    add_fastest_argument(p)
    p.add_argument("-q", "--quiet", action="store_true", help="no status line")
    p.add_argument(
        "--frames",
        action="store_true",
        help="stop motion: move to each frame (the path's fps), wait until still, then run "
        "--frame-hook or wait for Enter (e.g. a DFMoco head)",
    )
    p.add_argument("--from-frame", type=int, default=0, metavar="N",
                   help="with --frames: resume at frame N (the log names it)")  # fmt: skip
    p.add_argument("--frame-hook", metavar="CMD",
                   help="with --frames: shell command run at each frame ({frame}, {time} "
                   "replaced); non-zero exit stops")  # fmt: skip
    p.set_defaults(run=run)


class StatusLine:
    """One self-overwriting line on a terminal; nothing when the stream is not a tty."""

    def __init__(self, stream=None, enabled: bool | None = None) -> None:
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.width = 0

    def __call__(self, status) -> None:
        if not self.enabled:
            return
        pct = 100.0 * status.done / max(status.total, 1)
        text = (
            f"{status.phase:<8} {pct:5.1f}%  {status.rate_hz:7.1f} Hz  jitter "
            f"{status.jitter_ms:6.3f} ms  following {status.following_error:7.3f} "
            f"{status.following_unit:<4} "
            f"missed {status.missed}"
        )
        self.width = max(self.width, len(text))
        self.stream.write("\r" + text.ljust(self.width))
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.width:
            self.stream.write("\n")
            self.stream.flush()


def run(args: argparse.Namespace) -> int:
    from motionpath.devices.session import stream_path
    from motionpath.errors import InputError
    from motionpath.io.devicefile import load_device_file
    from motionpath_cli.commands._common import law_of, load_path_file
    from motionpath_cli.status import ExitStatus

    path = load_path_file(args)
    if (args.device is None) == (args.rig is None):
        raise InputError("give --device DEVICE.yaml or --rig RIG.yaml (one of them)")
    if args.rig:
        from motionpath_cli.commands.stream_rig import run_rig

        return run_rig(args, path, StatusLine(enabled=False if args.quiet or args.frames else None))
    config = load_device_file(args.device)
    if args.port:
        config = dataclasses.replace(config, port=args.port)
    if args.from_frame and not args.frames:
        raise InputError("--from-frame goes with --frames")
    status = StatusLine(enabled=False if args.quiet or args.frames else None)
    meta = {"path": args.file, "device_file": args.device}
    try:
        done = stream_path(
            path, config, rate_hz=args.rate, law=law_of(args, path), dry_run=args.dry_run,
            log_path=args.log, log_meta=meta, faults=",".join(args.faults or ()) or None,
            on_status=status,
            notify=lambda text: print(text, file=sys.stderr), frames=args.frames,
            from_frame=args.from_frame, frame_hook=args.frame_hook,
            realtime=realtime_option(args),
        )  # fmt: skip
    finally:
        status.close()
    plan, result = done.plan, done.result
    log_note = f"; log: {args.log}" if args.log else ""
    if args.frames:
        dry = " (dry run: nothing moved, no frame shot)" if done.dry_run else ""
        verb = "planned" if done.dry_run else "shot"
        print(f"{result.outcome}: {plural(result.frames_shot, 'frame')} {verb}, next frame "
              f"{result.next_frame} of {plan.frame.size}{dry}{log_note}",
              file=sys.stderr)  # fmt: skip
        return ExitStatus.OK if result.outcome == "completed" else ExitStatus.LIMITS_EXCEEDED
    s = result.stats.summary()
    print(
        f"{result.outcome}"
        + (f" ({result.reason})" if result.reason else "")
        + f": {result.path_samples_sent} of {plan.time_s.size} path samples sent"
        + result.stats.rejoin_text(result.path_samples_sent, plan.time_s.size)
        + "; "
        f"{plural(s['missed_deadlines'], 'missed deadline')} ({s['skipped']} skipped"
        + (
            f"; {s['missed_in_stalls']} while the process was stalled by the OS or host, "
            f"up to {s['stall_max_ms']:.1f} ms"
            if s["missed_in_stalls"]
            else ""
        )
        + (
            f"; {s['missed_after_work']} after a slow cycle ({s['missed_after_own_work']} of "
            "them by our own work), see the log"
            if s["missed_after_work"]
            else ""
        )
        + "), period error p99 "
        f"{s['period_error_p99_ms']:.3f} ms, send latency p99 {s['latency_p99_ms']:.3f} ms, "
        f"{s['reads']} position reads"
        + (f" ({s['reads_left_out']} left out: a reply was due)" if s["reads_left_out"] else "")
        + ", "
        + result.stats.following_text(dict(zip(plan.channels, plan.units, strict=True)))
        + ", "
        + plural(s["comm_errors"], "comm error")
        + log_note,
        file=sys.stderr,
    )
    return ExitStatus.OK if result.outcome == "completed" else ExitStatus.LIMITS_EXCEEDED


def realtime_option(args: argparse.Namespace):
    if not args.realtime:
        return None
    from motionpath.model.device import Realtime

    return Realtime()
