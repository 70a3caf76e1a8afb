"""`grbl`: GRBL 1.1 motion controllers (camera sliders, pan/tilt heads) over serial, as G-code.

GRBL plans its own motion, so a sample is not a setpoint but the end of a short straight move:
stream at a segment rate (the device file's `rate:`, 20-50 Hz) and each `send` becomes one
``G1 X.. Y.. F..`` (or a ``$J=`` jog line in `mode: jog`) whose feed makes the segment last one
send interval (the median of the last few intervals between calls). `send` never waits: lines go
out under character counting (the lengths of lines not yet acknowledged never exceed the RX
buffer, 128 bytes on GRBL, read from ``$I``); while the buffer is full the newest target replaces
the unsent one and the next line covers the whole span at its average speed, so the machine stays
on the path in time even when it falls behind. Status (``?``) is polled at most `status_rate_hz`
(<= 5 Hz) for `read_positions` (MPos minus the work offset). See docs/devices.md.

Open: the banner (GRBL resets when the port opens; otherwise a soft reset asks for one), ``$I``
(version, RX size, build options), ``$$`` (steps/mm, max rates, accelerations, soft limits,
homing, report units), `controller_settings` written where they differ, then the alarm lock:
``$H`` with `home: true` (needs ``$22=1``), else ``$X`` with `unlock: true`, else refused. The
feed and rapid overrides are set back to 100 % (0x90, 0x95) and must read 100 in ``Ov:``. The
work offset is GRBL's WCO, the active coordinate system (from ``$G``'s parser state, G54-G59)
plus G92 (from ``$#``), replaced by every ``WCO:`` a status report carries (never added to it).
Then ``G21 G90 G94``. Before any motion the device file's limits are compared with the
controller's (`$11x` max rate, `$12x` acceleration, and with `$20=1` the soft-limit box in
machine coordinates, [-$13x, 0] or [0, $13x], see `machine_box`); soft limits are refused
against a position GRBL has not homed (it reset when the port opened, or was in alarm lock and
`home` is off). Each target is checked again before it is sent.

Faults: ``error:N`` and ``ALARM:N`` raise DeviceError naming the code and its meaning (after
ALARM:1/2 GRBL answers nothing until a reset, so the reset is sent at once); a banner mid-stream
(the controller reset), a feed override changed mid-stream (g1 mode: the move would run late and
cut corners) and lines never acknowledged (bytes lost) too. Stopping: `stop(hold)` lets the
queued moves finish (the last commanded position is held); a fault or `stop(torque_off)` halts at
once: feed hold ``!``, wait for the stop, soft reset 0x18 (the queue is flushed, GRBL keeps its
position); in jog mode, jog cancel 0x85; in Alarm, the soft reset alone.

Settings (all optional): ``baud`` (115200), ``mode`` ("g1" | "jog"), ``axis_units`` ("mm": the
axis maps give GRBL millimetres | "steps": they give steps, divided by `$10x`),
``axis_letters`` ("XYZ": the axes the controller has; a standard GRBL answers error:20 to an
A/B/C word, so an axis map on A needs e.g. "XYZA" for a 4-axis build or grblHAL),
``status_rate_hz`` (5), ``controller_settings`` ({number: value}, written at open when
different: this writes GRBL's EEPROM), ``home`` (false: true homes with ``$H`` at every open),
``home_timeout_s`` (120), ``unlock`` (false: send ``$X`` on an alarm at open), ``machine_box``
("auto": from ``$I`` and ``$23``, [0, $13x] for an axis homing towards - in a
HOMING_FORCE_SET_ORIGIN build, else [-$13x, 0] | "negative" | "positive" | {channel: ...}; a
value GRBL 1.1's report contradicts is refused), ``open_timeout_s`` (3), ``ack_timeout_s`` (2),
``drain_timeout_s`` (20), ``max_lead_s`` (0.5: when the machine is further behind the last line
than it covers in this time, the next lines are coalesced too, so a controller slower than the
path stays within ~this much of it; 0: off).
"""

from __future__ import annotations

import contextlib
import math
import re
import time
from collections import deque

import numpy as np

from motionpath.devices.base import Capabilities, TransientTimeoutError
from motionpath.devices.drivers.grbl_codes import alarm_text, error_text
from motionpath.devices.drivers.serialio import LineReader, SerialDevice
from motionpath.errors import DeviceError, LimitExceededError
from motionpath.model.device import DeviceConfig, StopMode
from motionpath.model.text import plural

AXIS_LETTERS = "XYZABC"
STANDARD_AXIS_LETTERS = "XYZ"  # a standard GRBL 1.1 build (N_AXIS 3)
DEFAULT_RX_BYTES = 128
DEFAULT_SEGMENT_RATE_HZ = 25.0
MAX_STATUS_RATE_HZ = 5.0
MM_PER_INCH = 25.4
FEED_HOLD = b"!"
SOFT_RESET = b"\x18"
JOG_CANCEL = b"\x85"
STATUS_QUERY = b"?"
FEED_OVERRIDE_RESET = b"\x90"  # config.h CMD_FEED_OVR_RESET
RAPID_OVERRIDE_RESET = b"\x95"  # config.h CMD_RAPID_OVR_RESET (0x99 is the spindle's)
MODES = ("g1", "jog")
MACHINE_BOXES = ("auto", "negative", "positive")
COORDINATE_SYSTEMS = ("G54", "G55", "G56", "G57", "G58", "G59")
_BANNER = re.compile(r"^Grbl(HAL)?\s+(\d+)\.(\d+)(\w*)", re.IGNORECASE)
_SETTING = re.compile(r"^\$(\d+)=([-+0-9.]+)")
_PARAMETER = re.compile(r"^\[(G5[4-9]|G92|TLO):([-0-9.,]+)\]$")
_MODAL_WCS = re.compile(r"^\[GC:.*\b(G5[4-9])\b")
_OPT = re.compile(r"^\[OPT:([^,\]]*),(\d+),(\d+)")


def axis_index(axis: int | str) -> int:
    """A device-file axis (0..5 or a letter X Y Z A B C) -> index into GRBL's position list."""
    if isinstance(axis, int) and not isinstance(axis, bool) and 0 <= axis < len(AXIS_LETTERS):
        return axis
    if isinstance(axis, str) and len(axis) == 1 and axis.upper() in AXIS_LETTERS:
        return AXIS_LETTERS.index(axis.upper())
    raise DeviceError(f"GRBL axis {axis!r}: expected one of X Y Z A B C (or 0..5)")


def parse_status(line: str) -> tuple[str, dict[str, list[float]]]:
    """``<Idle|MPos:1.000,2.000,0.000|FS:0,0>`` -> ("Idle", {"MPos": [1, 2, 0], "FS": [0, 0]})."""
    fields = line.strip("<>").split("|")
    values: dict[str, list[float]] = {}
    for field in fields[1:]:
        key, _, text = field.partition(":")
        with contextlib.suppress(ValueError):
            values[key] = [float(v) for v in text.split(",")]
    return fields[0], values


class GrblDevice(SerialDevice):
    """See the module docstring."""

    stops_itself = True
    NAME = "GRBL"
    DEFAULT_BAUD = 115200
    CAPABILITIES = Capabilities(
        native_rate_hz=DEFAULT_SEGMENT_RATE_HZ, max_rate_hz=100.0, feedback=True
    )

    def teach_refusal(self) -> str:
        return (
            "GRBL reports the steps it has counted, not where the axes are: steppers have no "
            "encoders, so a slider pushed by hand is not measured"
        )
    SETTINGS = (
        "baud", "mode", "axis_units", "axis_letters", "status_rate_hz", "controller_settings",
        "home", "home_timeout_s", "unlock", "machine_box", "open_timeout_s", "ack_timeout_s",
        "drain_timeout_s", "max_lead_s"
    )  # fmt: skip

    def __init__(self, config: DeviceConfig) -> None:
        super().__init__(config)
        s = config.settings
        self.mode = s.get("mode", "g1")
        if self.mode not in MODES:
            raise config.setting_error("mode", f"one of {', '.join(MODES)}")
        self.axis_units = s.get("axis_units", "mm")
        if self.axis_units not in ("mm", "steps"):
            raise config.setting_error("axis_units", "mm or steps")
        rate = float(s.get("status_rate_hz", MAX_STATUS_RATE_HZ))
        if not 0 < rate <= MAX_STATUS_RATE_HZ:
            raise config.setting_error("status_rate_hz", "must be in (0, 5] Hz (GRBL guidance)")
        self.status_period_s = 1.0 / rate
        wanted = s.get("controller_settings", {}) or {}
        if not isinstance(wanted, dict):
            raise config.setting_error("controller_settings", "a mapping {number: value}")
        try:
            self.controller_settings = {
                int(str(k).lstrip("$")): float(v) for k, v in wanted.items()
            }
        except (TypeError, ValueError):
            raise config.setting_error(
                "controller_settings", "keys are setting numbers (120 or $120), values numbers"
            ) from None
        self.unlock = self.bool_setting("unlock", False)
        self.home = self.bool_setting("home", False)
        self.home_timeout_s = float(self.number_setting("home_timeout_s", 120.0, 1.0, 3600.0))
        self.open_timeout_s = float(s.get("open_timeout_s", 3.0))
        self.ack_timeout_s = float(s.get("ack_timeout_s", 2.0))
        self.drain_timeout_s = float(s.get("drain_timeout_s", 20.0))
        self.max_lead_s = float(s.get("max_lead_s", 0.5))
        self.index = [axis_index(a.axis) for a in config.axes]
        if len(set(self.index)) != len(self.index):
            raise DeviceError("GRBL: two channels map to the same axis")
        self.axis_letters = self._axis_letters()
        self.machine_box = self._machine_box_setting()
        self.nominal_period_s = 1.0 / (config.rate_hz or DEFAULT_SEGMENT_RATE_HZ)
        self._reader: LineReader | None = None
        self.version = ""
        self.rx_bytes = DEFAULT_RX_BYTES
        self.grbl_settings: dict[int, float] = {}
        self._event = lambda _text: None  # the streamer's log-event sink (prepare_stream)
        self._reset_state()

    def _axis_letters(self) -> str:
        """The controller's axes (`axis_letters`); every axis map must be on one of them."""
        letters = self.config.settings.get("axis_letters", STANDARD_AXIS_LETTERS)
        if (
            not isinstance(letters, str)
            or not letters
            or any(c not in AXIS_LETTERS for c in letters.upper())
            or len(set(letters.upper())) != len(letters)
        ):
            raise self.config.setting_error(
                "axis_letters", f"distinct letters of {AXIS_LETTERS}, e.g. XYZA; got {letters!r}"
            )
        letters = letters.upper()
        for a, idx in zip(self.config.axes, self.index, strict=True):
            if AXIS_LETTERS[idx] not in letters:
                raise DeviceError(
                    f"axis {a.channel!r} is on GRBL axis {AXIS_LETTERS[idx]}, but the controller "
                    f"has only {' '.join(letters)} (a standard GRBL 1.1 has X Y Z and answers "
                    "error:20 to an A/B/C word): map the channel to one of them, or say the "
                    f"controller has it, e.g. `axis_letters: {letters + AXIS_LETTERS[idx]}` in "
                    "settings (a 4-axis build, grblHAL)"
                )
        return letters

    def _machine_box_setting(self) -> list[str]:
        """Per axis: "auto", "negative" ([-$13x, 0]) or "positive" ([0, $13x])."""
        value = self.config.settings.get("machine_box", "auto")
        expected = f"one of {', '.join(MACHINE_BOXES)}, or {{channel: one of them}}"
        if isinstance(value, str):
            boxes = {a.channel: value for a in self.config.axes}
        elif isinstance(value, dict) and set(value) <= set(self.config.channels):
            boxes = {a.channel: value.get(a.channel, "auto") for a in self.config.axes}
        else:
            raise self.config.setting_error("machine_box", f"{expected}; got {value!r}")
        if any(b not in MACHINE_BOXES for b in boxes.values()):
            raise self.config.setting_error("machine_box", f"{expected}; got {value!r}")
        return [boxes[a.channel] for a in self.config.axes]

    def _reset_state(self) -> None:
        n = len(AXIS_LETTERS)
        self.state = ""
        self.mpos_mm = np.zeros(n)
        self.wco_mm = np.zeros(n)
        self._status_time_s = -math.inf
        self._status_asked_s = -math.inf
        self._inflight: deque[tuple[int, str]] = deque()
        self._last_ack_s = time.monotonic()
        self._last_call_s: float | None = None
        self._intervals: deque[float] = deque(maxlen=9)
        self._samples_since_line = 0
        self._last_words = ""
        self._pending: tuple[str, np.ndarray, float] | None = None  # (line, target, speed)
        self._sent_target_mm: np.ndarray | None = None
        self._draining = False
        self._faulted = False
        self._opened = False
        self._acked_line: str | None = None
        self.alarm_code: int | None = None  # the last ALARM:n seen
        self.overrides: tuple[int, ...] | None = None  # the last Ov: (feed, rapid, spindle) %
        self.build_options = ""  # $I's OPT letters
        self.homed = False  # homed ($H) at this open
        self.reset_on_open = False  # the controller reset itself when the port opened
        self.alarm_at_open = False
        self.status_axes = 0  # how many axes the status reports give
        self.work_coordinates = "G54"  # the active coordinate system
        self.lines_sent = 0
        self.lines_coalesced = 0
        self.messages: list[str] = []

    # ----- I/O -------------------------------------------------------------------------------

    def _fault(self, message: str, kind: type[Exception] = DeviceError) -> Exception:
        self._faulted = True
        return kind(message)

    def _dispatch(self, line: str) -> str | None:
        """Handle one received line; returns "ok" / the error line for a reply, else None."""
        if line == "ok" or line.startswith("error:"):
            self._acked_line = self._inflight.popleft()[1] if self._inflight else None
            self._last_ack_s = time.monotonic()
            return line
        if line.startswith("<"):
            self._on_status(line)
        elif line.startswith("ALARM:"):
            # after ALARM:1/2 GRBL answers nothing (not even `?`) until a reset: `halt` resets
            # at once in this state instead of waiting for a feed hold
            code = int(line[6:]) if line[6:].isdigit() else -1
            self.state, self.alarm_code = "Alarm", code
            raise self._fault(f"GRBL {alarm_text(code)}")
        elif _BANNER.match(line):
            if self._opened:
                raise self._fault(
                    f"GRBL reset itself mid-stream (banner {line!r}): power glitch, or another "
                    "program opened the port"
                )
        elif line.startswith("[MSG:"):
            self.messages.append(line)
        return None

    def _on_status(self, line: str) -> None:
        state, fields = parse_status(line)
        inch = MM_PER_INCH if self.grbl_settings.get(13, 0) else 1.0
        if "WCO" in fields:
            self.wco_mm[: len(fields["WCO"])] = np.array(fields["WCO"]) * inch
        if "MPos" in fields:
            self.mpos_mm[: len(fields["MPos"])] = np.array(fields["MPos"]) * inch
        elif "WPos" in fields:
            w = np.array(fields["WPos"]) * inch
            self.mpos_mm[: w.size] = w + self.wco_mm[: w.size]
        self.status_axes = len(fields.get("MPos", fields.get("WPos", [])))
        self.state = state
        self._status_time_s = time.monotonic()
        if "Ov" in fields:
            self.overrides = tuple(int(v) for v in fields["Ov"])
        if not self._opened:
            return
        if state.startswith("Alarm"):
            what = alarm_text(self.alarm_code) if self.alarm_code is not None else "an alarm"
            raise self._fault(f"GRBL is in Alarm state ({what}): it runs no more lines")
        if self.mode == "g1" and self.overrides and self.overrides[0] != 100:
            # planner.c scales every G1 by the feed override (jogs are exempt, jog.c)
            raise self._fault(
                f"GRBL's feed override changed to {self.overrides[0]} % mid-stream (a pendant "
                "or keypad on the controller?): the moves would run late and cut corners"
            )

    def _service(self) -> None:
        """Read what arrived (raising on error/alarm replies), poll status when due, and send the
        pending line if it now fits."""
        assert self._reader is not None
        for line in self._reader.poll():
            reply = self._dispatch(line)
            if reply is not None and reply.startswith("error:"):
                raise self._error_reply(reply, self._acked_line)
        now = time.monotonic()
        if now - self._status_asked_s >= self.status_period_s:
            self._status_asked_s = now
            self._write(STATUS_QUERY)
        if self._pending is not None:
            line, target_mm, speed_mm_s = self._pending
            if self._fits(line) and (
                self._draining or not self._too_far_ahead(target_mm, speed_mm_s)
            ):
                self._transmit(line)
                self._sent_target_mm = target_mm
                self._pending = None
                self._samples_since_line = 0
        if self._inflight and now - self._last_ack_s > self.ack_timeout_s:
            raise self._fault(
                f"GRBL acknowledged nothing for {self.ack_timeout_s:g} s with "
                f"{plural(len(self._inflight), 'line')} outstanding "
                f"(first: {self._inflight[0][1]!r}): "
                "bytes were lost on the serial line, or the controller hangs"
            )

    def _error_reply(self, reply: str, line: str | None = None) -> DeviceError:
        code = int(reply[6:]) if reply[6:].isdigit() else -1
        where = f" on line {line!r} (as sent)" if line else ""
        return self._fault(f"GRBL {error_text(code)}{where}")  # type: ignore[return-value]

    def _command(self, line: str, timeout_s: float = 2.0) -> list[str]:
        """Send one line and wait for its ok; returns the other lines received meanwhile."""
        assert self._reader is not None
        self._write(line.encode("ascii") + b"\n")
        self._inflight.append((len(line) + 1, line))
        deadline = time.monotonic() + timeout_s
        extra: list[str] = []
        while time.monotonic() < deadline:
            for received in self._reader.wait(max(0.0, deadline - time.monotonic())):
                reply = self._dispatch(received)
                if reply == "ok":
                    return extra
                if reply is not None:
                    raise self._error_reply(reply, line)
                extra.append(received)
        raise self._fault(f"GRBL did not answer {line!r} within {timeout_s:g} s",
                          DeviceError)  # fmt: skip

    def _wait_status(self, timeout_s: float = 1.0) -> None:
        assert self._reader is not None
        asked = time.monotonic()
        self._status_asked_s = asked
        self._write(STATUS_QUERY)
        deadline = asked + timeout_s
        while time.monotonic() < deadline:
            for received in self._reader.wait(max(0.0, deadline - time.monotonic())):
                self._dispatch(received)
            if self._status_time_s >= asked:
                return
            if time.monotonic() - self._status_asked_s > 0.25:  # the query byte may be lost
                self._status_asked_s = time.monotonic()
                self._write(STATUS_QUERY)
        raise TransientTimeoutError(f"GRBL sent no status report within {timeout_s:g} s")

    # ----- open ------------------------------------------------------------------------------

    def open(self) -> None:
        self._reset_state()
        # pyserial flushes input on open: an Arduino-based GRBL resets and prints its banner.
        # That reset is a power-up (grbl/main.c): the machine position is forgotten.
        self._reader = LineReader(self._open_port(), "GRBL", self.config.port)
        self.reset_on_open = self._wait_banner(self.open_timeout_s)
        if not self.reset_on_open:
            self._write(SOFT_RESET)  # it did not reset on open: ask for a banner (position kept)
            if not self._wait_banner(1.5):
                raise DeviceError(
                    f"no GRBL banner on {self.config.port} within {self.open_timeout_s:g} s "
                    "(not a GRBL controller, wrong baud rate, or still booting)"
                )
        time.sleep(0.05)
        self._reader.poll()  # anything printed after the banner ([MSG:...] of an alarm)
        for line in self._command("$I"):
            m = _OPT.match(line)
            if m:
                self.build_options, self.rx_bytes = m.group(1), int(m.group(3))
        self._wait_status()
        if self.status_axes and max(self.index) >= self.status_axes:
            raise DeviceError(
                f"GRBL reports {self.status_axes} axes; the device file uses "
                f"{AXIS_LETTERS[max(self.index)]}"
            )
        self._read_settings()
        self._write_settings()
        self._unlock_or_home()
        self._reset_overrides()
        self._read_work_offset()
        self._command("G21 G90 G94")
        self._check_limits()
        self._wait_status()
        if self.state not in ("Idle",):
            raise DeviceError(f"GRBL is in state {self.state!r}, not Idle: cannot stream")
        self._opened = True

    def _unlock_or_home(self) -> None:
        """`home: true`: ``$H`` (GRBL answers its ok when the cycle is done); else an alarm lock
        is lifted with ``$X`` when `unlock: true`, or refused."""
        self.alarm_at_open = self.state.startswith("Alarm")
        if self.home:
            if not self.grbl_settings.get(22, 0):
                raise DeviceError(
                    "`home: true` but homing is disabled on the controller ($22=0): enable it "
                    "(controller_settings: {22: 1}, with limit switches fitted) or drop `home`"
                )
            self._event("GRBL: homing ($H)")
            self._command("$H", timeout_s=self.home_timeout_s)
            self.homed = True
            self._wait_status()
        elif self.alarm_at_open:
            if not self.unlock:
                raise DeviceError(
                    "GRBL is in alarm lock: set `home: true` in the device file's settings to "
                    "home it ($H) at open, or `unlock: true` to unlock it ($X) where it stands"
                )
            self._command("$X")

    def _reset_overrides(self) -> None:
        """Feed and rapid overrides back to 100 % (a reset does that too, main.c), then read
        ``Ov:`` (report.c gives it within a few reports) and refuse anything else."""
        self.overrides = None  # only a report after the reset bytes counts
        self._write(FEED_OVERRIDE_RESET + RAPID_OVERRIDE_RESET)
        for _ in range(4):  # a change shows in the next report, or the one after with WCO
            self._wait_status()
            if self.overrides is not None:
                break
        if self.overrides is not None and tuple(self.overrides[:2]) != (100, 100):
            feed, rapid = self.overrides[:2]
            raise DeviceError(
                f"GRBL's overrides stay at feed {feed} %, rapid {rapid} % after 0x90/0x95 (reset "
                "to 100 %): the moves would not run in time; set them to 100 % on the controller"
            )

    def _read_work_offset(self) -> None:
        """The work offset (GRBL's WCO, interface.md): the coordinate system active in the
        parser (``$G``: G54-G59, a startup line may have chosen one) plus G92 plus the tool
        length offset on Z, from ``$#``. Status reports' ``WCO:`` replace it later."""
        wcs = None
        for line in self._command("$G"):
            m = _MODAL_WCS.match(line)
            if m:
                wcs = m.group(1)
        if wcs is None:
            raise DeviceError("GRBL's $G report names no coordinate system (G54-G59)")
        params: dict[str, np.ndarray] = {}
        for line in self._command("$#"):
            m = _PARAMETER.match(line)
            if m:
                params[m.group(1)] = np.array([float(v) for v in m.group(2).split(",")])
        if wcs not in params:
            raise DeviceError(f"GRBL's $# report has no {wcs} line")
        offset = np.zeros(len(AXIS_LETTERS))
        offset[: params[wcs].size] += params[wcs]
        g92 = params.get("G92", np.zeros(0))
        offset[: g92.size] += g92
        offset[2] += float(params.get("TLO", np.zeros(1))[0])  # TOOL_LENGTH_OFFSET_AXIS: Z
        self.work_coordinates = wcs
        self.wco_mm = offset * (MM_PER_INCH if self.grbl_settings.get(13, 0) else 1.0)

    def _wait_banner(self, timeout_s: float) -> bool:
        assert self._reader is not None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in self._reader.wait(max(0.0, deadline - time.monotonic())):
                m = _BANNER.match(line)
                if m:
                    major, minor = int(m.group(2)), int(m.group(3))
                    if (major, minor) < (1, 1):
                        raise DeviceError(
                            f"{line!r}: GRBL {major}.{minor} is not supported (needs 1.1 or "
                            "grblHAL: the status format changed)"
                        )
                    self.version = line
                    if m.group(1):  # grblHAL: larger buffers (refined by $I)
                        self.rx_bytes = 1024
                    return True
                if line.startswith("ALARM:"):
                    continue
        return False

    def _read_settings(self) -> None:
        for line in self._command("$$"):
            m = _SETTING.match(line)
            if m:
                self.grbl_settings[int(m.group(1))] = float(m.group(2))

    def _write_settings(self) -> None:
        for number, value in sorted(self.controller_settings.items()):
            current = self.grbl_settings.get(number)
            if current is not None and abs(current - value) <= 1e-9 * max(1.0, abs(value)):
                continue
            text = f"{value:g}" if value != int(value) else str(int(value))
            self._command(f"${number}={text}")
            self.grbl_settings[number] = value

    def _mm_per_unit(self, i: int) -> float:
        """GRBL mm per device unit of axis i (1 for mm; 1/steps-per-mm for steps)."""
        if self.axis_units == "mm":
            return 1.0
        steps = self.grbl_settings.get(100 + self.index[i], 0.0)
        if steps <= 0:
            raise DeviceError(f"GRBL ${100 + self.index[i]} (steps/mm) is not set")
        return 1.0 / steps

    def _check_limits(self) -> None:
        """Device-file limits against the controller's, before anything moves."""
        self.travel_mm: list[tuple[float, float] | None] = []
        soft = bool(self.grbl_settings.get(20, 0))
        for i, a in enumerate(self.config.axes):
            idx, letter = self.index[i], AXIS_LETTERS[self.index[i]]
            mm = abs(a.scale) * self._mm_per_unit(i)  # GRBL mm per path unit
            max_rate = self.grbl_settings.get(110 + idx)
            if a.limits.velocity is not None and max_rate is not None:
                if a.limits.velocity * mm * 60.0 > max_rate * (1 + 1e-9):
                    raise LimitExceededError(
                        f"{a.channel}: the device file allows {a.limits.velocity:g} {a.unit}/s "
                        f"({a.limits.velocity * mm * 60:g} mm/min) but GRBL's ${110 + idx} max "
                        f"rate of {letter} is {max_rate:g} mm/min; lower the limit or raise "
                        f"${110 + idx}"
                    )
            accel = self.grbl_settings.get(120 + idx)
            if a.limits.acceleration is not None and accel is not None:
                if a.limits.acceleration * mm > accel * (1 + 1e-9):
                    raise LimitExceededError(
                        f"{a.channel}: the device file allows {a.limits.acceleration:g} "
                        f"{a.unit}/s^2 ({a.limits.acceleration * mm:g} mm/s^2) but GRBL's "
                        f"${120 + idx} acceleration of {letter} is {accel:g} mm/s^2"
                    )
            travel = self.grbl_settings.get(130 + idx)
            if not soft or travel is None:
                self.travel_mm.append(None)
                continue
            self._require_homed()
            box = (0.0, travel) if self._box_side(i) == "positive" else (-travel, 0.0)
            self.travel_mm.append(box)
            if a.limits.position is not None:
                ends = [self._machine_mm(i, v) for v in a.limits.position]
                if min(ends) < box[0] - 1e-6 or max(ends) > box[1] + 1e-6:
                    raise LimitExceededError(
                        f"{a.channel}: the device file's range {list(a.limits.position)} "
                        f"{a.unit} is {min(ends):.3f}..{max(ends):.3f} mm in machine "
                        f"coordinates ({self.work_coordinates} offset "
                        f"{self.wco_mm[idx]:g} mm), outside GRBL's soft limits on {letter} "
                        f"[{box[0]:g}, {box[1]:g}] mm ($20=1, ${130 + idx}={travel:g})"
                    )

    def _require_homed(self) -> None:
        """Soft limits are in machine coordinates, which mean something only once homed."""
        if self.homed or not (self.reset_on_open or self.alarm_at_open):
            return  # homed now, or a position kept from before (soft reset, no alarm lock)
        why = ("it reset when the port opened (a power-up: the position is forgotten)"
               if self.reset_on_open else "it was in alarm lock at open")  # fmt: skip
        raise DeviceError(
            f"GRBL's soft limits ($20=1) are in machine coordinates, but the controller has not "
            f"been homed: {why}, so neither GRBL's soft limits nor this check know where the "
            "machine is; set `home: true` in the device file's settings to home it ($H) at open"
        )

    def _box_side(self, i: int) -> str:
        """Axis i's machine space, "negative" [-$13x, 0] or "positive" [0, $13x]: GRBL 1.1's rule
        (system.c system_check_travel_limits) is positive only in a HOMING_FORCE_SET_ORIGIN
        build (``Z`` in $I's options) for an axis homing towards - ($23 bit set)."""
        idx = self.index[i]
        force_origin = "Z" in self.build_options
        controller = (
            "positive" if force_origin and int(self.grbl_settings.get(23, 0)) & (1 << idx)
            else "negative"
        )  # fmt: skip
        wanted = self.machine_box[i]
        if wanted == "auto":
            return controller
        grbl_11 = bool(self.version) and not self.version.lower().startswith("grblhal")
        if grbl_11 and self.build_options and wanted != controller:
            a = self.config.axes[i]
            raise DeviceError(
                f"{a.channel}: `machine_box: {wanted}` but GRBL's machine space on "
                f"{AXIS_LETTERS[idx]} is {controller} (force-origin build: "
                f"{'yes' if force_origin else 'no'}, $23={int(self.grbl_settings.get(23, 0))}); "
                "drop the setting or correct it"
            )
        return wanted

    def _work_mm(self, i: int, value: float) -> float:
        return float(self.config.axes[i].to_device(value)) * self._mm_per_unit(i)

    def _machine_mm(self, i: int, value: float) -> float:
        return self._work_mm(i, value) + float(self.wco_mm[self.index[i]])

    # ----- streaming -------------------------------------------------------------------------

    def _fits(self, line: str) -> bool:
        used = sum(n for n, _ in self._inflight)
        return used + len(line) + 1 <= self.rx_bytes - 1

    def _transmit(self, line: str) -> None:
        self._write(line.encode("ascii") + b"\n")
        self._inflight.append((len(line) + 1, line))
        if len(self._inflight) == 1:
            self._last_ack_s = time.monotonic()
        self.lines_sent += 1

    def _interval_s(self) -> float:
        if not self._intervals:
            return self.nominal_period_s
        return float(np.median(self._intervals))

    def send(self, position: np.ndarray) -> None:
        now = time.monotonic()
        if self._last_call_s is not None:
            self._intervals.append(now - self._last_call_s)
        self._last_call_s = now
        self._service()
        position = np.asarray(position, dtype=float)
        work = np.array([self._work_mm(i, float(v)) for i, v in enumerate(position)])
        for i, box in enumerate(self.travel_mm):
            machine = work[i] + self.wco_mm[self.index[i]]
            if box is not None and not box[0] - 1e-6 <= machine <= box[1] + 1e-6:
                a = self.config.axes[i]
                raise self._fault(
                    f"refusing to send {a.channel}={position[i]:g} {a.unit}: machine "
                    f"{AXIS_LETTERS[self.index[i]]}{machine:.3f} is outside GRBL's soft limits "
                    f"[{box[0]:g}, {box[1]:g}] mm",
                    LimitExceededError,
                )
        self._samples_since_line += 1
        words = "".join(
            f"{AXIS_LETTERS[self.index[i]]}{w:.3f}" for i, w in enumerate(work)
        ).replace("-0.000", "0.000")
        if words == self._last_words:
            self._samples_since_line = 0  # standing still: nothing to send, no time to span
            return
        # the line runs from the last target sent (not from a held-back one it replaces)
        start = self._sent_target_mm if self._sent_target_mm is not None else self._current_mm()
        distance_mm = float(np.linalg.norm(work - start))
        duration_s = self._samples_since_line * self._interval_s()
        feed = max(distance_mm / duration_s * 60.0, 1.0)
        if self.mode == "jog":
            line = f"$J=G21G90{words}F{feed:.1f}"
        else:
            line = f"G1{words}F{feed:.1f}"
        self._last_words = words
        if self._pending is not None:
            self.lines_coalesced += 1
        if self._fits(line) and not self._too_far_ahead(work, feed / 60.0):
            self._transmit(line)
            self._sent_target_mm = work
            self._pending = None
            self._samples_since_line = 0
        else:
            # replaced by the next sample; sent when there is room and GRBL has caught up
            self._pending = (line, work, feed / 60.0)

    def _too_far_ahead(self, target_mm: np.ndarray, speed_mm_s: float) -> bool:
        """True when the machine (last status) is further from the last line sent than it
        covers in `max_lead_s` at the speed asked now: GRBL is behind, hold the next line."""
        if self._sent_target_mm is None or self.max_lead_s <= 0:
            return False
        age_s = time.monotonic() - self._status_time_s
        remaining_mm = float(np.linalg.norm(self._sent_target_mm - self._current_mm()))
        return remaining_mm > speed_mm_s * (self.max_lead_s + age_s) + 0.5

    def _current_mm(self) -> np.ndarray:
        """Where the mapped axes are, in work mm (from the last status)."""
        return np.array(
            [self.mpos_mm[idx] - self.wco_mm[idx] for idx in self.index], dtype=float
        )

    def read_positions(self) -> np.ndarray:
        self._service()
        age_s = time.monotonic() - self._status_time_s
        if age_s > max(1.5, 4 * self.status_period_s):
            raise TransientTimeoutError(f"GRBL: no status report for {age_s:.1f} s")
        work = self._current_mm()
        return self.from_device([w / self._mm_per_unit(i) for i, w in enumerate(work)])

    # ----- streamer hooks --------------------------------------------------------------------

    def prepare_stream(self, rate_hz: float, event) -> None:
        """The streamer's rate: the segment duration until send intervals are measured."""
        self.nominal_period_s = 1.0 / rate_hz
        self._event = event

    def decelerate(self) -> None:
        """On Ctrl-C: feed hold (GRBL decelerates within its own limits), then soft reset so the
        queued moves are dropped; the machine stays where it stopped."""
        self._event("GRBL: feed hold, then soft reset (queued moves dropped)")
        self.halt()

    def finish(self) -> bool:
        """After the last sample: wait until GRBL has run every queued move and is Idle."""
        if not self._drain():
            raise self._fault(f"GRBL did not finish the queued moves within "
                              f"{self.drain_timeout_s:g} s")  # fmt: skip
        self._event(f"GRBL: queue done ({plural(self.lines_sent, 'line')} sent, "
                    f"{plural(self.lines_coalesced, 'sample')} merged into longer "
                    "lines)")  # fmt: skip
        return True

    # ----- stopping --------------------------------------------------------------------------

    def stop(self, mode: StopMode) -> None:
        if self._port is None:
            return
        with contextlib.suppress(Exception):  # stop must not raise on a dead link
            if not self._faulted and StopMode(mode) == StopMode.HOLD and self._drain():
                return
        with contextlib.suppress(Exception):
            self.halt()

    def _drain(self) -> bool:
        """Wait until every queued move has run and GRBL reports Idle; False on timeout."""
        self._draining = True  # the held-back last target goes out as soon as it fits
        deadline = time.monotonic() + self.drain_timeout_s
        while time.monotonic() < deadline:
            self._service()
            if self._pending is None and not self._inflight and self.state == "Idle":
                if self._status_time_s > self._last_ack_s:  # a report after the last ok
                    return True
            time.sleep(0.01)
        return False

    def halt(self) -> None:
        """Stop now: feed hold (jog cancel in jog mode), wait for the stop, soft reset. In Alarm
        (an ``ALARM:n`` seen, or the Alarm state) the motion has already stopped and GRBL answers
        nothing after a critical one (protocol.c): the soft reset goes out at once."""
        assert self._reader is not None
        self._pending = None
        if not self.state.startswith("Alarm"):
            if self.mode == "jog":
                self._write(JOG_CANCEL)
                self._wait_state(("Idle",), 3.0)
            else:
                self._write(FEED_HOLD)
                self._wait_state(("Hold:0", "Idle"), 3.0)
        if self.mode != "jog" or self.state.startswith("Alarm"):
            self._write(SOFT_RESET)  # flushes the queue; position kept when at rest
        self._inflight.clear()
        self._opened = False  # the banner that follows is expected
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            if any(_BANNER.match(line) for line in self._reader.wait(0.1)):
                break

    def _wait_state(self, states: tuple[str, ...], timeout_s: float) -> None:
        assert self._reader is not None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            asked = time.monotonic()
            self._write(STATUS_QUERY)
            while time.monotonic() < min(deadline, asked + 0.1):
                for line in self._reader.wait(0.02):
                    with contextlib.suppress(DeviceError):
                        self._dispatch(line)
                if self.state.startswith("Alarm"):
                    return  # an ALARM:n arrived: stopped already, and `?` may go unanswered
            if self._status_time_s >= asked and self.state in states:
                return
