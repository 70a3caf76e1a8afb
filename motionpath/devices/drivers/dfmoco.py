"""`dfmoco`: Dragonframe DFMoco motion-control heads (stop motion), ASCII over serial.

Motors are numbered from 1 (`axis: 1`); the axis map converts path units into steps (e.g.
``ticks_per_rev: 16000`` for a 3200-step motor behind a 5:1 gear). Messages end in CR LF:
``hi`` -> ``hi <major> <axes> <version>``; ``mm m pos`` moves (answered ``mm m pos``, or
``mp m pos`` when already there); ``ms`` -> one digit per motor (1 = moving); ``mp m`` asks a
position, and moving motors report ``mp m pos`` on their own; ``sm m`` decelerates to a stop,
``sa`` stops all at once; ``pr m steps/s`` sets the pulse rate; a bad message gets
``parse error``.

The frame loop (`motionpath.devices.frames`) uses `move_and_wait`: command every motor to the
frame's position, then poll ``ms`` until all are stopped, watching each moving motor's reported
position: one reported moving without progress for `stall_timeout_s` is a stall (all motors
stopped, DeviceError). As a plain `Device` (streamed samples) `send` issues ``mm`` without
waiting, for slow jogs only.

Protocol versions: ``hi`` answers the major version, 1 (sketch 1.x) or 2 (2.0.0, the current
one); 2 adds only an optional velocity to ``jm`` (DFMoco_Protocol.rtf), which this driver never
sends, so any major version from 1 up is accepted.

What the stall check sees: the sketch reports a moving motor's position once a second
(``sendPositionCounter``, 20 velocity updates of 50 ms), so `stall_timeout_s` must leave margin
over that second (at least 1.5 s; 3.5 by default: three report periods and USB jitter). And the
position is the sketch's own count of
the step pulses it sent, not a measurement: a blocked or skipping motor reports exactly what a
free one does. So the check catches a sketch that says "moving" and stops counting (a hung move)
and reports that stop arriving; only an encoder or a look at the rig catches lost steps.

Settings (all optional): ``baud`` (57600), ``pulse_rate`` (whole steps/s for every motor, or
{channel: steps/s}, within 100..20000, the sketch's clamp, so the rate asked is the rate run;
sent with ``pr`` at open and its echo checked; the sketch's 5000 otherwise),
``handshake_timeout_s`` (5: an Arduino reboots when the port opens), ``stall_timeout_s`` (3.5),
``move_timeout_s`` (60), ``reply_timeout_s`` (1.0).
"""

from __future__ import annotations

import contextlib
import re
import time

import numpy as np

from motionpath.devices.base import Capabilities, TransientTimeoutError
from motionpath.devices.drivers.serialio import LineReader, SerialDevice
from motionpath.errors import DeviceError, DeviceTimeoutError
from motionpath.model.device import DeviceConfig, StopMode

MIN_PROTOCOL_MAJOR = 1  # `hi 1 ...` (sketch 1.x) and `hi 2 ...` (2.0.0) speak the same commands
POLL_PERIOD_S = 0.05
#: the sketch clamps `pr` into this range (DFMoco.ino setPulsesPerSecond, MAX_VELOCITY)
MIN_PULSE_RATE_STEPS_S, MAX_PULSE_RATE_STEPS_S = 100, 20000
#: how often the sketch reports a moving motor's position (sendPositionCounter: 20 x 50 ms)
REPORT_PERIOD_S = 1.0
MIN_STALL_TIMEOUT_S = 1.5
_HI = re.compile(r"^hi\s+(\d+)\s+(\d+)(?:\s+(\d+(?:\.\d+)*))?\s*$")
_MP = re.compile(r"^mp\s+(\d+)\s+(-?\d+)$")
_MS = re.compile(r"^ms\s+([01]+)$")


class ParseError(DeviceError):
    """The device answered ``parse error`` to a command."""


def parse_hi(line: str) -> tuple[int, int, tuple[int, ...]]:
    """``hi 1 8 1.2.7`` -> (protocol major 1, 8 axes, version (1, 2, 7)); version () if absent."""
    m = _HI.match(line.strip())
    if not m:
        raise DeviceError(f"DFMoco handshake: unexpected answer {line!r} to 'hi'")
    version = tuple(int(p) for p in m.group(3).split(".")) if m.group(3) else ()
    return int(m.group(1)), int(m.group(2)), version


#: the pulse rate a DFMoco sketch moves at when it has been sent no `pr` (steps/s): setup()'s
#: setPulsesPerSecond(i, 5000)
SKETCH_PULSE_RATE_STEPS_S = 5000.0


class DfmocoDevice(SerialDevice):
    """See the module docstring. `version` is the firmware version tuple after `open`."""

    settles_itself = True
    NAME = "DFMoco"
    DEFAULT_BAUD = 57600
    CAPABILITIES = Capabilities(native_rate_hz=10.0, max_rate_hz=50.0, feedback=True)

    def teach_refusal(self) -> str:
        return (
            "DFMoco reports the steps it has counted, not where the axes are: steppers have no "
            "encoders, so a move made by hand is not measured"
        )
    SETTINGS = (
        "baud", "pulse_rate", "handshake_timeout_s", "stall_timeout_s", "move_timeout_s",
        "reply_timeout_s"
    )  # fmt: skip

    def __init__(self, config: DeviceConfig) -> None:
        super().__init__(config)
        s = config.settings
        self.handshake_timeout_s = float(s.get("handshake_timeout_s", 5.0))
        self.stall_timeout_s = float(self.number_setting(
            "stall_timeout_s", 3.5, MIN_STALL_TIMEOUT_S, 3600.0,
            "seconds, at least {lo:g}: the sketch reports a moving motor's position only once a "
            "second, so less raises false stalls; got {value!r}",
        ))  # fmt: skip
        self.move_timeout_s = float(s.get("move_timeout_s", 60.0))
        self.reply_timeout_s = float(s.get("reply_timeout_s", 1.0))
        self.motors = self.numbered_axes(1, 32, "DFMoco motors are numbered from 1")
        rate = s.get("pulse_rate")
        if rate is None or isinstance(rate, dict):
            rates = dict(rate or {})
            if set(rates) - set(config.channels):
                raise config.setting_error("pulse_rate", "unknown channels in the mapping")
            self.pulse_rates = {a.axis: rates[a.channel] for a in config.axes if a.channel in rates}
        else:
            self.pulse_rates = {m: rate for m in self.motors}
        lo, hi = MIN_PULSE_RATE_STEPS_S, MAX_PULSE_RATE_STEPS_S
        for motor, value in self.pulse_rates.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
                raise config.setting_error("pulse_rate", f"steps per second, got {value!r}")
            if not lo <= round(value) <= hi:
                raise config.setting_error(
                    "pulse_rate",
                    f"{value:g} steps/s for motor {motor}: the DFMoco sketch clamps its pulse "
                    f"rate to {lo}..{hi} steps/s, so it would move at {min(hi, max(lo, value)):g} "
                    "steps/s, not the rate asked (and the speed checked against the limits)",
                )
        self.pulse_rates = {m: int(round(v)) for m, v in self.pulse_rates.items()}
        self._reader: LineReader | None = None
        self.device_axes = 0
        self.protocol_major = 0
        self.version: tuple[int, ...] = ()
        self.steps: dict[int, int] = {}

    # ----- wire ------------------------------------------------------------------------------

    def _write_line(self, text: str) -> None:
        self._write(text.encode("ascii") + b"\r\n")

    def _dispatch(self, line: str) -> None:
        m = _MP.match(line)
        if m:
            self.steps[int(m.group(1))] = int(m.group(2))

    def _poll(self) -> list[str]:
        assert self._reader is not None
        lines = self._reader.poll()
        for line in lines:
            self._dispatch(line)
        return lines

    def _request(self, command: str, accept, timeout_s: float | None = None) -> str:
        """Send `command`; return the first line for which `accept(line)` is true. `mp` lines
        arriving meanwhile update the positions; ``parse error`` raises ParseError."""
        assert self._reader is not None
        timeout_s = self.reply_timeout_s if timeout_s is None else timeout_s
        self._write_line(command)
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TransientTimeoutError(
                    f"DFMoco: no answer to {command!r} within {timeout_s:g} s"
                )
            for line in self._reader.wait(remaining):
                self._dispatch(line)
                if line == "parse error":
                    raise ParseError(f"DFMoco answered 'parse error' to {command!r}")
                if accept(line):
                    return line

    def _request_retrying(self, command: str, accept) -> str:
        """A request, sent once more after a ``parse error`` (a garbled byte on the line)."""
        try:
            return self._request(command, accept)
        except ParseError:
            return self._request(command, accept)

    # ----- open ------------------------------------------------------------------------------

    def open(self) -> None:
        self._reader = LineReader(self._open_port(), "DFMoco", self.config.port)
        self._handshake()
        for motor in self.motors:
            if motor > self.device_axes:
                raise DeviceError(
                    f"DFMoco on {self.config.port} has {self.device_axes} motors; the device "
                    f"file uses motor {motor}"
                )
        for motor, rate in sorted(self.pulse_rates.items()):
            echo = self._request_retrying(
                f"pr {motor} {rate}", lambda s, m=motor: s.startswith(f"pr {m} ")
            )
            if echo.split()[2:] != [str(rate)]:  # the sketch echoes the rate it set
                raise DeviceError(
                    f"DFMoco set motor {motor}'s pulse rate to {echo.split()[2:]} ({echo!r}), "
                    f"not the {rate} steps/s asked: the speed between frames would not be the "
                    "one checked"
                )
        for motor in self.motors:
            self._ask_position(motor)

    def _handshake(self) -> None:
        """``hi`` until answered (the board may still be booting), then check the version."""
        deadline = time.monotonic() + self.handshake_timeout_s
        last_error = ""
        while time.monotonic() < deadline:
            try:
                line = self._request("hi", lambda s: s.startswith("hi"), timeout_s=0.5)
            except TransientTimeoutError:
                continue
            except ParseError as exc:  # boot noise merged into our first 'hi'
                last_error = str(exc)
                continue
            major, axes, version = parse_hi(line)
            if major < MIN_PROTOCOL_MAJOR:
                raise DeviceError(
                    f"DFMoco protocol {major} ({line!r}) is not supported: this driver speaks "
                    f"protocol {MIN_PROTOCOL_MAJOR} and later"
                )
            self.protocol_major, self.device_axes, self.version = major, axes, version
            return
        detail = f"; last: {last_error}" if last_error else ""
        raise DeviceError(
            f"no DFMoco handshake on {self.config.port} within {self.handshake_timeout_s:g} s "
            f"(not a DFMoco device, wrong baud rate, or still booting){detail}"
        )

    def _ask_position(self, motor: int) -> int:
        line = self._request_retrying(f"mp {motor}", lambda s: s.startswith(f"mp {motor} "))
        return int(line.split()[2])

    # ----- conversions -----------------------------------------------------------------------

    def steps_of(self, position: np.ndarray) -> list[int]:
        """Path values (axes,) -> whole steps per motor."""
        return [int(round(float(steps))) for steps in self.to_device(position)]

    def positions(self) -> np.ndarray:
        """The last reported positions in path units (axes,)."""
        return self.from_device([self.steps.get(m, 0) for m in self.motors])

    # ----- the frame loop's move -------------------------------------------------------------

    def settle_speeds(self) -> np.ndarray:
        """Each axis's speed between frames, path units/s: its pulse rate (the sketch's
        default, SKETCH_PULSE_RATE_STEPS_S, where the device file sets none) over its steps per
        path unit."""
        return np.array(
            [
                self.pulse_rates.get(a.axis, SKETCH_PULSE_RATE_STEPS_S) / abs(a.scale)
                for a in self.config.axes
            ]
        )

    def move_and_wait(self, position: np.ndarray, should_stop=lambda: False) -> np.ndarray:
        """Move every motor to `position` (path units) and wait until all have stopped there.

        Returns the reported positions (path units). Raises DeviceError on a stall, a motor that
        stopped short, or `move_timeout_s`; DeviceTimeoutError if the device stops answering.
        When `should_stop()` turns true the motors decelerate to a stop and it returns early.
        """
        targets = dict(zip(self.motors, self.steps_of(position), strict=True))
        for motor, target in targets.items():
            self._request_retrying(
                f"mm {motor} {target}",
                lambda s, m=motor, t=target: s.startswith(f"mm {m}") or s == f"mp {m} {t}",
            )
        self.wait_stopped(targets, should_stop)
        return self.positions()

    def wait_stopped(self, targets: dict[int, int], should_stop=lambda: False) -> None:
        started = time.monotonic()
        progress = {m: (self.steps.get(m), started) for m in self.motors}
        stopping = False
        while True:
            line = self._request_retrying("ms", lambda s: _MS.match(s) is not None)
            digits = _MS.match(line).group(1)  # type: ignore[union-attr]
            now = time.monotonic()
            moving = {m: m <= len(digits) and digits[m - 1] == "1" for m in self.motors}
            if not any(moving.values()):
                break
            for motor in self.motors:
                pos = self.steps.get(motor)
                if not moving[motor] or pos != progress[motor][0]:
                    progress[motor] = (pos, now)
                elif now - progress[motor][1] > self.stall_timeout_s:
                    self._stop_all()
                    channel = self.config.axes[self.motors.index(motor)].channel
                    raise DeviceError(
                        f"DFMoco motor {motor} ({channel}) reports moving but has not moved for "
                        f"{self.stall_timeout_s:g} s (stuck at {pos} steps, target "
                        f"{targets.get(motor)}): stalled or blocked; all motors stopped"
                    )
            if should_stop() and not stopping:
                stopping = True
                for motor in self.motors:
                    if moving[motor]:
                        self._request_retrying(f"sm {motor}", lambda s, m=motor: s == f"sm {m}")
            if now - started > self.move_timeout_s:
                self._stop_all()
                raise DeviceTimeoutError(
                    f"DFMoco: the move to {targets} did not finish within "
                    f"{self.move_timeout_s:g} s"
                )
            time.sleep(POLL_PERIOD_S)
        for motor in self.motors:
            self.steps[motor] = self._ask_position(motor)
        if stopping:
            return
        short = {m: self.steps[m] for m in self.motors if self.steps[m] != targets[m]}
        if short:
            raise DeviceError(
                f"DFMoco motors stopped short of their targets: reported {short}, "
                f"targets { {m: targets[m] for m in short} }"
            )

    def _stop_all(self) -> None:
        with contextlib.suppress(Exception):
            self._write_line("sa")

    # ----- Device ----------------------------------------------------------------------------

    def send(self, position: np.ndarray) -> None:
        """Command the motors toward `position` without waiting (answers are read later)."""
        self._poll()
        for motor, target in zip(self.motors, self.steps_of(position), strict=True):
            self._write_line(f"mm {motor} {target}")

    def read_positions(self) -> np.ndarray:
        for line in self._poll():
            if line == "parse error":
                raise DeviceError("DFMoco answered 'parse error' while streaming")
        return self.positions()

    def stop(self, mode: StopMode) -> None:
        """`torque_off`: stop every motor at once (``sa``); `hold`: let the current moves end.
        Steppers keep holding their position either way."""
        if self._port is None or StopMode(mode) == StopMode.HOLD:
            return
        self._stop_all()
