"""The skeleton every way of driving a device shares: open, run, come to rest, log, close.

    run = DeviceRun(device, config, clock, log)
    outcome = run.run(body)        # body() -> "completed" | "interrupted"; raises on a fault

On the way out the device is left as the device file says: `on_end` after a run that returned,
`on_fault` at once after any exception (which is re-raised), and it is always closed. The log
gets the events and its end line either way. `PlanRunner` is the base of the runners, and
`stop_on_signals` turns SIGINT, SIGTERM and SIGHUP into a stop request of whatever is running.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator
from typing import Any, Protocol

from motionpath.devices.base import Device
from motionpath.devices.log import StreamLog
from motionpath.devices.pacing import Clock
from motionpath.errors import InputError
from motionpath.model.device import DeviceConfig, StopMode


class DeviceRun:
    """Runs a body on an (unopened) device; `event(text)` logs at the time since open."""

    def __init__(
        self, device: Device, config: DeviceConfig, clock: Clock, log: StreamLog | None
    ) -> None:
        self.device = device
        self.config = config
        self.clock = clock
        self.log = log
        self.t_start = clock.now()

    def event(self, text: str) -> None:
        if self.log is not None and not self.log.closed:
            self.log.event(f"t={self.clock.now() - self.t_start:.6f} {text}")

    def safe_stop(self, mode: StopMode) -> None:
        with contextlib.suppress(Exception):
            self.device.stop(mode)

    def run(
        self,
        body: Callable[[], str],
        opened: str = "device open",
        on_fault: Callable[[], None] | None = None,
    ) -> str:
        """Open the device, log `opened`, run `body` (its outcome is returned), stop as the
        device file says and close; `on_fault` logs more before a fault is re-raised."""
        try:
            self.t_start = self.clock.now()  # t=0: the device is asked to open (its own events
            self.device.open()  # while opening, e.g. UR's "connected", come before "device open")
            self.event(opened)
            outcome = body()
            self.safe_stop(self.config.on_end)
            self.event(f"at rest; device left {self.config.on_end.value}")
            if self.log is not None:
                self.log.close(outcome)
            return outcome
        except BaseException as exc:
            self.safe_stop(self.config.on_fault)
            if self.log is not None:
                self.event(f"stopped at once; device left {self.config.on_fault.value}")
                if on_fault is not None:
                    on_fault()
                self.log.close(f"fault: {exc}")
            raise
        finally:
            with contextlib.suppress(Exception):
                self.device.close()


class Stoppable(Protocol):
    def request_stop(self) -> None: ...


class PlanRunner:
    """What the runners (a stream, a frame run) share: the device, its file, a plan of the
    device's channels (its `channels` must be the device's axes), the clock and the log; and the
    stop flag, set by `request_stop()`, which the runner's loops look for in `_stop_requested`."""

    _stop_requested = False

    def __init__(
        self, device: Device, config: DeviceConfig, plan: Any, clock: Clock, log: StreamLog | None
    ) -> None:
        if tuple(device.axes) != plan.channels:
            raise InputError(f"device axes {device.axes} do not match the plan {plan.channels}")
        self.device = device
        self.config = config
        self.plan = plan
        self.clock = clock
        self.log = log

    def request_stop(self) -> None:
        """Ask for a controlled stop (safe to call from a signal handler or another thread)."""
        self._stop_requested = True

    @property
    def stop_requested(self) -> bool:
        return self._stop_requested


#: The signals that ask a run to stop instead of killing it: Ctrl-C, `kill`, and a dropped
#: terminal or ssh session (which would otherwise end the process mid-move).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextlib.contextmanager
def stop_on_signals(runner: Stoppable) -> Iterator[None]:
    """While inside, STOP_SIGNALS request a controlled stop instead of killing the loop."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}

    def handler(_signum, _frame) -> None:
        runner.request_stop()

    for sig in STOP_SIGNALS:
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
