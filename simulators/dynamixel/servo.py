"""One simulated X-series servo: its control table and a profile-limited motion model.

Units on the wire (as on the real servo): position in ticks (4096 per revolution), velocity in
0.229 rpm, profile acceleration in 214.577 rev/min^2. Internally the motion state is float ticks
and ticks/s in the *user frame* (the frame of goal and present position); with drive mode bit 0
(reverse) the shaft turns the other way, reported as `shaft_position` in `snapshot()`.

Time-based profile (drive mode bit 2) is modelled: profile velocity is then the move time in ms and
profile acceleration the ramp time in ms.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from . import protocol as p
from .hand import Hand

TICKS_PER_REV = 4096
VELOCITY_UNIT_RPM = 0.229
ACCEL_UNIT_RPM_PER_MIN = 214.577
TICKS_S_PER_VELOCITY_UNIT = VELOCITY_UNIT_RPM * TICKS_PER_REV / 60.0
TICKS_S2_PER_ACCEL_UNIT = ACCEL_UNIT_RPM_PER_MIN * TICKS_PER_REV / 3600.0
EXTENDED_POSITION_LIMIT = 1_048_575
TABLE_SIZE = 662  # last address of XM430 indirect data 2 is 661

BAUD_INDEX = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
              6: 4_000_000, 7: 4_500_000}


@dataclass(frozen=True)
class Model:
    """Static properties of one servo model."""

    number: int
    name: str
    max_speed_rpm: float  # no-load speed at 12 V
    velocity_limit: int  # default of address 44, 0.229 rpm units
    position_p_gain: int
    operating_modes: tuple[int, ...]
    has_current: bool


MODELS = {
    1020: Model(1020, "XM430-W350", 46.0, 200, 800, (0, 1, 3, 4, 5, 16), True),
    1060: Model(1060, "XL430-W250", 57.0, 265, 640, (1, 3, 4, 16), False),
}


@dataclass(frozen=True)
class Field:
    """One control-table item: address, size in bytes, writable, EEPROM, signed, range."""

    name: str
    addr: int
    size: int
    writable: bool
    eeprom: bool = False
    signed: bool = False
    lo: int = 0
    hi: int = 0


def _fields(model: Model) -> list[Field]:
    rw, ro = True, False
    f = [
        Field("model_number", 0, 2, ro), Field("model_information", 2, 4, ro),
        Field("firmware_version", 6, 1, ro),
        Field("id", 7, 1, rw, True, False, 0, 252),
        Field("baud_rate", 8, 1, rw, True, False, 0, 7),
        Field("return_delay_time", 9, 1, rw, True, False, 0, 254),
        Field("drive_mode", 10, 1, rw, True, False, 0, 13),
        Field("operating_mode", 11, 1, rw, True, False, 0, 16),
        Field("secondary_id", 12, 1, rw, True, False, 0, 255),
        Field("protocol_type", 13, 1, rw, True, False, 1, 2),
        Field("homing_offset", 20, 4, rw, True, True, -1_044_479, 1_044_479),
        Field("moving_threshold", 24, 4, rw, True, False, 0, 1023),
        Field("temperature_limit", 31, 1, rw, True, False, 0, 100),
        Field("max_voltage_limit", 32, 2, rw, True, False, 60, 160),
        Field("min_voltage_limit", 34, 2, rw, True, False, 60, 160),
        Field("pwm_limit", 36, 2, rw, True, False, 0, 885),
        Field("velocity_limit", 44, 4, rw, True, False, 0, 1023),
        Field("max_position_limit", 48, 4, rw, True, False, 0, 4095),
        Field("min_position_limit", 52, 4, rw, True, False, 0, 4095),
        Field("startup_configuration", 60, 1, rw, True, False, 0, 3),
        Field("shutdown", 63, 1, rw, True, False, 0, 255),
        Field("torque_enable", 64, 1, rw, False, False, 0, 1),
        Field("led", 65, 1, rw, False, False, 0, 1),
        Field("status_return_level", 68, 1, rw, False, False, 0, 2),
        Field("registered_instruction", 69, 1, ro),
        Field("hardware_error_status", 70, 1, ro),
        Field("velocity_i_gain", 76, 2, rw, False, False, 0, 16383),
        Field("velocity_p_gain", 78, 2, rw, False, False, 0, 16383),
        Field("position_d_gain", 80, 2, rw, False, False, 0, 16383),
        Field("position_i_gain", 82, 2, rw, False, False, 0, 16383),
        Field("position_p_gain", 84, 2, rw, False, False, 0, 16383),
        Field("feedforward_2nd_gain", 88, 2, rw, False, False, 0, 16383),
        Field("feedforward_1st_gain", 90, 2, rw, False, False, 0, 16383),
        Field("bus_watchdog", 98, 1, rw, False, False, 0, 127),
        Field("goal_pwm", 100, 2, rw, False, True, -885, 885),
        Field("goal_velocity", 104, 4, rw, False, True, -1023, 1023),
        Field("profile_acceleration", 108, 4, rw, False, False, 0, 32767),
        Field("profile_velocity", 112, 4, rw, False, False, 0, 32767),
        Field("goal_position", 116, 4, rw, False, True, -EXTENDED_POSITION_LIMIT,
              EXTENDED_POSITION_LIMIT),
        Field("realtime_tick", 120, 2, ro), Field("moving", 122, 1, ro),
        Field("moving_status", 123, 1, ro), Field("present_pwm", 124, 2, ro, signed=True),
        Field("present_load", 126, 2, ro, signed=True),
        Field("present_velocity", 128, 4, ro, signed=True),
        Field("present_position", 132, 4, ro, signed=True),
        Field("velocity_trajectory", 136, 4, ro, signed=True),
        Field("position_trajectory", 140, 4, ro, signed=True),
        Field("present_input_voltage", 144, 2, ro), Field("present_temperature", 146, 1, ro),
        Field("backup_ready", 147, 1, ro),
    ]
    if model.has_current:
        f.append(Field("current_limit", 38, 2, rw, True, False, 0, 1193))
        f.append(Field("goal_current", 102, 2, rw, False, True, -1193, 1193))
    return f


_FMT = {(1, False): "<B", (2, False): "<H", (4, False): "<I",
        (1, True): "<b", (2, True): "<h", (4, True): "<i"}

HW_ERR_OVERLOAD = 0x20
WATCHDOG_TRIPPED = 0xFF  # -1 as a signed byte
GOAL_FIELDS = ("goal_position", "goal_velocity", "goal_pwm", "goal_current")


class WriteError(Exception):
    """A write refused by the servo; `code` is the ERR number for the status packet."""

    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


class Servo:
    """Control table plus motion state of one servo.

    `initial_position_ticks` is where the shaft rests at power-up (user frame, drive mode 0).
    """

    def __init__(self, dxl_id: int, model_number: int = 1020, initial_position_ticks: int = 2048,
                 baud_index: int = 3, return_delay_2us: int = 250, protocol: int = 2,
                 hand: Hand | None = None) -> None:
        if model_number not in MODELS:
            raise ValueError(f"unknown model number {model_number}; known: {sorted(MODELS)}")
        self.model = MODELS[model_number]
        self.fields = {f.name: f for f in _fields(self.model)}
        self._by_addr: list[Field | None] = [None] * TABLE_SIZE
        for f in self.fields.values():
            for a in range(f.addr, f.addr + f.size):
                self._by_addr[a] = f
        self.table = bytearray(TABLE_SIZE)
        self.position_ticks = float(initial_position_ticks)
        self.velocity_ticks_s = 0.0
        self.last_packet_s = 0.0
        self.registered: tuple[int, bytes] | None = None
        self._move_limits: tuple[float, float] | None = None  # time-based profile (vmax, amax)
        #: a hand that turns the shaft while the torque is off (`hand.Hand`), None: nobody
        self.hand = hand
        self._reading_ticks = 0.0  # what a reading of Present Position adds (the hand's noise)
        self._factory_defaults(dxl_id, baud_index, return_delay_2us)
        if protocol not in (1, 2):
            raise ValueError(f"protocol {protocol}: 1 (Protocol 1.0) or 2 (Protocol 2.0)")
        self.set("protocol_type", protocol)
        self._ram_defaults()

    # ----- control table access -------------------------------------------------------------

    def get(self, name: str) -> int:
        f = self.fields[name]
        return struct.unpack_from(_FMT[f.size, f.signed], self.table, f.addr)[0]

    def set(self, name: str, value: int) -> None:
        f = self.fields[name]
        if not f.signed and value < 0:
            value &= (1 << (8 * f.size)) - 1
        struct.pack_into(_FMT[f.size, f.signed], self.table, f.addr, value)

    @property
    def dxl_id(self) -> int:
        return self.table[7]

    @property
    def torque_on(self) -> bool:
        return self.table[64] == 1

    @property
    def hardware_error(self) -> int:
        return self.table[70]

    @property
    def alert(self) -> int:
        """ERR bit 7 while any hardware error is latched."""
        return p.ERR_ALERT_BIT if self.table[70] else 0

    @property
    def return_delay_s(self) -> float:
        return self.table[9] * 2e-6

    @property
    def baud_bps(self) -> int:
        return BAUD_INDEX.get(self.table[8], 57600)

    @property
    def protocol(self) -> int:
        """1 or 2: the protocol it speaks (protocol type, 13); it ignores the other's packets."""
        return self.table[13]

    @property
    def status_return_level(self) -> int:
        return self.table[68]

    def _factory_defaults(self, dxl_id: int, baud_index: int, return_delay_2us: int) -> None:
        m = self.model
        self.table[:] = bytes(TABLE_SIZE)
        for name, value in (
            ("model_number", m.number), ("firmware_version", 46), ("id", dxl_id),
            ("baud_rate", baud_index), ("return_delay_time", return_delay_2us),
            ("operating_mode", 3), ("secondary_id", 255), ("protocol_type", 2),
            ("moving_threshold", 10), ("temperature_limit", 80 if m.has_current else 72),
            ("max_voltage_limit", 160 if m.has_current else 140),
            ("min_voltage_limit", 95 if m.has_current else 60),
            ("pwm_limit", 885), ("velocity_limit", m.velocity_limit),
            ("max_position_limit", 4095), ("min_position_limit", 0), ("shutdown", 52),
        ):
            self.set(name, value)
        if m.has_current:
            self.set("current_limit", 1193)

    def _ram_defaults(self) -> None:
        """RAM area (64+) at power-up / reboot: torque off, goal := present."""
        self.table[64:] = bytes(TABLE_SIZE - 64)
        for name, value in (
            ("status_return_level", 2), ("velocity_i_gain", 1920), ("velocity_p_gain", 100),
            ("position_p_gain", self.model.position_p_gain), ("present_input_voltage", 120),
            ("present_temperature", 30),
        ):
            self.set(name, value)
        if self.get("operating_mode") == 3:
            self.position_ticks %= TICKS_PER_REV
        self.velocity_ticks_s = 0.0
        self.registered = None
        self._move_limits = None
        self.set("goal_position", round(self.position_ticks))
        self.publish(0.0)

    def read(self, addr: int, length: int) -> bytes:
        """Bytes `addr`..`addr+length`; raises WriteError(ERR_ACCESS) past the table."""
        if length < 1 or addr + length > TABLE_SIZE:
            raise WriteError(p.ERR_ACCESS)
        return bytes(self.table[addr : addr + length])

    def write(self, addr: int, data: bytes, now_s: float) -> None:
        """Validate then apply a write of `data` at `addr` (all or nothing).

        Raises WriteError with ERR_ACCESS (read-only item, EEPROM with torque on, outside the
        table), ERR_DATA_RANGE (value outside the item's range, goal write after a watchdog trip),
        ERR_DATA_LIMIT (goal position outside the position limits in position mode).
        """
        end = addr + len(data)
        if not data or end > TABLE_SIZE:
            raise WriteError(p.ERR_ACCESS)
        touched: list[Field] = []
        for a in range(addr, end):
            f = self._by_addr[a]
            if f is not None and (not touched or touched[-1] is not f):
                touched.append(f)
        new = bytearray(self.table)
        for a in range(addr, end):
            if self._by_addr[a] is not None:
                new[a] = data[a - addr]
        for f in touched:
            if not f.writable:
                raise WriteError(p.ERR_ACCESS)
            if f.eeprom and self.torque_on:
                raise WriteError(p.ERR_ACCESS)
            value = struct.unpack_from(_FMT[f.size, f.signed], new, f.addr)[0]
            self._check(f, value, new)
        old_mode, old_drive = self.get("operating_mode"), self.get("drive_mode")
        was_on = self.torque_on
        self.table[:] = new
        names = {f.name for f in touched}
        if "drive_mode" in names and (old_drive ^ self.get("drive_mode")) & 1:
            # The shaft stays put; its angle in the user frame is mirrored.
            self.position_ticks = TICKS_PER_REV - 1 - self.position_ticks
            self.set("goal_position", round(self.position_ticks))
        if "operating_mode" in names and old_mode != self.get("operating_mode"):
            if self.get("operating_mode") == 3:
                self.position_ticks %= TICKS_PER_REV
            self.set("goal_position", round(self.position_ticks))
        if "torque_enable" in names and self.torque_on and not was_on:
            self.last_packet_s = now_s
            if self.hardware_error:
                self.table[64] = 0  # cannot enable torque until reboot
        if "torque_enable" in names and self.hand is not None:
            if was_on and not self.torque_on:  # released: the hand takes the shaft
                self.hand.release(now_s, self.position_ticks)
            elif self.torque_on:  # the servo drives again: the hand lets go
                self.hand.let_go()
                self._reading_ticks = 0.0
        if "goal_position" in names:
            self._plan_time_based(float(self.get("goal_position")))
        self.publish(now_s)

    def _check(self, f: Field, value: int, new: bytearray) -> None:
        if f.name in GOAL_FIELDS and self.table[98] == WATCHDOG_TRIPPED:
            raise WriteError(p.ERR_DATA_RANGE)
        if f.name == "bus_watchdog":
            if not 0 <= value <= 127:
                raise WriteError(p.ERR_DATA_RANGE)
            return
        if f.name == "operating_mode":
            if value not in self.model.operating_modes:
                raise WriteError(p.ERR_DATA_RANGE)
            return
        if f.name == "goal_position":
            mode = new[11]
            if mode == 3:
                lo = struct.unpack_from("<I", new, 52)[0]
                hi = struct.unpack_from("<I", new, 48)[0]
                if not lo <= value <= hi:
                    raise WriteError(p.ERR_DATA_LIMIT)
            elif not -EXTENDED_POSITION_LIMIT <= value <= EXTENDED_POSITION_LIMIT:
                raise WriteError(p.ERR_DATA_RANGE)
            return
        if not f.lo <= value <= f.hi:
            raise WriteError(p.ERR_DATA_RANGE)

    # ----- faults, instructions ---------------------------------------------------------------

    def set_hardware_error(self, bits: int, now_s: float) -> None:
        """Latch hardware error `bits` (e.g. overload 0x20): torque drops, motion stops."""
        self.table[70] |= bits
        self.table[64] = 0
        self.velocity_ticks_s = 0.0
        self.publish(now_s)

    def reboot(self, now_s: float) -> None:
        """Clear RAM (and hardware errors); EEPROM is kept, the shaft does not move."""
        self._ram_defaults()
        self.publish(now_s)

    def factory_reset(self, option: int, now_s: float) -> None:
        """0xFF resets everything, 0x01 all but the ID, 0x02 all but ID and baud rate."""
        dxl_id, baud = self.table[7], self.table[8]
        reverse = self.table[10] & 1
        if reverse:
            self.position_ticks = TICKS_PER_REV - 1 - self.position_ticks
        self._factory_defaults(1 if option == 0xFF else dxl_id, 1 if option == 0xFF or
                               option == 0x01 else baud, 250)
        self._ram_defaults()
        self.publish(now_s)

    def clear_multi_turn(self, now_s: float) -> None:
        """Reduce the present position to one turn (only while stopped)."""
        if self.velocity_ticks_s != 0.0:
            raise WriteError(p.ERR_RESULT_FAIL)
        self.position_ticks %= TICKS_PER_REV
        self.set("goal_position", round(self.position_ticks))
        self.publish(now_s)

    def note_packet(self, now_s: float) -> None:
        """An instruction packet concerning this servo arrived (bus watchdog feed)."""
        self.last_packet_s = now_s

    # ----- motion -----------------------------------------------------------------------------

    def _limits(self) -> tuple[float, float]:
        """(vmax ticks/s, amax ticks/s^2, inf for none) of the velocity profile in force."""
        if self.table[10] & 4 and self._move_limits is not None:
            return self._move_limits
        vmax_units = self.get("velocity_limit")
        max_speed = self.model.max_speed_rpm / VELOCITY_UNIT_RPM
        vmax_units = min(vmax_units, max_speed) if vmax_units else max_speed
        pv = self.get("profile_velocity")
        if pv and not self.table[10] & 4:
            vmax_units = min(pv, vmax_units)
        pa = self.get("profile_acceleration")
        amax = pa * TICKS_S2_PER_ACCEL_UNIT if pa and not self.table[10] & 4 else math.inf
        return vmax_units * TICKS_S_PER_VELOCITY_UNIT, amax

    def _plan_time_based(self, goal: float) -> None:
        if not self.table[10] & 4:
            return
        total_s = self.get("profile_velocity") / 1000.0
        ramp_s = min(self.get("profile_acceleration") / 1000.0, total_s / 2)
        distance = abs(goal - self.position_ticks)
        if total_s <= 0 or distance == 0:
            self._move_limits = None
            return
        vmax = distance / (total_s - ramp_s)
        amax = vmax / ramp_s if ramp_s > 0 else math.inf
        cap = self.model.max_speed_rpm / VELOCITY_UNIT_RPM * TICKS_S_PER_VELOCITY_UNIT
        self._move_limits = (min(vmax, cap), amax)

    def step(self, dt_s: float, now_s: float) -> None:
        """Advance the motion by `dt_s` seconds (call with dt <= ~1 ms for accuracy)."""
        if self.table[64] == 1:
            goal = float(self.get("goal_position"))
            err = goal - self.position_ticks
            v = self.velocity_ticks_s
            if err != 0.0 or v != 0.0:
                vmax, amax = self._limits()
                brake = math.sqrt(2.0 * amax * abs(err)) if amax != math.inf else abs(err) / dt_s
                v_target = math.copysign(min(vmax, brake), err)
                if amax != math.inf:
                    dv = amax * dt_s
                    v = min(max(v_target, v - dv), v + dv)
                else:
                    v = v_target
                move = v * dt_s
                if err != 0.0 and (move / err >= 1.0 or abs(err) < 0.5 and abs(v) < amax * dt_s):
                    self.position_ticks = goal
                    v = 0.0
                else:
                    self.position_ticks += move
                self.velocity_ticks_s = v
        elif self.hand is not None and self.hand.holding:  # torque off: the hand turns it
            shaft = self.hand.shaft_ticks(now_s, dt_s)
            self.velocity_ticks_s = (shaft - self.position_ticks) / dt_s if dt_s > 0 else 0.0
            self.position_ticks = shaft
            self._reading_ticks = self.hand.reading_offset(now_s, dt_s)
        else:
            self.velocity_ticks_s = 0.0
        self.publish(now_s)

    def check_watchdog(self, now_s: float) -> bool:
        """Trip the bus watchdog if due; returns True when it tripped now."""
        wd = self.table[98]
        if not self.torque_on or wd == 0 or wd == WATCHDOG_TRIPPED:
            return False
        if now_s - self.last_packet_s <= wd * 0.020:
            return False
        self.table[98] = WATCHDOG_TRIPPED
        self.set("goal_position", round(self.position_ticks))
        self.velocity_ticks_s = 0.0
        self.publish(now_s)
        return True

    def publish(self, now_s: float) -> None:
        """Mirror the motion state into the present-value registers."""
        t = self.table
        vel_units = round(self.velocity_ticks_s / TICKS_S_PER_VELOCITY_UNIT)
        pos = round(self.position_ticks + self._reading_ticks)
        struct.pack_into("<ii", t, 128, vel_units, pos)
        struct.pack_into("<ii", t, 136, vel_units, round(self.get("goal_position")))
        struct.pack_into("<H", t, 120, int(now_s * 1000) % 32768)
        profiling = self.torque_on and pos != self.get("goal_position")
        t[122] = 1 if abs(vel_units) > self.get("moving_threshold") or profiling else 0
        in_position = abs(self.get("goal_position") - pos) <= 1
        t[123] = (1 if in_position else 0) | (2 if profiling else 0)

    def snapshot(self) -> dict:
        """Plain-data view for tests: named items plus float motion state."""
        snap = {name: self.get(name) for name in self.fields}
        snap["bus_watchdog"] = self.table[98]
        snap["position_ticks"] = self.position_ticks
        snap["velocity_ticks_s"] = self.velocity_ticks_s
        reverse = self.table[10] & 1
        snap["shaft_position"] = (TICKS_PER_REV - 1 - self.position_ticks if reverse
                                  else self.position_ticks)
        sign = -1.0 if reverse else 1.0
        snap["shaft_velocity_ticks_s"] = sign * self.velocity_ticks_s
        return snap
