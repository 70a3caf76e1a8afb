"""Nuke channel files (.chan): one line per frame, ``frame tx ty tz rx ry rz [vfov]``.

Whitespace-separated numbers, rotations in degrees, the optional 8th column the vertical field
of view in degrees (what Nuke's Camera "Import chan file" / "Export chan file" read and write).
The rotation order is not in the file: it is the reading camera's `rotation order` knob, whose
default on Nuke's Camera and Axis nodes is ZXY, "applied from left to right" (Foundry's
reference pages; see docs/interop.md for the citations): rotate about Z first, then X, then Y,
about the parent's fixed axes, so R = Ry(ry) Rx(rx) Rz(rz) acting on column vectors. In
scipy's notation that is the extrinsic sequence ``"zxy"`` (lower case), which is what
`euler_sequence` returns for "ZXY".

Mapping to a path file (docs/interop.md): the importer writes channels tx, ty, tz (group
`position`), rx, ry, rz (deg) and vfov (deg, when the file has it), keyed at `frame:` with the
path's `fps:`; the exporter (motionpath.interop.tables) writes what `camera_columns` chooses.
"""

from __future__ import annotations

from typing import TextIO

import numpy as np

from motionpath.errors import InputError
from motionpath.io.frametable import FrameRate, PathText, check_increasing, read_numeric_table

#: Nuke's rotation orders (the knob's menu).
ROTATION_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
#: The default of Nuke's Camera (and Axis) node.
NUKE_DEFAULT_ORDER = "ZXY"
COLUMNS = ("tx", "ty", "tz", "rx", "ry", "rz")
#: `import --up z`: the rotation group's family for the channels' (`--interpolation`).
ROTATION_FAMILY = {"linear": "slerp", "step": "step"}


def euler_sequence(order: str) -> str:
    """Nuke's rotation order ("ZXY": Z applied first, about fixed axes) -> the scipy-style
    sequence of `motionpath.orientation.euler_from_quat` (extrinsic, lower case: "zxy")."""
    order = order.upper()
    if order not in ROTATION_ORDERS:
        raise InputError(f"rotation order {order!r} is not one of {', '.join(ROTATION_ORDERS)}")
    return order.lower()


def read_chan(file: str) -> tuple[np.ndarray, np.ndarray]:
    """(frames (N,), values (N, 6 or 7)) of a .chan file; errors at file:line:col."""
    table = read_numeric_table(file, None, header=False, what=".chan file", widths=(7, 8))
    frames = table.values[:, 0]
    check_increasing(table, 0, frames, "frame")
    return frames, table.values[:, 1:]


def write_chan(stream: TextIO, frames: np.ndarray, values: np.ndarray) -> None:
    """Lines ``frame tx ty tz rx ry rz [vfov]``: frames as integers where whole, every value with
    17 significant digits (reads back bit for bit)."""
    for f, row in zip(frames, values, strict=True):
        frame = str(int(f)) if float(f).is_integer() else repr(float(f))
        stream.write(" ".join([frame, *(repr(float(v)) for v in row)]) + "\n")


def chan_path_text(
    file: str,
    rate: FrameRate,
    interpolation: str,
    rotation_order: str = NUKE_DEFAULT_ORDER,
    every: int = 1,
    name: str | None = None,
    up: str = "y",
    units: str = "m",
) -> PathText:
    """The path file of a .chan: keys at the kept frames (`every`, the last always kept).

    The .chan's lengths are in `units` (Nuke has none of its own), written as the path's
    `frame: {up, units}`. ``up="y"`` keeps Nuke's axes: channels tx, ty, tz, rx, ry, rz as
    in the file. ``up="z"`` turns them into a Z-up path, as the glTF import does: positions
    (x, y, z)_nuke -> (x, -z, y), and the orientation R -> W R W^-1 as a rotation group
    `camera` (quaternion keys, read as pan/tilt/roll: the camera looks along +Y, +Z up; slerp
    for linear channels, step for step, else catmull-rom)."""
    from motionpath.io.frametable import keep_every
    from motionpath.io.gltf import Z_UP, metres_per

    seq = euler_sequence(rotation_order)  # validates
    if up not in ("y", "z"):
        raise InputError(f"--up must be y or z, got {up!r}")
    metres_per(units)
    frames, values = read_chan(file)
    keep = keep_every(frames.size, every)
    fov = ["vfov"] if values.shape[1] == 7 else []
    names = list(COLUMNS) + fov
    units_of = {"rx": "deg", "ry": "deg", "rz": "deg", "vfov": "deg"}
    units_of.update({n: units for n in ("tx", "ty", "tz")})
    rotations = None
    if up == "z":
        kept = values[keep]
        pos = kept[:, :3] @ Z_UP.T
        quats = _path_quats(seq, kept[:, 3:6], Z_UP)
        table = np.hstack([pos, kept[:, 6:]])
        names = ["tx", "ty", "tz", *fov]
        rotations = {
            "camera": {
                "form": "quaternion",
                "output": "pan-tilt-roll",
                "degrees": True,
                "interpolation": {"type": ROTATION_FAMILY.get(interpolation, "catmull-rom")},
            }
        }
    else:
        table = values[keep]
    keyframes = []
    for row, i in enumerate(keep):
        kf: dict = {"frame": float(frames[i])}
        kf.update({n: float(table[row, j]) for j, n in enumerate(names)})
        if rotations:
            kf["camera"] = [float(v) for v in quats[row]]
        keyframes.append(kf)
    comments = [
        f"Imported from {file} by `motionpath import` ({keep.size} of {frames.size} frames).",
        (
            f"Rotations rx, ry, rz are Nuke's, in degrees, rotation order {rotation_order.upper()}"
            " (applied left to right about fixed axes); see docs/interop.md."
            if up == "y"
            else f"Nuke's Y-up axes turned to Z up ((x, y, z) -> (x, -z, y)); rotation group "
            f"`camera` from rx, ry, rz in order {rotation_order.upper()} (docs/interop.md)."
        ),
        f"Lengths in {units} (the .chan's).",
    ]
    comments += _rate_comment(rate)
    return PathText(
        name=name or f"{file}",
        comments=comments,
        fps=rate.fps,
        interpolation={"type": interpolation},
        channels={n: ({"unit": units_of[n]} if n in units_of else {}) for n in names},
        groups={"position": ["tx", "ty", "tz"]},
        rotations=rotations,
        keyframes=keyframes,
        frame={"up": up, "units": units},
    )


def _path_quats(seq: str, rxyz_deg: np.ndarray, world: np.ndarray) -> np.ndarray:
    """Quaternions (N, 4) of the path's frame, W R W^-1, of Nuke angles (N, 3), signs kept
    continuous from row to row (q and -q are one rotation: no flip between keys)."""
    from motionpath.orientation import matrix_from_quat, quat_from_euler, quat_from_matrix

    q = quat_from_euler(seq, rxyz_deg[:, ["xyz".index(a) for a in seq]], degrees=True)
    q = quat_from_matrix(world @ matrix_from_quat(q) @ world.T)
    flips = np.sum(q[1:] * q[:-1], axis=1) < 0
    sign = np.cumprod(np.r_[1.0, np.where(flips, -1.0, 1.0)])
    return q * sign[:, None]


def _rate_comment(rate: FrameRate) -> list[str]:
    if rate.capture_fps is None or rate.capture_fps == rate.fps:
        return [f"Frame n plays at n / {rate.fps:g} s."]
    return [
        f"Captured at {rate.capture:g} fps, played at {rate.fps:g} fps: frame n plays at "
        f"n / {rate.fps:g} s ({rate.speed:.6g}x the captured speed)."
    ]
