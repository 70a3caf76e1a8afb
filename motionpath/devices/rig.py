"""A rig: several devices playing one move in lockstep, on one clock, with one stop.

    rig = load_rig_file("configs/rigs/slider-head-focus.yaml")          # motionpath.io.rigfile
    result = stream_rig(load_path("move.yaml"), rig, log_path="run.csv")

What `stream_path` is for one device, `stream_rig` is for a rig file's devices together:

1. Channels: every channel of the path goes to exactly one device, or is listed under
   `leave_out:` (`check_rig_channels`, errors at the rig file's lines).
2. One pre-flight per device, against its own limits (the tighter of path and device), at its
   own rate (its file's `rate:`, else `--rate`, else the rig's `rate:`, else the path's); nothing
   moves unless every device passes. Every device samples the same timeline: the deadlines of
   the rig are the union of the devices' sample times (a 500 Hz arm and a 25 Hz slider: a
   deadline every 2 ms, the slider sending on every 20th).
3. One clock and one pacer: at each deadline every device due sends its sample, all before the
   next deadline; then the feedback reads. A device whose own clock paces it alone (the UR
   driver's `SteadyClock`) is paced by the rig's clock instead: one clock owns the deadlines;
   both are the same CLOCK_MONOTONIC and the controller takes the newest
   servoJ at its own 2 ms tick, as it does from the single-device pacer. After a stall (the
   loop held 20 ms or more) every device holds its last goal, and all ramp back onto the one
   timeline together within their limits (`rejoin.plan_rig_rejoin`), in lockstep after it.
4. Approach: the moves of all devices to the first sample are planned together: each device's
   trapezoid at its own approach.speed_fraction, then all stretched in time to the longest one
   (slower, so within every limit), so they arrive together; a device that moves to the start
   itself (UR moveJ) is started at the same time and the others are stretched to its planned
   duration; the path starts once every device has settled at its first sample.
5. Stops: Ctrl-C (`request_stop`) decelerates every device within its limits (a device that stops
   itself, e.g. UR servoStop, does so at the same time). A fault on one device stops that one at
   once (its `on_fault`) and decelerates all others to rest within their limits, then leaves them
   as their own `on_fault` says; the log says which device faulted first and what each other did.
6. One log (`StreamLog`): the rig's channels as columns; each device's commands and measurements
   are rows of its own channels (the other cells `nan`), events are prefixed with the device.

Frame mode (`frames=True`): every device moves to each frame at the same time, the rig waits
until all have settled, then fires the frame hook once.
"""

from __future__ import annotations

import contextlib
import dataclasses
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from motionpath.checks.device_limits import check_trajectory
from motionpath.checks.preflight import preflight
from motionpath.curves.build import build_curves
from motionpath.devices.base import Device, TransientDeviceError
from motionpath.devices.frames import (
    FrameHook,
    FramePlan,
    FrameRunner,
    OperatorStop,
    check_settle_speeds,
    operator_hook,
    plan_frames,
    shell_hook,
)
from motionpath.devices.lifecycle import stop_on_signals
from motionpath.devices.log import (
    StreamLog,
    following_error,
    following_fault,
    following_limit_text,
)
from motionpath.devices.pacing import Clock, ManualClock, MonotonicClock, Pacer
from motionpath.devices.realtime import FIFO_SPIN_S, under_fifo
from motionpath.devices.realtime import after_open as realtime_after_open
from motionpath.devices.rejoin import (
    RejoinError,
    Track,
    catmull_rom,
    common_period_s,
    plan_rig_rejoin,
)
from motionpath.devices.safety import check_position, plan_move, plan_stop
from motionpath.devices.session import (
    check_opening,
    connect,
    prepare_device,
    refuse_overwriting_inputs,
)
from motionpath.devices.streamer import (
    DEFAULT_SPIN_S,
    REJOIN_AFTER_S,
    StreamPlan,
    StreamStats,
    StreamStatus,
    gc_paused,
)
from motionpath.errors import DeviceError, InputError, LimitExceededError
from motionpath.model.device import DeviceConfig, Realtime, StopMode
from motionpath.model.path import Path
from motionpath.model.rig import RigConfig
from motionpath.model.text import plural
from motionpath.model.timing import DEFAULT_RATE_HZ, TimeLaw

#: deadlines of different devices closer than this are one deadline (float rounding of k / rate)
GRID_RESOLUTION_S = 1e-9


class RigFaultError(DeviceError):
    """A device of a rig faulted; `device` names it. The rig was stopped (see the log)."""

    def __init__(self, message: str, device: str) -> None:
        super().__init__(message)
        self.device = device


# ----- the plan ---------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MemberPlan:
    """One device's part of a rig plan: its file (in path units), its checked samples at its
    own rate, and the rig deadline of each of its samples (`deadline` (N_m,) into
    `RigPlan.offsets_s`)."""

    name: str
    config: DeviceConfig
    plan: StreamPlan | FramePlan
    deadline: np.ndarray
    columns: np.ndarray  # its channels' columns in the rig's channels


@dataclass(frozen=True, eq=False)
class RigPlan:
    """A checked rig move: the devices' plans and the rig's deadlines (D,) after the first."""

    rig: RigConfig
    members: tuple[MemberPlan, ...]
    offsets_s: np.ndarray
    channels: tuple[str, ...]
    units: tuple[str, ...]
    frames: bool = False

    @property
    def rate_hz(self) -> float:
        """The finest rate of the rig (its fastest device)."""
        return max(m.plan.fps if self.frames else m.plan.rate_hz for m in self.members)


def check_rig_channels(rig: RigConfig, path_channels: tuple[str, ...]) -> None:
    """Every channel of the path goes to one device or is left out; a left-out name must be a
    channel of the path. (Two devices sending one channel is refused when the file is read.)"""
    sent = set(rig.channels)
    for channel in rig.leave_out:
        if channel not in path_channels:
            raise rig.error(
                f"leave_out.{channel}",
                f"leave_out: {channel!r} is not a channel of the path (its channels: "
                f"{', '.join(path_channels)})",
            )
    missing = [c for c in path_channels if c not in sent and c not in rig.leave_out]
    if missing:
        raise rig.error(
            "devices",
            f"path {plural(len(missing), 'channel')} {', '.join(map(repr, missing))} "
            "sent to no device of the rig: map each in one device's axes, or list it under "
            "`leave_out:` to leave it out on purpose",
        )


def plan_rig(
    path: Path,
    rig: RigConfig,
    *,
    rate_hz: float | None = None,
    law: TimeLaw | None = None,
    frames: bool = False,
) -> tuple[RigPlan, list[Device]]:
    """Check every device of `rig` against `path` (see the module docstring) and plan the move;
    returns the plan and each device's driver, constructed and not opened. Raises InputError
    (files), LimitExceededError (a device's pre-flight; nothing moved)."""
    check_rig_channels(rig, path.channel_names)
    curves = build_curves(path)
    plans: list[tuple[str, DeviceConfig, StreamPlan | FramePlan]] = []
    drivers: list[Device] = []
    for member in rig.members:
        name = member.name
        driver, config = prepare_device(member.config)
        rate = config.rate_hz or rate_hz or rig.rate_hz or path.rate_hz or DEFAULT_RATE_HZ
        try:
            if frames:
                plan: StreamPlan | FramePlan = plan_frames(path, config, law=law, curves=curves)
                fitted = plan.device
            else:
                report = preflight(path, config, rate_hz=rate, law=law, curves=curves)
                bad = report.failures
                # a limit of a channel this device does not send is the path's own
                mine = not bad or bad[0].channel in config.channels
                report.refuse(f"device {name}" if mine else "path")
                plan = StreamPlan.from_preflight(report)
                fitted = report.device
        except LimitExceededError as exc:
            text = str(exc)
            known = text.startswith(("device ", "path"))
            raise LimitExceededError(text if known else f"device {name}: {text}") from None
        if fitted is not None and fitted is not config:
            driver, config = prepare_device(fitted)
        if frames:
            check_settle_speeds(driver, plan.limits)
        elif plan.rate_hz > driver.capabilities.max_rate_hz:
            raise config.error(
                "rate",
                f"device {name}: rate {plan.rate_hz:g} Hz is above what the {config.driver} "
                f"driver takes ({driver.capabilities.max_rate_hz:g} Hz)",
            )
        try:
            check_opening(driver, plan)
        except LimitExceededError as exc:
            raise LimitExceededError(f"device {name}: {exc}") from None
        plans.append((name, config, plan))
        drivers.append(driver)
    return _on_one_grid(rig, plans, frames), drivers


def _on_one_grid(rig: RigConfig, plans: list, frames: bool) -> RigPlan:
    starts = [float(p.time_s[0]) for _, _, p in plans]
    ends = [float(p.time_s[-1]) for _, _, p in plans]
    if frames:
        fps = {float(p.fps) for _, _, p in plans}
        if len(fps) != 1:
            raise InputError(f"frame mode: the devices' plans have different fps {sorted(fps)}")
    if max(starts) - min(starts) > 1e-6 or (not frames and max(ends) - min(ends) > 1e-6):
        raise InputError(
            "the devices' samples are not on one timeline (the time law gives the path "
            f"different durations at their rates: {', '.join(f'{e:g} s' for e in ends)}); "
            "stream every device at one rate (`rate:` in the rig file, none in the devices)"
        )
    t0 = min(starts)
    keys = [np.round((p.time_s - t0) / GRID_RESOLUTION_S).astype(np.int64) for _, _, p in plans]
    grid = np.unique(np.concatenate(keys))
    channels: list[str] = []
    units: list[str] = []
    members = []
    for (name, config, plan), k in zip(plans, keys, strict=True):
        cols = np.arange(len(channels), len(channels) + len(plan.channels))
        channels += plan.channels
        units += plan.units
        members.append(MemberPlan(name, config, plan, np.searchsorted(grid, k), cols))
    return RigPlan(rig, tuple(members), grid * GRID_RESOLUTION_S, tuple(channels), tuple(units),
                   frames)  # fmt: skip


# ----- one device of a running rig --------------------------------------------------------------


class _Fault(Exception):
    """A device of the rig failed: `member` (which), `exc` (why)."""

    def __init__(self, member: _Member, exc: BaseException) -> None:
        super().__init__(str(exc))
        self.member = member
        self.exc = exc


class _Member:
    """A device in a running rig, with what the single-device streamer keeps per device: its
    stats, failure streak, feedback cadence and the last two samples sent."""

    def __init__(self, part: MemberPlan, device: Device, label: str, rig: RigStreamer) -> None:
        self.name = part.name
        self.part = part
        self.device = device
        self.label = label
        self.config = part.config
        self.plan = part.plan
        self.limits = part.plan.limits
        self.rig = rig
        self.rate_hz = float(part.plan.rate_hz)
        self.period_s = 1.0 / self.rate_hz
        self.stats = StreamStats()
        self.streak = 0
        self.cycle = 0
        self.every = self.config.feedback_every
        self.feedback = device.capabilities.feedback
        self.following = self.config.following_thresholds()
        self.awaiting: tuple | None = None
        self.prev: tuple[float, np.ndarray] | None = None
        self.last: tuple[float, np.ndarray] | None = None
        self.last_follow = 0.0
        self.path_sent = 0
        self.opened = False
        self.faulted = False
        self.done = ""  # what it was left doing (for the log)

    @property
    def pipelined(self) -> bool:
        """Whether its reads are started after the sends and collected while waiting: asked of
        the device each time, since a driver knows only once open (Dynamixel `fast_sync_read:
        auto` resolves against the servos' models)."""
        return bool(self.every) and self.device.pipelined_feedback

    # every call into the device goes through here: a failure is this device's fault
    def call(self, fn: Callable, *args):
        try:
            return fn(*args)
        except (DeviceError, LimitExceededError) as exc:
            raise _Fault(self, exc) from exc

    def tolerating(self, fn: Callable, *args) -> tuple[bool, object]:
        try:
            return True, fn(*args)
        except TransientDeviceError as exc:
            self.transient(exc)
            return False, None
        except (DeviceError, LimitExceededError) as exc:
            raise _Fault(self, exc) from exc

    def transient(self, exc: TransientDeviceError) -> None:
        self.stats.comm_errors += 1
        self.streak += 1
        limit = self.config.max_comm_errors
        self.rig.event(f"{self.name}: communication error {self.streak}/{limit}: {exc}")
        if self.streak >= limit:
            raise _Fault(self, DeviceError(
                f"{self.streak} device transactions failed in a row (max_comm_errors {limit}); "
                f"last: {exc}"))  # fmt: skip

    def read_retrying(self) -> np.ndarray:
        while True:
            done, meas = self.tolerating(self.device.read_positions)
            if done:
                self.streak = 0
                self.stats.reads += 1
                return np.asarray(meas, dtype=float)

    def send(self, row: np.ndarray, sample: int, planned_abs: float) -> bool:
        rig = self.rig
        try:
            check_position(row, self.limits)
        except LimitExceededError as exc:
            raise _Fault(self, exc) from exc
        t_send = rig.clock.now()
        if not self.tolerating(self.device.send, row)[0]:
            return False
        t_done = rig.clock.now()
        st = self.stats
        st.sent += 1
        st.latency_s.append(t_done - t_send)
        st.send_time_s.append(t_send)
        st.planned_s.append(planned_abs)
        rig.log_row("cmd", self, t_send, sample, row)
        self.prev, self.last = self.last, (planned_abs, row)
        if sample >= 0:
            self.path_sent += 1
        return True

    def after_send(self, previous, sample: int) -> None:
        """Feedback after this deadline's sends, every `feedback_every` of its own cycles."""
        self.cycle += 1
        if not self.every or self.cycle % self.every:
            return
        if self.pipelined:
            if self.awaiting is not None:
                self.collect()  # a reply that came within the pacer's guard before the sends
            if self.awaiting is not None:
                self.stats.reads_left_out += 1
                return
            t_read = self.rig.clock.now()
            done, sent = self.tolerating(self.device.request_positions)
            if not done:
                return
            if sent is False:
                self.stats.reads_left_out += 1
                return
            self.awaiting = (previous, sample, t_read)
        else:
            t_read = self.rig.clock.now()
            done, meas = self.tolerating(self.device.read_positions)
            if done:
                self.measured(np.asarray(meas, dtype=float), previous, sample, t_read)

    def collect(self) -> None:
        if self.awaiting is None:
            return
        try:
            meas = self.device.poll_positions()
        except TransientDeviceError as exc:
            self.awaiting = None
            self.transient(exc)
            return
        except (DeviceError, LimitExceededError) as exc:
            raise _Fault(self, exc) from exc
        if meas is not None:
            previous, sample, t_read = self.awaiting
            self.awaiting = None
            self.measured(np.asarray(meas, dtype=float), previous, sample, t_read)

    def drain(self) -> None:
        started = self.rig.clock.now()
        while self.awaiting is not None:
            self.collect()
            if self.awaiting is not None and self.rig.clock.now() - started > 1.0:
                self.awaiting = None
                self.rig.event(f"{self.name}: a pipelined read got no reply: dropped")

    def measured(self, meas: np.ndarray, previous, sample: int, t_read: float) -> None:
        self.stats.read_s.append(self.rig.clock.now() - t_read)
        self.streak = 0
        self.stats.reads += 1
        self.rig.log_row("meas", self, self.rig.clock.now(), sample, meas)
        if previous is None:
            return
        signed = following_error(meas, previous[1])  # the one definition (devices.log)
        self.rig.log_row("err", self, self.rig.clock.now(), sample, signed)
        err = np.abs(signed)
        self.last_follow = float(err.max()) if err.size else 0.0
        self.stats.note_following(err, [lim.channel for lim in self.limits])
        fault = following_fault(meas, previous[1], self.following, self.limits)
        if fault is not None:
            raise _Fault(self, fault)

    def check_losses(self, final: bool = False) -> None:
        allowed = self.config.max_missed_fraction
        st = self.stats
        n = max(self.plan.time_s.size, st.sent + st.skipped)
        if st.skipped > allowed * n:
            raise _Fault(self, DeviceError(
                f"{st.skipped} of {n} of its samples were missed, more than max_missed_fraction "
                f"{allowed:g} allows: the move was not the one planned"))  # fmt: skip
        tried = st.reads + st.comm_errors
        if (final or tried >= 20) and tried and st.comm_errors > allowed * tried:
            raise _Fault(self, DeviceError(
                f"{st.comm_errors} of {tried} device transactions failed, more than "
                f"max_missed_fraction {allowed:g} allows"))  # fmt: skip

    def velocity(self) -> np.ndarray:
        if self.last is None:
            return np.zeros(len(self.limits))
        t1, x1 = self.last
        if self.prev is not None and t1 > self.prev[0]:
            t0, x0 = self.prev
            return (x1 - x0) / (t1 - t0)
        return np.zeros_like(x1)

    def safe_stop(self, mode: StopMode) -> None:
        with contextlib.suppress(Exception):
            self.device.stop(mode)


@dataclass
class _Track:
    """A device's rows in a segment: `rows` (K, C), each sent at deadline `when` (K,), path
    sample `samples` (K,) (-1: not the path). They were planned as `base` (B, C), one per
    period from `t0_s` (`base_samples` (B,)); `pos` (K,) is each row's position in base rows
    (0, 1, 2, ... until a stall's ramp back in, `rejoin.plan_rig_rejoin`)."""

    rows: np.ndarray
    when: np.ndarray
    samples: np.ndarray
    base: np.ndarray
    base_samples: np.ndarray
    t0_s: float
    pos: np.ndarray

    @classmethod
    def planned(cls, rows: np.ndarray, when: np.ndarray, samples: np.ndarray, t0_s: float):
        return cls(rows, when, samples, rows, samples, t0_s, np.arange(rows.shape[0], dtype=float))


@dataclass
class _Segment:
    """Rows of some devices on a common grid: offsets (D,) from pacer.t0; a track per device."""

    offsets_s: np.ndarray
    rows: dict[_Member, _Track]


def _grid_segment(parts: dict[_Member, tuple[np.ndarray, np.ndarray, np.ndarray]]) -> _Segment:
    """parts: member -> (rows (K, C), times (K,) from the segment start, samples (K,))."""
    keys = {m: np.round(t / GRID_RESOLUTION_S).astype(np.int64) for m, (_, t, _) in parts.items()}
    if not keys:
        return _Segment(np.zeros(0), {})
    grid = np.unique(np.concatenate(list(keys.values())))
    rows = {
        m: _Track.planned(parts[m][0], np.searchsorted(grid, keys[m]), parts[m][2],
                          float(parts[m][1][0]) if parts[m][1].size else 0.0)
        for m in parts
    }  # fmt: skip
    return _Segment(grid * GRID_RESOLUTION_S, rows)


@dataclass
class RigResult:
    """How a rig stream ended: "completed" or "interrupted" (a fault raises RigFaultError).
    `stats`: each device's (by name); `send_spread_s`: per deadline with two or more devices,
    the time from the first device's send to the last one's."""

    outcome: str
    stats: dict[str, StreamStats]
    path_samples_sent: dict[str, int]
    send_spread_s: list[float] = field(default_factory=list)
    lateness_s: list[float] = field(default_factory=list)
    reason: str = ""


# ----- the streamer -----------------------------------------------------------------------------


class RigStreamer:
    """Streams a checked `RigPlan` to its (unopened) devices on one clock; see the module
    docstring. `devices[i]` plays `plan.members[i]`; `labels` name them in the log."""

    def __init__(
        self,
        devices: list[Device],
        plan: RigPlan,
        clock: Clock | None = None,
        log: StreamLog | None = None,
        on_status: Callable[[StreamStatus], None] | None = None,
        labels: list[str] | None = None,
        status_interval_s: float = 0.2,
        spin_s: float | None = None,
    ) -> None:
        self.plan = plan
        self.clock = clock or MonotonicClock()
        self.log = log
        self.on_status = on_status
        labels = labels or [m.name for m in plan.members]
        self.members = [
            _Member(part, dev, label, self)
            for part, dev, label in zip(plan.members, devices, labels, strict=True)
        ]
        for m in self.members:
            if tuple(m.device.axes) != m.plan.channels:
                raise InputError(f"device {m.name}: axes {m.device.axes} do not match its plan")
        spins = [m.config.spin_s for m in self.members if m.config.spin_s is not None]
        # spin at most a quarter of the fastest period: a rig runs several simulators or
        # clients beside it, which a pacer spinning whole periods (500 Hz) would starve
        fastest = min(m.period_s for m in self.members)
        default = min(DEFAULT_SPIN_S, 0.25 * fastest)
        spin = spin_s if spin_s is not None else (max(spins) if spins else default)
        self.pacer = Pacer(self.clock, spin)
        self._spin_chosen = spin_s is not None or bool(spins)
        #: called once every device is open, before the approach, with the log's event writer
        #: (the session's real-time options, as for one device: `Streamer.after_open`)
        self.after_open: Callable[[Callable[[str], None]], None] | None = None
        self.t_start = self.clock.now()
        self._stop_requested = False
        self.reason = ""
        self.phase = "open"
        self.spread_s: list[float] = []
        self.lateness_s: list[float] = []
        self.missed = 0
        self._status_every_s = status_interval_s
        self._status_mark = (0.0, 0)
        self._deadlines_done = 0
        self._row = np.full(len(plan.channels), np.nan)
        if log is not None:
            log.on_error = lambda _exc: self.request_stop()
        for m in self.members:
            m.device.prepare_stream(m.rate_hz, self._member_event(m))
            m.device.use_limits(list(m.limits))

    # ----- small things --------------------------------------------------------------------

    def request_stop(self) -> None:
        """A controlled stop of every device (safe from a signal handler or another thread)."""
        self._stop_requested = True

    @property
    def stop_requested(self) -> bool:
        return self._stop_requested

    def event(self, text: str) -> None:
        if self.log is not None and not self.log.closed:
            self.log.event(f"t={self.clock.now() - self.t_start:.6f} {text}")

    def _member_event(self, m: _Member) -> Callable[[str], None]:
        return lambda text: self.event(f"{m.name}: {text}")

    def log_row(self, kind: str, m: _Member, t: float, sample: int, values: np.ndarray) -> None:
        if self.log is None:
            return
        row = self._row
        row[:] = np.nan
        row[m.part.columns] = values
        if kind == "cmd":
            self.log.command(t - self.t_start, sample, row)
        elif kind == "err":
            self.log.following(t - self.t_start, sample, row)
        else:
            self.log.measure(t - self.t_start, sample, row)

    # ----- the run -------------------------------------------------------------------------

    def run(self) -> RigResult:
        """Open every device, approach together, stream, come to rest, close every device.
        Raises RigFaultError when a device faulted (all were stopped), else another error after
        stopping every device at once."""
        with gc_paused():
            return self._run()

    def _result(self, outcome: str) -> RigResult:
        return RigResult(outcome, {m.name: m.stats for m in self.members},
                         {m.name: m.path_sent for m in self.members}, self.spread_s,
                         self.lateness_s, self.reason)  # fmt: skip

    def _run(self) -> RigResult:
        try:
            self.t_start = self.clock.now()
            zero = time.monotonic() - (self.clock.now() - self.t_start)  # t=0 on CLOCK_MONOTONIC
            self.event(f"clock: t=0 is {zero:.9f} s on the host's monotonic clock")
            # a device with a watchdog (keepalive) opens last: it must hear from the rig within
            # its period, and opening another (a UR connects in 0.15 s) would starve it
            for m in sorted(self.members, key=lambda m: bool(m.device.keepalive_s)):
                m.call(m.device.open)
                m.opened = True
                self.event(f"{m.name}: device open ({m.label}, {m.rate_hz:g} Hz)")
            outcome = self._body()
            for m in self.members:
                m.safe_stop(m.config.on_end)
                self.event(f"{m.name}: at rest; device left {m.config.on_end.value}")
            if self.log is not None:
                self.log.close(outcome)
            return self._result(outcome)
        except _Fault as fault:
            message = self._fault_stop(fault)
            if self.log is not None:
                self.log.close(f"fault: {message}")
            raise RigFaultError(message, fault.member.name) from fault.exc
        except BaseException as exc:
            for m in self.members:
                m.safe_stop(m.config.on_fault)
                self.event(f"{m.name}: stopped at once; device left {m.config.on_fault.value}")
            if self.log is not None:
                self.log.close(f"fault: {exc}")
            raise
        finally:
            for m in self.members:
                with contextlib.suppress(Exception):
                    m.device.close()

    def _fault_stop(self, fault: _Fault) -> str:
        """The faulted device at once as its file says; every other one decelerated to rest
        within its limits, then left as its own `on_fault` says. Returns the fault's text."""
        first = fault.member
        message = f"device {first.name} faulted first: {fault.exc}"
        self.event(message)
        first.faulted = True
        # stopped at once in a thread of its own, while the others decelerate (a GRBL halt
        # takes 0.1 s: a servo bus waiting for it would trip its watchdog)
        halting = self._in_threads(
            [(first, lambda: first.safe_stop(first.config.on_fault))],
            f"stopping at once ({first.config.on_fault.value})",
        )
        faulted = {first}
        others = [m for m in self.members if m is not first and m.opened]
        while others:
            try:
                self._decelerate(others, "a fault on device " + first.name)
                break
            except _Fault as again:  # a second device failed while stopping: at once too
                m = again.member
                m.faulted = True
                faulted.add(m)
                m.safe_stop(m.config.on_fault)
                m.done = (f"faulted while decelerating ({again.exc}); stopped at once; "
                          f"device left {m.config.on_fault.value}")  # fmt: skip
                self.event(f"{m.name}: {m.done}")
                others = [o for o in others if o is not m]
        with contextlib.suppress(_Fault):
            self._join(halting)
        first.done = f"stopped at once; device left {first.config.on_fault.value}"
        self.event(f"{first.name}: {first.done}")
        for m in self.members:
            if m in faulted:
                continue
            m.safe_stop(m.config.on_fault)
            if not m.opened:
                m.done = "was not open"
            else:
                m.done = f"{m.done or 'at rest'}; device left {m.config.on_fault.value}"
            self.event(f"{m.name}: {m.done}")
        return message

    def _body(self) -> str:
        if self.after_open is not None:
            self.after_open(self.event)
        if not self._spin_chosen and self.clock.spins and under_fifo():
            self.pacer.spin_s = min(self.pacer.spin_s, FIFO_SPIN_S)  # FIFO wakes on time
        self.pacer.restart()
        self._approach()
        if not self._stop_requested:
            self.phase = "path"
            self.event("path start")
            rows = {
                m: _Track.planned(m.plan.positions, m.part.deadline,
                                  np.arange(m.plan.time_s.size),
                                  float(self.plan.offsets_s[m.part.deadline[0]]))
                for m in self.members
            }  # fmt: skip
            self._segment(_Segment(self.plan.offsets_s, rows), interruptible=True, count=True)
        if self._stop_requested:
            self._decelerate(self.members, "a stop request")
            if self.log is not None and self.log.error is not None:
                self.reason = f"the log could not be written ({self.log.error})"
            return "interrupted"
        finished: list[_Member] = []

        def finish(m: _Member) -> None:
            if m.device.finish():
                finished.append(m)

        # each device reaches its last sample at once (GRBL drains its queue, UR holds it), the
        # others' held samples kept alive meanwhile
        self._join(self._in_threads([(m, lambda m=m: finish(m)) for m in self.members], None))
        for m in finished:
            self.log_row("meas", m, self.clock.now(), -1, m.read_retrying())
        for m in self.members:
            m.check_losses(final=True)
        self.phase = "end"
        self._settle_all(last=True)
        return "completed"

    # ----- approach ------------------------------------------------------------------------

    def _approach(self) -> None:
        self.phase = "approach"
        streamed: dict[_Member, tuple[np.ndarray, np.ndarray, float]] = {}
        itself: list[tuple[_Member, np.ndarray]] = []
        holding: list[_Member] = []  # at the first sample already: held there meanwhile
        durations: dict[str, float] = {}
        for m in self.members:
            cfg = m.config.approach
            goal = m.plan.positions[0]
            if not m.feedback:
                self.event(f"{m.name}: device reports no positions: approach skipped")
                continue
            start = m.read_retrying()
            self.log_row("meas", m, self.clock.now(), -1, start)
            m.last = (self.pacer.t0, start)
            if not cfg.enabled:
                off = np.abs(start - goal)
                if np.any(off > cfg.tolerance):
                    c = int(np.argmax(off))
                    lim = m.limits[c]
                    raise LimitExceededError(
                        f"device {m.name}: approach is off but {lim.channel} is at {start[c]:g} "
                        f"{lim.unit}, {off[c]:g} {lim.unit} from the first sample {goal[c]:g} "
                        f"{lim.unit} (tolerance {cfg.tolerance:g}); nothing was moved"
                    )
                self.event(f"{m.name}: approach disabled: the machine is at the first sample")
                holding.append(m)
                continue
            for c, lim in enumerate(m.limits):
                if lim.position is None:
                    continue
                slack = 1e-9 * (lim.position[1] - lim.position[0])
                if not lim.position[0] - slack <= start[c] <= lim.position[1] + slack:
                    raise LimitExceededError(
                        f"device {m.name}: {lim.channel} is at {start[c]:g} {lim.unit}, outside "
                        f"its {lim.position_source} limits [{lim.position[0]:g}, "
                        f"{lim.position[1]:g}]; move it inside first; nothing was moved"
                    )
            if np.max(np.abs(goal - start), initial=0.0) <= 1e-9:
                holding.append(m)
                continue
            try:
                traj = plan_move(start, goal, m.limits, m.rate_hz, cfg.speed_fraction)
            except LimitExceededError as exc:
                if not m.device.moves_to_start:
                    raise LimitExceededError(f"device {m.name}: {exc}") from None
                traj = None  # the device's own move, of a duration we cannot know
            duration = 0.0 if traj is None else (traj.shape[0] - 1) / m.rate_hz
            durations[m.name] = duration
            if m.device.moves_to_start:
                itself.append((m, goal))
            else:
                streamed[m] = (start, goal, duration)
        longest = max(durations.values(), default=0.0)
        if durations:
            slowest = max(durations, key=lambda k: durations[k])
            self.event(f"approach: every device arrives at its first sample together in "
                       f"{longest:.3f} s (the longest move: {slowest})")  # fmt: skip
        parts = {}
        for m, (start, goal, duration) in streamed.items():
            frac = m.config.approach.speed_fraction
            # the same trapezoid run slower: sampled at rate * stretch it lasts `longest`
            stretch = longest / duration if duration > 0 else 1.0
            traj = plan_move(start, goal, m.limits, m.rate_hz * stretch, frac)
            times = np.arange(traj.shape[0]) / m.rate_hz
            check_trajectory(f"approach move of device {m.name}", times, traj, m.limits)
            self.event(f"{m.name}: approach: {traj.shape[0]} samples, {times[-1]:.3f} s")
            parts[m] = (traj[1:], times[1:], np.full(traj.shape[0] - 1, -1))
        if parts:  # the others hold their first sample meanwhile (servicing links, watchdogs)
            for m in holding:
                k = int(np.ceil(longest * m.rate_hz - 1e-9))
                times = np.arange(1, k + 1) / m.rate_hz
                goal = m.plan.positions[0]
                parts[m] = (np.tile(goal, (k, 1)), times, np.full(k, -1))
        threads = self._in_threads(
            [(m, lambda m=m, g=goal: m.device.approach(g, m.config.approach.speed_fraction,
                                                         m.limits, lambda: self._stop_requested))
             for m, goal in itself],
            "the device moves itself to the first sample",
        )  # fmt: skip
        try:
            if parts:
                # the timeline starts now, not before the reads and planning above: from rest
                self.pacer.restart(self.clock.now())
                self._segment(_grid_segment(parts), interruptible=True)
        except BaseException:
            # a fault while a device moves itself: it stops its move (should_stop) and its
            # thread ends before anything else talks to that device
            self._stop_requested = True
            with contextlib.suppress(BaseException):
                self._join(threads)
            raise
        self._join(threads)
        if self._stop_requested:
            return
        for m, goal in itself:
            m.last = (self.pacer.t0, goal)
        self._settle_all(last=False)
        self.event("approach done: every device is at its first sample")

    def _settle_all(self, last: bool) -> None:
        """Wait (reading every device's positions every fastest period) until each is within
        its approach tolerance of its first (or last) sample; a device not there within its
        approach.timeout_s is a fault."""
        waiting = [m for m in self.members if m.feedback]
        started = self.clock.now()
        period = min(m.period_s for m in self.members)
        readers = list(waiting)  # all are read until all are there (a link read keeps it served)
        while waiting:
            for m in readers:
                goal = m.plan.positions[-1 if last else 0]
                cfg = m.config.approach
                meas = m.read_retrying()
                self.log_row("meas", m, self.clock.now(), -1, meas)
                err = np.abs(meas - goal)
                if m not in waiting:
                    continue
                if np.all(err <= cfg.tolerance):
                    waiting.remove(m)
                elif self.clock.now() - started > cfg.timeout_s:
                    c = int(np.argmax(err))
                    lim = m.limits[c]
                    what = "the last sample" if last else "the first sample (approach)"
                    raise _Fault(m, DeviceError(
                        f"{lim.channel} did not reach {what} {goal[c]:g} {lim.unit} within "
                        f"{cfg.timeout_s:g} s (it is at {meas[c]:g} {lim.unit}, tolerance "
                        f"{cfg.tolerance:g})"))  # fmt: skip
            if not waiting or self._stop_requested:
                break
            self.clock.sleep(period)
        self.pacer.restart(self.clock.now() + period)

    # ----- the paced loop ------------------------------------------------------------------

    def _idle(self) -> bool:
        """The pacer's idle work: collect each device's reply that is in; whether any is still
        out."""
        for m in self.members:
            if m.awaiting is not None:
                m.collect()
        return any(m.awaiting is not None for m in self.members)

    def _segment(self, seg: _Segment, interruptible: bool, count: bool = False) -> None:
        """At each deadline of `seg` send every device's row due, all before the next deadline,
        then its feedback. A device's row whose deadline passed while late is skipped for the
        row due now; after a stall of the host longer than REJOIN_AFTER_S all ramp back in
        together (`_rejoin`) instead of jumping ahead. Returns early on a stop request."""
        offsets = seg.offsets_s
        n = offsets.size
        if n == 0:
            return
        members = list(seg.rows)
        ptr = {m: 0 for m in members}
        d = 0
        while d < n:
            now = self.pacer.wait_until(offsets[d], self._idle)
            behind = now - (self.pacer.t0 + offsets[d])
            if behind >= REJOIN_AFTER_S:
                # every device held its goal: all ramp back onto the timeline together
                self.missed += 1
                self.event(f"stall: the process did not run for {1e3 * behind:.2f} ms; every "
                           "device held its goal")  # fmt: skip
                seg = self._rejoin(seg, ptr)
                offsets, members = seg.offsets_s, list(seg.rows)
                n, d, ptr = offsets.size, 0, {m: 0 for m in members}
                if n == 0:
                    break
                continue
            due = self.pacer.due_index(offsets, d, now)
            if due > d:
                self.missed += due - d
            first_send = None
            last_send = None
            sent_here = []
            for m in members:
                track = seg.rows[m]
                rows, when, samples = track.rows, track.when, track.samples
                k = ptr[m]
                if k >= when.size or when[k] > due:
                    continue
                j = int(np.searchsorted(when, due, side="right")) - 1  # its row due now
                m.stats.skipped += j - k
                planned = self.pacer.t0 + offsets[when[j]]
                lateness = now - planned
                late = lateness > 0.5 * m.period_s
                m.stats.late += late
                m.stats.lateness_s.append(max(0.0, lateness))
                previous = m.last
                t = self.clock.now()
                if m.send(rows[j], int(samples[j]), planned):
                    first_send = t if first_send is None else first_send
                    last_send = t
                sent_here.append((m, previous, int(samples[j])))
                ptr[m] = j + 1
            if len(sent_here) > 1 and last_send is not None:
                self.spread_s.append(last_send - first_send)
            self.lateness_s.append(max(0.0, now - (self.pacer.t0 + offsets[due])))
            for m, previous, sample in sent_here:
                m.after_send(previous, sample)
            if count:
                self._deadlines_done = due + 1
                for m, _, _ in sent_here:
                    if m.stats.sent % 20 == 0:
                        m.check_losses()
            self._report(due, n)
            if interruptible and self._stop_requested:
                break
            d = due + 1
        for m in members:
            if m.pipelined:
                m.drain()
        if d >= n:
            self.pacer.restart(self.pacer.t0 + float(offsets[-1]) + min(
                m.period_s for m in members))  # fmt: skip

    def _rejoin(self, seg: _Segment, ptr: dict[_Member, int]) -> _Segment:
        """After a stall: every device still moving in `seg` holds the goal of its last row
        sent (ptr: how many were); the rest of the segment with one ramp for all of them from
        there back onto the common timeline within each one's limits (`plan_rig_rejoin`),
        starting now. A device that has sent all its rows holds its last one. No ramp within
        the limits: that device's fault (all stop)."""
        going = [m for m in seg.rows if ptr[m] < seg.rows[m].when.size]
        if not going:
            return _Segment(np.zeros(0), {})
        tracks = []
        for m in going:
            tr, k = seg.rows[m], ptr[m]
            held_pos = float(tr.pos[k - 1] if k > 0 else max(tr.pos[0] - 1.0, 0.0))
            at = catmull_rom(tr.base, np.array([held_pos]))[0]
            held = m.last[1] if m.last is not None else at
            tracks.append(Track(tr.base, m.period_s, tr.t0_s, held_pos, np.asarray(held, float),
                                m.limits))  # fmt: skip
        try:
            rej = plan_rig_rejoin(tracks, common_period_s([m.rate_hz for m in going]))
        except RejoinError as exc:
            lagging = going[int(np.argmin([t.t0_s + t.held_pos * t.period_s for t in tracks]))]
            raise _Fault(lagging, exc) from exc
        parts = {}
        for m, rows, pos in zip(going, rej.rows, rej.pos, strict=True):
            tr = seg.rows[m]
            whole = np.abs(pos - np.round(pos)) < 1e-9
            labels = tr.base_samples[np.clip(np.floor(pos).astype(int), 0, tr.base.shape[0] - 1)]
            times = np.arange(1, rows.shape[0] + 1) * m.period_s
            parts[m] = (rows, times, np.where(whole, labels, -1))
            m.stats.rejoins += 1
            m.stats.rejoin_behind_s += rej.behind_s
        new = _grid_segment(parts)
        for m, pos in zip(going, rej.pos, strict=True):
            tr = seg.rows[m]
            t = new.rows[m]
            new.rows[m] = dataclasses.replace(t, base=tr.base, base_samples=tr.base_samples,
                                              t0_s=tr.t0_s, pos=pos)  # fmt: skip
        self.event(f"rejoin: every device ramps back onto the timeline together in "
                   f"{rej.ramp_s:.3f} s within its limits; the rest of the move runs "
                   f"{1e3 * rej.behind_s:.1f} ms later than planned besides the stall")  # fmt: skip
        self.pacer.restart(self.clock.now())
        return new

    def _report(self, d: int, n: int) -> None:
        if self.on_status is None:
            return
        now = self.clock.now()
        t_mark, done_mark = self._status_mark
        if now - t_mark < self._status_every_s:
            return
        rate = (d - done_mark) / (now - t_mark) if now > t_mark and done_mark else 0.0
        self._status_mark = (now, d)
        recent = self.lateness_s[-50:]
        self.on_status(StreamStatus(
            self.phase, d + 1, n, rate, 1e3 * max(recent, default=0.0),
            max(m.last_follow for m in self.members),
            sum(m.stats.missed_deadlines for m in self.members)))  # fmt: skip

    # ----- stopping ------------------------------------------------------------------------

    def _decelerate(self, members: list[_Member], why: str) -> None:
        """Bring `members` to rest within their limits, all at once: the ones that stop
        themselves (UR servoStop) in threads, the others by stopping trajectories on the
        rig's clock."""
        self.phase = "stopping"
        parts = {}
        itself = []
        began = self.clock.now()
        for m in members:
            if m.device.stops_itself:
                itself.append((m, m.device.decelerate))
                continue
            if m.last is None:
                m.done = "had not moved"
                continue
            rows = plan_stop(m.last[1], m.velocity(), m.limits, m.rate_hz)
            times = (np.arange(rows.shape[0]) + 1) * m.period_s
            parts[m] = (rows, times, np.full(rows.shape[0], -1))
        if not parts and not itself:
            return
        self.event(f"{why}: decelerating {', '.join(m.name for m in members)} to rest within "
                   "their limits")  # fmt: skip
        threads = self._in_threads(itself, "the device decelerates itself")
        self.pacer.restart(self.clock.now())
        try:
            self._segment(_grid_segment(parts), interruptible=False)
        finally:
            self._join(threads)
        for m in members:
            if m in parts or any(m is o for o, _ in itself):
                with contextlib.suppress(_Fault):
                    if m.feedback:
                        self.log_row("meas", m, self.clock.now(), -1, m.read_retrying())
                m.done = f"decelerated to rest in {self.clock.now() - began:.3f} s"
                self.event(f"{m.name}: {m.done}")

    def _in_threads(self, calls: list[tuple[_Member, Callable[[], object]]], what: str | None):
        """Run each device's blocking move (its own approach or stop) in a thread of its own,
        so they run alongside the streamed ones; `_join` re-raises a failure as its fault."""
        threads = []
        for m, fn in calls:
            if what:
                self.event(f"{m.name}: {what}")
            box: list[BaseException] = []

            def target(fn=fn, box=box) -> None:
                try:
                    fn()
                except BaseException as exc:  # re-raised by _join as this device's fault
                    box.append(exc)

            t = threading.Thread(target=target, name=f"rig-{m.name}", daemon=True)
            t.start()
            threads.append((m, t, box))
        return threads

    def _join(self, threads) -> None:
        """Wait for the threads, meanwhile resending the held sample of every other device
        with a keepalive (a bus watchdog) often enough; a thread's failure is its fault."""
        every = 0.05
        while True:
            alive = [(m, t) for m, t, _ in threads if t.is_alive()]
            if not alive:
                break
            busy = {m for m, _ in alive}
            keep = [m for m in self.members if m not in busy and m.opened and not m.faulted
                    and m.device.keepalive_s and m.last is not None]  # fmt: skip
            every = min((m.device.keepalive_s for m in keep), default=0.1) / 2
            alive[0][1].join(every)
            for m in keep:
                m.call(m.device.send, m.last[1])
        for m, _t, box in threads:
            if box:
                exc = box[0]
                if isinstance(exc, (DeviceError, LimitExceededError)):
                    raise _Fault(m, exc) from exc
                raise exc


# ----- frame by frame ---------------------------------------------------------------------------


class RigFrameRunner:
    """Frame by frame on every device of a rig: each frame, all devices move at once (each as
    its single-device frame runner would), the rig waits until every one has settled, then
    fires the hook once. A fault on one stops the others' moves and stops every device."""

    def __init__(
        self,
        devices: list[Device],
        plan: RigPlan,
        hook: FrameHook | None = None,
        from_frame: int = 0,
        log: StreamLog | None = None,
        clock: Clock | None = None,
        labels: list[str] | None = None,
    ) -> None:
        self.plan = plan
        self.clock = clock or MonotonicClock()
        self.log = log
        self.hook = hook
        self.labels = labels or [m.name for m in plan.members]
        self.runners = [
            FrameRunner(dev, part.config, part.plan, from_frame=from_frame, clock=self.clock)
            for dev, part in zip(devices, plan.members, strict=True)
        ]
        self.from_frame = from_frame
        self.next_frame = from_frame
        self.shot = 0
        self._stop_requested = False
        self.t_start = self.clock.now()
        self._row = np.full(len(plan.channels), np.nan)

    def request_stop(self) -> None:
        self._stop_requested = True
        for r in self.runners:
            r.request_stop()

    @property
    def stop_requested(self) -> bool:
        return self._stop_requested

    def event(self, text: str) -> None:
        if self.log is not None and not self.log.closed:
            self.log.event(f"t={self.clock.now() - self.t_start:.6f} {text}")

    def _log(self, kind: str, i: int, frame: int, values: np.ndarray) -> None:
        if self.log is None:
            return
        self._row[:] = np.nan
        self._row[self.plan.members[i].columns] = values
        t = self.clock.now() - self.t_start
        (self.log.command if kind == "cmd" else self.log.measure)(t, frame, self._row)

    def run(self):
        from motionpath.devices.frames import FrameResult

        names = [m.name for m in self.plan.members]
        opened: list[int] = []
        try:
            self.t_start = self.clock.now()
            for i, r in enumerate(self.runners):
                self._guard(i, r.device.open)
                opened.append(i)
                self.event(f"{names[i]}: device open ({self.labels[i]})")
            frames = self.plan.members[0].plan.frame
            self.event(f"frames {self.from_frame}..{int(frames[-1])} at "
                       f"{self.plan.members[0].plan.fps:g} fps")  # fmt: skip
            for i, r in enumerate(self.runners):
                self._guard(i, r._check_start)
            outcome = self._frames(frames.size)
            for i, r in enumerate(self.runners):
                with contextlib.suppress(Exception):
                    r.device.stop(r.config.on_end)
                self.event(f"{names[i]}: at rest; device left {r.config.on_end.value}")
            if self.log is not None:
                self.log.close(outcome)
            return FrameResult(outcome, self.shot, self.next_frame)
        except _FrameFault as fault:
            i = fault.index
            message = f"device {names[i]} faulted first: {fault.exc}"
            self.event(message)
            self.event(f"fault at frame {self.next_frame}; frames before it are shot: resume "
                       f"with --from-frame {self.next_frame}")  # fmt: skip
            for j, r in enumerate(self.runners):
                with contextlib.suppress(Exception):
                    r.device.stop(r.config.on_fault)
                how = "stopped at once" if j == i else "its move stopped"
                self.event(f"{names[j]}: {how}; device left {r.config.on_fault.value}")
            if self.log is not None:
                self.log.close(f"fault: {message}")
            raise RigFaultError(message, names[i]) from fault.exc
        except BaseException as exc:
            for r in self.runners:
                with contextlib.suppress(Exception):
                    r.device.stop(r.config.on_fault)
            if self.log is not None:
                self.log.close(f"fault: {exc}")
            raise
        finally:
            for r in self.runners:
                with contextlib.suppress(Exception):
                    r.device.close()

    def _guard(self, i: int, fn: Callable, *args):
        try:
            return fn(*args)
        except (DeviceError, LimitExceededError) as exc:
            raise _FrameFault(i, exc) from exc

    def _frames(self, count: int) -> str:
        names = [m.name for m in self.plan.members]
        while self.next_frame < count and not self._stop_requested:
            k = self.next_frame
            targets = [part.plan.positions[k] for part in self.plan.members]
            for i, (r, target) in enumerate(zip(self.runners, targets, strict=True)):
                self._guard(i, check_position, target, r.plan.limits)
                self._log("cmd", i, k, target)
            measured = self._move_all(targets)
            for i, meas in enumerate(measured):
                self._log("meas", i, k, meas)
            if self._stop_requested:
                break
            self.event(f"frame {k}: every device still ({', '.join(names)})")
            if self.hook is not None:
                try:
                    self._run_hook(k, targets)
                except OperatorStop:
                    self._stop_requested = True
                    break
                except DeviceError as exc:  # the hook failed: a fault of no device; stop all
                    raise exc
            self.event(f"frame {k} shot")
            self.shot += 1
            self.next_frame = k + 1
        if self.next_frame >= count:
            return "completed"
        self.event(f"stopped before frame {self.next_frame}: resume with --from-frame "
                   f"{self.next_frame}")  # fmt: skip
        return "interrupted"

    def _move_all(self, targets: list[np.ndarray]) -> list[np.ndarray]:
        """Every device's move to its target at once (a thread each); a failure of one stops
        the others' moves and is raised as its fault once all have returned."""
        results: list[np.ndarray | None] = [None] * len(self.runners)
        failures: list[tuple[int, BaseException]] = []

        def move(i: int) -> None:
            try:
                results[i] = self.runners[i]._move(targets[i])
            except BaseException as exc:
                failures.append((i, exc))
                for r in self.runners:
                    r.request_stop()

        threads = [threading.Thread(target=move, args=(i,), daemon=True, name=f"rig-frame-{i}")
                   for i in range(len(self.runners))]  # fmt: skip
        for t in threads:
            t.start()
        # a device already still keeps its frame alive (a bus watchdog) while the others move
        keep = [i for i, r in enumerate(self.runners) if r.device.keepalive_s]
        every = min((self.runners[i].device.keepalive_s for i in keep), default=0.1) / 2
        while any(t.is_alive() for t in threads):
            next(t for t in threads if t.is_alive()).join(every)
            for i in keep:
                if not threads[i].is_alive() and results[i] is not None and not failures:
                    self._guard(i, self.runners[i].device.send, targets[i])
        if failures:
            i, exc = failures[0]
            if isinstance(exc, (DeviceError, LimitExceededError)):
                raise _FrameFault(i, exc) from exc
            raise exc
        return [np.asarray(r, dtype=float) for r in results]

    def _run_hook(self, frame: int, targets: list[np.ndarray]) -> None:
        time_s = float(self.plan.members[0].plan.time_s[frame])
        keep = [(i, r) for i, r in enumerate(self.runners) if r.device.keepalive_s]
        if not keep:
            self.hook(frame, time_s)
            return
        every = min(r.device.keepalive_s for _, r in keep)
        failure: list[BaseException] = []

        def call() -> None:
            try:
                self.hook(frame, time_s)
            except BaseException as exc:
                failure.append(exc)

        worker = threading.Thread(target=call, name=f"rig-frame-hook-{frame}", daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(every)
            if worker.is_alive():
                for i, r in keep:
                    self._guard(i, r.device.send, targets[i])
        if failure:
            raise failure[0]


class _FrameFault(Exception):
    def __init__(self, index: int, exc: BaseException) -> None:
        super().__init__(str(exc))
        self.index = index
        self.exc = exc


# ----- the session ------------------------------------------------------------------------------


@dataclass
class RigSessionResult:
    """How a rig run ended: `result` (RigResult, or FrameResult with `frames`), its plan, and
    each device as the log names it."""

    plan: RigPlan
    result: object
    labels: list[str]
    dry_run: bool

    @property
    def outcome(self) -> str:
        return self.result.outcome


def stream_rig(
    path: Path,
    rig: RigConfig,
    *,
    rate_hz: float | None = None,
    law: TimeLaw | None = None,
    dry_run: bool = False,
    log_path: str | None = None,
    log_meta: dict[str, str] | None = None,
    faults: dict[str, str] | None = None,
    clock: Clock | None = None,
    on_status: Callable[[StreamStatus], None] | None = None,
    notify: Callable[[str], None] | None = None,
    frames: bool = False,
    from_frame: int = 0,
    frame_hook: FrameHook | str | None = None,
    sim_args: dict[str, list[str]] | None = None,
    realtime: Realtime | None = None,
) -> RigSessionResult:
    """`stream_path` for a rig: check every device and the channels, one pre-flight per device,
    then connect all (simulators of `sim:` ports started, `faults` per device name) and run
    them together (see the module docstring). Raises InputError, LimitExceededError (nothing
    moved) or RigFaultError (a device faulted; all were stopped and the log says how).
    `sim_args`: extra arguments of a device's simulator, by device name (e.g. stamps).
    `realtime` (else the first device file's `realtime:`) applies to the rig's one loop once
    every device is open (`motionpath.devices.realtime`)."""
    faults = dict(faults or {})
    for name in faults:
        if name not in [m.name for m in rig.members]:
            raise InputError(f"faults for {name!r}: the rig has no such device (devices: "
                             f"{', '.join(m.name for m in rig.members)})")  # fmt: skip
    plan, drivers = plan_rig(path, rig, rate_hz=rate_hz, law=law, frames=frames)
    refuse_overwriting_inputs(log_path, path.source, rig.source,
                               *(m.config.source for m in plan.members))  # fmt: skip
    say = notify or (lambda _text: None)
    if not frames:
        duration = float(plan.offsets_s[-1])
        say(f"{path.source or path.name}: {plural(len(plan.members), 'device')} "
            f"({', '.join(f'{m.name} {m.plan.rate_hz:g} Hz' for m in plan.members)}), "
            f"{plan.offsets_s.size} deadlines ({duration:.3f} s): every device within the "
            "path's and its own limits")  # fmt: skip
    links = {}
    if not frames:
        for part, driver in zip(plan.members, drivers, strict=True):
            note = driver.cycle_note(part.plan.rate_hz, part.config.feedback_every)
            if note:
                links[part.name] = note
                say(f"{part.name}: {note}")
    with contextlib.ExitStack() as stack:
        devices, labels = [], []
        for part in plan.members:
            config = part.config
            extra = (sim_args or {}).get(part.name)
            if extra and not dry_run and (config.port or "").startswith("sim:"):
                config = _with_sim_args(config, extra, faults.get(part.name), stack, say)
                device, label = _create(config)
            else:
                device, config, label = connect(
                    config,
                    part.plan,
                    stack,
                    dry_run=dry_run,
                    faults=faults.get(part.name),
                    notify=say,
                )
            devices.append(device)
            labels.append(label)
        if dry_run and clock is None:
            clock = ManualClock()
        meta = dict(log_meta or {})
        meta["rig"] = ";".join(f"{m.name}={','.join(m.plan.channels)}" for m in plan.members)
        if frames:
            meta.update(mode="frames", fps=f"{plan.rate_hz:g}", from_frame=str(from_frame))
        else:
            meta["rates_hz"] = ";".join(f"{m.name}={m.plan.rate_hz:g}" for m in plan.members)
        trips = np.full(len(plan.channels), np.inf)  # each channel's trip, as one device's
        for part in plan.members:
            trips[part.columns] = part.config.following_thresholds()
        meta["following_limit"] = following_limit_text(trips)
        if links:
            meta["link"] = "; ".join(f"{name}: {note}" for name, note in links.items())
        log = (
            StreamLog(log_path, plan.channels, plan.units, plan.rate_hz,
                      device=f"rig {rig.name}: " + "; ".join(labels), meta=meta)
            if log_path else None
        )  # fmt: skip
        if frames:
            runner: RigStreamer | RigFrameRunner = RigFrameRunner(
                devices, plan, from_frame=from_frame, log=log, clock=clock, labels=labels
            )
            runner.hook = _rig_frame_hook(frame_hook, runner, dry_run)
        else:
            runner = RigStreamer(devices, plan, clock=clock, log=log, on_status=on_status,
                                 labels=labels)  # fmt: skip
        options = None
        if not (frames or dry_run):
            asked = [m.config.realtime for m in plan.members if m.config.realtime is not None]
            options = realtime or (asked[0] if asked else None)
        with stop_on_signals(runner), contextlib.ExitStack() as rt:
            if options is not None and isinstance(runner, RigStreamer):
                runner.after_open = realtime_after_open(options, say, rt)
            result = runner.run()
    return RigSessionResult(plan, result, labels, dry_run)


def _create(config: DeviceConfig) -> tuple[Device, str]:
    from motionpath.devices.registry import create_device

    return create_device(config), f"{config.name} ({config.driver} on {config.port})"


def _with_sim_args(config, extra, faults, stack, say) -> DeviceConfig:
    """Start a `sim:` port's simulator as `resolve_port` does, with extra arguments after the
    file's own (e.g. `--stamps FILE`: when it received each command)."""
    from motionpath.devices.simulators import (
        TAKES_BAUD,
        TAKES_IDS,
        simulator_args,
        start_simulator,
    )

    name = (config.port or "").split(":", 1)[1] or config.driver
    ids = ",".join(str(a.axis) for a in config.axes) if name in TAKES_IDS else None
    args = []
    if name in TAKES_BAUD and "baud" in config.settings:
        args = ["--baud", str(int(config.settings["baud"]))]
    _, address = stack.enter_context(
        start_simulator(name, simulator_args(ids, faults, [*args, *extra]))
    )
    say(f"started simulator {name} on {address}")
    return dataclasses.replace(config, port=address)


def _rig_frame_hook(hook, runner: RigFrameRunner, dry_run: bool):
    if dry_run:
        return None
    if isinstance(hook, str):
        return shell_hook(hook)
    if hook is None:
        return operator_hook(lambda: runner.stop_requested)
    return hook
