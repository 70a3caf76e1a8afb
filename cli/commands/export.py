"""`motionpath export FILE --format chan|dragonframe|gltf -o OUT`: a path for other software."""

from __future__ import annotations

import argparse

from motionpath_cli.commands._common import (
    HelpFormatter,
    add_path_argument,
    completes,
    plural,
    positive_float,
)

FORMATS = ("chan", "dragonframe", "gltf", "glb")
#: Output extensions that name a format.
EXTENSIONS = {".chan": "chan", ".gltf": "gltf", ".glb": "glb", ".txt": "dragonframe"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export",
        help="write a path as a Nuke .chan, a Dragonframe raw move or a glTF camera",
        description="Write a path for other software. Frame tables (chan, dragonframe) are "
        "sampled at every whole frame under the path's time law; glTF keeps every cubic "
        "segment exactly (CUBICSPLINE). Which channels make a camera: docs/interop.md. "
        "A file is replaced only when complete.",
        formatter_class=HelpFormatter,
        epilog="examples:\n"
        "  motionpath export configs/virtual-camera.yaml --format chan --fps 24 -o move.chan\n"
        "  motionpath export configs/slider-pan-tilt.yaml --format dragonframe --fps 24 "
        "-o move.txt\n"
        "  motionpath export configs/virtual-camera.yaml -o move.gltf",
    )
    add_path_argument(p)
    completes(p.add_argument("-o", "--output", metavar="OUT", required=True, help="output file"))
    p.add_argument(
        "--format", choices=FORMATS, help="default: from OUT's extension (.chan .txt .gltf .glb)"
    )
    add_rate_options(p, "frames of the table play at (default: the path's `fps:`)")
    p.add_argument(
        "--rotation-order",
        default="ZXY",
        metavar="ORDER",
        help="chan: the Euler order of rx, ry, rz, as Nuke's `rotation order` knob "
        "(applied left to right; default ZXY, Nuke's camera default)",
    )
    p.add_argument("--position", metavar="GROUP", help="group of the 3 translation channels")
    p.add_argument("--rotation", metavar="NAME", help="rotation group of the camera")
    p.add_argument("--vfov", metavar="CHANNEL", help="channel of the vertical field of view (deg)")
    p.add_argument(
        "--axes",
        metavar="A,B,...",
        help="dragonframe: the columns, in order (default: every channel)",
    )
    p.add_argument(
        "--rate",
        type=positive_float,
        metavar="HZ",
        help="gltf: samples per second where a rotation must be resampled (default 100)",
    )
    p.add_argument(
        "--up",
        choices=("y", "z"),
        help="gltf: the path's up axis (default: its `frame:`, else z; converted to glTF's Y up)",
    )
    p.add_argument(
        "--units",
        metavar="UNIT",
        help="gltf: the path's length unit (m, cm, mm, in, ft; default: its `frame:`, else m)",
    )
    p.set_defaults(run=run)


def add_rate_options(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument(
        "--fps", type=positive_float, metavar="FPS", help=f"frames per second the {what}"
    )
    p.add_argument(
        "--capture-fps",
        type=positive_float,
        metavar="FPS",
        help="the rate the move was captured (shot) at, when it plays at another --fps: "
        "frame n still plays at n / fps, times in seconds scale by capture/fps",
    )


def format_of(output: str, given: str | None, known: dict[str, str]) -> str:
    from pathlib import Path

    from motionpath.errors import InputError

    if given:
        return given
    suffix = Path(output).suffix.lower()
    if suffix in known:
        return known[suffix]
    raise InputError(
        f"{output}: cannot tell the format from {suffix or 'no extension'!r}; give --format"
    )


def run(args: argparse.Namespace) -> int:
    import sys

    from motionpath.errors import InputError
    from motionpath.io.frametable import FrameRate
    from motionpath_cli.commands._common import load_path_file
    from motionpath_cli.output import atomic_output

    fmt = format_of(args.output, args.format, EXTENSIONS)
    path = load_path_file(args)
    if fmt in ("gltf", "glb"):
        from motionpath.interop.gltf_export import export_gltf

        blob, summary = export_gltf(
            path,
            args.output,
            binary=fmt == "glb",
            position=args.position,
            rotation=args.rotation,
            vfov=args.vfov,
            rate_hz=args.rate,
            up=args.up or (path.frame.up if path.frame else "z"),
            units=args.units or (path.frame.units if path.frame else "m"),
        )
        with atomic_output(args.output, binary=True, inputs=[args.file]) as out:
            out.write(blob)
        print(f"motionpath: {args.output}: {summary}", file=sys.stderr)
        return 0
    fps = args.fps or path.fps
    if fps is None:
        raise InputError(f"{args.file} has no `fps:`: give --fps (the frames per second)")
    rate = FrameRate(fps, args.capture_fps)
    if fmt == "chan":
        from motionpath.interop.tables import camera_columns, chan_table
        from motionpath.io.nukechan import euler_sequence, write_chan

        euler_sequence(args.rotation_order)
        cols = camera_columns(path, args.position, args.rotation, args.vfov)
        frames, values = chan_table(path, rate, cols, args.rotation_order)
        with atomic_output(args.output, inputs=[args.file]) as out:
            write_chan(out, frames, values)
        what = cols.describe()
    else:
        from motionpath.interop.tables import raw_move_table
        from motionpath.io.dragonframe import write_raw_move

        axes = [a.strip() for a in args.axes.split(",")] if args.axes else None
        names, frames, values = raw_move_table(path, rate, axes)
        with atomic_output(args.output, inputs=[args.file]) as out:
            write_raw_move(out, values)
        what = f"columns {', '.join(names)}"
    print(
        f"motionpath: {args.output}: {plural(frames.size, 'frame')} "
        f"({frames[0]:g}..{frames[-1]:g} at "
        f"{fps:g} fps), {what}",
        file=sys.stderr,
    )
    return 0
