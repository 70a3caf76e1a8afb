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

FORMATS = ("chan", "dragonframe", "gltf", "glb", "csv")
#: Output extensions that name a format.
EXTENSIONS = {
    ".chan": "chan", ".gltf": "gltf", ".glb": "glb", ".txt": "dragonframe", ".csv": "csv"
}  # fmt: skip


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
        "  motionpath export configs/virtual-camera.yaml -o move.gltf\n"
        "  motionpath export configs/jib-move.yaml --world -o camera.csv\n"
        "  motionpath export configs/slider-head-orbit.yaml --world --log slider-run.csv "
        "-o measured.csv",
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
        "--world",
        action="store_true",
        help="a `space: world` path (its `rig:`): the camera pose its joints play, by forward "
        "kinematics, as CSV (t, x, y, z, qx, qy, qz, qw, pan, tilt, roll); at --rate (default: "
        "the path's rate) or, with --log, of a stream log's measured joints",
    )
    completes(
        p.add_argument(
            "--log",
            metavar="RUN.csv",
            help="with --world: the stream log (`stream --log`) whose measured joints to play "
            "through FILE's rig (adds a `sample` column)",
        )
    )
    p.add_argument(
        "--up",
        choices=("y", "z"),
        help="gltf, chan: the path's up axis (default: its `frame:`, else z; converted to "
        "glTF's and Nuke's Y up)",
    )
    p.add_argument(
        "--units",
        metavar="UNIT",
        help="gltf: the path's length unit (m, cm, mm, in, ft; default: its `frame:`, else m); "
        "chan: the unit the .chan's lengths are written in (default: the path's `frame:` units)",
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
    if args.world or args.log:
        return _world(args, fmt)
    if fmt == "csv":
        raise InputError("CSV is what `export --world` writes; give --world (a `rig:` path)")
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
        frames, values = chan_table(
            path, rate, cols, args.rotation_order, up=args.up, chan_units=args.units
        )
        with atomic_output(args.output, inputs=[args.file]) as out:
            write_chan(out, frames, values)
        up = args.up or (path.frame.up if path.frame else "z")
        units = args.units or (path.frame.units if path.frame else "m")
        what = f"{cols.describe()}; {up.upper()} up -> Nuke's Y up, lengths in {units}"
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


def _world(args: argparse.Namespace, fmt: str) -> int:
    """`export --world`: FK of the path's joints (or of a stream log's measured joints)."""
    import sys

    import numpy as np

    from motionpath.checks.preflight import resolve_rate
    from motionpath.errors import InputError
    from motionpath.interop.world import (
        WORLD_COLUMNS,
        log_world_table,
        path_world_table,
        world_rig,
    )
    from motionpath_cli.commands._common import load_path_file
    from motionpath_cli.output import atomic_output, write_csv

    if not args.world:
        raise InputError("--log goes with --world (the camera pose of a log's measured joints)")
    if fmt != "csv":
        raise InputError(f"--world writes CSV (-o FILE.csv), not {fmt}")
    path = load_path_file(args)
    world_rig(path)
    if args.log:
        from motionpath.devices.log import read_log

        log = read_log(args.log)
        time_s, sample, values = log.measured
        if time_s.size == 0:
            raise InputError(f"{args.log}: the log has no measured rows (`meas`) to play")
        table = log_world_table(path, log.channels, time_s, values)
        table = np.hstack([table[:, :1], sample[:, None].astype(float), table[:, 1:]])
        names = [WORLD_COLUMNS[0], "sample", *WORLD_COLUMNS[1:]]
        what = f"{plural(time_s.size, 'measured row')} of {args.log}"
        inputs = [args.file, args.log]
    else:
        rate = resolve_rate(path, rate_hz=args.rate)
        table = path_world_table(path, rate)
        names = list(WORLD_COLUMNS)
        what = f"{plural(table.shape[0], 'sample')} at {rate:g} Hz"
        inputs = [args.file]
    with atomic_output(args.output, inputs=inputs) as out:
        write_csv(out, names, [table])
    print(
        f"motionpath: {args.output}: the camera pose of the {path.rig.kinematics.describe()} "
        f"(forward kinematics), {what}",
        file=sys.stderr,
    )
    return 0
