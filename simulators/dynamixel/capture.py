"""Decode a bus capture (``--capture FILE`` / ``start_bus(capture_path=...)``) into packets.

    python -m motionpath_simulators.dynamixel.capture FILE

One line per packet: time (s from the first byte), direction (``<`` to the bus, ``>`` from it),
id, instruction, CRC, and the parameters; sync writes of 4-byte items show each id's value as a
signed number (goal positions in ticks). Each direction is parsed as its own byte stream, so a
packet split over several reads is still one line.
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
from collections.abc import Iterator
from dataclasses import dataclass

from . import protocol as p

INSTRUCTIONS = {
    value: name[5:]
    for name, value in vars(p).items()
    if name.startswith("INST_") and isinstance(value, int)
}


@dataclass(frozen=True)
class CapturedPacket:
    time_s: float
    direction: str
    packet: p.Packet


class CaptureError(ValueError):
    """A line that is not `time_s dir hex`; the message names the line."""


def read_capture(lines: Iterator[str], name: str = "capture") -> Iterator[CapturedPacket]:
    """Packets of a capture, in order of the chunk that completed them."""
    parsers = {"<": p.PacketParser(), ">": p.PacketParser()}
    for lineno, line in enumerate(lines, 1):
        if not line.strip() or line.startswith("#"):
            continue
        try:
            time_text, direction, hex_text = line.split()
            time_s, data = float(time_text), bytes.fromhex(hex_text)
            parser = parsers[direction]
        except (ValueError, KeyError):
            raise CaptureError(
                f"{name}:{lineno}: not a capture line (time_s, < or >, hex bytes): "
                f"{line.strip()[:60]!r}"
            ) from None
        for pkt in parser.feed(data):
            yield CapturedPacket(time_s, direction, pkt)


def describe(pkt: p.Packet) -> str:
    """A one-line reading of a packet's instruction and parameters."""
    name = INSTRUCTIONS.get(pkt.inst, f"0x{pkt.inst:02X}")
    who = "all" if pkt.dxl_id == p.BROADCAST_ID else str(pkt.dxl_id)
    text = f"id {who:>3} {name:<15}"
    prm = pkt.params
    if pkt.inst == p.INST_SYNC_WRITE and len(prm) >= 4:
        addr, size = struct.unpack_from("<HH", prm)
        items = [prm[i : i + 1 + size] for i in range(4, len(prm) - size, 1 + size)]
        if size == 4:
            values = [f"{it[0]}:{struct.unpack('<i', it[1:])[0]}" for it in items]
        else:
            values = [f"{it[0]}:{it[1:].hex()}" for it in items]
        text += f" addr {addr} len {size} " + " ".join(values)
    elif pkt.inst in (p.INST_SYNC_READ, p.INST_FAST_SYNC_READ) and len(prm) >= 4:
        addr, size = struct.unpack_from("<HH", prm)
        text += f" addr {addr} len {size} ids {' '.join(str(b) for b in prm[4:])}"
    elif pkt.inst in (p.INST_READ, p.INST_WRITE) and len(prm) >= 2:
        addr = prm[0] | (prm[1] << 8)
        text += f" addr {addr} {prm[2:].hex()}"
    elif pkt.inst == p.INST_STATUS and prm:
        text += f" err {prm[0]:02x} {prm[1:].hex()}".rstrip()
    elif prm:
        text += f" {prm.hex()}"
    return text + ("" if pkt.crc_ok else "  CRC BAD")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m motionpath_simulators.dynamixel.capture",
        description=__doc__.splitlines()[0],
    )
    parser.add_argument("file")
    args = parser.parse_args(argv)
    t0 = None
    try:
        with open(args.file, encoding="ascii") as f:
            for item in read_capture(f, args.file):
                t0 = item.time_s if t0 is None else t0
                print(f"{item.time_s - t0:10.6f} {item.direction} {describe(item.packet)}")
        sys.stdout.flush()  # a reader that left shows here, not at exit
    except BrokenPipeError:  # `... capture bus.txt | head`: the reader left, not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        print(f"{parser.prog}: cannot read {args.file}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except (CaptureError, UnicodeDecodeError) as exc:
        text = exc if isinstance(exc, CaptureError) else f"{args.file}: not a text capture"
        print(f"{parser.prog}: {text}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
