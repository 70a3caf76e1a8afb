"""Streaming a path to a device from start to finish: what `motionpath stream` does, as a library.

    from motionpath.io.devicefile import load_device_file
    from motionpath.io.pathfile import load_path
    from motionpath.devices.session import stream_path

    result = stream_path(load_path("move.yaml"), load_device_file("rig.yaml"), log_path="run.csv")

One function, every mode: time streams and frame by frame (`frames=True`), real ports, `sim:NAME`
ports (the simulator is started for the run and stopped after it) and dry runs. The order is
always the same, and nothing moves before its end:

1. the device file is checked by its own driver (`check_device`: settings, axis map, rate);
2. the pre-flight (`motionpath.checks.preflight`) refuses a path that exceeds any limit of path
   or device, in the words `motionpath check` uses;
3. the device is connected (`connect`): a dry run substitutes an in-memory loopback device at
   this one place, so no mode can reach the real one, and never starts a simulator;
4. the streamer (or the frame runner) approaches, streams and stops, logging everything.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from motionpath.checks.preflight import Preflight, preflight
from motionpath.devices.base import Device
from motionpath.devices.frames import (
    FrameHook,
    FramePlan,
    FrameResult,
    FrameRunner,
    check_settle_speeds,
    operator_hook,
    plan_frames,
    shell_hook,
)
from motionpath.devices.lifecycle import stop_on_signals
from motionpath.devices.log import StreamLog, following_limit_text
from motionpath.devices.pacing import Clock, ManualClock
from motionpath.devices.realtime import after_open as realtime_after_open
from motionpath.devices.registry import create_device, resolve_port
from motionpath.devices.streamer import Streamer, StreamPlan, StreamResult, StreamStatus
from motionpath.errors import InputError, LimitExceededError
from motionpath.model.device import DeviceConfig, Realtime
from motionpath.model.path import Path
from motionpath.model.timing import TimeLaw


@dataclass
class SessionResult:
    """How a stream ended: `result` (a StreamResult, or a FrameResult with `frames`), the plan
    that was run, and the device as the log names it."""

    plan: StreamPlan | FramePlan
    result: StreamResult | FrameResult
    label: str
    dry_run: bool

    @property
    def outcome(self) -> str:
        return self.result.outcome


def check_device(config: DeviceConfig) -> Device:
    """The driver for `config`, constructed (not opened): it refuses settings and axis maps it
    cannot take; a `sim:` port must name a simulator. Raises InputError naming the file."""
    from motionpath.errors import DeviceError

    if (config.port or "").startswith("sim:"):
        from motionpath.devices.simulators import check_simulator

        try:
            check_simulator(sim_name(config))
        except InputError as exc:
            raise config.error("port", f"port {config.port}: {exc}") from None
    try:
        device = create_device(config)
    except DeviceError as exc:  # a driver refusing its configuration: the file is wrong
        raise config.error("driver", str(exc)) from None
    if config.rate_hz is not None and config.rate_hz > device.capabilities.max_rate_hz:
        raise config.error(
            "rate",
            f"rate {config.rate_hz:g} Hz is above what the {config.driver} driver takes "
            f"({device.capabilities.max_rate_hz:g} Hz)",
        )
    return device


def prepare_device(config: DeviceConfig) -> tuple[Device, DeviceConfig]:
    """`check_device`, then the config with what the driver knows of its own axes before it is
    opened made device limits: each axis's reachable range (e.g. a servo's ticks, a pulse
    range) tightens its position limit, so the pre-flight keeps every sample inside it."""
    driver = check_device(config)
    axes = []
    for axis, reach in zip(config.axes, driver.position_ranges(), strict=True):
        own = axis.limits.position
        if reach is not None:
            lo, hi = reach if own is None else (max(own[0], reach[0]), min(own[1], reach[1]))
            if not lo < hi:
                where = f"{config.source}: " if config.source else ""
                raise InputError(
                    f"{where}axis {axis.channel!r}: its position limits {list(own)} are outside "
                    f"what the {config.driver} device can reach {list(reach)}"
                )
            axis = dataclasses.replace(
                axis, limits=dataclasses.replace(axis.limits, position=(lo, hi))
            )
        axes.append(axis)
    return driver, dataclasses.replace(config, axes=tuple(axes))


def check_opening(driver: Device, plan: StreamPlan | FramePlan) -> None:
    """Refuse a device whose opening would drive an axis outside its limits."""
    at = driver.opening_positions()
    if at is None:
        return
    for c, lim in enumerate(plan.limits):
        if lim.position is not None and not lim.position[0] <= at[c] <= lim.position[1]:
            raise LimitExceededError(
                f"{lim.channel}: opening the device drives it to {at[c]:g} {lim.unit} "
                f"(settings.start), outside its {lim.position_source} limits "
                f"[{lim.position[0]:g}, {lim.position[1]:g}] {lim.unit}; nothing was moved"
            )


def sim_name(config: DeviceConfig) -> str:
    """The simulator a `sim:NAME` port names (`sim:` alone: the driver's own)."""
    return (config.port or "").split(":", 1)[1] or config.driver


def dry_run_start(plan: StreamPlan | FramePlan, config: DeviceConfig) -> dict[str, float]:
    """Where the loopback "machine" of a dry run is: 0, or the nearest position inside the
    limits; at the first sample for an axis without velocity and acceleration limits (its
    approach could not be planned; such a device, e.g. UR quaternions, makes its own move), and
    for every axis when the device file turns the approach off (the real machine must then be
    there, which only a real run can see)."""
    start = {}
    for c, lim in enumerate(plan.limits):
        if lim.velocity is None or lim.acceleration is None or not config.approach.enabled:
            start[lim.channel] = float(plan.positions[0, c])
        elif lim.position is not None:
            start[lim.channel] = min(max(0.0, lim.position[0]), lim.position[1])
    return start


def connect(
    config: DeviceConfig,
    plan: StreamPlan | FramePlan,
    stack: contextlib.ExitStack,
    *,
    dry_run: bool = False,
    faults: str | None = None,
    notify: Callable[[str], None] | None = None,
) -> tuple[Device, DeviceConfig, str]:
    """(device to run, its config, its label for the log). The one place a dry run is made:
    the device is then an in-memory loopback at `dry_run_start`, no port is opened and no
    simulator started. Otherwise a `sim:` port starts its simulator (with `faults`) on `stack`."""
    if faults and (dry_run or not (config.port or "").startswith("sim:")):
        why = "a dry run starts no simulator" if dry_run else f"port {config.port} is no sim: port"
        raise InputError(f"faults {faults!r} are for a simulator, but {why}")
    if dry_run:
        loop = dataclasses.replace(
            config, driver="loopback", settings={"start": dry_run_start(plan, config)}, port=None
        )
        return create_device(loop), loop, f"{config.name} (dry run: loopback)"
    config = resolve_port(config, stack, faults, notify)
    return create_device(config), config, f"{config.name} ({config.driver} on {config.port})"


def stream_path(
    path: Path,
    config: DeviceConfig,
    *,
    rate_hz: float | None = None,
    law: TimeLaw | None = None,
    dry_run: bool = False,
    log_path: str | None = None,
    log_meta: dict[str, str] | None = None,
    faults: str | None = None,
    clock: Clock | None = None,
    on_status: Callable[[StreamStatus], None] | None = None,
    notify: Callable[[str], None] | None = None,
    frames: bool = False,
    from_frame: int = 0,
    frame_hook: FrameHook | str | None = None,
    report: Preflight | None = None,
    realtime: Realtime | None = None,
) -> SessionResult:
    """Check, connect, stream (or shoot frame by frame) and stop; see the module docstring.

    Raises InputError (bad files), LimitExceededError (nothing moved) or DeviceError (a fault:
    the device was stopped as `on_fault` says and the log keeps everything up to it). `notify`
    gets one-line messages for a person (the simulator started, the plan); a dry run runs on a
    manual clock (no waiting) unless `clock` is given. `frame_hook`: a shell command or a
    callable per frame; None asks the operator (a dry run shoots nothing and asks nobody).
    `realtime`: the pacing loop's real-time options (default: the device file's `realtime:`;
    `motionpath.devices.realtime`), not for a dry run or frame mode."""
    driver, config = prepare_device(config)
    _refuse_overwriting_inputs(log_path, path.source, config.source)
    if frames:
        plan: StreamPlan | FramePlan = plan_frames(path, config, law=law)
        fitted = plan.device
    else:
        report = report or preflight(path, config, rate_hz=rate_hz, law=law)
        plan = StreamPlan.from_preflight(report)
        fitted = report.device
    if fitted is not None and fitted is not config:  # axes converted to the path's units
        driver, config = prepare_device(fitted)
    if frames:
        check_settle_speeds(driver, plan.limits)  # a dry run checks it too
    check_opening(driver, plan)
    say = notify or (lambda _text: None)
    link = None if frames else driver.cycle_note(plan.rate_hz, config.feedback_every)
    if link:
        say(f"{config.name or 'device'}: {link}")
    if not frames:
        duration = plan.time_s[-1] - plan.time_s[0]
        say(f"{path.source or path.name}: {plan.time_s.size} samples of "
            f"{', '.join(plan.channels)} at {plan.rate_hz:g} Hz ({duration:.3f} s): within the "
            "path's and the device's limits")  # fmt: skip
    with contextlib.ExitStack() as stack:
        device, used, label = connect(
            config, plan, stack, dry_run=dry_run, faults=faults, notify=say
        )
        if dry_run and clock is None:
            clock = ManualClock()
        rate = plan.fps if frames else plan.rate_hz
        meta = dict(log_meta or {})
        meta["following_limit"] = following_limit_text(used.following_thresholds())
        if link:
            meta["link"] = link
        if frames:
            meta.update(mode="frames", fps=f"{rate:g}", from_frame=str(from_frame))
        log = (
            StreamLog(log_path, plan.channels, plan.units, rate, device=label, meta=meta)
            if log_path
            else None
        )
        if frames:
            runner = FrameRunner(device, used, plan, log=log, from_frame=from_frame, clock=clock)
            runner.hook = _frame_hook(frame_hook, runner, dry_run)
        else:
            runner = Streamer(device, used, plan, clock=clock, log=log, on_status=on_status)
        options = None if frames or dry_run else (realtime or used.realtime)
        with stop_on_signals(runner), contextlib.ExitStack() as rt:
            if options is not None:
                runner.after_open = realtime_after_open(options, say, rt)
            result = runner.run()
    return SessionResult(plan, result, label, dry_run)


def refuse_overwriting_inputs(log_path: str | None, *inputs: str | None) -> None:
    """Refuse a log path that is one of the stream's input files (a rig's too)."""
    _refuse_overwriting_inputs(log_path, *inputs)


def _refuse_overwriting_inputs(log_path: str | None, *inputs: str | None) -> None:
    import os

    if not log_path or not os.path.exists(log_path):
        return
    for name in inputs:
        if name and os.path.exists(name) and os.path.samefile(log_path, name):
            raise InputError(
                f"the log {log_path} is an input of this stream: refusing to write over it"
            )


def _frame_hook(hook: FrameHook | str | None, runner: FrameRunner, dry_run: bool):
    if dry_run:
        return None  # a dry run fires no camera and asks nobody
    if isinstance(hook, str):
        return shell_hook(hook)
    if hook is None:
        return operator_hook(lambda: runner.stop_requested)
    return hook
