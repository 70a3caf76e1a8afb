"""The GRBL 1.1 controller state machine (serial protocol side) of the simulator.

Input path, as in grbl/serial.c + protocol.c: every received byte first passes the real-time
filter (``?`` ``!`` ``~`` 0x18 and every byte >= 0x80: acted on at once, never buffered); the rest
go into a 128-byte ring (127 usable) and bytes that do not fit are dropped silently (counted in
``overflow_bytes``). The protocol loop pulls bytes out of the ring into a line buffer; a complete
line is parsed and executed. A motion line needs a free planner block (15 usable of 16, as in
grbl's ``plan_check_full_buffer``); while the planner is full the line waits, the ring fills, and
its ``ok`` is held back: the back-pressure character-counting senders rely on.

Resets (grbl/main.c): the port "opening" (the client flushing its input, as pyserial does on
``open()``) is the Arduino auto-reset, a **power-up**: the machine position is forgotten (zero
wherever the carriage physically is; ``physical_mm`` in the stats keeps the truth), G92 and the
overrides are cleared, and with homing enabled (``$22=1``, HOMING_INIT_LOCK) it starts locked in
Alarm. ``reset_on_open=False`` turns this off. A soft reset (0x18) keeps the position and an
alarm state. Both print the banner and then run the startup lines (``$N0``/``$N1``, printed as
``>line:ok``) unless in Alarm (protocol.c). A sender must not call ``reset_input_buffer()``
mid-job.

Work coordinates (gcode.py): G54-G59 are stored (``coord_systems=``, kept over resets like the
EEPROM; set with G10 L2/L20), the active one is G54 after every reset unless a startup line
selects another; ``$#`` and ``$G`` report them, status reports give MPos (``$10=1``) or WPos and
``WCO:`` = active system + G92 (report.c: in the first report after a reset, then every 10th
idle / 30th busy report, and in the next one after a change). ``Ov:feed,rapid,spindle`` follows
the same counters (second report after a reset, every 10th idle / 20th busy, next report after a
change, one later when ``WCO:`` is in it). ``report_wco=False`` / ``report_overrides=False`` are
builds with REPORT_FIELD_WORK_COORD_OFFSET / REPORT_FIELD_OVERRIDES commented out (config.h).

Homing (``$H``, limits.c): only with ``$22=1`` (else error:5); the carriage runs to its switch at
the seek rate ``$25`` (state Home, no line is processed meanwhile), then the machine position is
set: ``-$27`` (pull-off) for an axis homing towards + ($23 bit clear), ``-$13x + $27`` towards -,
or 0 with ``homing_force_origin=True`` (the HOMING_FORCE_SET_ORIGIN build, ``Z`` in ``$I``'s
OPT). Soft limits (``$20=1``, system.c ``system_check_travel_limits``): machine space is
[-$13x, 0] per axis, or [0, $13x] for an axis with its $23 bit set in a force-origin build.

Alarms (protocol.c ``protocol_exec_rt_system``): ALARM:1 (hard limit) and ALARM:2 (soft limit)
are critical: the controller answers nothing, not even ``?``, until a soft reset, after which it
stays in Alarm (``[MSG:'$H'|'$X' to unlock]``). A soft reset while moving is ALARM:3, during
homing ALARM:6.

Deviations worth knowing: a pty has no wire time, so one client write lands in the ring at
once (a 300-byte blast overflows even with an empty planner); no junction look-ahead (every
block starts and ends at rest); homing runs at the seek rate only (no slow locate pass) and
reports the position only when done; a soft-limit alarm stops at once instead of decelerating
first; no tool length offset; 3 axes (A/B/C words are error:20, as in a standard build).

Faults (see :mod:`motionpath_simulators.serialsim` for the grammar):

- ``alarm=T``      hard limit: ALARM:1 T s after start, whatever the state (stops motion at
  once; critical: everything but 0x18 is ignored until reset).
- ``jobalarm=T``   the same, T s after the first motion line was queued (mid-job).
- ``feedov=P@T``   the feed override becomes P % T s after the first motion line was queued
  (someone at a pendant or keypad), as if sent with 0x91-0x94.
- ``dropbytes=P``  each received byte (real-time ones included) is lost with probability P.
- ``disconnect=T`` the pty is closed T s after start (the client sees EIO / SerialException).
- ``jobdisconnect=T`` the same, T s after the first motion line was queued.
- ``seed=N``       seed of the random generator used by ``dropbytes``.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from motionpath_simulators.grbl import gcode, settings
from motionpath_simulators.grbl.motion import Executor, plan_block
from motionpath_simulators.serialsim import (
    PtyDevice,
    parse_fault_spec,
    parse_index_at_time,
    parse_probability,
    parse_seconds,
)

BANNER = "Grbl 1.1h ['$' for help]"
RX_BUFFER_BYTES = 128
RX_USABLE_BYTES = RX_BUFFER_BYTES - 1
PLANNER_BLOCKS = 16
LINE_BUFFER_CHARS = 80  # lines may hold 79 characters after whitespace removal
N_STARTUP_LINES = 2
# report.c refresh counts (config.h REPORT_OVR/WCO_REFRESH_*_COUNT)
WCO_REFRESH_IDLE, WCO_REFRESH_BUSY = 10, 30
OVR_REFRESH_IDLE, OVR_REFRESH_BUSY = 10, 20
BUSY_STATES = ("Home", "Run", "Hold:0", "Hold:1", "Jog", "Door")
FAULT_SCHEMA = {
    "alarm": parse_seconds,
    "jobalarm": parse_seconds,
    "feedov": parse_index_at_time,
    "dropbytes": parse_probability,
    "disconnect": parse_seconds,
    "jobdisconnect": parse_seconds,
    "seed": int,
}
_HELP = "[HLP:$$ $# $G $I $N $x=val $Nx=line $J=line $SLP $C $X $H ~ ! ? ctrl-x]"
_NEEDS_IDLE = ("$$", "$X", "$H", "$C", "$#")
_COORD_NAMES = ("G54", "G55", "G56", "G57", "G58", "G59")


def _coord_table(given: Mapping[Any, Sequence[float]] | None) -> list[list[float]]:
    """``{"G54": [x, y, z]}`` or ``{1: [...]}`` (P number) -> the stored G54..G59 table."""
    table = gcode.zero_coord_systems()
    for key, values in (given or {}).items():
        name = str(key).upper()
        index = _COORD_NAMES.index(name) if name in _COORD_NAMES else int(key) - 1
        if not 0 <= index < len(table):
            raise ValueError(f"coordinate system {key!r}: expected G54..G59 or 1..6")
        table[index][: len(values)] = [float(v) for v in values]
    return table


class GrblDevice(PtyDevice):
    """Simulated GRBL 1.1h controller (3 axes, 115200 baud); options in the module docstring."""

    def __init__(
        self,
        faults: str = "",
        reset_on_open: bool = True,
        settings_override: dict[int, float] | None = None,
        coord_systems: Mapping[Any, Sequence[float]] | None = None,
        startup_lines: Iterable[str] = (),
        report_wco: bool = True,
        report_overrides: bool = True,
        homing_force_origin: bool = False,
    ) -> None:
        super().__init__()
        self.faults = parse_fault_spec(faults, FAULT_SCHEMA)
        self._rng = random.Random(self.faults.get("seed", 0))
        self.reset_on_open = reset_on_open
        self.settings = dict(settings.DEFAULT_SETTINGS)
        self.settings.update(settings_override or {})
        self.coord_systems = _coord_table(coord_systems)  # "EEPROM": kept over resets
        self.startup_lines = [gcode.clean_line(s) for s in startup_lines]
        if len(self.startup_lines) > N_STARTUP_LINES:
            raise ValueError(f"at most {N_STARTUP_LINES} startup lines")
        self.startup_lines += [""] * (N_STARTUP_LINES - len(self.startup_lines))
        self.report_wco = report_wco
        self.report_overrides = report_overrides
        self.homing_force_origin = homing_force_origin
        self.executor = Executor(PLANNER_BLOCKS - 1)
        self.physical_offset_mm = [0.0, 0.0, 0.0]  # carriage = machine position + this
        self.rx = bytearray()
        self.line = bytearray()
        self.pending: tuple[str, gcode.Move, bool] | None = None  # line waiting for the planner
        self.modal = gcode.ModalState(coord_systems=self.coord_systems)
        self.state = "Idle"
        self.critical = False
        self.jog_cancel_pending = False
        self.overrides = {"feed": 100, "rapid": 100, "spindle": 100}
        self.spindle_rpm = 0.0
        self.homed = False
        self._homing: tuple[float, list[float]] | None = None  # (done at, machine position)
        self._wco_counter = 0
        self._ovr_counter = 0
        self._last_s = time.monotonic()
        self._job_start_s: float | None = None  # the first motion line queued
        self._fired: set[str] = set()
        self.counters = {
            "lines_received": 0, "replies": 0, "oks": 0, "errors": 0, "overflow_bytes": 0,
            "fault_dropped_bytes": 0, "max_rx_fill": 0, "status_reports": 0, "resets": 0,
            "realtime_bytes": 0, "unanswered_status_queries": 0, "homing_cycles": 0,
        }  # fmt: skip
        self.error_codes: list[int] = []
        self.alarm_codes: list[int] = []
        self.alarm_times_s: list[float] = []  # since start, one per ALARM:n
        self.reset_times_s: list[float] = []  # since start, one per reset (power-up or 0x18)
        if self.settings[22]:
            self.state = "Alarm"
        self._banner()
        self._run_startup_lines()

    # ------------------------------------------------------------------ output helpers

    def _push(self, text: str) -> None:
        self.send(text.encode("ascii") + b"\r\n")

    def _banner(self) -> None:
        self.send(b"\r\n" + BANNER.encode("ascii") + b"\r\n")
        if self.state == "Alarm":
            self._push("[MSG:'$H'|'$X' to unlock]")

    def _reply(self, code: int) -> None:
        self.counters["replies"] += 1
        if code == 0:
            self.counters["oks"] += 1
            self._push("ok")
        else:
            self.counters["errors"] += 1
            self.error_codes.append(code)
            self._push(f"error:{code}")

    def _alarm(self, code: int, critical: bool) -> None:
        self.executor.flush()
        self.pending = None
        self._homing = None
        self.state = "Alarm"
        self.critical = critical
        self.alarm_codes.append(code)
        self.alarm_times_s.append(time.monotonic() - self.start_time_s)
        self._push(f"ALARM:{code}")
        if critical:
            self._push("[MSG:Reset to continue]")

    # ------------------------------------------------------------------ input

    def on_input_flush(self, now_s: float) -> None:
        if self.reset_on_open:
            self.poll(now_s)
            self._power_up()

    def on_data(self, data: bytes, now_s: float) -> None:
        self.poll(now_s)
        drop_p = self.faults.get("dropbytes", 0.0)
        for byte in data:
            if drop_p and self._rng.random() < drop_p:
                self.counters["fault_dropped_bytes"] += 1
                continue
            if byte in b"?!~\x18" or byte >= 0x80:
                self.counters["realtime_bytes"] += 1
                self._realtime(byte)
                continue
            if len(self.rx) >= RX_USABLE_BYTES:
                self.counters["overflow_bytes"] += 1
                continue
            self.rx.append(byte)
            self.counters["max_rx_fill"] = max(self.counters["max_rx_fill"], len(self.rx))
        self._process_rx()

    def _realtime(self, byte: int) -> None:
        if byte == 0x18:
            self._soft_reset(abort_alarm=True)
        elif self.critical:  # protocol.c: the critical-alarm loop waits for a reset only
            if byte == ord("?"):
                self.counters["unanswered_status_queries"] += 1
            return
        elif byte == ord("?"):
            self.counters["status_reports"] += 1
            self._push(self.status_report())
        elif self._homing is not None:
            return  # homing: only status and reset are acted on here
        elif byte == ord("!"):
            self._feed_hold()
        elif byte == ord("~"):
            if self.state == "Hold:0":
                self.executor.holding = False
                self.state = "Run" if self.executor.busy else "Idle"
        elif byte == 0x85:
            if self.state == "Jog":
                self.jog_cancel_pending = True
                self.executor.holding = True
        elif 0x90 <= byte <= 0x9E:
            self._override(byte)

    def _feed_hold(self) -> None:
        if self.state == "Run":
            self.executor.holding = True
            self.state = "Hold:1"
        elif self.state == "Idle":
            self.executor.holding = True
            self.state = "Hold:0"
        elif self.state == "Jog":  # a feed hold cancels a jog
            self.jog_cancel_pending = True
            self.executor.holding = True

    def _override(self, byte: int) -> None:
        """0x90-0x94 feed, 0x95-0x97 rapid, 0x99-0x9D spindle (config.h CMD_*_OVR_*)."""
        feed, rapid = self.overrides["feed"], self.overrides["rapid"]
        steps = {0x91: 10, 0x92: -10, 0x93: 1, 0x94: -1}
        if byte == 0x90:
            feed = 100
        elif byte in steps:
            feed = min(200, max(10, feed + steps[byte]))
        elif byte in (0x95, 0x96, 0x97):
            rapid = {0x95: 100, 0x96: 50, 0x97: 25}[byte]
        elif 0x99 <= byte <= 0x9D:
            step = {0x99: 100, 0x9A: 10, 0x9B: -10, 0x9C: 1, 0x9D: -1}[byte]
            current = self.overrides["spindle"]
            new = 100 if byte == 0x99 else min(200, max(10, current + step))
            if new != current:
                self.overrides["spindle"] = new
                self._ovr_counter = 0
        self._set_motion_overrides(feed, rapid)

    def _set_motion_overrides(self, feed: int, rapid: int) -> None:
        if (feed, rapid) != (self.overrides["feed"], self.overrides["rapid"]):
            self.overrides["feed"], self.overrides["rapid"] = feed, rapid
            self._ovr_counter = 0  # protocol.c: "Set to report change immediately"

    def _clear_runtime(self) -> None:
        """What every reset clears (main.c: the sys struct, planner, parser state)."""
        self.counters["resets"] += 1
        self.reset_times_s.append(time.monotonic() - self.start_time_s)
        self.executor.flush()
        self.executor.holding = False
        self.rx.clear()
        self.line.clear()
        self.pending = None
        self._homing = None
        self.jog_cancel_pending = False
        self.critical = False
        self.overrides = {"feed": 100, "rapid": 100, "spindle": 100}
        self._wco_counter = self._ovr_counter = 0
        self.modal = gcode.ModalState(
            position_mm=list(self.executor.position_mm), coord_systems=self.coord_systems
        )

    def _soft_reset(self, abort_alarm: bool) -> None:
        moving = self.state in ("Run", "Jog", "Hold:1")
        homing = self._homing is not None
        self._clear_runtime()
        if abort_alarm and (moving or homing):
            code = 6 if homing else 3
            self.alarm_codes.append(code)
            self.alarm_times_s.append(time.monotonic() - self.start_time_s)
            self._push(f"ALARM:{code}")
            self.state = "Alarm"
        elif self.state != "Alarm":
            self.state = "Idle"
        self._banner()
        self._run_startup_lines()

    def _power_up(self) -> None:
        """A hardware reset (the Arduino auto-reset on open): the position is forgotten."""
        for axis in range(3):
            self.physical_offset_mm[axis] += self.executor.position_mm[axis]
        self.executor.position_mm = [0.0, 0.0, 0.0]
        self.homed = False
        self._clear_runtime()
        self.state = "Alarm" if self.settings[22] else "Idle"
        self._banner()
        self._run_startup_lines()

    def _run_startup_lines(self) -> None:
        """protocol.c: after the banner, unless in Alarm, each stored ``$N`` line runs and is
        reported ``>line:ok`` (or ``>line:error:N``)."""
        if self.state == "Alarm":
            return
        for text in self.startup_lines:
            if not text:
                continue
            try:
                move = gcode.parse(text, self.modal)
                code = 0
            except gcode.GcodeError as error:
                move, code = None, error.code
            if move is not None:
                self.modal.position_mm = list(move.target_mm)
                self.pending = (text, move, False)
                self._try_plan(reply=False)
            self._push(f">{text}:" + ("ok" if code == 0 else f"error:{code}"))
        self._take_wco_change()

    def _take_wco_change(self) -> None:
        if self.modal.wco_changed:
            self.modal.wco_changed = False
            self._wco_counter = 0  # system.c system_flag_wco_change

    # ------------------------------------------------------------------ protocol loop

    def _process_rx(self) -> None:
        while not self.critical and self._homing is None:
            if self.pending is not None:
                if not self._try_plan():
                    return
                continue
            if not self.rx:
                return
            byte = self.rx.pop(0)
            if byte in b"\r\n":
                raw = self.line.decode("ascii", errors="replace")
                self.line.clear()
                self._execute_line(raw)
            elif len(self.line) < 4096:  # longer lines are error:11 anyway
                self.line.append(byte)

    def _try_plan(self, reply: bool = True) -> bool:
        """Queue the pending motion line if the planner has room; reply ok. False if full."""
        if self.executor.free_blocks <= 0:
            return False
        assert self.pending is not None
        _, move, jog = self.pending
        self.pending = None
        max_rate = (self.settings[110], self.settings[111], self.settings[112])
        accel = (self.settings[120], self.settings[121], self.settings[122])
        start = self.executor.queue[-1].target_mm if self.executor.queue else None
        block = plan_block(list(start) if start else self.executor.position_mm, move.target_mm,
                           move.feed_mm_min, move.rapid, jog, max_rate, accel)  # fmt: skip
        self.executor.push(block)
        if self._job_start_s is None:
            self._job_start_s = time.monotonic()
        if self.state == "Idle":
            self.state = "Jog" if jog else "Run"
        if reply:
            self._reply(0)
        return True

    def _execute_line(self, raw: str) -> None:
        self.counters["lines_received"] += 1
        text = gcode.clean_line(raw)
        if len(text) >= LINE_BUFFER_CHARS:
            self._reply(11)
        elif not text:
            self._reply(0)
        elif text.startswith("$"):
            self._system_command(text)
        else:
            self._gcode_line(text)

    def _gcode_line(self, text: str) -> None:
        if self.state in ("Alarm", "Jog"):
            self._reply(9)
            return
        try:
            move = gcode.parse(text, self.modal)
        except gcode.GcodeError as error:
            self._reply(error.code)
            return
        finally:
            self._take_wco_change()
        if move is None or self.state == "Check":
            if move is not None:
                self.modal.position_mm = list(move.target_mm)
            self._reply(0)
            return
        if self.settings[20] and not self._within_travel(move.target_mm):
            self._alarm(2, critical=True)  # no reply: grbl resets before answering this line
            return
        self.modal.position_mm = list(move.target_mm)
        self.stamp()
        self.pending = (text, move, False)
        self._try_plan()

    def machine_box(self, axis: int) -> tuple[float, float]:
        """Soft-limit machine space of an axis (system.c system_check_travel_limits)."""
        travel = self.settings[130 + axis]
        if self.homing_force_origin and int(self.settings[23]) & (1 << axis):
            return (0.0, travel)
        return (-travel, 0.0)

    def _within_travel(self, target_mm: tuple[float, float, float]) -> bool:
        boxes = [self.machine_box(axis) for axis in range(3)]
        pairs = zip(target_mm, boxes, strict=True)
        return all(lo - 1e-6 <= x <= hi + 1e-6 for x, (lo, hi) in pairs)

    def _system_command(self, text: str) -> None:
        idle_or_alarm = self.state in ("Idle", "Alarm")
        if text.startswith("$J"):
            self._jog(text)
        elif text == "$":
            self._push(_HELP)
            self._reply(0)
        elif text.startswith("$N"):
            self._startup_command(text)
        elif text in _NEEDS_IDLE or (text[1:2].isdigit() and "=" in text):
            if not (idle_or_alarm or (self.state == "Check" and text != "$H")):
                self._reply(8)
            elif text == "$$":
                for line in settings.listing(self.settings):
                    self._push(line)
                self._reply(0)
            elif text == "$X":
                if self.state == "Alarm":
                    self._push("[MSG:Caution: Unlocked]")
                    self.state = "Idle"
                self._reply(0)
            elif text == "$H":
                self._home()
            elif text == "$C":
                self._toggle_check()
            elif text == "$#":
                self._parameters_report()
                self._reply(0)
            else:
                self._write_setting(text)
        elif text == "$G":
            self._push(self._modal_report())
            self._reply(0)
        elif text == "$I":
            self._push("[VER:1.1h.20190830:]")
            options = "V" + ("Z" if self.homing_force_origin else "")
            self._push(f"[OPT:{options},{PLANNER_BLOCKS - 1},{RX_BUFFER_BYTES}]")
            self._reply(0)
        else:
            self._reply(3)

    def _startup_command(self, text: str) -> None:
        """``$N`` lists the startup lines; ``$Nx=line`` stores one (Idle only, system.c)."""
        if text == "$N":
            if self.state not in ("Idle", "Alarm"):
                self._reply(8)
                return
            for index, line in enumerate(self.startup_lines):
                self._push(f"$N{index}={line}")
            self._reply(0)
            return
        number_text, sep, line = text[2:].partition("=")
        if not sep or not number_text.isdigit() or int(number_text) >= N_STARTUP_LINES:
            self._reply(3)
        elif self.state != "Idle":
            self._reply(8)
        else:
            self.startup_lines[int(number_text)] = line
            self._reply(0)

    def _write_setting(self, text: str) -> None:
        number_text, _, value_text = text[1:].partition("=")
        try:
            number = int(number_text)
        except ValueError:
            self._reply(3)
            return
        try:
            value = float(value_text)
        except ValueError:
            self._reply(2)
            return
        code = settings.validate_write(self.settings, number, value)
        if code == 0:
            self.settings[number] = value
        self._reply(code)

    def _home(self) -> None:
        """Start the homing cycle; it ends in `_advance_homing` (the ``ok`` comes then)."""
        if not self.settings[22]:
            self._reply(5)
            return
        self.executor.flush()
        pulloff = self.settings[27]
        home = []
        for axis in range(3):
            if self.homing_force_origin:
                home.append(0.0)
            elif int(self.settings[23]) & (1 << axis):  # homes towards -: the far end
                home.append(-self.settings[130 + axis] + pulloff)
            else:
                home.append(-pulloff)
        physical = [p + o for p, o in zip(self.executor.position_mm, self.physical_offset_mm,
                                          strict=True)]  # fmt: skip
        distance = max(abs(p - h) for p, h in zip(physical, home, strict=True))
        seek_mm_s = max(self.settings[25], 1.0) / 60.0
        self._homing = (time.monotonic() + distance / seek_mm_s + 0.05, home)
        self.state = "Home"

    def _advance_homing(self, now_s: float) -> None:
        if self._homing is None or now_s < self._homing[0]:
            return
        home = self._homing[1]
        self._homing = None
        self.executor.position_mm = list(home)
        self.physical_offset_mm = [0.0, 0.0, 0.0]  # the carriage is where GRBL says
        self.modal.position_mm = list(home)
        self.homed = True
        self.counters["homing_cycles"] += 1
        self.state = "Idle"
        self._run_startup_lines()  # system.c: after a successful $H
        self._reply(0)

    def _toggle_check(self) -> None:
        if self.state == "Check":
            self._push("[MSG:Disabled]")
            self._reply(0)
            self.state = "Idle"
            self._soft_reset(abort_alarm=False)
        elif self.state == "Idle":
            self.state = "Check"
            self._push("[MSG:Enabled]")
            self._reply(0)
        else:
            self._reply(8)

    def _jog(self, text: str) -> None:
        if self.state not in ("Idle", "Jog"):
            self._reply(8)
            return
        if not text.startswith("$J="):
            self._reply(3)
            return
        jog_state = gcode.ModalState(
            inches=self.modal.inches, incremental=self.modal.incremental,
            position_mm=list(self.modal.position_mm), wcs=self.modal.wcs,
            coord_systems=self.coord_systems, g92_mm=list(self.modal.g92_mm),
        )  # fmt: skip
        try:
            move = gcode.parse(text[3:], jog_state, jog=True)
        except gcode.GcodeError as error:
            self._reply(error.code)
            return
        if move is None:
            self._reply(0)
            return
        if self.settings[20] and not self._within_travel(move.target_mm):
            self._reply(15)
            return
        self.modal.position_mm = list(move.target_mm)
        self.pending = (text, move, True)
        self._try_plan()

    # ------------------------------------------------------------------ time

    def poll(self, now_s: float) -> float:
        dt_s = max(0.0, now_s - self._last_s)
        self._last_s = now_s
        elapsed_s = now_s - self.start_time_s
        self.executor.speed_scale = self._speed_scale()
        self.executor.advance(dt_s)
        self._advance_homing(now_s)
        self._fault_events(now_s, elapsed_s)
        self._update_state()
        self._process_rx()
        if self.executor.busy or self._homing is not None:
            return 0.002
        return 0.05

    def _speed_scale(self) -> float:
        block = self.executor.current
        if block is None or block.jog:
            return 1.0  # jog.c: jogs do not honour the feed override
        return (self.overrides["rapid"] if block.rapid else self.overrides["feed"]) / 100.0

    def _fault_events(self, now_s: float, elapsed_s: float) -> None:
        in_job_s = -math.inf if self._job_start_s is None else now_s - self._job_start_s
        alarm_s, job_alarm_s = self.faults.get("alarm"), self.faults.get("jobalarm")
        if alarm_s is not None and "alarm" not in self._fired and elapsed_s >= alarm_s:
            self._fired.add("alarm")
            self._alarm(1, critical=True)
        if job_alarm_s is not None and "jobalarm" not in self._fired and in_job_s >= job_alarm_s:
            self._fired.add("jobalarm")
            self._alarm(1, critical=True)
        feedov = self.faults.get("feedov")
        if feedov is not None and "feedov" not in self._fired and in_job_s >= feedov[1]:
            self._fired.add("feedov")
            self._set_motion_overrides(min(200, max(10, feedov[0])), self.overrides["rapid"])
        disconnect_s = self.faults.get("disconnect")
        if disconnect_s is not None and elapsed_s >= disconnect_s:
            self.disconnect_requested = True
        job_disconnect_s = self.faults.get("jobdisconnect")
        if job_disconnect_s is not None and in_job_s >= job_disconnect_s:
            self.disconnect_requested = True

    def _update_state(self) -> None:
        stopped = self.executor.speed_mm_s == 0.0
        if self.jog_cancel_pending and stopped:
            self.executor.flush()
            self.executor.holding = False
            self.jog_cancel_pending = False
            self.pending = None
            self.rx_sync_after_jog()
            self.state = "Idle"
            return
        if self.state == "Hold:1" and stopped:
            self.state = "Hold:0"
        elif self.state in ("Run", "Jog") and not self.executor.busy and self.pending is None:
            self.state = "Idle"
        elif self.state == "Idle" and self.executor.busy:
            self.state = "Jog" if self.executor.queue[0].jog else "Run"

    def rx_sync_after_jog(self) -> None:
        """After a jog cancel the parser position follows the machine (grbl protocol.c)."""
        self.modal.position_mm = list(self.executor.position_mm)

    # ------------------------------------------------------------------ reports

    def _axis_values(self, values_mm: Sequence[float]) -> str:
        """report.c report_util_axis_values: mm with 3 decimals, or inches with 4 ($13=1)."""
        if self.settings[13]:
            return ",".join(f"{x / gcode.MM_PER_INCH:.4f}" for x in values_mm)
        return ",".join(f"{x:.3f}" for x in values_mm)

    def status_report(self) -> str:
        """report.c report_realtime_status, with its WCO/Ov refresh counters."""
        inches = bool(self.settings[13])
        scale = 1 / gcode.MM_PER_INCH if inches else 1.0
        wco = self.modal.work_offset_mm()
        machine = list(self.executor.position_mm)
        if int(self.settings[10]) & 1:
            fields = [self.state, f"MPos:{self._axis_values(machine)}"]
        else:
            work = [m - w for m, w in zip(machine, wco, strict=True)]
            fields = [self.state, f"WPos:{self._axis_values(work)}"]
        feed = self.executor.speed_mm_s * 60.0 * scale
        feed_text = f"{feed:.1f}" if inches else f"{feed:.0f}"
        if int(self.settings[10]) & 2:
            fields.append(f"Bf:{self.executor.free_blocks},{RX_BUFFER_BYTES - len(self.rx)}")
        fields.append(f"FS:{feed_text},{self.spindle_rpm:.0f}")
        busy = self.state in BUSY_STATES
        if self.report_wco:
            if self._wco_counter > 0:
                self._wco_counter -= 1
            else:
                self._wco_counter = (WCO_REFRESH_BUSY if busy else WCO_REFRESH_IDLE) - 1
                if self._ovr_counter == 0:
                    self._ovr_counter = 1  # Ov waits one report when WCO is in this one
                fields.append(f"WCO:{self._axis_values(wco)}")
        if self.report_overrides:
            if self._ovr_counter > 0:
                self._ovr_counter -= 1
            else:
                self._ovr_counter = (OVR_REFRESH_BUSY if busy else OVR_REFRESH_IDLE) - 1
                ov = self.overrides
                fields.append(f"Ov:{ov['feed']},{ov['rapid']},{ov['spindle']}")
        return "<" + "|".join(fields) + ">"

    def _parameters_report(self) -> None:
        """``$#`` (report.c report_ngc_parameters): the stored systems, G28/G30, G92, TLO."""
        for name, values in zip(_COORD_NAMES, self.coord_systems, strict=True):
            self._push(f"[{name}:{self._axis_values(values)}]")
        self._push(f"[G28:{self._axis_values([0.0] * 3)}]")
        self._push(f"[G30:{self._axis_values([0.0] * 3)}]")
        self._push(f"[G92:{self._axis_values(self.modal.g92_mm)}]")
        self._push("[TLO:0.000]")
        self._push("[PRB:0.000,0.000,0.000:0]")

    def _modal_report(self) -> str:
        """``$G`` (report.c report_gcode_modes)."""
        motion = f"G{self.modal.motion}"
        units = "G20" if self.modal.inches else "G21"
        distance = "G91" if self.modal.incremental else "G90"
        feed = self.modal.feed_mm_min / (gcode.MM_PER_INCH if self.modal.inches else 1.0)
        wcs = _COORD_NAMES[self.modal.wcs]
        return f"[GC:{motion} {wcs} G17 {units} {distance} G94 M5 M9 T0 F{feed:g} S0]"

    def stats(self) -> dict[str, Any]:
        """Counters plus ``state``, ``position_mm`` [x, y, z] (machine position, as GRBL
        believes it), ``physical_mm`` (where the carriage is, in the frame of the last homing),
        ``work_offset_mm`` (WCO), ``wcs`` (G54..), ``homed``, ``lines_executed`` (motion blocks
        completed), ``planner_blocks``, ``rx_fill``, ``error_codes``, ``alarm_codes``,
        ``alarm_times_s`` / ``reset_times_s`` (since start), ``overrides`` and ``settings``."""
        position = list(self.executor.position_mm)
        physical = [p + o for p, o in zip(position, self.physical_offset_mm, strict=True)]
        return {
            **self.counters,
            "state": self.state,
            "position_mm": position,
            "physical_mm": physical,
            "work_offset_mm": self.modal.work_offset_mm(),
            "wcs": _COORD_NAMES[self.modal.wcs],
            "homed": self.homed,
            "lines_executed": self.executor.completed_blocks,
            "planner_blocks": len(self.executor.queue),
            "rx_fill": len(self.rx),
            "error_codes": list(self.error_codes),
            "alarm_codes": list(self.alarm_codes),
            "alarm_times_s": list(self.alarm_times_s),
            "reset_times_s": list(self.reset_times_s),
            "overrides": dict(self.overrides),
            "settings": dict(self.settings),
            "disconnected": self.disconnect_requested,
        }
