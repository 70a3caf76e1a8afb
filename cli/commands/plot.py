"""`motionpath plot FILE`: the motion profile or the path view as PNG / SVG / PDF, or
`motionpath plot --log STREAM_LOG`: commanded vs measured positions and the following error."""

from __future__ import annotations

import argparse
from pathlib import Path as FsPath

from motionpath_cli.commands._common import (
    HelpFormatter,
    add_fastest_argument,
    add_rate_argument,
    completes,
)

FIGURE_FORMATS = ("png", "svg", "pdf")
VIEWS = ("profile", "path", "orientation")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plot",
        help="draw motion profiles, path views or stream logs (PNG / SVG / PDF)",
        description="Draw a path file without needing a display.\n\n"
        "  --view profile (default): per channel, position, velocity, acceleration and jerk\n"
        "    against time; keyframes marked; limits as bands, violations in red; knots\n"
        "    below C2 marked with their class.\n"
        "  --view path: each channel group's curve (1 channel: against time, 2: the plane,\n"
        "    3+: projections) with control points, control graph and keyframe labels, speed\n"
        "    by colour; --hull adds the control points' convex hull.\n"
        "  --view orientation: look-at channels (angle, velocity, acceleration, jerk) and\n"
        "    rotation groups (outputs, angular velocity and acceleration) with limits.\n"
        "  --log STREAM_LOG: commanded vs measured positions and the following error.\n\n"
        "Output: -o OUT, its format from the extension (or --format). Default OUT, in the\n"
        "current directory: <FILE stem>-profile.png, <FILE stem>-path.png or\n"
        "<LOG stem>-log.png. With --show the figure opens in a window instead (and is\n"
        "written too only if -o is given). A file is replaced only when complete.",
        formatter_class=HelpFormatter,
        epilog="examples:\n"
        "  motionpath plot configs/pan-tilt-head.yaml                 # pan-tilt-head-profile.png\n"
        "  motionpath plot configs/robot-joints.yaml --channels j1,j2 -o joints.svg\n"
        "  motionpath plot configs/crane-hermite.yaml --view path --hull -o crane.pdf\n"
        "  motionpath plot configs/pan-tilt-head.yaml --group pan,tilt  # ad-hoc group\n"
        "  motionpath plot --log run.csv -o following.png           # a stream's --log",
    )
    completes(
        p.add_argument(
            "file", metavar="FILE", nargs="?", help="path file (YAML), see docs/path-format.md"
        )
    )
    completes(
        p.add_argument("-o", "--output", metavar="OUT", help="figure file (.png, .svg or .pdf)")
    )
    p.add_argument(
        "--format",
        choices=FIGURE_FORMATS,
        help="figure format (default: OUT's extension, else png)",
    )
    add_rate_argument(p)
    add_fastest_argument(p)
    p.add_argument(
        "--channels", metavar="A,B", help="profile or log: only these channels, in this order"
    )
    p.add_argument("--view", choices=VIEWS, help="profile (default), path or orientation")
    p.add_argument(
        "--group",
        action="append",
        metavar="NAME|A,B[,C]",
        help="path view of this group, or of these channels (repeatable; implies --view path; "
        "default: every group of the file)",
    )
    p.add_argument("--hull", action="store_true", help="path view: draw the convex hull")
    completes(
        p.add_argument(
            "--log", metavar="STREAM_LOG", help="plot a stream log instead of a path file"
        )
    )
    p.add_argument("--dpi", type=_dpi, default=100, help="PNG resolution (default: 100)")
    p.add_argument("--show", action="store_true", help="open the figure in a window")
    p.set_defaults(run=run)


def _dpi(text: str) -> float:
    from motionpath_cli.commands._common import positive_float

    value = positive_float(text)
    if not 10 <= value <= 1200:
        raise argparse.ArgumentTypeError(f"{text!r} must be within 10..1200")
    return value


def figure_format(output: str | None, given: str | None) -> str:
    from motionpath.errors import InputError

    if given:
        return given
    if output and output != "-":
        suffix = FsPath(output).suffix.lower().lstrip(".")
        if suffix in FIGURE_FORMATS:
            return suffix
        if suffix:
            raise InputError(
                f"cannot tell the figure format of {output!r}: use .png, .svg or .pdf, or --format"
            )
    return "png"


def run(args: argparse.Namespace) -> int:
    from motionpath.errors import InputError

    if (args.file is None) == (args.log is None):
        raise InputError("give a path FILE or --log STREAM_LOG (one of them)")
    from motionpath_cli.progress import Busy

    fmt = figure_format(args.output, args.format)
    if args.show and args.output is None and not _has_display():  # before any work
        raise InputError("no display to --show on: give -o OUT to write the figure to a file")
    with Busy(f"checking {args.file or args.log}") as busy:  # a 10,000-key path takes seconds
        if args.log is not None:
            fig, stem = _log_figure(args), FsPath(args.log).stem + "-log"
        else:
            fig, stem = _path_figure(args, busy)
        output = args.output
        if output is None and not args.show:
            output = f"{stem}.{fmt}"
        if output is not None:
            from motionpath.plotting.style import save_figure
            from motionpath_cli.output import atomic_output

            busy.stage(f"writing {output}")
            with atomic_output(output, binary=True) as stream:
                save_figure(fig, stream, fmt, dpi=args.dpi)
    if output is not None:
        if output != "-":
            import sys

            print(f"wrote {output}", file=sys.stderr)
    if args.show:
        _show(fig, wrote=output is not None)
    return 0


def _path_figure(args: argparse.Namespace, busy=None):
    from motionpath.errors import InputError
    from motionpath_cli.commands._common import load_preflight

    report = load_preflight(args)
    if busy is not None:
        busy.stage(f"drawing {args.file}")
    path, curve, rate = report.path, report.timed, report.rate_hz
    key_t = curve.time_at(path.keyframe_time_s)  # the keys in the time the machine runs
    stem = FsPath(args.file).stem
    view = args.view or ("path" if args.group else "profile")
    if view == "profile":
        if args.group or args.hull:
            raise InputError("--group and --hull belong to --view path")
        from motionpath.plotting.profile import profile_figure

        channels = _split(args.channels) if args.channels else None
        knots = report.knots if not report.retimed else []
        fig = profile_figure(path, curve, rate, channels, knots=knots, limits=report.limits,
                             keyframe_time_s=key_t, ends=report.ends)  # fmt: skip
        return fig, f"{stem}-profile"
    if view == "orientation":
        from motionpath.plotting.orientation import orientation_figure

        fig = orientation_figure(path, report.oriented, rate, limits=report.limits,
                                 keyframe_time_s=key_t,
                                 rotation_knots=report.rotation_knots)  # fmt: skip
        return fig, f"{stem}-orientation"
    if args.channels:
        raise InputError("--channels belongs to --view profile; use --group a,b for a path view")
    groups = args.group or list(path.groups)
    if not groups:
        raise InputError(
            f"{args.file} has no `groups:`; name the channels of a path view with --group a,b"
        )
    from motionpath.plotting.pathview import path_view_figure

    arg = groups[0] if len(groups) == 1 else groups
    fig = path_view_figure(path, curve, arg, hull=args.hull, rate_hz=rate, keyframe_time_s=key_t)
    return fig, f"{stem}-path"


def _log_figure(args: argparse.Namespace):
    from motionpath.errors import InputError

    if args.view or args.group or args.hull or args.rate:
        raise InputError("--view, --group, --hull and --rate do not apply to --log")
    from motionpath.devices.log import read_log
    from motionpath.plotting.streamlog import log_figure

    log = read_log(args.log)
    return log_figure(log, _split(args.channels) if args.channels else None)


def _split(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _has_display() -> bool:
    """Whether matplotlib's backend opens windows (not a file-only one: Agg in a headless
    session)."""
    import matplotlib.pyplot as plt

    return plt.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo", "template")


def _show(fig, wrote: bool) -> None:
    import sys

    import matplotlib.pyplot as plt

    if not _has_display():
        if wrote:  # the figure is in its file: say so, and that no window opened
            print("motionpath: no display to --show on; the figure is in the file", file=sys.stderr)
            return
        from motionpath.errors import InputError

        raise InputError("no display to --show on: give -o OUT to write the figure to a file")
    plt.figure(fig)
    plt.show()
