"""The simulated bus: instruction handling (`BusCore`), the pty server loop, and `SimBus`.

`BusCore` is pure logic: packets in, timed status packets out. `serve()` runs it on a pty master
with select(); `start_bus()` runs `serve()` in its own process (a fresh interpreter) and returns a
`SimBus` handle whose `.port` is the pty slave path to give to `dynamixel_sdk.PortHandler`.

Timing of replies: a servo answers `return_delay_time * 2 us` after the instruction (plus its `slow`
fault delay); in sync/bulk reads each servo starts after the previous one finished. With
`wire_model=True` every packet also takes 10 bits per byte at the baud rate to cross the wire (the
instruction at the bus baud rate, each reply at its servo's baud rate) and a reply is released when
its last byte would have arrived.

A write of the ID (7) is answered under the old ID (the id the client addressed). Replies still
queued when the next instruction arrives are sent anyway (the client's clearPort drops them).
Simulated time is the host's monotonic clock; motion is integrated in 0.5 ms steps. When the
server itself did not run for a while (its wait returned more than SIM_STALL_S late: a loaded
host) and the client's bytes waited meanwhile, that time does not count towards the bus
watchdogs (`BusStats.sim_stalls`).

Bus watchdog feed: a unicast instruction feeds its servo, a broadcast one (sync/bulk, broadcast
ping, action) feeds every servo. A status packet (INST 0x55) on the bus is ignored.

Baud rate and protocol: a pty carries bytes at any speed, so the server reads the line speed the
client set on the port (termios, at each chunk received) and a servo hears only packets sent at
its own baud rate (8, `baud_rate`) in its own protocol (13, `protocol_type`: 1 = Protocol 1.0,
2 = 2.0; `BusConfig.protocol`), as on a real bus, where a wrong baud or protocol gets no answer.
Protocol 1.0 servos (an X-series switched to 1.0, as MX servos ship) answer ping, read and write
(`protocol.PacketParserV1`); packets nobody heard are counted in `BusStats.rx_unheard`.

Fast sync read reply (one packet, ID 0xFE, never stuffed)::

    FF FF FD 00 FE LEN_L LEN_H 55 | ERR ID data CRC2 | ERR ID data CRC2 | ...

LEN is 1 + n * (len + 4) for the n requested ids, so the last servo's CRC is the packet CRC; each
CRC2 is the running CRC over the packet from its header to that servo's data. The first listed servo
writes the header; each later one appends after the previous one, so a missing id truncates the
packet there (the client sees a short, corrupt packet; a missing first id gives no reply at all).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import heapq
import json
import os
import random
import select
import signal
import socket
import struct
import subprocess
import sys
import termios
import time
import tty
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from . import protocol as p
from .faults import FaultSpec, parse_faults
from .hand import Hand, parse_hand
from .servo import BAUD_INDEX, Servo, WriteError

BITS_PER_BYTE = 10
MOTION_STEP_S = 0.0005  # control period of the motion model
GOAL_ADDR, GOAL_SIZE = 116, 4  # goal position: what `record_goals` keeps
IDLE_TICK_S = 0.002  # wake-up interval when nothing is scheduled
PACKET_GAP_S = 0.0015  # inter-byte gap after which a servo drops a partial packet
#: The server's wait returning this much later than asked, with bytes waiting: the simulator
#: itself did not run (a loaded host) while the client sent. That time is not counted towards the
#: bus watchdogs: a real servo would have had those packets in time. (A quiet client's time
#: counts: a host stall still trips them.)
SIM_STALL_S = 0.010
TCGETS2, TERMIOS2_SIZE, TERMIOS2_OSPEED = 0x802C542A, 44, 40  # Linux struct termios2
_SPEED_BY_CODE = {getattr(termios, f"B{bps}"): bps for bps in BAUD_INDEX.values()
                  if hasattr(termios, f"B{bps}")}


@dataclass
class BusStats:
    """Counters for tests: packets received/with bad CRC, status packets sent/dropped/corrupted."""

    rx_packets: int = 0
    rx_crc_errors: int = 0
    rx_gap_drops: int = 0
    tx_packets: int = 0
    tx_dropped: int = 0
    tx_corrupted: int = 0
    tx_overflow: int = 0
    rx_unheard: int = 0  # packets no servo heard: sent at another baud rate or protocol
    sim_stalls: int = 0  # times this process did not run for SIM_STALL_S or more
    sim_stall_max_s: float = 0.0


@dataclass
class _Reply:
    dxl_id: int
    packet: bytes
    baud_bps: int
    delay_s: float
    can_fault: bool = True


@dataclass
class BusCore:
    """Servos on one bus plus fault state; `handle()` turns a packet into timed output."""

    servos: dict[int, Servo]
    faults: FaultSpec = field(default_factory=FaultSpec)
    wire_model: bool = False
    baud_bps: int = 1_000_000
    stats: BusStats = field(default_factory=BusStats)
    #: (time_s, id, goal ticks) of every goal-position write accepted, when recording
    goal_log: list[tuple[float, int, int]] | None = None

    def __post_init__(self) -> None:
        self.rng = random.Random(self.faults.seed)
        self.fault_t0_s: float | None = None
        self._fired_overload: set[int] = set()
        self.vanished = False
        self._sim_s: float | None = None

    # ----- time -------------------------------------------------------------------------------

    def advance(self, now_s: float) -> None:
        """Integrate motion up to `now_s`, then trip watchdogs and timed faults."""
        if self._sim_s is None:
            self._sim_s = now_s
            for servo in self.servos.values():
                servo.last_packet_s = now_s
        dt_total = now_s - self._sim_s
        if dt_total < MOTION_STEP_S:
            return
        steps = max(1, int(dt_total / MOTION_STEP_S))
        steps = min(steps, 20_000)
        dt = dt_total / steps
        t = self._sim_s
        for _ in range(steps):
            t += dt
            for servo in self.servos.values():
                servo.step(dt, t)
                servo.check_watchdog(t)
        self._sim_s = now_s
        self._timed_faults(now_s)

    def excuse(self, stall_s: float, now_s: float) -> None:
        """This process did not run for `stall_s` until `now_s`: the watchdogs do not count it."""
        self.stats.sim_stalls += 1
        self.stats.sim_stall_max_s = max(self.stats.sim_stall_max_s, stall_s)
        for servo in self.servos.values():
            servo.last_packet_s = min(now_s, servo.last_packet_s + stall_s)

    def _timed_faults(self, now_s: float) -> None:
        if self.fault_t0_s is None:
            return
        fault_t = now_s - self.fault_t0_s
        for dxl_id, at_s in self.faults.overload.items():
            if dxl_id not in self._fired_overload and fault_t >= at_s:
                self._fired_overload.add(dxl_id)
                servo = self.servos.get(dxl_id)
                if servo is not None:
                    servo.set_hardware_error(0x20, now_s)
        if self.faults.vanish_s is not None and fault_t >= self.faults.vanish_s:
            self.vanished = True

    # ----- packets ----------------------------------------------------------------------------

    def handle(self, pkt: p.Packet, now_s: float,
               line_bps: int | None = None) -> list[tuple[float, bytes]]:
        """Process one Protocol 2.0 instruction packet received (completely) at `now_s`, sent
        at `line_bps` (None: whatever the servos' baud rates). Only the servos speaking 2.0 at
        that rate hear it.

        Returns (release_time_s, bytes) pairs in wire order.
        """
        if pkt.inst == p.INST_STATUS:
            return []
        return self._heard_by(2, line_bps, now_s, lambda: self._handle(pkt, now_s))

    def handle_v1(self, pkt: p.Packet, now_s: float,
                  line_bps: int | None = None) -> list[tuple[float, bytes]]:
        """`handle` for a Protocol 1.0 packet: heard by the servos speaking 1.0 at `line_bps`."""
        return self._heard_by(1, line_bps, now_s, lambda: self._handle_v1(pkt, now_s))

    def _heard_by(self, protocol: int, line_bps: int | None, now_s: float,
                  handle: Any) -> list[tuple[float, bytes]]:
        """Run `handle()` with `servos` narrowed to those that hear a packet of `protocol`
        sent at `line_bps`; the others are put back afterwards, untouched."""
        everyone = self.servos
        hearing = {i: s for i, s in everyone.items()
                   if s.protocol == protocol and (line_bps is None or s.baud_bps == line_bps)}
        if len(hearing) == len(everyone):
            return handle()
        if not hearing:
            self.stats.rx_unheard += 1
            return []
        self.advance(now_s)  # every servo moves on, heard or not
        deaf = [s for i, s in everyone.items() if i not in hearing]
        self.servos = hearing
        try:
            return handle()
        finally:
            merged = list(self.servos.values()) + deaf  # an ID write may have rekeyed one
            self.servos = {s.dxl_id: s for s in sorted(merged, key=lambda s: s.dxl_id)}
            self._timed_faults(now_s)

    def _handle(self, pkt: p.Packet, now_s: float) -> list[tuple[float, bytes]]:
        self.stats.rx_packets += 1
        if not pkt.crc_ok:
            self.stats.rx_crc_errors += 1
            servo = self.servos.get(pkt.dxl_id)
            if servo is None:
                return []
            reply = _Reply(pkt.dxl_id, p.build_status(pkt.dxl_id, p.ERR_CRC | servo.alert),
                           servo.baud_bps, servo.return_delay_s)
            return self._schedule([reply], pkt.wire_len, now_s)
        if self.fault_t0_s is None:
            self.fault_t0_s = now_s
        self.advance(now_s)
        if pkt.dxl_id == p.BROADCAST_ID:
            for servo in self.servos.values():
                servo.note_packet(now_s)
        elif pkt.dxl_id in self.servos:
            self.servos[pkt.dxl_id].note_packet(now_s)
        else:
            return []
        replies = self._dispatch(pkt, now_s)
        self._timed_faults(now_s)
        return self._schedule(replies, pkt.wire_len, now_s)

    def _schedule(self, replies: list[_Reply], instr_len: int,
                  now_s: float) -> list[tuple[float, bytes]]:
        out: list[tuple[float, bytes]] = []
        cursor = now_s
        if self.wire_model:
            cursor += instr_len * BITS_PER_BYTE / self.baud_bps
        for reply in replies:
            start = cursor + reply.delay_s + self.faults.slow_s.get(reply.dxl_id, 0.0)
            end = start
            if self.wire_model:
                end += len(reply.packet) * BITS_PER_BYTE / reply.baud_bps
            cursor = end
            packet = reply.packet
            if reply.can_fault:
                if self.faults.drop_p and self.rng.random() < self.faults.drop_p:
                    self.stats.tx_dropped += 1
                    continue
                if self.faults.crc_p and self.rng.random() < self.faults.crc_p:
                    self.stats.tx_corrupted += 1
                    packet = packet[:-2] + bytes((packet[-2] ^ 0x5A, packet[-1] ^ 0xA5))
            self.stats.tx_packets += 1
            split_s = self.faults.split_s
            if split_s and len(packet) > 1:
                half = len(packet) // 2
                out += [(end, packet[:half]), (end + split_s, packet[half:])]
                cursor = end + split_s
            else:
                out.append((end, packet))
        return out

    # ----- Protocol 1.0 -------------------------------------------------------------------------

    def _handle_v1(self, pkt: p.Packet, now_s: float) -> list[tuple[float, bytes]]:
        self.stats.rx_packets += 1
        broadcast = pkt.dxl_id == p.BROADCAST_ID
        if broadcast:
            targets = list(self.servos.values())
        else:
            targets = [self.servos[pkt.dxl_id]] if pkt.dxl_id in self.servos else []
        if not pkt.crc_ok:
            self.stats.rx_crc_errors += 1
            if broadcast or not targets:
                return []
            replies = self._status_v1(targets[0], p.V1_ERR_CHECKSUM, level_needed=0)
            return self._schedule(replies, pkt.wire_len, now_s)
        if self.fault_t0_s is None:
            self.fault_t0_s = now_s
        self.advance(now_s)
        replies: list[_Reply] = []
        for s in targets:
            s.note_packet(now_s)
            answer = self._unicast_v1(s, pkt.inst, pkt.params, now_s)
            if not broadcast:  # Protocol 1.0 never answers a broadcast, not even a ping
                replies += answer
        self._timed_faults(now_s)
        return self._schedule(replies, pkt.wire_len, now_s)

    def _unicast_v1(self, s: Servo, inst: int, prm: bytes, now_s: float) -> list[_Reply]:
        if inst == p.INST_PING:
            return self._status_v1(s, 0, level_needed=0)
        if inst == p.INST_READ:
            if len(prm) != 2:
                return self._status_v1(s, p.V1_ERR_INSTRUCTION, level_needed=1)
            try:
                data = s.read(prm[0], prm[1])
            except WriteError:
                return self._status_v1(s, p.V1_ERR_RANGE, level_needed=1)
            return self._status_v1(s, 0, data, level_needed=1)
        if inst == p.INST_WRITE:
            if len(prm) < 2:
                return self._status_v1(s, p.V1_ERR_INSTRUCTION)
            old_id = s.dxl_id
            err = self._write(s, prm[0], prm[1:], now_s)
            replies = self._status_v1(s, p.V1_ERR_INSTRUCTION if err == p.ERR_INSTRUCTION
                                      else p.V1_ERR_RANGE if err else 0, dxl_id=old_id)
            self._rekey(s, old_id)
            return replies
        return self._status_v1(s, p.V1_ERR_INSTRUCTION)

    def _status_v1(self, s: Servo, error: int, params: bytes = b"", level_needed: int = 2,
                   dxl_id: int | None = None) -> list[_Reply]:
        """A Protocol 1.0 status; its ERR carries the latched hardware errors as 1.0 bits."""
        if s.status_return_level < level_needed:
            return []
        hw = s.hardware_error
        error |= ((p.V1_ERR_VOLTAGE if hw & 0x01 else 0) | (p.V1_ERR_OVERHEATING if hw & 0x04
                  else 0) | (p.V1_ERR_OVERLOAD if hw & 0x38 else 0))
        answer_id = s.dxl_id if dxl_id is None else dxl_id
        return [_Reply(answer_id, p.build_packet_v1(answer_id, error, params), s.baud_bps,
                       s.return_delay_s)]

    # ----- Protocol 2.0 -------------------------------------------------------------------------

    def _status(self, servo: Servo, error: int, params: bytes = b"",
                level_needed: int = 2) -> list[_Reply]:
        if servo.status_return_level < level_needed:
            return []
        packet = p.build_status(servo.dxl_id, error | servo.alert, params)
        return [_Reply(servo.dxl_id, packet, servo.baud_bps, servo.return_delay_s)]

    def _dispatch(self, pkt: p.Packet, now_s: float) -> list[_Reply]:
        inst, prm = pkt.inst, pkt.params
        broadcast = pkt.dxl_id == p.BROADCAST_ID
        if inst == p.INST_PING:
            targets = sorted(self.servos) if broadcast else [pkt.dxl_id]
            out: list[_Reply] = []
            for dxl_id in targets:
                s = self.servos[dxl_id]
                info = struct.pack("<HB", s.get("model_number"), s.get("firmware_version"))
                out += self._status(s, 0, info, level_needed=0)
            return out
        if inst == p.INST_SYNC_WRITE:
            self._sync_write(prm, now_s)
            return []
        if inst == p.INST_BULK_WRITE:
            self._bulk_write(prm, now_s)
            return []
        if inst in (p.INST_SYNC_READ, p.INST_FAST_SYNC_READ):
            if not broadcast or len(prm) < 4:
                return []
            addr, length = struct.unpack_from("<HH", prm)
            items = [(dxl_id, addr, length) for dxl_id in prm[4:]]
            if inst == p.INST_SYNC_READ:
                return self._group_read(items)
            return self._fast_read(items)
        if inst in (p.INST_BULK_READ, p.INST_FAST_BULK_READ):
            if not broadcast or len(prm) % 5:
                return []
            items = [struct.unpack_from("<BHH", prm, i) for i in range(0, len(prm), 5)]
            if inst == p.INST_BULK_READ:
                return self._group_read(items)
            return self._fast_read(items)
        if inst == p.INST_ACTION:
            targets = list(self.servos.values()) if broadcast else [self.servos[pkt.dxl_id]]
            out = []
            for s in targets:
                err = self._action(s, now_s)
                if not broadcast:
                    out += self._status(s, err)
            return out
        if broadcast:
            # Plain write/reboot/... to everyone: applied, never answered.
            for s in list(self.servos.values()):
                self._unicast(s, inst, prm, now_s)
            return []
        return self._unicast(self.servos[pkt.dxl_id], inst, prm, now_s)

    def _unicast(self, s: Servo, inst: int, prm: bytes, now_s: float) -> list[_Reply]:
        old_id = s.dxl_id
        if inst == p.INST_READ:
            if len(prm) != 4:
                return self._status(s, p.ERR_DATA_LENGTH, level_needed=1)
            addr, length = struct.unpack_from("<HH", prm)
            try:
                data = s.read(addr, length)
            except WriteError as exc:
                return self._status(s, exc.code, level_needed=1)
            return self._status(s, 0, data, level_needed=1)
        if inst == p.INST_WRITE:
            if len(prm) < 3:
                return self._status(s, p.ERR_DATA_LENGTH)
            addr = prm[0] | (prm[1] << 8)
            err = self._write(s, addr, prm[2:], now_s)
            replies = self._status_as(s, old_id, err)
            self._rekey(s, old_id)
            return replies
        if inst == p.INST_REG_WRITE:
            if len(prm) < 3:
                return self._status(s, p.ERR_DATA_LENGTH)
            s.registered = (prm[0] | (prm[1] << 8), bytes(prm[2:]))
            s.table[69] = 1
            return self._status(s, 0)
        if inst == p.INST_REBOOT:
            replies = self._status(s, 0)
            s.reboot(now_s)
            return replies
        if inst == p.INST_FACTORY_RESET:
            option = prm[0] if prm else 0xFF
            if option not in (0x01, 0x02, 0xFF):
                return self._status(s, p.ERR_DATA_RANGE)
            replies = self._status(s, 0)
            s.factory_reset(option, now_s)
            self._rekey(s, old_id)
            return replies
        if inst == p.INST_CLEAR:
            if prm[:5] != b"\x01\x44\x58\x4c\x22":
                return self._status(s, p.ERR_DATA_RANGE)
            try:
                s.clear_multi_turn(now_s)
            except WriteError as exc:
                return self._status(s, exc.code)
            return self._status(s, 0)
        return self._status(s, p.ERR_INSTRUCTION)

    def _status_as(self, s: Servo, dxl_id: int, err: int) -> list[_Reply]:
        """Status from `s` under the id the instruction addressed (an ID write answers as old)."""
        if s.status_return_level < 2:
            return []
        packet = p.build_status(dxl_id, err | s.alert)
        return [_Reply(dxl_id, packet, s.baud_bps, s.return_delay_s)]

    def _rekey(self, s: Servo, old_id: int) -> None:
        if s.dxl_id != old_id and self.servos.get(old_id) is s:
            del self.servos[old_id]
            self.servos[s.dxl_id] = s

    def _write(self, s: Servo, addr: int, data: bytes, now_s: float) -> int:
        try:
            s.write(addr, data, now_s)
        except WriteError as exc:
            return exc.code
        if self.goal_log is not None and addr <= GOAL_ADDR <= addr + len(data) - GOAL_SIZE:
            self.goal_log.append((now_s, s.dxl_id, s.get("goal_position")))
        return 0

    def _action(self, s: Servo, now_s: float) -> int:
        if s.registered is None:
            return p.ERR_INSTRUCTION
        addr, data = s.registered
        s.registered = None
        s.table[69] = 0
        old_id = s.dxl_id
        err = self._write(s, addr, data, now_s)
        self._rekey(s, old_id)
        return err

    def _sync_write(self, prm: bytes, now_s: float) -> None:
        if len(prm) < 4:
            return
        addr, length = struct.unpack_from("<HH", prm)
        stride = 1 + length
        for i in range(4, len(prm) - stride + 1, stride):
            s = self.servos.get(prm[i])
            if s is not None:
                old_id = s.dxl_id
                self._write(s, addr, prm[i + 1 : i + stride], now_s)
                self._rekey(s, old_id)

    def _bulk_write(self, prm: bytes, now_s: float) -> None:
        i = 0
        while i + 5 <= len(prm):
            dxl_id, addr, length = struct.unpack_from("<BHH", prm, i)
            data = prm[i + 5 : i + 5 + length]
            i += 5 + length
            s = self.servos.get(dxl_id)
            if s is not None and len(data) == length:
                old_id = s.dxl_id
                self._write(s, addr, data, now_s)
                self._rekey(s, old_id)

    def _group_read(self, items: list[tuple[int, int, int]]) -> list[_Reply]:
        out: list[_Reply] = []
        for dxl_id, addr, length in items:
            s = self.servos.get(dxl_id)
            if s is None:
                continue  # a missing servo simply does not answer
            try:
                data = s.read(addr, length)
            except WriteError as exc:
                out += self._status(s, exc.code, level_needed=1)
                continue
            out += self._status(s, 0, data, level_needed=1)
        return out

    def _fast_read(self, items: list[tuple[int, int, int]]) -> list[_Reply]:
        if not items:
            return []
        total_len = 1 + sum(length + 4 for _, _, length in items)
        packet = bytearray(p.HEADER + bytes((p.BROADCAST_ID, total_len & 0xFF, total_len >> 8,
                                             p.INST_STATUS)))
        first: Servo | None = None
        for dxl_id, addr, length in items:
            s = self.servos.get(dxl_id)
            if s is None:
                break
            try:
                data, err = s.read(addr, length), 0
            except WriteError as exc:
                data, err = bytes(length), exc.code
            packet += bytes((err | s.alert, dxl_id)) + data
            crc = p.crc16(packet)
            packet += bytes((crc & 0xFF, crc >> 8))
            if first is None:
                first = s
            # A partial packet still goes on the wire; only the timing uses the first servo.
        if first is None:
            return []
        delay_s = first.return_delay_s
        return [_Reply(first.dxl_id, bytes(packet), first.baud_bps, delay_s)]

    # ----- tests ------------------------------------------------------------------------------

    def snapshot(self) -> dict[int, dict[str, Any]]:
        return {dxl_id: s.snapshot() for dxl_id, s in sorted(self.servos.items())}


# ===== the pty server ==========================================================================


@dataclass(frozen=True)
class BusConfig:
    """Everything `serve()` needs, picklable for a spawned process."""

    ids: tuple[int, ...] = (1, 2)
    model: int = 1020
    faults: str = ""
    baud_bps: int = 1_000_000
    wire_model: bool = False
    return_delay_2us: int = 250
    packet_gap_s: float | None = None
    initial_position_ticks: int = 2048
    record_goals: bool = False  # keep every goal written (`SimBus.goals()`)
    capture_path: str | None = None  # raw traffic log (see `Capture`)
    protocol: int = 2  # 1: the servos speak Protocol 1.0 (protocol type 1), as MX servos ship
    hand: str = "off"  # a hand turning the servos while their torque is off (`hand` grammar)


def make_core(cfg: BusConfig) -> BusCore:
    """Build the servos and the core described by `cfg`."""
    index = {bps: i for i, bps in BAUD_INDEX.items()}
    if cfg.baud_bps not in index:
        raise ValueError(f"baud {cfg.baud_bps} is not an X-series rate: {sorted(index)}")
    spec = parse_hand(cfg.hand)
    servos = {
        i: Servo(i, cfg.model, cfg.initial_position_ticks, index[cfg.baud_bps],
                 cfg.return_delay_2us, cfg.protocol,
                 None if spec is None else Hand(spec, place, i))
        for place, i in enumerate(cfg.ids)
    }
    return BusCore(servos, parse_faults(cfg.faults), cfg.wire_model, cfg.baud_bps,
                   goal_log=[] if cfg.record_goals else None)


class Capture:
    """Raw traffic log: one line per chunk of bytes, ``time_s dir hex``, flushed as it goes.

    `time_s` is the host's monotonic clock; dir ``<`` is bytes the bus received (instructions),
    ``>`` bytes it sent (status packets). Decode with ``python -m
    motionpath_simulators.dynamixel.capture``.
    """

    def __init__(self, path: str) -> None:
        self._file = open(path, "w", buffering=1)  # noqa: SIM115 - lives as long as the server
        self._file.write("# dynamixel bus capture: time_s dir hex (< to the bus, > from it)\n")

    def record(self, direction: str, data: bytes, time_s: float) -> None:
        self._file.write(f"{time_s:.6f} {direction} {data.hex()}\n")

    def close(self) -> None:
        self._file.close()


def open_pty() -> tuple[int, int, str]:
    """(master_fd, slave_fd, slave_path); the slave is raw and kept open by the caller."""
    master_fd, slave_fd = os.openpty()
    tty.setraw(slave_fd)
    os.set_blocking(master_fd, False)
    return master_fd, slave_fd, os.ttyname(slave_fd)


class _Server:
    """The select() loop over the pty master and an optional control connection."""

    def __init__(self, core: BusCore, master_fd: int, slave_fd: int, ctrl: Any = None,
                 packet_gap_s: float | None = None, capture: Capture | None = None) -> None:
        self.core = core
        self.capture = capture
        self.master_fd: int | None = master_fd
        self.slave_fd: int | None = slave_fd
        self.ctrl = ctrl
        self.packet_gap_s = packet_gap_s
        self.parser = p.PacketParser()
        self.parser_v1 = p.PacketParserV1()
        self.queue: list[tuple[float, int, bytes]] = []
        self._seq = 0
        self._last_release_s = 0.0
        self._last_rx_s = 0.0
        self.running = True

    def close_port(self) -> None:
        for fd in (self.master_fd, self.slave_fd):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.master_fd = self.slave_fd = None
        self.queue.clear()

    def _send(self, data: bytes) -> None:
        if self.master_fd is None:
            return
        try:
            os.write(self.master_fd, data)
            if self.capture is not None:
                self.capture.record(">", data, time.monotonic())
        except BlockingIOError:
            self.core.stats.tx_overflow += 1  # nobody reads the port: bytes are lost
        except OSError:
            self.core.stats.tx_overflow += 1

    def line_bps(self) -> int | None:
        """The baud rate the client set on the port (None: unknown, then not checked)."""
        if self.slave_fd is None:
            return None
        with contextlib.suppress(OSError):
            buf = bytearray(TERMIOS2_SIZE)
            fcntl.ioctl(self.slave_fd, TCGETS2, buf)  # Linux: the exact rate, custom ones too
            speed = struct.unpack_from("<I", buf, TERMIOS2_OSPEED)[0]
            if speed:
                return speed
        try:
            code = termios.tcgetattr(self.slave_fd)[5]
        except (OSError, termios.error):
            return None
        return _SPEED_BY_CODE.get(code)

    def _on_bytes(self, data: bytes, now_s: float) -> None:
        if (self.packet_gap_s is not None and (self.parser.pending or self.parser_v1.pending)
                and now_s - self._last_rx_s > self.packet_gap_s):
            self.parser.clear()
            self.parser_v1.clear()
            self.core.stats.rx_gap_drops += 1
        self._last_rx_s = now_s
        line_bps = self.line_bps()
        handled = [self.core.handle(pkt, now_s, line_bps) for pkt in self.parser.feed(data)]
        if any(s.protocol == 1 for s in self.core.servos.values()):
            handled += [self.core.handle_v1(pkt, now_s, line_bps)
                        for pkt in self.parser_v1.feed(data)]
        for replies in handled:
            for release_s, out in replies:
                if release_s <= time.monotonic() and not self.queue:
                    self._send(out)
                else:
                    # one wire: nothing overtakes bytes still queued (e.g. a split reply's tail)
                    release_s = max(release_s, self._last_release_s)
                    self._last_release_s = release_s
                    self._seq += 1
                    heapq.heappush(self.queue, (release_s, self._seq, out))

    def _on_ctrl(self) -> None:
        try:
            msg = self.ctrl.recv()
        except (EOFError, OSError):
            self.running = False
            return
        try:
            self._command(msg)
        except Exception as exc:  # a bad test command must not kill the bus
            self.ctrl.send(("error", repr(exc)))

    def _command(self, msg: tuple[Any, ...]) -> None:
        cmd = msg[0]
        if cmd == "stop":
            self.running = False
            self.ctrl.send(("ok", None))
        elif cmd == "snapshot":
            self.core.advance(time.monotonic())
            self.ctrl.send(("ok", self.core.snapshot()))
        elif cmd == "stats":
            self.ctrl.send(("ok", self.core.stats.__dict__.copy()))
        elif cmd == "goals":
            # ("goals", clear): the goal writes recorded so far
            log = self.core.goal_log
            self.ctrl.send(("ok", None if log is None else list(log)))
            if log is not None and msg[1]:
                log.clear()
        elif cmd == "set":
            # ("set", id, name, value): write a control-table item or "position_ticks".
            _, dxl_id, name, value = msg
            s = self.core.servos[dxl_id]
            if name == "position_ticks":
                s.position_ticks = float(value)
                s.set("goal_position", round(value))
            else:
                s.set(name, value)
            s.publish(time.monotonic())
            self.ctrl.send(("ok", None))
        else:
            self.ctrl.send(("error", f"unknown command {cmd!r}"))

    def run(self) -> None:
        ctrl_fd = self.ctrl.fileno() if self.ctrl is not None else None
        while self.running:
            now = time.monotonic()
            while self.queue and self.queue[0][0] <= now:
                self._send(heapq.heappop(self.queue)[2])
            timeout = IDLE_TICK_S
            if self.queue:
                timeout = max(0.0, min(timeout, self.queue[0][0] - now))
            fds = [fd for fd in (self.master_fd, ctrl_fd) if fd is not None]
            before = time.monotonic()
            try:
                readable, _, _ = select.select(fds, [], [], timeout)
            except InterruptedError:
                continue
            now = time.monotonic()
            late_s = now - before - timeout
            if late_s > SIM_STALL_S and self.master_fd is not None and self.master_fd in readable:
                self.core.excuse(late_s, now)  # the client's bytes waited for us, not the reverse
            if self.master_fd is not None and self.master_fd in readable:
                try:
                    data = os.read(self.master_fd, 65536)
                except (BlockingIOError, InterruptedError):
                    data = b""
                except OSError:
                    data = b""  # EIO: no slave open by anyone but us (cannot happen) or closed
                if data:
                    if self.capture is not None:
                        self.capture.record("<", data, now)
                    self._on_bytes(data, now)
            if ctrl_fd is not None and ctrl_fd in readable:
                self._on_ctrl()
            self.core.advance(time.monotonic())
            if self.core.vanished and self.master_fd is not None:
                self.close_port()
        self.close_port()


def serve(cfg: BusConfig, ctrl: Any = None, announce: Any = None) -> None:
    """Run the bus described by `cfg` until stopped (SIGINT/SIGTERM or a "stop" on `ctrl`).

    `announce(path)` is called once with the pty slave path when the port is ready.
    """
    core = make_core(cfg)
    master_fd, slave_fd, path = open_pty()
    capture = Capture(cfg.capture_path) if cfg.capture_path else None
    server = _Server(core, master_fd, slave_fd, ctrl, cfg.packet_gap_s, capture)

    def _stop(_signum: int, _frame: Any) -> None:
        server.running = False

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    if announce is not None:
        announce(path)
    try:
        server.run()
    finally:
        server.close_port()
        if capture is not None:
            capture.close()


def _child_main(cfg_json: str, ctrl_fd: int) -> None:
    """Entry point of the bus process started by `SimBus` (config as JSON, control socket fd)."""
    ctrl = Connection(ctrl_fd)
    try:
        cfg = BusConfig(**json.loads(cfg_json))
        cfg = dataclasses.replace(cfg, ids=tuple(cfg.ids))
        serve(cfg, ctrl, announce=lambda path: ctrl.send(("ready", path)))
    except Exception as exc:  # report start-up failures to the parent instead of hanging it
        with contextlib.suppress(Exception):
            ctrl.send(("error", repr(exc)))
        raise


class SimBus:
    """Handle on a bus running in its own process. Use as a context manager or call `stop()`.

    The process is a fresh interpreter (`subprocess`, not a fork), so callers need no
    `if __name__ == "__main__"` guard; it talks to this handle over a socketpair.
    """

    def __init__(self, cfg: BusConfig, start_timeout_s: float = 10.0) -> None:
        parent_sock, child_sock = socket.socketpair()
        self.config = cfg
        package_root = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            [package_root] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
        code = ("import sys; from motionpath_simulators.dynamixel.bus import _child_main; "
                "_child_main(sys.argv[1], int(sys.argv[2]))")
        child_fd = child_sock.fileno()
        self._proc = subprocess.Popen(
            [sys.executable, "-c", code, json.dumps(dataclasses.asdict(cfg)), str(child_fd)],
            pass_fds=(child_fd,), env=env, stdin=subprocess.DEVNULL)
        child_sock.close()
        self._conn = Connection(parent_sock.detach())
        try:
            if not self._conn.poll(start_timeout_s):
                raise TimeoutError(f"simulated bus did not start within {start_timeout_s} s")
            kind, value = self._conn.recv()
        except EOFError:
            kind, value = "error", f"bus process exited with status {self._proc.wait(5)}"
        except BaseException:
            self._kill()
            raise
        if kind != "ready":
            self._kill()
            raise RuntimeError(f"simulated bus failed to start: {value}")
        self.port: str = value

    @property
    def pid(self) -> int:
        return self._proc.pid

    def alive(self) -> bool:
        """True while the bus process runs."""
        return self._proc.poll() is None

    def _call(self, *msg: Any, timeout_s: float = 5.0) -> Any:
        self._conn.send(msg)
        if not self._conn.poll(timeout_s):
            raise TimeoutError(f"simulated bus did not answer {msg[0]!r} within {timeout_s} s")
        kind, value = self._conn.recv()
        if kind != "ok":
            raise RuntimeError(value)
        return value

    def snapshot(self) -> dict[int, dict[str, Any]]:
        """State of every servo: control-table items by name plus float motion state."""
        return self._call("snapshot")

    def stats(self) -> dict[str, int]:
        """Counters of the bus (see `BusStats`)."""
        return self._call("stats")

    def goals(self, clear: bool = False) -> list[tuple[float, int, int]]:
        """Every goal-position write the bus accepted, as (time_s, id, ticks), in order; needs
        `record_goals=True`. `clear` forgets them afterwards."""
        goals = self._call("goals", clear)
        if goals is None:
            raise RuntimeError("the bus was started without record_goals=True")
        return [tuple(g) for g in goals]

    def set(self, dxl_id: int, name: str, value: float) -> None:
        """Test hook: set a control-table item by name, or "position_ticks" (moves the shaft)."""
        self._call("set", dxl_id, name, value)

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop the bus process and close the pty; idempotent."""
        if self.alive():
            with contextlib.suppress(Exception):
                self._call("stop", timeout_s=timeout_s)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self._proc.wait(timeout_s)
        self._kill()
        with contextlib.suppress(Exception):
            self._conn.close()

    def _kill(self) -> None:
        if self.alive():
            self._proc.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):
                self._proc.wait(2.0)
        if self.alive():
            self._proc.kill()
            self._proc.wait(2.0)

    def __enter__(self) -> SimBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def start_bus(ids: tuple[int, ...] = (1, 2), model: int = 1020, faults: str = "",
              baud: int = 1_000_000, wire_model: bool = False, return_delay_2us: int = 250,
              packet_gap_s: float | None = None,
              initial_position_ticks: int = 2048, record_goals: bool = False,
              capture_path: str | None = None, protocol: int = 2, hand: str = "off") -> SimBus:
    """Start a simulated bus of servos `ids` in its own process; returns a running SimBus.

    `faults` follows the grammar of `motionpath_simulators.dynamixel.faults`; `packet_gap_s` (e.g.
    0.0015)
    enables dropping a partial packet after that inter-byte gap (off by default);
    `record_goals` keeps every goal written (`SimBus.goals`); `capture_path` writes the raw traffic
    there (`Capture`); `protocol` 1 makes the servos speak Protocol 1.0 instead of 2.0. A servo
    hears only what is sent at its `baud` in its protocol (the line speed the client set).
    `hand` (the grammar of `motionpath_simulators.dynamixel.hand`) turns the servos while
    their torque is off.
    """
    parse_faults(faults)  # fail here, in the caller, on a bad spec
    parse_hand(hand)
    cfg = BusConfig(tuple(ids), model, faults, baud, wire_model, return_delay_2us, packet_gap_s,
                    initial_position_ticks, record_goals, capture_path, protocol, hand)
    return SimBus(cfg)
