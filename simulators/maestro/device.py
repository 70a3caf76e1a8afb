"""Pololu Maestro servo controller, serial command interface (compact and Pololu protocols).

Compact protocol (Pololu 0J40 section 5.e); values are 14-bit, sent low 7 bits then high 7 bits::

    0x84 ch lo hi              set target, quarter-microseconds (6000 = 1500 us; 0 = pulses off)
    0x87 ch lo hi              set speed, 0.25 us per 10 ms (0 = unlimited)
    0x89 ch lo hi              set acceleration, 0.25 us per 10 ms per 80 ms (0 = unlimited)
    0x9F n first (lo hi)*n     set n targets starting at channel ``first``
    0x90 ch                 -> position lo, hi (quarter-us; 0 while off)
    0x93                    -> 0x01 if any servo is still moving, else 0x00
    0xA1                    -> error bits lo, hi (then cleared)
    0xA2                       go home (every channel off)

Pololu protocol: ``0xAA device cmd&0x7F data...``; commands for another device number are
ignored. A data byte where a command byte was expected, a command byte before the previous
command's data was complete, or a channel out of range sets bit 4 (serial protocol error).

Motion runs in 10 ms updates as on the device: a channel turned on from off jumps to its
target; otherwise the position approaches the target by at most ``speed`` per update, with the
speed ramped by ``accel / 8`` per update (and braking so as to stop on the target) when an
acceleration is set. Targets outside [min, max] (default 3968..8000) are clamped.

Faults (grammar in :mod:`motionpath_simulators.serialsim`): ``dropbytes=P`` (each received byte
lost with
probability P), ``seed=N``, ``disconnect=T`` (pty closed T s after start).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import Any

from motionpath_simulators.serialsim import (
    PtyDevice,
    parse_fault_spec,
    parse_probability,
    parse_seconds,
)

UPDATE_PERIOD_S = 0.010
ERROR_PROTOCOL = 1 << 4
DEFAULT_DEVICE_NUMBER = 12
FAULT_SCHEMA = {"dropbytes": parse_probability, "seed": int, "disconnect": parse_seconds}
_FIXED_DATA_BYTES = {0x84: 3, 0x87: 3, 0x89: 3, 0x90: 1, 0x93: 0, 0xA1: 0, 0xA2: 0}


@dataclass
class Channel:
    """One servo channel; all values in quarter-microseconds (speed per 10 ms update)."""

    target_qus: int = 0
    position_qus: float = 0.0
    speed: int = 0
    accel: int = 0
    velocity_qus: float = 0.0  # per 10 ms update, signed
    min_qus: int = 3968
    max_qus: int = 8000

    @property
    def moving(self) -> bool:
        return self.target_qus != 0 and round(self.position_qus) != self.target_qus

    def set_target(self, target_qus: int) -> None:
        """Set the target; without limits (or from off) the position follows at once, as the
        Maestro documents "position = target when not speed or acceleration limited"."""
        if target_qus != 0:
            target_qus = min(self.max_qus, max(self.min_qus, target_qus))
        self.target_qus = target_qus
        if target_qus == 0 or self.position_qus == 0 or (self.speed == 0 and self.accel == 0):
            self.position_qus, self.velocity_qus = float(target_qus), 0.0

    def update(self) -> None:
        """One 10 ms update."""
        if self.target_qus == 0:
            self.position_qus, self.velocity_qus = 0.0, 0.0
            return
        if self.position_qus == 0 or (self.speed == 0 and self.accel == 0):
            self.position_qus, self.velocity_qus = float(self.target_qus), 0.0
            return
        remaining = self.target_qus - self.position_qus
        if remaining == 0:
            self.velocity_qus = 0.0
            return
        direction = math.copysign(1.0, remaining)
        speed_cap = float(self.speed) if self.speed else math.inf
        if self.accel == 0:
            step = speed_cap
        else:
            accel = self.accel / 8.0
            if self.velocity_qus * direction < 0:
                new = max(0.0, abs(self.velocity_qus) - accel)
                self.velocity_qus = math.copysign(new, self.velocity_qus)
                self.position_qus += self.velocity_qus
                return
            braking = math.sqrt(2.0 * accel * abs(remaining))
            step = max(min(abs(self.velocity_qus) + accel, speed_cap, braking), min(accel, 1.0))
        if step >= abs(remaining):
            self.position_qus, self.velocity_qus = float(self.target_qus), 0.0
        else:
            self.position_qus += direction * step
            self.velocity_qus = direction * step


class MaestroDevice(PtyDevice):
    """Simulated Maestro with ``channels`` servo channels (6 = Micro Maestro)."""

    def __init__(self, faults: str = "", channels: int = 6,
                 device_number: int = DEFAULT_DEVICE_NUMBER) -> None:  # fmt: skip
        super().__init__()
        self.faults = parse_fault_spec(faults, FAULT_SCHEMA)
        self._rng = random.Random(self.faults.get("seed", 0))
        self.channels = [Channel() for _ in range(channels)]
        self.device_number = device_number
        self.errors = 0
        self._command: list[int] = []  # command byte then data bytes received so far
        self._pololu: list[int] | None = None  # bytes after 0xAA while in Pololu protocol
        self._for_other_device = False  # Pololu-protocol command addressed to another device
        self._updates_done = 0
        self.counters = {"commands": 0, "protocol_errors": 0, "fault_dropped_bytes": 0}

    # ------------------------------------------------------------------ parsing

    def on_data(self, data: bytes, now_s: float) -> None:
        self.poll(now_s)
        drop_p = self.faults.get("dropbytes", 0.0)
        for byte in data:
            if drop_p and self._rng.random() < drop_p:
                self.counters["fault_dropped_bytes"] += 1
                continue
            self._byte(byte)

    def _protocol_error(self) -> None:
        self.errors |= ERROR_PROTOCOL
        self.counters["protocol_errors"] += 1

    def _byte(self, byte: int) -> None:
        if byte & 0x80:
            if self._command or self._pololu is not None:
                self._protocol_error()  # previous command incomplete
            self._command, self._pololu = [], None
            self._for_other_device = False
            if byte == 0xAA:
                self._pololu = []
                return
            self._command = [byte]
        elif self._pololu is not None:
            self._pololu.append(byte)
            if len(self._pololu) == 2:  # device number, command with MSB cleared
                device, command = self._pololu
                self._pololu = None
                self._command = [command | 0x80]
                self._for_other_device = device != self.device_number
        elif self._command:
            self._command.append(byte)
        else:
            self._protocol_error()
            return
        self._maybe_execute()

    def _needed_bytes(self) -> int:
        command = self._command[0]
        if command == 0x9F:
            return 2 + 2 * self._command[1] if len(self._command) > 1 else 2
        return _FIXED_DATA_BYTES.get(command, 0)

    def _maybe_execute(self) -> None:
        if not self._command:
            return
        if len(self._command) - 1 < self._needed_bytes():
            return
        command, data = self._command[0], self._command[1:]
        self._command = []
        if self._for_other_device:
            return
        self.counters["commands"] += 1
        self._execute(command, data)

    def _channel(self, index: int) -> Channel | None:
        if 0 <= index < len(self.channels):
            return self.channels[index]
        self._protocol_error()
        return None

    def _execute(self, command: int, data: list[int]) -> None:
        if command in (0x84, 0x87, 0x89):
            channel = self._channel(data[0])
            if channel is None:
                return
            value = data[1] | (data[2] << 7)
            if command == 0x84:
                self.stamp()
                channel.set_target(value)
            elif command == 0x87:
                channel.speed = value
            else:
                channel.accel = min(value, 255)
        elif command == 0x9F:
            self.stamp()
            count, first = data[0], data[1]
            for offset in range(count):
                channel = self._channel(first + offset)
                if channel is None:
                    return
                low, high = data[2 + 2 * offset], data[3 + 2 * offset]
                channel.set_target(low | (high << 7))
        elif command == 0x90:
            channel = self._channel(data[0])
            if channel is not None:
                position = int(round(channel.position_qus))
                self.send(bytes([position & 0xFF, (position >> 8) & 0xFF]))
        elif command == 0x93:
            self.send(b"\x01" if any(c.moving for c in self.channels) else b"\x00")
        elif command == 0xA1:
            self.send(bytes([self.errors & 0xFF, (self.errors >> 8) & 0xFF]))
            self.errors = 0
        elif command == 0xA2:
            for channel in self.channels:
                channel.set_target(0)
        else:
            self._protocol_error()

    # ------------------------------------------------------------------ time

    def poll(self, now_s: float) -> float:
        elapsed_s = now_s - self.start_time_s
        due = int(elapsed_s / UPDATE_PERIOD_S)
        # Catch up at most 10 s of updates at once (a stalled loop must not spin forever).
        self._updates_done = max(self._updates_done, due - 1000)
        while self._updates_done < due:
            self._updates_done += 1
            for channel in self.channels:
                channel.update()
        disconnect_s = self.faults.get("disconnect")
        if disconnect_s is not None and elapsed_s >= disconnect_s:
            self.disconnect_requested = True
        if any(c.moving for c in self.channels):
            return (self._updates_done + 1) * UPDATE_PERIOD_S - elapsed_s
        return 0.05

    def stats(self) -> dict[str, Any]:
        """Counters plus per-channel ``targets``, ``positions`` (quarter-us), ``speeds``,
        ``accels`` and the pending ``errors`` bits."""
        return {
            **self.counters,
            "targets": [c.target_qus for c in self.channels],
            "positions": [int(round(c.position_qus)) for c in self.channels],
            "speeds": [c.speed for c in self.channels],
            "accels": [c.accel for c in self.channels],
            "errors": self.errors,
            "disconnected": self.disconnect_requested,
        }
