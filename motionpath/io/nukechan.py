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
) -> PathText:
    """The path file of a .chan: keys at the kept frames (`every`, the last always kept)."""
    from motionpath.io.frametable import keep_every

    euler_sequence(rotation_order)  # validates
    frames, values = read_chan(file)
    keep = keep_every(frames.size, every)
    names = list(COLUMNS) + (["vfov"] if values.shape[1] == 7 else [])
    units = {"rx": "deg", "ry": "deg", "rz": "deg", "vfov": "deg"}
    keyframes = []
    for i in keep:
        kf: dict = {"frame": float(frames[i])}
        kf.update({n: float(values[i, j]) for j, n in enumerate(names)})
        keyframes.append(kf)
    comments = [
        f"Imported from {file} by `motionpath import` ({keep.size} of {frames.size} frames).",
        f"Rotations rx, ry, rz are Nuke's, in degrees, rotation order {rotation_order.upper()}"
        " (applied left to right about fixed axes); see docs/interop.md.",
    ]
    comments += _rate_comment(rate)
    return PathText(
        name=name or f"{file}",
        comments=comments,
        fps=rate.fps,
        interpolation={"type": interpolation},
        channels={n: ({"unit": units[n]} if n in units else {}) for n in names},
        groups={"position": ["tx", "ty", "tz"]},
        keyframes=keyframes,
    )


def _rate_comment(rate: FrameRate) -> list[str]:
    if rate.capture_fps is None or rate.capture_fps == rate.fps:
        return [f"Frame n plays at n / {rate.fps:g} s."]
    return [
        f"Captured at {rate.capture:g} fps, played at {rate.fps:g} fps: frame n plays at "
        f"n / {rate.fps:g} s ({rate.speed:.6g}x the captured speed)."
    ]
