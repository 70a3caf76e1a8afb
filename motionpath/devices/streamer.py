"""The real-time streamer: safety gate, approach move, paced streaming, feedback, safe stops.

    plan = plan_stream(path, config)                  # the pre-flight; raises before motion
    result = Streamer(device, config, plan, clock=MonotonicClock(), log=log).run()

Phases: open -> approach (read where the machine is, trapezoid to the first sample, wait until
there) -> path (one sample per deadline) -> rest. `request_stop()` (wired to SIGINT/SIGTERM by
`stop_on_signals`) switches to a stopping trajectory that decelerates from the current velocity
within the acceleration limits; the result is then "interrupted". A device fault (non-retryable
DeviceError, too many failed transactions in a row, a following error above its threshold)
stops at once with the device file's `on_fault` state, logs it and raises DeviceError.

The device's optional hooks (declared with their defaults on `motionpath.devices.base.Device`):
its own `clock` paces the stream when none is injected (the pacer then spins only
DEVICE_CLOCK_SPIN_S); `prepare_stream` is told the rate; with `moves_to_start` it makes its own
approach move (the streamer still checks it arrived); with `stops_itself` it decelerates itself on
a stop request; `finish()` lets it reach the last sample; with `pipelined_feedback` reads are
`request_positions()` after a send and `poll_positions()` while the pacer waits: one read is out
at a time, and reads due meanwhile (or held back by the device) are left out and counted in
`reads_left_out`.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motionpath.checks.device_limits import AxisLimits, check_trajectory
from motionpath.checks.preflight import Preflight, preflight
from motionpath.curves.build import PathCurves
from motionpath.devices.base import Device, TransientDeviceError
from motionpath.devices.lifecycle import DeviceRun, PlanRunner
from motionpath.devices.log import StreamLog, following_error, following_fault
from motionpath.devices.pacing import Clock, MonotonicClock, Pacer
from motionpath.devices.realtime import FIFO_SPIN_S, under_fifo
from motionpath.devices.rejoin import plan_rejoin
from motionpath.devices.safety import check_position, plan_move, plan_stop
from motionpath.errors import DeviceError, InputError, LimitExceededError
from motionpath.model.device import DeviceConfig
from motionpath.model.path import Path
from motionpath.model.text import plural
from motionpath.model.timing import TimeLaw

#: A gap in the goals of at least this long (and two missed deadlines) is a stall: the machine
#: has come to rest on the goal it held, so the path is held there and ramped back into. A
#: shorter one is sent on the timeline: the next goal is the sample due, at most this much of
#: the path's motion on (counted toward `max_missed_fraction`).
REJOIN_AFTER_S = 0.02
REJOIN_AFTER = 2

#: Pacer spin before each deadline: time.sleep here wakes ~1.5 ms late at p99.99 and up to 3 ms
#: (2-vCPU VM; bench/RESULTS.md), so the last 2 ms are spun: at >= 500 Hz the whole period.
DEFAULT_SPIN_S = 0.002
#: With a device's own clock (the UR driver's `SteadyClock`, a sleep that spins its last 1 ms as
#: the ur_rtde client's waitPeriod did) only 0.5 ms more: DEFAULT_SPIN_S (the whole period at
#: 500 Hz) starved the UR client's worker and the controller on 2 cores (bench/RESULTS.md)
DEVICE_CLOCK_SPIN_S = 0.0005
DRAIN_TIMEOUT_S = 1.0  # the longest wait for a pipelined read's reply at the end of a segment


@dataclass(frozen=True, eq=False)
class StreamPlan:
    """What will be streamed: path samples of the device's channels, all checked.

    time_s (N,) path time; positions (N, C) in path units, C = device axes in device-file order.
    """

    channels: tuple[str, ...]
    units: tuple[str, ...]
    time_s: np.ndarray
    positions: np.ndarray
    rate_hz: float
    limits: list[AxisLimits]

    @property
    def offsets_s(self) -> np.ndarray:
        """Deadline of each sample after the first, seconds (N,)."""
        return self.time_s - self.time_s[0]

    @classmethod
    def from_preflight(cls, report: Preflight) -> StreamPlan:
        """The samples of a pre-flight made with a device; raises LimitExceededError (the
        words `check` uses) when it found a limit exceeded."""
        if report.device is None:
            raise InputError("a stream plan needs a pre-flight made with the device")
        report.refuse()
        return cls(report.device.channels, tuple(lim.unit for lim in report.axis_limits),
                   report.time_s, report.positions, report.rate_hz,
                   list(report.axis_limits))  # fmt: skip


def plan_stream(
    path: Path,
    config: DeviceConfig,
    rate_hz: float | None = None,
    law: TimeLaw | None = None,
    curves: PathCurves | None = None,
) -> StreamPlan:
    """The pre-flight of `path` on `config` (every limit of path and device, the samples sent)
    as a plan; raises LimitExceededError (naming channel, kind, value, limit, time) before any
    motion. `law`: the time law (default the path's `timing:`)."""
    return StreamPlan.from_preflight(
        preflight(path, config, rate_hz=rate_hz, law=law, curves=curves)
    )


@dataclass
class StreamStatus:
    """A snapshot for a status line: phase, progress, measured rate, jitter, following error."""

    phase: str
    done: int
    total: int
    rate_hz: float
    jitter_ms: float
    following_error: float  # of the last read, the channel furthest from its goal
    missed: int
    following_unit: str = ""  # that channel's unit


@dataclass
class StreamStats:
    """Timing and error counts of a stream. Lists hold one value per sent sample (`read_s`: per
    successful feedback read)."""

    sent: int = 0
    skipped: int = 0
    late: int = 0
    reads: int = 0
    reads_left_out: int = 0  # pipelined feedback: due while the previous read was still out
    comm_errors: int = 0
    # stalls: the process did not run (the OS or the host), seen by the pacer while spinning
    stalls: int = 0
    stall_max_s: float = 0.0
    stall_total_s: float = 0.0
    missed_in_stalls: int = 0  # missed deadlines whose deadline passed during a stall
    missed_after_work: int = 0  # missed because the cycle before (send, read, log) overran
    #: of those, the ones where our own work took that cycle past the deadline (the device's
    #: send and read alone would not have; the rest: they did, or the cycle began late)
    missed_after_own_work: int = 0
    lateness_s: list[float] = field(default_factory=list)
    latency_s: list[float] = field(default_factory=list)
    read_s: list[float] = field(default_factory=list)  # duration of each feedback read
    send_time_s: list[float] = field(default_factory=list)
    planned_s: list[float] = field(default_factory=list)
    max_following_error: float = 0.0  # over all channels (see `following_max` for units)
    #: per channel the largest |following error| (`motionpath.devices.log.following_error`)
    following_max: dict[str, float] = field(default_factory=dict)
    rejoins: int = 0  # stalls after which the path was held and ramped back into
    rejoin_behind_s: float = 0.0  # how much later the path ran for the ramps (besides stalls)

    def rejoin_text(self, sent: int, total: int) -> str:
        """Why `sent` of `total` path samples went out after stalls: ` (the other 70 as a ramp
        back onto the path after a stall, the rest 365 ms later)`, or ""."""
        if not self.rejoins:
            return ""
        ramps = "a ramp" if self.rejoins == 1 else f"{self.rejoins} ramps"
        stalls = "a stall" if self.rejoins == 1 else "stalls"
        other = f"the other {total - sent} as " if total > sent else ""
        return (f" ({other}{ramps} back onto the path after {stalls}, the rest "
                f"{1e3 * self.rejoin_behind_s:.0f} ms later)")  # fmt: skip

    def following_text(self, units: dict[str, str]) -> str:
        """`max following error pan 0.268 deg, tilt 0.11 deg` (each channel in its unit), or
        that none was measured."""
        if not self.following_max:
            return "no following error measured"
        parts = [
            f"{name} {value:.4g} {units.get(name, '')}".rstrip()
            for name, value in self.following_max.items()
        ]
        return "max following error " + ", ".join(parts)

    def note_following(self, err: np.ndarray, channels: list[str]) -> None:
        """Keep the largest |following error| (C,) per channel and overall."""
        for name, e in zip(channels, err, strict=True):
            self.following_max[name] = max(self.following_max.get(name, 0.0), float(e))
        if err.size:
            self.max_following_error = max(self.max_following_error, float(err.max()))

    @property
    def missed_deadlines(self) -> int:
        """Cycles sent more than half a period late, plus samples skipped."""
        return self.late + self.skipped

    @property
    def missed_by_stream(self) -> int:
        """Missed deadlines not explained by a stall of the process."""
        return self.missed_deadlines - self.missed_in_stalls

    def period_error_s(self) -> np.ndarray:
        """|actual - planned| time between consecutive sends, (sent-1,)."""
        actual = np.diff(np.array(self.send_time_s))
        planned = np.diff(np.array(self.planned_s))
        return np.abs(actual - planned)

    def summary(self) -> dict[str, float]:
        def pct(values, q):
            return float(np.percentile(values, q)) if len(values) else 0.0

        pe = self.period_error_s()
        lat = np.array(self.latency_s)
        late = np.array(self.lateness_s)
        read = np.array(self.read_s)
        return {
            "sent": self.sent,
            "skipped": self.skipped,
            "late": self.late,
            "missed_deadlines": self.missed_deadlines,
            "missed_in_stalls": self.missed_in_stalls,
            "missed_after_work": self.missed_after_work,
            "missed_after_own_work": self.missed_after_own_work,
            "stalls": self.stalls,
            "stall_max_ms": 1e3 * self.stall_max_s,
            "stall_total_ms": 1e3 * self.stall_total_s,
            "reads": self.reads,
            "reads_left_out": self.reads_left_out,
            "comm_errors": self.comm_errors,
            "period_error_p50_ms": 1e3 * pct(pe, 50),
            "period_error_p99_ms": 1e3 * pct(pe, 99),
            "period_error_max_ms": 1e3 * float(pe.max()) if pe.size else 0.0,
            "lateness_p99_ms": 1e3 * pct(late, 99),
            "latency_p50_ms": 1e3 * pct(lat, 50),
            "latency_p99_ms": 1e3 * pct(lat, 99),
            "latency_max_ms": 1e3 * float(lat.max()) if lat.size else 0.0,
            "read_p50_ms": 1e3 * pct(read, 50),
            "read_p99_ms": 1e3 * pct(read, 99),
            "read_max_ms": 1e3 * float(read.max()) if read.size else 0.0,
            "max_following_error": self.max_following_error,
            "max_following_error_by_channel": dict(self.following_max),
            "rejoins": self.rejoins,
            "rejoin_behind_ms": 1e3 * self.rejoin_behind_s,
        }


@dataclass
class StreamResult:
    """How a stream ended: "completed" or "interrupted" (a fault raises instead)."""

    outcome: str
    stats: StreamStats
    path_samples_sent: int
    reason: str = ""  # why it was interrupted when nobody asked (e.g. the log failed)


class Streamer(PlanRunner):
    """Streams a checked `StreamPlan` to an (unopened) device; see the module docstring.

    `clock` is injected (tests pass `ManualClock`); `log` receives every command and measurement;
    `on_status` is called about every `status_interval_s` with a `StreamStatus`; `spin_s`
    overrides the device file's `spin_ms` (default DEFAULT_SPIN_S).
    """

    def __init__(
        self,
        device: Device,
        config: DeviceConfig,
        plan: StreamPlan,
        clock: Clock | None = None,
        log: StreamLog | None = None,
        on_status: Callable[[StreamStatus], None] | None = None,
        status_interval_s: float = 0.2,
        spin_s: float | None = None,
    ) -> None:
        device_clock = device.clock
        super().__init__(device, config, plan, clock or device_clock or MonotonicClock(), log)
        caps = device.capabilities
        if plan.rate_hz > caps.max_rate_hz:
            raise InputError(
                f"rate {plan.rate_hz:g} Hz is above what the device takes ({caps.max_rate_hz:g} Hz)"
            )
        self.on_status = on_status
        self.period_s = 1.0 / plan.rate_hz
        self.late_tolerance_s = 0.5 * self.period_s
        own = clock is None and device_clock is not None
        default_spin = DEVICE_CLOCK_SPIN_S if own else DEFAULT_SPIN_S
        spin = next(s for s in (spin_s, config.spin_s, default_spin) if s is not None)
        self.pacer = Pacer(self.clock, spin)
        self._spin_chosen = spin_s is not None or config.spin_s is not None
        self.stats = StreamStats()
        self.limits = plan.limits
        self._status_every = max(1, int(round(status_interval_s * plan.rate_hz)))
        self._following = config.following_thresholds()
        # pipelined feedback: (sample commanded before the read, sample index, read start time)
        self._awaiting: tuple[tuple[float, np.ndarray] | None, int, float] | None = None
        self._streak = 0
        self._cycle = 0
        self._io_s = 0.0  # the device's send and read time in the current cycle
        self._phase = "open"
        self._last_follow = 0.0
        self._follow_unit = ""
        self._prev: tuple[float, np.ndarray] | None = None  # (planned time, sample) one back
        self._last: tuple[float, np.ndarray] | None = None
        self._path_sent = 0
        self._life = DeviceRun(device, config, self.clock, log)
        self.reason = ""  # why an "interrupted" stream stopped, when not by request
        if log is not None:
            log.on_error = self._on_log_error
        self._rate_mark = (0.0, 0)
        device.prepare_stream(plan.rate_hz, self._event)
        device.use_limits(list(plan.limits))
        #: called once the device is open, before the approach, with the log's event writer
        #: (the session's real-time options)
        self.after_open: Callable[[Callable[[str], None]], None] | None = None

    # ----- the run ------------------------------------------------------------------------------

    def run(self) -> StreamResult:
        """Open, approach, stream, come to rest, close. Raises DeviceError on a fault.

        The cyclic garbage collector is paused meanwhile (`gc_paused`). Under SCHED_FIFO
        (`motionpath.devices.realtime`) the pacer spins only FIFO_SPIN_S before each deadline
        unless a spin was chosen: a FIFO thread that spins whole periods is throttled by the
        kernel for 50 ms a second (`sched_rt_runtime_us`), and one that sleeps wakes on time."""
        with gc_paused():
            return self._run()

    def _opened(self) -> None:
        """The device is open: the real-time options (`after_open`, e.g. SCHED_FIFO) take
        effect now, not while it opens: a driver that busy-waits for its first replies (the
        Dynamixel SDK pinging) under FIFO starves the kernel's tty worker on its core, and the
        servos seem not to answer."""
        if self.after_open is not None:
            self.after_open(self._event)
        if not self._spin_chosen and self.clock.spins and under_fifo():
            self.pacer.spin_s = FIFO_SPIN_S  # the scheduler wakes a FIFO thread on time

    def _run(self) -> StreamResult:
        outcome = self._life.run(self._body)
        return StreamResult(outcome, self.stats, self._path_sent, self.reason)

    def _body(self) -> str:
        self._opened()
        self.pacer.restart()  # the device is open now: deadlines from here
        self._approach()
        if not self._stop_requested:
            self._phase = "path"
            self._event("path start")
            idx = np.arange(self.plan.time_s.size)
            self._segment(self.plan.positions, self.plan.offsets_s, idx, interruptible=True)
        if self._stop_requested:
            self._decelerate()
            if self.log is not None and self.log.error is not None:
                self.reason = f"the log could not be written ({self.log.error})"
            return "interrupted"
        if self.device.finish():
            self._log_meas(self.device.read_positions(), -1)
        self._check_losses(final=True)
        if self.device.capabilities.feedback:  # "completed" means every axis got there
            cfg = self.config.approach
            self._phase = "end"
            self._settle(self.plan.positions[-1], cfg.tolerance, cfg.timeout_s, "the last sample")
        return "completed"

    def _on_log_error(self, exc: OSError) -> None:
        """The log failed (disk full, ...): come to a decelerated stop; what it holds stays."""
        self._stop_requested = True

    def _check_losses(self, final: bool = False) -> None:
        """Fault once more of the path's samples were skipped, or of the reads failed, than the
        device file's `max_missed_fraction` allows (checked as they happen, and at the end)."""
        allowed = self.config.max_missed_fraction
        st = self.stats
        # of the deadlines so far, at least the path's (a rejoin adds the cycles of its ramp)
        n = max(self.plan.time_s.size, st.sent + st.skipped)
        if st.skipped > allowed * n:
            raise DeviceError(
                f"{st.skipped} of {n} deadlines were missed (path samples skipped or held), "
                f"more than max_missed_fraction {allowed:g} allows: the move was not the one "
                "planned; the log's events say why (stalls of the host, slow cycles)"
            )
        tried = st.reads + st.comm_errors
        if (final or tried >= 20) and tried and st.comm_errors > allowed * tried:
            raise DeviceError(
                f"{st.comm_errors} of {tried} device transactions failed, more than "
                f"max_missed_fraction {allowed:g} allows"
            )

    @property
    def _t_start(self) -> float:
        return self._life.t_start

    def _event(self, text: str) -> None:
        self._life.event(text)

    # ----- phases -------------------------------------------------------------------------------

    def _approach(self) -> None:
        cfg = self.config.approach
        goal = self.plan.positions[0]
        if not self.device.capabilities.feedback:
            self._event("device reports no positions: approach skipped")
            return
        if not cfg.enabled:  # then the machine must already be at the first sample
            start = self._read_retrying()
            self._log_meas(start, -1)
            off = np.abs(start - goal)
            if np.any(off > cfg.tolerance):
                c = int(np.argmax(off))
                lim = self.limits[c]
                raise LimitExceededError(
                    f"approach is off but {lim.channel} is at {start[c]:g} {lim.unit}, "
                    f"{off[c]:g} {lim.unit} from the first sample {goal[c]:g} {lim.unit} "
                    f"(tolerance {cfg.tolerance:g}): its first send would be a jump; move it "
                    "there or turn the approach on; nothing was moved"
                )
            self._event("approach disabled: the machine is at the first sample")
            self.pacer.restart()  # the path's deadlines from now, after this read
            self._last = (self.pacer.t0, start)
            return
        self._phase = "approach"
        start = self._read_retrying()
        self._log_meas(start, -1)
        for c, lim in enumerate(self.limits):
            if lim.position is None:
                continue
            slack = 1e-9 * (lim.position[1] - lim.position[0])  # unit conversion rounding
            if not lim.position[0] - slack <= start[c] <= lim.position[1] + slack:
                raise LimitExceededError(
                    f"{lim.channel} is at {start[c]:g} {lim.unit}, outside its "
                    f"{lim.position_source} limits [{lim.position[0]:g}, {lim.position[1]:g}]; "
                    "move it inside first"
                )
        self._last = (self.pacer.t0, start)
        if self.device.moves_to_start and np.max(np.abs(goal - start)) > 1e-9:
            self._event("approach: the device moves itself")
            self.device.approach(
                goal, cfg.speed_fraction, self.limits, lambda: self._stop_requested
            )
            if self._stop_requested:
                return
            self._last = (self.pacer.t0, goal)
        elif np.max(np.abs(goal - start)) > 1e-9:
            traj = plan_move(start, goal, self.limits, self.plan.rate_hz, cfg.speed_fraction)
            times = np.arange(traj.shape[0]) * self.period_s
            check_trajectory("approach move", times, traj, self.limits)
            self._event(f"approach: {traj.shape[0]} samples, {times[-1]:.3f} s")
            # row 0 is where the machine already is
            rows = traj[1:]
            offsets = times[1:]
            self._segment(rows, offsets, np.full(rows.shape[0], -1), interruptible=True)
            if self._stop_requested:
                return
        self._settle(goal, cfg.tolerance, cfg.timeout_s)
        self._event("approach done")

    def _settle(
        self, goal: np.ndarray, tolerance: float, timeout_s: float, what: str = "approach"
    ) -> None:
        """Wait (reading every period) until every axis is within `tolerance` of `goal`."""
        started = self.clock.now()
        while True:
            meas = self._read_retrying()
            self._log_meas(meas, -1)
            err = np.abs(meas - goal)
            if np.all(err <= tolerance):
                break
            if self.clock.now() - started > timeout_s:
                c = int(np.argmax(err))
                lim = self.limits[c]
                where, target = ("approach: ", "") if what == "approach" else ("", f"{what} ")
                raise DeviceError(
                    f"{where}{lim.channel} did not reach {target}{goal[c]:g} {lim.unit} within "
                    f"{timeout_s:g} s (it is at {meas[c]:g} {lim.unit}, tolerance "
                    f"{tolerance:g}): the stream did not complete"
                )
            if self._stop_requested:
                return
            self.clock.sleep(self.period_s)
        # the path's first deadline is one period after now
        self.pacer.restart(self.clock.now() + self.period_s)

    def _decelerate(self) -> None:
        self._phase = "stopping"
        if self.device.stops_itself:
            self._event("stop requested: the device decelerates itself")
            self.device.decelerate()
            with contextlib.suppress(DeviceError):
                self._log_meas(self.device.read_positions(), -1)
            return
        if self._last is None:
            return
        t1, x1 = self._last
        if self._prev is not None and t1 > self._prev[0]:
            t0, x0 = self._prev
            velocity = (x1 - x0) / (t1 - t0)
        else:
            velocity = np.zeros_like(x1)
        self._event("stop requested: decelerating")
        rows = plan_stop(x1, velocity, self.limits, self.plan.rate_hz)
        offsets = (np.arange(rows.shape[0]) + 1) * self.period_s
        self.pacer.restart(self.clock.now())
        self._segment(rows, offsets, np.full(rows.shape[0], -1), interruptible=False)

    # ----- the paced loop -----------------------------------------------------------------------

    def _segment(
        self, rows: np.ndarray, offsets: np.ndarray, samples: np.ndarray, interruptible: bool
    ) -> None:
        """Send rows (M, C) at pacer.t0 + offsets (M,), one per deadline; late cycles skip ahead
        to the sample due now instead of bursting. Returns early on a stop request."""
        n = rows.shape[0]
        every = self.config.feedback_every
        pipelined = bool(every) and self.device.pipelined_feedback
        idle = self._collect if pipelined else None
        k = 0
        pos_s = np.where(samples >= 0, samples, np.nan).astype(float)  # path position per row
        work_began, self._io_s = self.clock.now(), 0.0
        while k < n:
            work_s, io_s = self.clock.now() - work_began, self._io_s
            now = self.pacer.wait_until(offsets[k], idle)
            work_began, self._io_s = now, 0.0
            due = self.pacer.due_index(offsets, k, now)
            skipped = due - k
            self.stats.skipped += skipped
            stalled = skipped >= REJOIN_AFTER and (skipped + 1) * self.period_s >= REJOIN_AFTER_S
            if stalled and np.isfinite(pos_s[k]):  # held: ramp back in
                self._check_losses()
                self._missed(skipped, False, work_s, io_s)
                grid_s = self.pacer.t0 + float(offsets[due])  # keep the deadlines' grid
                rows, offsets, samples, pos_s = self._rejoin(pos_s, k, grid_s)
                n, k = rows.shape[0], 0
                continue
            k = due
            lateness = now - (self.pacer.t0 + offsets[k])
            late = bool(lateness > self.late_tolerance_s)
            self.stats.late += late
            self.stats.lateness_s.append(max(0.0, lateness))
            if skipped or late:
                self._missed(skipped, late, work_s, io_s)
            previous = self._last
            if self._send(rows[k], int(samples[k]), float(offsets[k])):
                if samples[k] >= 0:
                    self._path_sent += 1
            self._cycle += 1
            if every and self._cycle % every == 0:
                if pipelined:
                    self._request(previous, int(samples[k]))
                else:
                    self._feedback(previous, int(samples[k]))
            if self.on_status is not None and self._cycle % self._status_every == 0:
                self._report(int(k), n)
            if interruptible and self._stop_requested:
                break
            k += 1
        if pipelined:
            self._drain()
        self._take_stalls()
        if k < n:
            return  # stopped early
        # keep the timebase continuous: the next segment starts one period after this one
        self.pacer.restart(self.pacer.t0 + float(offsets[-1]) + self.period_s)

    def _rejoin(self, pos_s: np.ndarray, k: int, grid_s: float):
        """After a stall made rows k.. late, the machine holds the goal before row k: ramp back
        onto the path from there within the limits (`motionpath.devices.rejoin`) instead of
        jumping to the row due now. pos_s: each row's path position in samples (NaN: not the
        path). Returns the new (rows, offsets, samples, pos_s), the first row one period after
        grid_s (the deadline just passed, so the deadlines stay on their grid)."""
        held_s = pos_s[k - 1] if k > 0 and np.isfinite(pos_s[k - 1]) else pos_s[k]
        held = self._last[1] if self._last is not None else None
        rej = plan_rejoin(self.plan.positions, float(held_s), self.limits, self.period_s, held)
        st = self.stats
        st.rejoins += 1
        st.rejoin_behind_s += rej.behind_s
        self._event(
            f"rejoin: the machine held sample {held_s:.6g} while the timeline ran on; ramped back "
            f"onto the path in {rej.ramp} cycles within the limits; the rest of the path runs "
            f"{1e3 * rej.behind_s:.1f} ms later than planned besides the stall"
        )
        whole = np.abs(rej.s - np.round(rej.s)) < 1e-9
        samples = np.where(whole, np.round(rej.s), -1).astype(int)
        # after the ramp the rows are the path itself, at the held fractional offset when a
        # ramp was cut short: each is the path's sample at or before it
        after = np.arange(rej.s.size) >= rej.ramp
        samples = np.where(after & ~whole, np.floor(rej.s), samples).astype(int)
        self.pacer.restart(grid_s)
        return rej.rows, np.arange(1, rej.rows.shape[0] + 1) * self.period_s, samples, rej.s

    def _missed(self, skipped: int, late: bool, work_s: float, io_s: float) -> None:
        """Count a missed deadline by its cause and log it: a stall of the process seen by the
        pacer, the cycle before (`work_s`: from its wake-up to the next wait, `io_s` of it in
        the device's send and read) running past this deadline, else a late wake (slow idle
        work, or a sleep that returned late)."""
        pacer, st = self.pacer, self.stats
        self._take_stalls()
        what = "; ".join(
            part
            for part in (
                f"{plural(skipped, 'deadline')} missed" if skipped else "",
                "sent late" * late,
            )
            if part
        )
        if pacer.woke_from_stall:
            st.missed_in_stalls += skipped + late
            began, duration_s = pacer.last_stall
            self._event(
                f"stall: the process did not run for {1e3 * duration_s:.2f} ms from "
                f"t={began - self._t_start:.6f} (held up by the OS or the host, not the device); "
                f"{what}"
            )
        elif pacer.entered_late:
            st.missed_after_work += skipped + late
            send = f"; its send {1e3 * st.latency_s[-1]:.2f} ms" if st.latency_s else ""
            # the time the cycle had from its wake-up to this deadline: without our own work
            # it would have ended io_s after that wake-up
            available_s = work_s - pacer.overran_s
            if available_s <= 0.0:
                share = f"it began {1e3 * -available_s:.2f} ms past this deadline already"
            elif io_s >= available_s:
                share = (f"the device's send and read {1e3 * io_s:.2f} ms of it, past the "
                         "deadline alone")  # fmt: skip
            else:
                st.missed_after_own_work += skipped + late
                share = (f"our own work {1e3 * (work_s - io_s):.2f} ms of it, the device's send "
                         f"and read {1e3 * io_s:.2f} ms")  # fmt: skip
            self._event(
                f"slow cycle: the cycle before took {1e3 * work_s:.2f} ms ({share}){send}; {what}"
            )
        elif pacer.longest_idle_s > pacer.overslept_s:
            self._event(
                f"late wake: collecting a reply took {1e3 * pacer.longest_idle_s:.2f} ms; {what}"
            )
        else:
            self._event(
                f"late wake: the sleep before the spin returned {1e3 * pacer.overslept_s:.2f} ms "
                f"late (the OS's timer; a longer spin_ms spins instead); {what}"
            )

    def _take_stalls(self) -> None:
        st, pacer = self.stats, self.pacer
        st.stalls, st.stall_max_s = pacer.stall_count, pacer.stall_max_s
        st.stall_total_s = pacer.stall_total_s

    def _send(self, row: np.ndarray, sample_index: int, planned_s: float) -> bool:
        check_position(row, self.limits)
        t_send = self.clock.now()
        if not self._tolerating(self.device.send, row)[0]:
            return False
        t_done = self.clock.now()  # no reset of the failure streak: a write proves nothing
        self._io_s += t_done - t_send
        st = self.stats
        st.sent += 1
        st.latency_s.append(t_done - t_send)
        st.send_time_s.append(t_send)
        st.planned_s.append(self.pacer.t0 + planned_s)
        if self.log is not None:
            self.log.command(t_send - self._t_start, sample_index, row)
        planned_abs = self.pacer.t0 + planned_s
        self._prev, self._last = self._last, (planned_abs, row)
        return True

    def _feedback(self, previous: tuple[float, np.ndarray] | None, sample_index: int) -> None:
        """Read positions (blocking), then `_measured`."""
        t_read = self.clock.now()
        done, meas = self._tolerating(self.device.read_positions)
        self._io_s += self.clock.now() - t_read
        if done:
            self._measured(meas, previous, sample_index, t_read)

    def _request(self, previous: tuple[float, np.ndarray] | None, sample_index: int) -> None:
        """Pipelined feedback: start a read now, collected by `_collect` while waiting for the
        next deadlines. One read at a time: while one is out, a due read is left out."""
        if self._awaiting is not None:
            self._collect()  # a reply that came within the pacer's guard before the send
        if self._awaiting is not None:
            self.stats.reads_left_out += 1
            return
        t_read = self.clock.now()
        done, sent = self._tolerating(self.device.request_positions)
        self._io_s += self.clock.now() - t_read
        if not done:
            return
        if sent is False:  # the device holds reads back (a late reply may still come)
            self.stats.reads_left_out += 1
            return
        self._awaiting = (previous, sample_index, t_read)

    def _collect(self) -> bool:
        """The pacer's idle work: take the reply of the read out, once it is all here. Returns
        whether a read is still out."""
        if self._awaiting is None:
            return False
        t_poll = self.clock.now()
        try:
            meas = self.device.poll_positions()
        except TransientDeviceError as exc:
            self._awaiting = None
            self._transient(exc)
            return False
        finally:
            self._io_s += self.clock.now() - t_poll  # (in a wait: not this cycle's, reset)
        if meas is not None:
            previous, sample_index, t_read = self._awaiting
            self._awaiting = None
            self._measured(meas, previous, sample_index, t_read)
        return self._awaiting is not None

    def _drain(self) -> None:
        """Wait for the read still out (the device's own reply timeout ends it; else dropped
        after DRAIN_TIMEOUT_S)."""
        started = self.clock.now()
        while self._awaiting is not None:
            self._collect()
            if self._awaiting is not None and self.clock.now() - started > DRAIN_TIMEOUT_S:
                self._awaiting = None
                self._event("a pipelined read got no reply: dropped")

    def _measured(
        self,
        meas: np.ndarray,
        previous: tuple[float, np.ndarray] | None,
        sample_index: int,
        t_read: float,
    ) -> None:
        """Log a measurement; trip when an axis is further than its threshold from the sample
        commanded one cycle before the read (the device has had a period to get there)."""
        self.stats.read_s.append(self.clock.now() - t_read)
        failed_before, self._streak = self._streak, 0
        self.stats.reads += 1
        self._log_meas(meas, sample_index)
        if previous is None:
            return
        signed = following_error(meas, previous[1])
        if self.log is not None:
            self.log.following(self.clock.now() - self._t_start, sample_index, signed)
        err = np.abs(signed)
        self._last_follow = float(err.max()) if err.size else 0.0
        self._follow_unit = self.limits[int(np.argmax(err))].unit if err.size else ""
        self.stats.note_following(err, [lim.channel for lim in self.limits])
        after = f"; this read came after {failed_before} failed ones" if failed_before else ""
        fault = following_fault(meas, previous[1], self._following, self.limits, after)
        if fault is not None:
            raise fault

    def _read_retrying(self) -> np.ndarray:
        while True:
            try:
                meas = self.device.read_positions()
            except TransientDeviceError as exc:
                self._transient(exc)
                continue
            self._streak = 0
            self.stats.reads += 1
            return np.asarray(meas, dtype=float)

    def _tolerating(self, transaction: Callable[..., Any], *args: Any) -> tuple[bool, Any]:
        """(True, `transaction(*args)`), or (False, None) after a TransientDeviceError, which
        counts towards `max_comm_errors` in a row (`_transient`)."""
        try:
            return True, transaction(*args)
        except TransientDeviceError as exc:
            self._transient(exc)
            return False, None

    def _transient(self, exc: TransientDeviceError) -> None:
        self.stats.comm_errors += 1
        self._streak += 1
        limit = self.config.max_comm_errors
        self._event(f"communication error {self._streak}/{limit}: {exc}")
        if self._streak >= limit:
            raise DeviceError(
                f"{self._streak} device transactions failed in a row (max_comm_errors "
                f"{limit}); last: {exc}"
            ) from exc

    def _log_meas(self, meas: np.ndarray, sample_index: int) -> None:
        if self.log is not None:
            self.log.measure(self.clock.now() - self._t_start, sample_index, meas)

    def _report(self, k: int, n: int) -> None:
        now = self.clock.now()
        t_mark, sent_mark = self._rate_mark
        rate = (self.stats.sent - sent_mark) / (now - t_mark) if now > t_mark else 0.0
        self._rate_mark = (now, self.stats.sent)
        recent = self.stats.lateness_s[-self._status_every :]
        jitter_ms = 1e3 * float(np.max(recent)) if recent else 0.0
        self.on_status(
            StreamStatus(
                self._phase,
                k + 1,
                n,
                rate,
                jitter_ms,
                self._last_follow,
                self.stats.missed_deadlines,
                self._follow_unit,
            )
        )


@contextlib.contextmanager
def gc_paused() -> Iterator[None]:
    """Collect once, then keep Python's cyclic garbage collector off until the end: its passes
    over a grown heap took 0.7 ms and more in the middle of 1 kHz cycles (bench/RESULTS.md).
    The loop frees its objects by reference counting; cycles wait for the end."""
    was_enabled = gc.isenabled()
    gc.collect(1)  # the young generations: a full pass over a big heap costs ~0.1 s
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()
