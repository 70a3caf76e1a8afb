"""`maestro`: Pololu Maestro hobby-servo controllers, compact serial protocol (Pololu 0J40 5.e).

Each axis is a servo channel (`axis: 0` ...). The axis map converts the path value into a pulse
width in microseconds: ``pulse_us = zero + scale * value``; 1000-2000 us over -90..90 deg is
``scale: 5.555556, zero: 1500``. On the wire targets are quarter-microseconds (1500 us = 6000).

Each sample is one "set multiple targets" (0x9F) when the channels are consecutive, else one
0x84 per channel: write-only, it never waits for the device. `read_positions` asks 0x90 per
channel plus the error register (0xA1): these are the pulse widths the Maestro is driving
(after its own speed/acceleration limits), not a measurement: hobby servos report nothing.

Settings (all optional):

- ``baud``: 115200 (ignored on the USB command port; the TTL port detects it)
- ``device_number``: use the Pololu protocol (0xAA, device, command) for a daisy chain
- ``speed``, ``acceleration``: Maestro units (0.25 us / 10 ms, and per 80 ms), sent at open;
  default 0 (unlimited: the streamer shapes the motion)
- ``pulse_range_us``: [min, max] the servos accept (default [992, 2000], the Maestro's default
  channel range; the device clamps outside it, so we refuse instead)
- ``start``: {channel: value} where a servo that is off at open is switched on (default 0,
  clipped into the axis limits). A servo jumps there at its own speed: start near it.
- ``reply_timeout_s``: how long a position reply may take (default 0.2)

`stop(torque_off)` turns the pulses off (servos go limp); `stop(hold)` keeps the last targets.
"""

from __future__ import annotations

import contextlib

import numpy as np

from motionpath.devices.base import Capabilities, TransientDeviceError, TransientTimeoutError
from motionpath.devices.drivers.serialio import SerialDevice, link_errors, read_exactly
from motionpath.errors import DeviceError
from motionpath.model.device import DeviceConfig, StopMode
from motionpath.model.text import plural

SET_TARGET = 0x84
SET_SPEED = 0x87
SET_ACCELERATION = 0x89
SET_MULTIPLE_TARGETS = 0x9F
GET_POSITION = 0x90
GET_ERRORS = 0xA1
QUARTER_US_PER_US = 4
#: Error register bits (Pololu 0J40 section 4.e); bits 0-5 are serial errors: one lost command.
ERROR_BITS = {
    0: "serial signal error",
    1: "serial overrun error",
    2: "serial receive buffer full",
    3: "serial CRC error",
    4: "serial protocol error (a byte was lost or garbled)",
    5: "serial timeout error",
    6: "script stack error",
    7: "script call stack error",
    8: "script program counter error",
}
SERIAL_ERROR_MASK = 0x3F


def us_to_quarter_us(pulse_us: float) -> int:
    return int(round(pulse_us * QUARTER_US_PER_US))


def quarter_us_to_us(target_qus: int) -> float:
    return target_qus / QUARTER_US_PER_US


def fourteen_bits(value: int) -> bytes:
    """A 14-bit value as the protocol's two data bytes, low 7 bits first."""
    return bytes([value & 0x7F, (value >> 7) & 0x7F])


def describe_errors(bits: int) -> str:
    names = [text for bit, text in ERROR_BITS.items() if bits & (1 << bit)]
    return ", ".join(names) or f"error bits 0x{bits:04X}"


class MaestroDevice(SerialDevice):
    """See the module docstring."""

    NAME = "Maestro"
    DEFAULT_BAUD = 115200
    # 0x9F for 6 channels is 15 bytes; the servos themselves update every 20 ms
    CAPABILITIES = Capabilities(native_rate_hz=50.0, max_rate_hz=500.0, feedback=True)

    def teach_refusal(self) -> str:
        return (
            "a Maestro reports the pulse widths it drives, not where the servos are: hobby "
            "servos send nothing back, so a move made by hand is not measured"
        )
    SETTINGS = (
        "baud", "device_number", "speed", "acceleration", "pulse_range_us", "reply_timeout_s",
        "start"
    )  # fmt: skip

    def __init__(self, config: DeviceConfig) -> None:
        super().__init__(config)
        s = config.settings
        self.device_number = s.get("device_number")
        if self.device_number is not None and not (
            isinstance(self.device_number, int) and 0 <= self.device_number <= 127
        ):
            raise config.setting_error("device_number", "must be a whole number 0..127")
        self.speed = self._units_setting("speed")
        self.acceleration = self._units_setting("acceleration")
        pulse_range = s.get("pulse_range_us", [992, 2000])
        if not (
            isinstance(pulse_range, (list, tuple))
            and len(pulse_range) == 2
            and 0 < float(pulse_range[0]) < float(pulse_range[1]) <= 4095.75
        ):
            raise config.setting_error("pulse_range_us", "must be [min, max] microseconds")
        self.min_qus = us_to_quarter_us(float(pulse_range[0]))
        self.max_qus = us_to_quarter_us(float(pulse_range[1]))
        self.reply_timeout_s = float(s.get("reply_timeout_s", 0.2))
        self.channels = self.numbered_axes(0, 23, "Maestro channel must be a number 0..23")
        start = s.get("start", {}) or {}
        if not isinstance(start, dict) or set(start) - set(config.channels):
            raise config.setting_error("start", f"a mapping of channels ({config.channels})")
        self.start = start
        order = sorted(self.channels)
        self._consecutive = order == list(range(order[0], order[0] + len(order)))

    def _units_setting(self, key: str) -> int:
        return self.whole_number_setting(
            key, 0, 0, 16383, "must be a whole number 0..16383 (0: unlimited)"
        )

    # ----- wire ------------------------------------------------------------------------------

    def _command(self, command: int, data: bytes = b"") -> bytes:
        if self.device_number is None:
            return bytes([command]) + data
        return bytes([0xAA, self.device_number, command & 0x7F]) + data

    def _read_exactly(self, count: int) -> bytes:
        return read_exactly(self._port, count, self.reply_timeout_s, "Maestro", self.config.port)

    def position_ranges(self) -> list[tuple[float, float] | None]:
        """The pulse range in path units, per axis."""
        out = []
        for a in self.config.axes:
            ends = sorted(float(a.from_device(q / 4.0)) for q in (self.min_qus, self.max_qus))
            out.append((ends[0], ends[1]))
        return out

    def opening_positions(self) -> np.ndarray:
        """A servo that is off at open is switched on at `start` (it jumps there)."""
        return self.start_positions(self.start)

    def targets_of(self, position: np.ndarray) -> list[int]:
        """Path values (axes,) -> quarter-microsecond targets; DeviceError if out of range."""
        position = np.asarray(position, dtype=float)
        pulses_us = self.to_device(position)
        out = []
        for a, v, pulse_us in zip(self.config.axes, position, pulses_us, strict=True):
            qus = us_to_quarter_us(float(pulse_us))
            if not self.min_qus <= qus <= self.max_qus:
                raise DeviceError(
                    f"{a.channel} = {v:g} {a.unit} is a {qus / 4:g} us pulse on channel "
                    f"{a.axis}, outside pulse_range_us [{self.min_qus / 4:g}, "
                    f"{self.max_qus / 4:g}]; nothing was sent"
                )
            out.append(qus)
        return out

    def _targets_message(self, targets: list[int]) -> bytes:
        if self._consecutive and len(targets) > 1:
            by_channel = dict(zip(self.channels, targets, strict=True))
            first = min(self.channels)
            data = bytes([len(targets), first])
            for ch in range(first, first + len(targets)):
                data += fourteen_bits(by_channel[ch])
            return self._command(SET_MULTIPLE_TARGETS, data)
        return b"".join(
            self._command(SET_TARGET, bytes([ch]) + fourteen_bits(t))
            for ch, t in zip(self.channels, targets, strict=True)
        )

    # ----- Device ----------------------------------------------------------------------------

    def open(self) -> None:
        self._open_port()
        with link_errors("Maestro", self.config.port):
            self._port.reset_input_buffer()
        self._read_errors()  # clears what power-up or an earlier session left
        setup = b""
        for ch in self.channels:
            setup += self._command(SET_SPEED, bytes([ch]) + fourteen_bits(self.speed))
            setup += self._command(SET_ACCELERATION, bytes([ch]) + fourteen_bits(self.acceleration))
        self._write(setup)
        raw = self._read_raw_positions()
        off = [i for i, qus in enumerate(raw) if qus == 0]
        if off:
            targets = self.targets_of(self.start_positions(self.start))
            self._write(
                b"".join(
                    self._command(SET_TARGET, bytes([self.channels[i]]) + fourteen_bits(targets[i]))
                    for i in off
                )
            )

    def _read_errors(self) -> int:
        self._write(self._command(GET_ERRORS))
        reply = self._read_exactly(2)
        if len(reply) < 2:
            raise DeviceError(
                f"Maestro on {self.config.port} does not answer (no reply to 'get errors' within "
                f"{self.reply_timeout_s:g} s): wrong port, baud or device_number?"
            )
        return reply[0] | (reply[1] << 8)

    def _read_raw_positions(self) -> list[int]:
        with link_errors("Maestro", self.config.port):
            # late bytes of a timed-out read must not shift this one
            self._port.reset_input_buffer()
        request = b"".join(self._command(GET_POSITION, bytes([ch])) for ch in self.channels)
        self._write(request + self._command(GET_ERRORS))
        count = 2 * len(self.channels) + 2
        reply = self._read_exactly(count)
        if len(reply) < count:
            raise TransientTimeoutError(
                f"Maestro: {len(reply)} of {plural(count, 'reply byte')} within "
                f"{self.reply_timeout_s:g} s"
            )
        errors = reply[-2] | (reply[-1] << 8)
        if errors & ~SERIAL_ERROR_MASK:
            raise DeviceError(f"Maestro reports {describe_errors(errors)}")
        if errors:
            raise TransientDeviceError(f"Maestro reports {describe_errors(errors)}")
        return [reply[2 * i] | (reply[2 * i + 1] << 8) for i in range(len(self.channels))]

    def read_positions(self) -> np.ndarray:
        raw = self._read_raw_positions()
        for a, qus in zip(self.config.axes, raw, strict=True):
            if qus == 0:
                raise DeviceError(
                    f"Maestro channel {a.axis} ({a.channel}) is off: the controller was reset?"
                )
        return self.from_device([quarter_us_to_us(qus) for qus in raw])

    def send(self, position: np.ndarray) -> None:
        self._write(self._targets_message(self.targets_of(position)))

    def stop(self, mode: StopMode) -> None:
        if self._port is None or StopMode(mode) != StopMode.TORQUE_OFF:
            return
        with contextlib.suppress(Exception):
            self._write(
                b"".join(self._command(SET_TARGET, bytes([ch, 0, 0])) for ch in self.channels)
            )
            self._port.flush()
