"""`motionpath record --device DEV.yaml -o take.csv`: a move taught by hand, recorded."""

from __future__ import annotations

import argparse
import sys

from motionpath_cli.commands._common import HelpFormatter, completes, plural, positive_float

#: Simulators that take `--hand SPEC` (a scripted hand moving the machine while it is taught).
HAND_SIMULATORS = ("dynamixel", "ur")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "record",
        help="record a move taught by hand (servos limp, arm in teach mode) as a take",
        description="Open the device, make it safe to move by hand where it can be "
        "(Dynamixel: torque off; UR: teach mode), and record its measured positions at "
        "--rate: on a terminal from Enter to Enter (or Ctrl-C), else at once; --duration "
        "stops it after that long. At the end the machine holds where the hand left it "
        "(Dynamixel: goal := present position, then torque on; UR: teach mode off), then as "
        "its file's on_end says. Devices that cannot be moved by hand and measured (no "
        "feedback, or positions that are only their own commands: FreeD, Maestro, GRBL, "
        "DFMoco) are refused, exit 2. The take is a CSV of t,<channel>[unit],... for "
        "`motionpath fit` (docs/fitting.md). A `sim:` port's simulator is moved by a "
        "scripted hand (--hand), so it can be tried without hardware.",
        formatter_class=HelpFormatter,
        epilog="examples:\n"
        "  motionpath record --device configs/devices/sim-pan-tilt.yaml -o take.csv "
        "--duration 8\n"
        "  motionpath fit take.csv -o taught.yaml --tolerance 0.5 --device "
        "configs/devices/sim-pan-tilt.yaml",
    )
    completes(p.add_argument("--device", required=True, metavar="DEVICE.yaml", help="device file"))
    completes(
        p.add_argument("-o", "--output", metavar="OUT.csv", default="-",
                       help="the take (default: stdout)")  # fmt: skip
    )
    p.add_argument("--rate", type=positive_float, metavar="HZ",
                   help="samples per second (default 100)")  # fmt: skip
    p.add_argument("--duration", type=positive_float, metavar="S",
                   help="stop after S seconds (Enter or Ctrl-C stop earlier)")  # fmt: skip
    p.add_argument("--port", help="override the device file's port")
    p.add_argument(
        "--now",
        action="store_true",
        help="start recording at once, not at Enter (without a terminal it always does)",
    )
    p.add_argument(
        "--hand",
        default="on",
        metavar="SPEC",
        help="with a sim: port, the simulated hand: on (default), off, or e.g. "
        '"noise=0.6,glitch=0.5,seed=1" (docs/fitting.md)',
    )
    p.add_argument("--faults", help="with port sim:NAME: the simulator's fault spec")
    p.add_argument("-q", "--quiet", action="store_true", help="no status line")
    p.set_defaults(run=run)


class RecordLine:
    """The operator's self-overwriting status line (stderr, a terminal only)."""

    def __init__(self, units: tuple[str, ...], channels: tuple[str, ...], enabled: bool) -> None:
        self.units, self.channels = units, channels
        self.enabled = enabled
        self.width = 0

    def __call__(self, status) -> None:
        if not self.enabled:
            return
        where = "  ".join(
            f"{c} {v:+9.3f}{' ' + u if u else ''}"
            for c, v, u in zip(self.channels, status.position, self.units, strict=True)
        )
        text = (
            f"{status.phase:<9} {status.elapsed_s:7.2f} s  {status.samples:6d} samples  {where}"
            f"  missed {status.missed + status.failed_reads}"
        )
        self.width = max(self.width, len(text))
        sys.stderr.write("\r" + text.ljust(self.width))
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.width:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self.width = 0


def _line_entered() -> bool:
    """Whether a line (Enter) is waiting on a terminal's stdin; it is read."""
    import select

    try:
        ready, _, _ = select.select([sys.stdin], [], [], 0)
    except (OSError, ValueError):
        return False
    if ready:
        sys.stdin.readline()
        return True
    return False


def run(args: argparse.Namespace) -> int:
    import dataclasses

    from motionpath.devices.record import check_teachable, record_take
    from motionpath.errors import DeviceError, InputError
    from motionpath.io.devicefile import load_device_file
    from motionpath.io.takefile import write_take
    from motionpath_cli.output import atomic_output
    from motionpath_cli.status import ExitStatus

    config = load_device_file(args.device)
    if args.port:
        config = dataclasses.replace(config, port=args.port)
    driver = check_teachable(config)  # before anything is opened: exit 2 with the reason
    port = config.port or ""
    options = None
    if port.startswith("sim:"):
        name = port.split(":", 1)[1] or config.driver
        if name in HAND_SIMULATORS:
            options = ["--hand", args.hand]
    elif args.hand != "on":
        raise InputError(f"--hand is for a sim: port; {args.device} uses {port or 'no port'}")
    interactive = sys.stdin.isatty() and not args.now
    status = RecordLine(tuple(a.unit for a in config.axes), config.channels,
                        enabled=sys.stderr.isatty() and not args.quiet)  # fmt: skip
    started = {"now": not interactive}

    def start() -> bool:
        if not started["now"] and _line_entered():
            started["now"] = True
            status.close()
            print("recording: Enter (or Ctrl-C) stops"
                  + (f", or {args.duration:g} s" if args.duration else ""),
                  file=sys.stderr, flush=True)  # fmt: skip
        return started["now"]

    def should_stop() -> bool:
        return interactive and started["now"] and _line_entered()

    def say(text: str) -> None:
        print(f"motionpath: {text}", file=sys.stderr, flush=True)

    how = driver.teach_mode
    if interactive:
        say(f"{config.name}: {how}: move it by hand; Enter starts recording, Ctrl-C quits")
    else:
        say(f"{config.name}: {how}: recording"
            + (f" for {args.duration:g} s" if args.duration else " until Ctrl-C"))  # fmt: skip
    try:
        done = record_take(config, rate_hz=args.rate, duration_s=args.duration,
                           on_status=status, start=start, should_stop=should_stop,
                           notify=say, sim_options=options, faults=args.faults)  # fmt: skip
    except DeviceError as exc:
        status.close()
        take = getattr(exc, "take", None)
        if take is not None and take.size >= 2 and args.output not in (None, "-"):
            with atomic_output(args.output, inputs=[args.device]) as out:
                write_take(out, take)
            say(f"the {plural(take.size, 'sample')} recorded before the fault are in "
                f"{args.output}")  # fmt: skip
        raise
    finally:
        status.close()
    take = done.take
    if not take.size:
        say("nothing recorded (stopped before the start)")
        return ExitStatus.LIMITS_EXCEEDED
    with atomic_output(args.output, inputs=[args.device]) as out:
        write_take(out, take)
    held = ""
    if done.held is not None:
        held = "; held at " + ", ".join(
            f"{c} {v + 0.0:.4g}{' ' + a.unit if a.unit else ''}"
            for c, v, a in zip(config.channels, done.held, config.axes, strict=True)
        )
    target = args.output if args.output not in (None, "-") else "<stdout>"
    lost = done.missed + done.failed_reads
    say(
        f"{done.outcome}: {plural(take.size, 'sample')} of {', '.join(take.channels)} over "
        f"{take.duration_s:.3f} s at {take.rate_hz:g} Hz ({plural(lost, 'dropped sample')}: "
        f"{done.missed} missed deadlines, {done.failed_reads} failed reads) to {target}{held}"
    )
    return ExitStatus.OK
