"""Recording a move taught by hand: what `motionpath record` does, as a library.

    from motionpath.devices.record import record_take
    from motionpath.io.devicefile import load_device_file

    done = record_take(load_device_file("configs/devices/sim-pan-tilt.yaml"), duration_s=8)
    done.take            # a motionpath.model.take.Take: t (s from the start) and positions

The device is opened as for a stream, then made safe to move by hand where it can be (its
`teach_mode`: Dynamixel servos with the torque off, a UR arm in teach mode); a device that
cannot be moved by hand and measured (no feedback, or positions that are only its own commands:
FreeD, Maestro, GRBL, DFMoco) is refused before anything is opened, with the reason. Its measured
positions are then read on absolute deadlines at `rate_hz`: from the start (`start()` true, e.g.
Enter; at once by default) until `duration_s` has passed, `should_stop()` is true (Enter) or a
stop is requested (Ctrl-C, SIGTERM). Each sample's time is the middle of its read, so the take's
times are what was measured, jitter and all; a failed read is a dropped sample (up to the device
file's `max_comm_errors` in a row, then it is a fault). Before the start the positions are read
too (the operator sees them; a UR arm's watchdog is fed). At the end the device holds where the
hand left it (`end_teach`: Dynamixel goal := present position, then torque on), and is then left
as its file's `on_end` says; on a fault, as `on_fault` says (hold: held where it is first).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from motionpath.devices.base import Device, TransientDeviceError
from motionpath.devices.lifecycle import DeviceRun, stop_on_signals
from motionpath.devices.pacing import Clock, MonotonicClock, Pacer
from motionpath.devices.registry import create_device, resolve_port
from motionpath.errors import DeviceError, InputError
from motionpath.model.device import DeviceConfig, StopMode
from motionpath.model.take import Take
from motionpath.model.text import plural

#: The default rate of a recording: hand motion has nothing above ~10 Hz.
RECORD_RATE_HZ = 100.0
#: The operator's status is updated this often (s).
STATUS_EVERY_S = 0.1
#: What can be taught, for the refusal's message.
TEACHABLE = "Dynamixel servos (torque off) and UR arms (teach mode)"


@dataclass(frozen=True)
class RecordStatus:
    """For a status line: "ready" (free to move, not recording yet) or "recording", for how
    long, how many samples, where the machine is (axes,), and what went missing."""

    phase: str
    elapsed_s: float
    samples: int
    position: np.ndarray
    missed: int
    failed_reads: int


@dataclass(frozen=True, eq=False)
class RecordResult:
    """How a recording ended: the take, "completed" (its duration), "stopped" (a stop asked
    for) or "no samples"; where the machine was held at the end (None: not known); deadlines
    missed and reads failed (both dropped samples)."""

    take: Take
    outcome: str
    held: np.ndarray | None
    missed: int
    failed_reads: int
    label: str
    teach_mode: str
    events: list[str] = field(default_factory=list)


def check_teachable(config: DeviceConfig) -> Device:
    """The driver for `config` (constructed, not opened) if it can be taught by hand; else the
    device file's error at its `driver:`, saying why."""
    from motionpath.devices.session import check_device

    driver = check_device(config)
    if driver.teach_mode is None:
        raise config.error(
            "driver",
            f"cannot record a move by hand on {config.name or 'this device'} "
            f"({config.driver}): {driver.teach_refusal()}; `motionpath record` needs a "
            f"machine that can be moved by hand and measures where it is: {TEACHABLE}",
        )
    return driver


class Recorder:
    """Reads an unopened `device` (its config `config`) at `rate_hz` while it is taught by
    hand; see the module docstring. `request_stop()` ends it from a signal handler."""

    def __init__(
        self,
        device: Device,
        config: DeviceConfig,
        rate_hz: float,
        *,
        duration_s: float | None = None,
        clock: Clock | None = None,
        on_status: Callable[[RecordStatus], None] | None = None,
        start: Callable[[], bool] | None = None,
        should_stop: Callable[[], bool] | None = None,
        label: str = "",
    ) -> None:
        if not 0 < rate_hz <= device.capabilities.max_rate_hz:
            raise InputError(
                f"a recording rate of {rate_hz:g} Hz: the {config.driver} driver reads at up "
                f"to {device.capabilities.max_rate_hz:g} Hz"
            )
        if duration_s is not None and not duration_s > 0:
            raise InputError(f"a recording's duration must be positive, got {duration_s:g} s")
        self.device = device
        self.config = config
        self.rate_hz = float(rate_hz)
        self.duration_s = duration_s
        self.clock = clock or MonotonicClock()
        self.on_status = on_status
        self.start = start or (lambda: True)
        self.should_stop = should_stop or (lambda: False)
        self.label = label
        self.events: list[str] = []
        self._stop = False
        self._times: list[float] = []
        self._rows: list[np.ndarray] = []
        self.missed = 0
        self.failed_reads = 0
        self.held: np.ndarray | None = None

    def request_stop(self) -> None:
        self._stop = True

    def take(self) -> Take:
        """What has been recorded so far."""
        values = np.array(self._rows, dtype=float).reshape(-1, len(self.config.axes))
        return Take(
            channels=self.config.channels,
            units=tuple(a.unit for a in self.config.axes),
            time_s=np.array(self._times, dtype=float),
            values=values,
            rate_hz=self.rate_hz,
            meta={"device": self.label, "teach": self.device.teach_mode or ""},
        )

    def run(self) -> RecordResult:
        """Open, teach, record, hold and close. A DeviceError carries what was recorded up to
        the fault as its `take`."""
        run = DeviceRun(self.device, self.config, self.clock, None)
        self.device.prepare_stream(self.rate_hz, self.events.append)
        try:
            outcome = run.run(self._body)
        except DeviceError as exc:
            exc.take = self.take()  # type: ignore[attr-defined]
            raise
        take = self.take()
        if not take.size:
            outcome = "no samples"
        return RecordResult(take, outcome, self.held, self.missed, self.failed_reads,
                            self.label, self.device.teach_mode or "", self.events)  # fmt: skip

    def _body(self) -> str:
        device = self.device
        device.begin_teach()
        try:
            outcome = self._loop()
        except BaseException:
            if self.config.on_fault is StopMode.HOLD:  # hold where it is, as on_fault says
                with contextlib.suppress(Exception):
                    self.held = device.end_teach()
            raise
        self.held = device.end_teach()
        return outcome

    def _loop(self) -> str:
        period = 1.0 / self.rate_hz
        spin = self.config.spin_s if self.config.spin_s is not None else 0.002
        pacer = Pacer(self.clock, spin_s=spin)
        k, in_row = 0, 0
        t_start: float | None = None
        next_status = -math.inf
        position = np.full(len(self.config.axes), np.nan)
        while True:
            pacer.wait_until(k * period)
            if self._stop:
                return "stopped"
            before = self.clock.now()
            try:
                measured = self.device.read_positions()
            except TransientDeviceError as exc:
                self.failed_reads += 1
                in_row += 1
                if in_row > self.config.max_comm_errors:
                    raise DeviceError(
                        f"{plural(in_row, 'read')} failed in a row (max_comm_errors "
                        f"{self.config.max_comm_errors}): {exc}"
                    ) from exc
                measured = None
            else:
                in_row = 0
            after = self.clock.now()
            at = 0.5 * (before + after)
            if t_start is None and self.start():
                t_start = at
            if measured is not None:
                position = np.asarray(measured, dtype=float)
                if t_start is not None:
                    self._times.append(at - t_start)
                    self._rows.append(position.copy())
            elapsed = 0.0 if t_start is None else at - t_start
            if self.duration_s is not None and t_start is not None and elapsed >= self.duration_s:
                return "completed"
            if self.should_stop():
                return "stopped"
            if self.on_status is not None and after >= next_status:
                next_status = after + STATUS_EVERY_S
                self.on_status(RecordStatus("ready" if t_start is None else "recording",
                                            elapsed, len(self._times), position, self.missed,
                                            self.failed_reads))  # fmt: skip
            due = math.floor((self.clock.now() - pacer.t0) / period)
            if due > k + 1:  # deadlines passed meanwhile: skipped, not read in a burst
                self.missed += due - k - 1
                k = due
            else:
                k += 1


def record_take(
    config: DeviceConfig,
    *,
    rate_hz: float | None = None,
    duration_s: float | None = None,
    clock: Clock | None = None,
    on_status: Callable[[RecordStatus], None] | None = None,
    start: Callable[[], bool] | None = None,
    should_stop: Callable[[], bool] | None = None,
    notify: Callable[[str], None] | None = None,
    sim_options: list[str] | None = None,
    faults: str | None = None,
) -> RecordResult:
    """Check that the device can be taught, connect (a `sim:NAME` port starts its simulator,
    with `sim_options` and `faults`), record, and leave it as its file says; see the module
    docstring. Raises PathFileError (a device that cannot be taught), InputError or
    DeviceError (a fault: the device was stopped as `on_fault` says)."""
    check_teachable(config)
    port = config.port or ""
    if (sim_options or faults) and not port.startswith("sim:"):
        raise InputError(f"simulator options are for a sim: port, but the port is {port!r}")
    rate = float(rate_hz or RECORD_RATE_HZ)
    with contextlib.ExitStack() as stack:
        used = resolve_port(config, stack, faults, notify, options=sim_options)
        device = create_device(used)
        label = f"{config.name} ({config.driver} on {used.port})"
        recorder = Recorder(device, used, rate, duration_s=duration_s, clock=clock,
                            on_status=on_status, start=start, should_stop=should_stop,
                            label=label)  # fmt: skip
        with stop_on_signals(recorder):
            return recorder.run()
