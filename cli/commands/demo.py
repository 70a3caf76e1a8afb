"""`motionpath demo`: the main job on the built-in example, end to end, in one command."""

from __future__ import annotations

import argparse
from pathlib import Path

from motionpath_cli.commands._common import FOLDERS, HelpFormatter, completes

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
EXAMPLE = CONFIGS / "pan-tilt-head.yaml"
SIM_DEVICE = CONFIGS / "devices" / "sim-pan-tilt.yaml"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="run the main job on the built-in example",
        description="Run, on the example pan/tilt path, the commands a user runs: check it, "
        "sample it to CSV, plot its motion profile, stream it live to a simulated "
        "pan/tilt head (two Dynamixel servos speaking Protocol 2.0 on a pty) with a "
        "log, and plot the log: commanded vs measured. Each command is printed "
        "before it runs. Nothing here needs hardware.",
        formatter_class=HelpFormatter,
        epilog="example:\n  motionpath demo --out demo-out",
    )
    completes(
        p.add_argument(
            "--out",
            default="demo-out",
            metavar="DIR",
            help="folder for the outputs (default: demo-out)",
        ),
        FOLDERS,
    )
    p.set_defaults(run=run)


def steps(out: Path) -> list[list[str]]:
    """The demo's commands, as argv lists for `motionpath`."""
    example = str(EXAMPLE)
    return [
        ["check", example],
        ["sample", example, "--derivatives", "-o", str(out / "pan-tilt-head.csv")],
        ["plot", example, "-o", str(out / "pan-tilt-head-profile.png")],
        ["stream", example, "--device", str(SIM_DEVICE), "--log", str(out / "stream-log.csv")],
        ["plot", "--log", str(out / "stream-log.csv"), "-o", str(out / "stream-log.png")],
    ]


def run(args: argparse.Namespace) -> int:
    from motionpath_cli.main import main

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for argv in steps(out):
        print(f"\n$ motionpath {' '.join(argv)}", flush=True)
        status = main(argv)
        if status != 0:
            print(f"motionpath demo: step failed with exit status {status}")
            return status
    print(f"\ndemo done: outputs in {out}/")
    return 0
