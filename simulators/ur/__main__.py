"""``python -m motionpath_simulators.ur [--version 5.11] [--faults SPEC] [--host 127.0.0.N] [--q
...]``

Starts the simulated controller in this process, prints its host address (one line,
flushed) and serves until SIGINT or SIGTERM.
"""

from __future__ import annotations

import argparse
import signal
import sys

from ..hand import HandSpecError
from .controller import Controller, ControllerConfig, ControllerError, parse_q
from .faults import FaultSpecError
from .robot import DEFAULT_Q_RAD


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m motionpath_simulators.ur", description=__doc__)
    parser.add_argument("--version", default="5.11", help="controller version: 3.15 or 5.x")
    parser.add_argument("--faults", default="", help="fault spec, see simulators/ur/faults.py")
    parser.add_argument("--host", default=None, help="loopback address (default: a free one)")
    parser.add_argument("--q", default=None, help="initial joint angles, 6 values in rad")
    parser.add_argument("--hand", metavar="SPEC", default="off",
                        help='a hand moves the arm in teach mode (for `motionpath record`): '
                        '"on", or e.g. "noise=0.6,seed=1" (simulators/hand.py)')
    parser.add_argument("--stamps", metavar="FILE", default=None,
                        help="at exit, write the receipt time of every servoJ/servoL to FILE "
                        "(one per line, seconds on the host's monotonic clock)")
    args = parser.parse_args(argv)
    try:
        q = parse_q(args.q) if args.q else tuple(DEFAULT_Q_RAD)
        controller = Controller(
            ControllerConfig(version=args.version, faults=args.faults, host=args.host, initial_q=q,
                             hand=args.hand)
        )
        host = controller.bind()
    except (ControllerError, FaultSpecError, HandSpecError, ValueError) as error:
        print(f"motionpath_simulators.ur: {error}", file=sys.stderr)
        return 2
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: controller.request_stop())
    if args.stamps:
        controller.stamps = []
    print(host, flush=True)
    try:
        controller.run()
    finally:
        if args.stamps:
            with open(args.stamps, "w", encoding="utf-8") as f:
                f.write("# servoJ/servoL receipt times, s on the host's monotonic clock\n")
                f.writelines(f"{t:.9f}\n" for t in controller.stamps or [])
    return 0


if __name__ == "__main__":
    sys.exit(main())
