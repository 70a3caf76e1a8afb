"""`motionpath sim NAME`: start a simulated device, print its address, run until Ctrl-C.

The simulators and how they are started: `motionpath.devices.simulators`.
"""

from __future__ import annotations

import argparse
import signal
import sys

from motionpath.devices.simulators import known_simulators, simulator_args, start_simulator
from motionpath_cli.commands._common import HelpFormatter


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sim",
        help="start a simulated device (e.g. a Dynamixel bus) and print its port",
        description="Start a simulated device in its own process, print its address (the pty "
        "path or host:port to give as `port:` or `--port`) on one line, and run until Ctrl-C "
        "or SIGTERM. Arguments after `--` go to the simulator unchanged.",
        formatter_class=HelpFormatter,
        epilog="examples:\n  motionpath sim dynamixel --ids 1,2\n"
        '  motionpath sim dynamixel --ids 1,2,3 --faults "drop=0.05,overload=2@1.5s"\n'
        "  motionpath sim dynamixel -- --wire-model\n"
        f"simulators: {', '.join(known_simulators()) or 'none found'}",
    )
    p.add_argument("name", metavar="NAME", help="which simulator: " + ", ".join(known_simulators()))
    p.add_argument("--ids", help="device ids, e.g. 1,2 (where the simulator has them)")
    p.add_argument("--faults", help='fault-injection spec, e.g. "drop=0.05,crc=0.01"')
    # arguments after `--` reach the simulator unchanged: motionpath_cli.main sets args.passthrough
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    def on_term(_signum, _frame) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        sim_args = simulator_args(args.ids, args.faults, args.passthrough)
        with start_simulator(args.name, sim_args) as (proc, address):
            try:  # from the address on, a stop is the normal end (a signal may come at once)
                print(address, flush=True)
                print(f"simulator {args.name} running (pid {proc.pid}); Ctrl-C stops it",
                      file=sys.stderr, flush=True)  # fmt: skip
                return proc.wait() and 1
            except KeyboardInterrupt:
                return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
