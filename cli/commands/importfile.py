"""`motionpath import SOURCE -o PATH.yaml`: a .chan, CSV table or glTF animation as a path file."""

from __future__ import annotations

import argparse

from motionpath_cli.commands._common import HelpFormatter, completes, plural
from motionpath_cli.commands.export import add_rate_options, format_of

EXTENSIONS = {".chan": "chan", ".csv": "csv", ".gltf": "gltf", ".glb": "gltf"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "import",
        help="turn a .chan, a CSV table or a glTF animation into a path file",
        description="Write a path file from another program's move. Frame tables become one "
        "key per kept row (--every N keeps every Nth, and the last); a glTF animation becomes "
        "keys whose curves equal the glTF's exactly (docs/interop.md). The path file written "
        "is validated before it replaces OUT; nothing is written on an error.",
        formatter_class=HelpFormatter,
        epilog="examples:\n"
        "  motionpath export configs/virtual-camera.yaml --format chan --fps 24 -o move.chan\n"
        "  motionpath import move.chan --fps 24 -o move.yaml\n"
        "  motionpath import move.chan --capture-fps 24 --fps 25 -o move-25.yaml\n"
        "  motionpath sample configs/slider-pan-tilt.yaml --rate 1000 -o samples.csv\n"
        "  motionpath import samples.csv --interpolation linear --every 10 -o move.yaml\n"
        "  motionpath import configs/blender-camera.gltf --node Camera -o move.yaml",
    )
    completes(p.add_argument("file", metavar="SOURCE", help=".chan, .csv, .gltf or .glb"))
    completes(
        p.add_argument(
            "-o", "--output", metavar="OUT", default="-", help="path file (default: stdout)"
        )
    )
    p.add_argument("--format", choices=("chan", "csv", "gltf"), help="default: SOURCE's extension")
    add_rate_options(p, "table's frames play at")
    p.add_argument(
        "--interpolation",
        default="natural",
        metavar="TYPE",
        help="tables: the keys' interpolation, a family of docs/path-format.md (natural, "
        "catmull-rom, linear, step, ...; default natural, the path file's default)",
    )
    p.add_argument("--every", type=int, default=1, metavar="N", help="tables: keep every Nth row")
    p.add_argument(
        "--rotation-order",
        default="ZXY",
        metavar="ORDER",
        help="chan: the order of rx, ry, rz (recorded in the file; default ZXY, Nuke's)",
    )
    p.add_argument("--node", metavar="NAME", help="gltf: the node (default: the animated camera)")
    p.add_argument(
        "--animation",
        metavar="NAME",
        help="gltf: the animation (name or index), or several comma-separated played together "
        "(Blender writes one per object: --animation Rig,Camera)",
    )
    p.add_argument(
        "--up",
        choices=("y", "z"),
        help="the path's up axis: gltf default z (Blender's and our camera heads'; glTF is "
        "y); chan default y (Nuke's axes and rx, ry, rz kept; z turns them into a rotation group)",
    )
    p.add_argument(
        "--units",
        default="m",
        metavar="UNIT",
        help="gltf: the path's length unit (m, cm, mm, in, ft; default m as glTF); chan: the "
        "unit of the .chan's lengths (default m), written as the path's `frame:`",
    )
    p.add_argument("--name", help="the path's `name:` (default: the source file)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import sys

    from motionpath.errors import InputError, MotionPathError
    from motionpath.io.frametable import FrameRate
    from motionpath.io.pathfile import parse_path
    from motionpath.splines import FAMILIES
    from motionpath_cli.output import atomic_output

    fmt = format_of(args.file, args.format, EXTENSIONS)
    if args.interpolation not in FAMILIES:
        raise InputError(
            f"--interpolation {args.interpolation!r} is not one of {', '.join(FAMILIES)}"
        )
    if args.every < 1:
        raise InputError(f"--every must be at least 1, got {args.every}")
    if args.capture_fps is not None and args.fps is None:
        raise InputError("--capture-fps needs --fps (the rate the move plays at)")
    rate = FrameRate(args.fps, args.capture_fps) if args.fps is not None else None
    if fmt == "chan":
        from motionpath.io.nukechan import chan_path_text

        if rate is None:
            raise InputError("a .chan counts frames: give --fps (the rate they play at)")
        doc = chan_path_text(
            args.file,
            rate,
            args.interpolation,
            args.rotation_order,
            args.every,
            args.name,
            up=args.up or "y",
            units=args.units,
        )
    elif fmt == "csv":
        from motionpath.io.csvimport import csv_path_text

        doc = csv_path_text(args.file, rate, args.interpolation, args.every, args.name)
    else:
        from motionpath.io.gltf import gltf_path_text

        doc = gltf_path_text(
            args.file,
            node=args.node,
            animation=args.animation,
            up=args.up or "z",
            units=args.units,
            name=args.name,
            fps=args.fps,
        )
    text = doc.text()
    target = args.output if args.output not in (None, "-") else "<stdout>"
    try:  # what we write must read back as a valid path
        path = parse_path(text, target)
    except MotionPathError as exc:
        raise InputError(f"the path file made from {args.file} would be invalid: {exc}") from exc
    with atomic_output(args.output, inputs=[args.file]) as out:
        out.write(text)
    for note in doc.notes or []:
        print(f"motionpath: {args.file}: {note}", file=sys.stderr)
    lo, hi = path.interval
    print(
        f"motionpath: {target}: {plural(len(path.keyframe_time_s), 'keyframe')}, {lo:g}..{hi:g} s, "
        f"channels {', '.join(path.channel_names)}"
        + (f", rotations {', '.join(r.name for r in path.rotations)}" if path.rotations else ""),
        file=sys.stderr,
    )
    return 0
