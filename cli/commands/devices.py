"""`motionpath devices`: the serial ports present and what each looks like; `--scan PORT`: the
Dynamixel servos answering on one, at which baud rate and protocol."""

from __future__ import annotations

import argparse
import json
import sys

from motionpath_cli.commands._common import completes, plural

#: USB vendor[:product] -> what is usually behind it.
LOOKS_LIKE = {
    "0403:6014": "FTDI FT232H: a ROBOTIS U2D2 (Dynamixel)",
    "0403:6001": "FTDI FT232R serial: Dynamixel USB2Dynamixel, or an Arduino clone (GRBL/DFMoco)",
    "0403": "FTDI serial adapter",
    "2341": "Arduino (GRBL or DFMoco firmware?)",
    "2a03": "Arduino (GRBL or DFMoco firmware?)",
    "1a86:7523": "CH340 serial: an Arduino clone (GRBL or DFMoco firmware?)",
    "10c4:ea60": "Silicon Labs CP210x serial adapter",
    "1ffb": "Pololu (Maestro servo controller?)",
    "16d0:0d3a": "OpenMoCo / DFMoco controller?",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "devices",
        help="list serial ports and what each looks like",
        description="List the serial ports present (pyserial's list_ports) with their USB ids, "
        "description and a guess at what is connected. A simulated bus is not listed: start "
        "one with `motionpath sim dynamixel`. With --scan PORT: ping Dynamixel servos on PORT "
        "at the usual baud rates (57600, 1000000, 115200, 2000000, 3000000, 4000000, 9600) in "
        "Protocol 2.0 (one broadcast ping each) and 1.0 (each id of --ids) and list what "
        "answers; the time it takes at most is printed first. Exit 1 if nothing answers.",
    )
    p.add_argument("--json", action="store_true", help="machine-readable list on stdout")
    completes(p.add_argument("--scan", metavar="PORT", help="find the Dynamixel servos on PORT"))
    p.add_argument(
        "--baud",
        type=_bauds,
        metavar="B[,B...]",
        help="--scan only these baud rates (default: the usual seven)",
    )
    p.add_argument(
        "--protocol",
        choices=("1", "2", "both"),
        default="both",
        help="--scan in this protocol only (default: both)",
    )
    p.add_argument(
        "--ids",
        type=_ids,
        metavar="A-B|A,B,...",
        default=None,
        help="Protocol 1.0 ids to ping (default 0-31; 2.0 pings every id at once)",
    )
    p.set_defaults(run=run)


def _bauds(text: str) -> tuple[int, ...]:
    try:
        bauds = tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: baud rates, e.g. 57600,1000000") from None
    if not bauds or min(bauds) <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: baud rates, e.g. 57600,1000000")
    return bauds


def _ids(text: str) -> tuple[int, ...]:
    ids: list[int] = []
    try:
        for part in text.split(","):
            lo, dash, hi = part.strip().partition("-")
            ids += range(int(lo), int(hi) + 1) if dash else [int(lo)]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: ids, e.g. 0-31 or 1,2,5") from None
    if not ids or not all(0 <= i <= 252 for i in ids):
        raise argparse.ArgumentTypeError(f"{text!r}: ids within 0..252, e.g. 0-31 or 1,2,5")
    return tuple(sorted(set(ids)))


def looks_like(vid: int | None, pid: int | None, description: str) -> str:
    if vid is None:
        return "on-board or virtual serial port" if "n/a" not in description.lower() else ""
    full, vendor = f"{vid:04x}:{pid or 0:04x}", f"{vid:04x}"
    return LOOKS_LIKE.get(full) or LOOKS_LIKE.get(vendor) or "USB serial device"


def run(args: argparse.Namespace) -> int:
    if args.scan:
        return scan(args)
    from serial.tools import list_ports

    ports = []
    for p in sorted(list_ports.comports(), key=lambda p: p.device):
        ports.append(
            {
                "port": p.device,
                "description": p.description,
                "hwid": p.hwid,
                "usb_id": f"{p.vid:04x}:{p.pid:04x}" if p.vid is not None else None,
                "manufacturer": p.manufacturer,
                "serial_number": p.serial_number,
                "looks_like": looks_like(p.vid, p.pid, p.description or ""),
            }
        )
    if args.json:
        print(json.dumps(ports, indent=2))
        return 0
    if not ports:
        print("no serial ports found (try `motionpath sim dynamixel` for a simulated bus)")
        return 0
    width = max(len(p["port"]) for p in ports)
    for p in ports:
        usb = f" [{p['usb_id']}]" if p["usb_id"] else ""
        guess = f"  -> {p['looks_like']}" if p["looks_like"] else ""
        print(f"{p['port']:<{width}}  {p['description']}{usb}{guess}")
    return 0


def scan(args: argparse.Namespace) -> int:
    """`--scan PORT`: what answers, on stdout; the plan and progress on stderr."""
    from motionpath.devices.drivers import dynamixel as dxl

    bauds = args.baud or dxl.SCAN_BAUDS
    protocols = {"1": (1.0,), "2": (2.0,), "both": dxl.SCAN_PROTOCOLS}[args.protocol]
    ids_v1 = args.ids or dxl.SCAN_IDS_V1
    what = " and ".join(
        "Protocol 2.0 (broadcast ping)" if p == 2.0
        else f"Protocol 1.0 (ping of {len(ids_v1)} ids, {ids_v1[0]}..{ids_v1[-1]})"
        for p in protocols
    )  # fmt: skip
    bound = dxl.scan_time_s(bauds, protocols, ids_v1)
    print(f"scanning {args.scan}: {plural(len(bauds), 'baud rate')} x {what}; about {bound:.0f} s",
          file=sys.stderr)  # fmt: skip

    def progress(baud: int, protocol: float, hits: list) -> None:
        found = ", ".join(str(h.dxl_id) for h in hits) or "nothing"
        print(f"  {baud:>7} baud, Protocol {protocol:.1f}: {found}", file=sys.stderr)

    hits = dxl.scan_bus(args.scan, bauds, protocols, ids_v1, progress=progress)
    rows = [
        {"id": h.dxl_id, "model_number": h.model_number, "model": h.model_name,
         "baud": h.baud, "protocol": h.protocol}
        for h in hits
    ]  # fmt: skip
    if args.json:
        print(json.dumps(rows, indent=2))
    elif rows:
        print(f"{'id':>3}  {'model':<18}  {'baud':>7}  protocol")
        for r in rows:
            model = f"{r['model_number']} {r['model']}".strip()
            print(f"{r['id']:>3}  {model:<18}  {r['baud']:>7}  {r['protocol']:.1f}")
    if not rows:
        print(f"nothing answered on {args.scan} (power on? the servos' LED blinks once at "
              "power-up; data line and ground connected?)", file=sys.stderr)  # fmt: skip
        return 1
    bauds_found = sorted({r["baud"] for r in rows})
    print(f"device file: settings: {{baud: {bauds_found[0]}}}"
          + (f" (servos answer at {len(bauds_found)} rates)" if len(bauds_found) > 1 else ""),
          file=sys.stderr)  # fmt: skip
    if any(r["protocol"] == 1.0 for r in rows):
        print(
            "servos speaking Protocol 1.0: the dynamixel driver speaks 2.0; switch them to 2.0 "
            "(protocol type, address 13, e.g. in ROBOTIS' Dynamixel Wizard)",
            file=sys.stderr,
        )
    return 0
