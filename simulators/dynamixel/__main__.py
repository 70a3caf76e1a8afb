"""CLI: ``python -m motionpath_simulators.dynamixel --ids 1,2 [--model 1020] [--faults SPEC]
[--baud 1000000] [--protocol 2] [--wire-model] [--hand SPEC]``.

Prints the pty path (one line, flushed) and serves until SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import sys

from .bus import BusConfig, serve
from .faults import FaultSpecError, parse_faults
from .hand import HandSpecError, parse_hand
from .servo import MODELS


def _ids(text: str) -> tuple[int, ...]:
    try:
        ids = tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"--ids {text!r}: expected e.g. 1,2,3") from exc
    if not ids or any(not 0 <= i <= 252 for i in ids) or len(set(ids)) != len(ids):
        raise argparse.ArgumentTypeError(f"--ids {text!r}: distinct ids within 0..252")
    return ids


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m motionpath_simulators.dynamixel",
                                     description="Simulated Dynamixel Protocol 2.0 bus on a pty.")
    parser.add_argument("--ids", type=_ids, default=(1, 2), help="servo ids, e.g. 1,2,3")
    parser.add_argument("--model", type=int, default=1020, choices=sorted(MODELS),
                        help="model number: 1020 XM430-W350, 1060 XL430-W250")
    parser.add_argument("--faults", default="", help='fault spec, e.g. "drop=0.05,crc=0.01"')
    parser.add_argument("--baud", type=int, default=1_000_000,
                        help="baud rate in bit/s; the servos hear only what is sent at it")
    parser.add_argument("--protocol", type=int, default=2, choices=(1, 2),
                        help="2: Protocol 2.0 (X series default); 1: Protocol 1.0 (as MX ship)")
    parser.add_argument("--wire-model", action="store_true",
                        help="delay replies by the wire time (10 bits per byte)")
    parser.add_argument("--return-delay", type=int, default=250,
                        help="initial return delay time, 2 us units (0..254)")
    parser.add_argument("--packet-gap-ms", type=float, default=None,
                        help="drop a partial packet after this inter-byte gap (e.g. 1.5)")
    parser.add_argument("--hand", metavar="SPEC", default="off",
                        help='a hand turns the servos while their torque is off (for '
                             '`motionpath record`): "on", or e.g. "noise=0.6,glitch=0.3,seed=1"')
    parser.add_argument("--capture", metavar="FILE", default=None,
                        help="write every byte on the bus to FILE (time, direction, hex); decode "
                             "with python -m motionpath_simulators.dynamixel.capture FILE")
    args = parser.parse_args(argv)
    try:
        parse_faults(args.faults)
        parse_hand(args.hand)
    except (FaultSpecError, HandSpecError) as exc:
        parser.error(str(exc))
    gap_s = None if args.packet_gap_ms is None else args.packet_gap_ms / 1000.0
    cfg = BusConfig(args.ids, args.model, args.faults, args.baud, args.wire_model,
                    args.return_delay, gap_s, capture_path=args.capture,
                    protocol=args.protocol, hand=args.hand)

    def announce(path: str) -> None:
        print(path, flush=True)

    serve(cfg, announce=announce)
    return 0


if __name__ == "__main__":
    sys.exit(main())
