"""`motionpath sample FILE`: the path sampled at a fixed rate, as CSV, JSON or NPZ."""

from __future__ import annotations

import argparse

from motionpath_cli.commands._common import (
    HelpFormatter,
    add_fastest_argument,
    add_path_argument,
    add_rate_argument,
    completes,
)
from motionpath_cli.output import FORMATS

CHUNK = 50_000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sample",
        help="sample a path in time and write CSV / JSON / NPZ",
        description="Sample every channel at a fixed rate from the first to the last keyframe "
        "(the last sample lands exactly on the last keyframe). Columns: t, then the "
        "channels in the file's order; with --derivatives also <channel>.vel, "
        ".acc and .jerk (unit/s, /s^2, /s^3). A file is replaced only when complete.",
        formatter_class=HelpFormatter,
        epilog="examples:\n"
        "  motionpath sample configs/slider-pan-tilt.yaml            # CSV to stdout\n"
        "  motionpath sample configs/robot-joints.yaml --rate 500 -o joints.npz\n"
        "  motionpath sample configs/pan-tilt-head.yaml --derivatives -o head.csv\n"
        "  motionpath sample configs/crane-hermite.yaml --by arclength --step 0.005 -o 5mm.csv\n"
        "  motionpath sample configs/crane-hermite.yaml --fastest --derivatives -o fastest.npz",
    )
    add_path_argument(p)
    add_rate_argument(p)
    completes(p.add_argument("-o", "--output", metavar="OUT", help="output file (default: stdout)"))
    p.add_argument(
        "--format", choices=FORMATS, help="output format (default: from OUT's extension, else csv)"
    )
    p.add_argument(
        "--derivatives", action="store_true", help="add velocity, acceleration and jerk columns"
    )
    p.add_argument(
        "--by",
        choices=("time", "arclength"),
        default="time",
        help="time: every 1/rate s under the path's time law (default); arclength: every "
        "--step along the group curve, `t` holding the time the path passes there",
    )
    p.add_argument(
        "--step",
        metavar="D",
        help="arc-length step (with --by arclength), in the group's unit or with its own "
        "(5mm, 0.5 m)",
    )
    p.add_argument(
        "--group",
        metavar="NAME",
        help="group for --by arclength (default: the only one, or the timing's, or `position`)",
    )
    add_fastest_argument(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from motionpath.errors import InputError
    from motionpath.sampling.samples import column_names, iter_chunks, sample_count
    from motionpath_cli.commands._common import load_preflight, warn_limits
    from motionpath_cli.output import (
        atomic_output,
        format_from_name,
        write_csv,
        write_json,
        write_npz,
    )
    from motionpath_cli.progress import Progress

    fmt = format_from_name(args.output, args.format)
    report = load_preflight(args)
    warn_limits(report)
    path, curves, timed, rate = report.path, report.curves, report.timed, report.rate_hz
    oriented = report.oriented  # look-at channels and rotation columns
    order = 3 if args.derivatives else 0
    if args.by == "arclength":
        if args.step is None:
            raise InputError("--by arclength needs --step D (arc length between samples)")
        plan = _arclength_plan(path, curves, timed, args)
        total = plan.count
    else:
        if args.step is not None or args.group is not None:
            raise InputError("--step and --group go with --by arclength")
        total = sample_count(timed.interval, rate)
    progress = Progress(
        total, "sampling", enabled=None if args.output not in (None, "-") else False
    )
    names = column_names(path.channel_names, order) + oriented.names(order)

    def tables():
        done = 0
        chunks = (
            plan.chunks(order, CHUNK)
            if args.by == "arclength"
            else (
                c.columns()[1] for c in iter_chunks(timed, path.channel_names, rate, order, CHUNK)
            )
        )
        for table in chunks:
            table = oriented.append(table, order)
            done += table.shape[0]
            progress.update(done)
            yield table
        progress.close()

    with atomic_output(args.output, binary=fmt == "npz", inputs=[args.file]) as out:
        if fmt == "csv":
            write_csv(out, names, tables())
        elif fmt == "json":
            meta = {
                "file": args.file,
                "rate_hz": rate,
                "units": {c.name: c.unit for c in path.channels} | oriented.units(),
            }
            if timed is not curves or args.by == "arclength":
                meta["timing"] = report.law.mode
                if report.law.mode == "fastest":
                    meta["ends"] = list(report.law.ends)  # rest, or keyed (u' = 1)
            if args.by == "arclength":
                meta.update(by="arclength", step=args.step, group=plan.group)
            write_json(out, names, tables(), meta)
        else:
            write_npz(out, names, tables(), total)
    if args.by == "arclength":
        import sys

        print(f"motionpath: {plan.summary()}", file=sys.stderr)
    return 0


def _arclength_plan(path, curves, timed, args):
    from motionpath.errors import InputError
    from motionpath.timing.arclength_sampling import ArcLengthSampler
    from motionpath.timing.laws import group_name
    from motionpath.units import parse_quantity

    requested = args.group or path.timing.group
    group = group_name(path, requested)
    unit = path.channel(path.groups[group][0]).unit  # a group's channels share one unit
    try:
        step = parse_quantity(args.step, unit)
    except InputError as exc:
        raise InputError(f"--step: {exc} (group {group!r} is in {unit or 'no unit'})") from None
    if not step > 0:
        raise InputError(f"--step must be positive, got {args.step}")
    args.step = step
    return ArcLengthSampler(curves, timed, group, step)
