"""Dynamixel Protocol 2.0 framing: CRC-16 (poly 0x8005), byte stuffing, packet build and parse.

Packet layout (both directions)::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | [ERR] params... | CRC_L CRC_H

LEN counts INST, params (stuffed) and the two CRC bytes. The CRC covers every byte from the
header to the last (stuffed) parameter. Stuffing inserts an extra ``FD`` after every ``FF FF FD``
found from INST to the last parameter.
"""

from __future__ import annotations

from dataclasses import dataclass

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC

INST_PING = 0x01
INST_READ = 0x02
INST_WRITE = 0x03
INST_REG_WRITE = 0x04
INST_ACTION = 0x05
INST_FACTORY_RESET = 0x06
INST_REBOOT = 0x08
INST_CLEAR = 0x10
INST_STATUS = 0x55
INST_SYNC_READ = 0x82
INST_SYNC_WRITE = 0x83
INST_FAST_SYNC_READ = 0x8A
INST_BULK_READ = 0x92
INST_BULK_WRITE = 0x93
INST_FAST_BULK_READ = 0x9A

# ERR byte: low 7 bits are an error number, bit 7 is the hardware alert flag.
ERR_RESULT_FAIL = 1
ERR_INSTRUCTION = 2
ERR_CRC = 3
ERR_DATA_RANGE = 4
ERR_DATA_LENGTH = 5
ERR_DATA_LIMIT = 6
ERR_ACCESS = 7
ERR_ALERT_BIT = 0x80

MAX_PACKET_LEN = 1024


def _make_crc_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _make_crc_table()


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16/BUYPASS (poly 0x8005, init 0, not reflected); pass `crc` to continue a running sum."""
    table = _CRC_TABLE
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[((crc >> 8) ^ byte) & 0xFF]
    return crc


def stuff(body: bytes) -> bytes:
    """Insert an extra 0xFD after every FF FF FD in `body` (INST through the last parameter)."""
    if b"\xff\xff\xfd" not in body:
        return body
    return body.replace(b"\xff\xff\xfd", b"\xff\xff\xfd\xfd")


def unstuff(body: bytes) -> bytes:
    """Undo `stuff`: FF FF FD FD -> FF FF FD."""
    if b"\xff\xff\xfd\xfd" not in body:
        return body
    return body.replace(b"\xff\xff\xfd\xfd", b"\xff\xff\xfd")


def build_packet(dxl_id: int, body: bytes, stuffed: bool = True) -> bytes:
    """Frame `body` (INST + params, unstuffed) for `dxl_id`: header, LEN, stuffing, CRC."""
    if stuffed:
        body = stuff(body)
    length = len(body) + 2
    head = HEADER + bytes((dxl_id, length & 0xFF, length >> 8))
    packet = head + body
    crc = crc16(packet)
    return packet + bytes((crc & 0xFF, crc >> 8))


def build_instruction(dxl_id: int, inst: int, params: bytes = b"") -> bytes:
    """An instruction packet, as a client would send it."""
    return build_packet(dxl_id, bytes((inst,)) + params)


def build_status(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet (INST 0x55) with ERR byte `error`."""
    return build_packet(dxl_id, bytes((INST_STATUS, error)) + params)


@dataclass(frozen=True)
class Packet:
    """A received packet: `params` are unstuffed; `crc_ok` False means the CRC did not match."""

    dxl_id: int
    inst: int
    params: bytes
    crc_ok: bool
    wire_len: int


class PacketParser:
    """Incremental parser of a byte stream into `Packet`s; resynchronises on the header."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def clear(self) -> None:
        """Forget any partial packet (e.g. after an inter-byte gap)."""
        self._buf.clear()

    @property
    def pending(self) -> int:
        """Bytes held that do not yet form a whole packet."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[Packet]:
        """Append `data`; return every whole packet now available, in order."""
        buf = self._buf
        buf += data
        out: list[Packet] = []
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # Keep a possible partial header at the tail.
                keep = 0
                for k in (3, 2, 1):
                    if len(buf) >= k and buf[-k:] == HEADER[:k]:
                        keep = k
                        break
                del buf[: len(buf) - keep]
                return out
            if start:
                del buf[:start]
            if len(buf) < 7:
                return out
            length = buf[5] | (buf[6] << 8)
            if length < 3 or length > MAX_PACKET_LEN:
                del buf[:1]
                continue
            total = 7 + length
            if len(buf) < total:
                return out
            raw = bytes(buf[:total])
            del buf[:total]
            crc_ok = crc16(raw[:-2]) == (raw[-2] | (raw[-1] << 8))
            body = unstuff(raw[7:-2])
            out.append(Packet(raw[4], body[0], body[1:], crc_ok, total))


# ===== Protocol 1.0 ============================================================================
#
# ``FF FF | ID | LEN | INST | params... | CHK`` with LEN = len(params) + 2 and
# CHK = ~(ID + LEN + INST + params) & 0xFF; a status packet has ERR in place of INST, a bit
# field (bit 0 input voltage, 1 angle limit, 2 overheating, 3 range, 4 checksum, 5 overload,
# 6 instruction). No stuffing, no fast or sync reads; a broadcast (0xFE) is never answered.

HEADER_V1 = b"\xff\xff"
V1_ERR_VOLTAGE = 0x01
V1_ERR_OVERHEATING = 0x04
V1_ERR_RANGE = 0x08
V1_ERR_CHECKSUM = 0x10
V1_ERR_OVERLOAD = 0x20
V1_ERR_INSTRUCTION = 0x40


def checksum_v1(body: bytes | bytearray) -> int:
    """Protocol 1.0 checksum of ID through the last parameter."""
    return ~sum(body) & 0xFF


def build_packet_v1(dxl_id: int, first: int, params: bytes = b"") -> bytes:
    """A Protocol 1.0 packet: `first` is the INST of an instruction or the ERR of a status."""
    body = bytes((dxl_id, len(params) + 2, first)) + params
    return HEADER_V1 + body + bytes((checksum_v1(body),))


class PacketParserV1(PacketParser):
    """Incremental parser of Protocol 1.0 packets (`Packet`, `crc_ok` = checksum matched);
    resynchronises on FF FF. A Protocol 2.0 header (FF FF FD 00) is skipped: no packet. The
    buffer, `clear` and `pending` are Protocol 2.0's."""

    def feed(self, data: bytes) -> list[Packet]:
        buf = self._buf
        buf += data
        out: list[Packet] = []
        while True:
            start = buf.find(HEADER_V1)
            if start < 0:
                del buf[: len(buf) - (1 if buf[-1:] == b"\xff" else 0)]
                return out
            if start:
                del buf[:start]
            if len(buf) < 4:
                return out
            dxl_id, length = buf[2], buf[3]
            if dxl_id == 0xFF or length < 2:
                del buf[:1]
                continue
            total = 4 + length
            if len(buf) < total:
                return out
            raw = bytes(buf[:total])
            del buf[:total]
            ok = checksum_v1(raw[2:-1]) == raw[-1]
            out.append(Packet(dxl_id, raw[4], raw[5:-1], ok, total))
