"""`loopback`: an in-memory device, a real driver (like python-can's virtual bus).

It keeps the commanded positions in device units (through each axis map, so conversions are
exercised) and reports them back as measurements, optionally a few samples late. `--dry-run`
streams to it; tests use it with a fake clock. Settings (all optional):

- ``start``: {channel: value} where the axes are at open (default 0, clipped into the limits)
- ``lag_samples``: measurements trail the commands by this many sends (default 0)
- ``fail_after_sends``: once this many samples were sent, every send and read raises `fail_kind`
- ``fail_kind``: "hardware" (DeviceError), "timeout" (TransientTimeoutError, retryable) or
  "gone" (DeviceError, port vanished); default "hardware"
"""

from __future__ import annotations

from collections import deque

import numpy as np

from motionpath.devices.base import Capabilities, TransientTimeoutError
from motionpath.devices.drivers.configured import ConfiguredDevice
from motionpath.errors import DeviceError
from motionpath.model.device import DeviceConfig, StopMode

FAIL_KINDS = ("hardware", "timeout", "gone")


class LoopbackDevice(ConfiguredDevice):
    """See the module docstring. `sent` holds every commanded sample (path units, (axes,))."""

    CAPABILITIES = Capabilities(native_rate_hz=None, max_rate_hz=1e6, feedback=True)

    def teach_refusal(self) -> str:
        return "the loopback device only echoes what it was sent: there is nothing to move"

    def __init__(self, config: DeviceConfig) -> None:
        super().__init__(config)
        s = config.settings
        self.lag_samples = int(s.get("lag_samples", 0))
        self.fail_after_sends = s.get("fail_after_sends")
        self.fail_kind = s.get("fail_kind", "hardware")
        if self.fail_kind not in FAIL_KINDS:
            raise config.setting_error("fail_kind", f"one of {', '.join(FAIL_KINDS)}")
        start = s.get("start", {}) or {}
        unknown = set(start) - set(config.channels)
        if unknown:
            raise config.setting_error("start", f"unknown channels {sorted(unknown)}")
        self._raw = self.to_device(self.start_positions(start))
        self._history: deque[np.ndarray] = deque([self._raw.copy()], maxlen=self.lag_samples + 1)
        self.sent: list[np.ndarray] = []
        self.is_open = False
        self.stopped_with: StopMode | None = None

    def open(self) -> None:
        self.is_open = True
        self.stopped_with = None

    def _check_open(self) -> None:
        if not self.is_open:
            raise DeviceError("loopback device is not open")

    def read_positions(self) -> np.ndarray:
        self._check_open()
        if self.fail_after_sends is not None and len(self.sent) >= int(self.fail_after_sends):
            self._fail()
        return self.from_device(self._history[0])

    def send(self, position: np.ndarray) -> None:
        self._check_open()
        if self.fail_after_sends is not None and len(self.sent) >= int(self.fail_after_sends):
            self._fail()
        position = np.asarray(position, dtype=float)
        self._raw = self.to_device(position)
        self._history.append(self._raw.copy())
        self.sent.append(position.copy())

    def _fail(self) -> None:
        if self.fail_kind == "timeout":
            raise TransientTimeoutError("loopback: no reply (injected timeout)")
        if self.fail_kind == "gone":
            self.is_open = False
            raise DeviceError("loopback: the port is gone (injected)")
        raise DeviceError("loopback: hardware error (injected)")

    def stop(self, mode: StopMode) -> None:
        self.stopped_with = StopMode(mode)

    def close(self) -> None:
        self.is_open = False
