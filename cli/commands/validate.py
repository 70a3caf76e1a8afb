"""`motionpath validate FILE`: is the path file valid?"""

from __future__ import annotations

import argparse

from motionpath_cli.commands._common import HelpFormatter, add_path_argument


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "validate",
        help="check that a path file is valid",
        description="Read a path file and report the first problem as FILE:LINE:COL with the "
        "offending line. Exit 0 when valid, 2 when not.",
        formatter_class=HelpFormatter,
        epilog="example:\n  motionpath validate configs/slider-pan-tilt.yaml",
    )
    add_path_argument(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from motionpath_cli.commands._common import load_path_file, plural

    path = load_path_file(args)
    lo, hi = path.interval
    print(
        f"{args.file}: valid: {plural(len(path.channels), 'channel')} "
        f"({', '.join(path.channel_names)}), {plural(path.keyframe_time_s.size, 'keyframe')}, "
        f"{lo:g} to {hi:g} s"
    )
    return 0
