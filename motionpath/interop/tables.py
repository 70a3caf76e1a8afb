"""Frame tables of a path: a Nuke .chan camera (``tx ty tz rx ry rz [vfov]``) and a Dragonframe
raw move (one column per axis), sampled at whole frames under the path's time law.

Which parts of the path make the .chan's columns (`camera_columns`, docs/interop.md):

* translation: the group `position` (or the group named by `position=`), of 3 channels;
* rotation: the rotation group named by `rotation=`, else the path's only rotation group,
  converted to Euler angles in the .chan's rotation order (degrees, unwrapped frame to frame so
  they never jump by 360); else channels named rx, ry, rz written as they are (a path imported
  from a .chan); else zeros;
* vfov: the channel named by `vfov=`, else a channel named `vfov`; else no 8th column.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.curves.build import build_curves
from motionpath.curves.oriented import OrientedCurve
from motionpath.errors import InputError
from motionpath.io.frametable import FrameRate
from motionpath.io.gltf import Z_UP, metres_per
from motionpath.io.nukechan import NUKE_DEFAULT_ORDER, euler_sequence
from motionpath.model.path import Path
from motionpath.orientation import (
    euler_from_quat,
    matrix_from_quat,
    quat_from_euler,
    quat_from_matrix,
)
from motionpath.timing.laws import timed_curve


@dataclass(frozen=True)
class CameraColumns:
    """Where the .chan columns come from (names in the path)."""

    position: tuple[str, str, str]
    rotation_group: str | None = None
    rotation_channels: tuple[str, str, str] | None = None
    vfov: str | None = None

    def describe(self) -> str:
        rot = (
            f"rotation group {self.rotation_group!r}"
            if self.rotation_group
            else f"channels {', '.join(self.rotation_channels)}"
            if self.rotation_channels
            else "no rotation (zeros)"
        )
        fov = f", vfov from {self.vfov!r}" if self.vfov else ""
        return f"translation from {', '.join(self.position)}; {rot}{fov}"


def camera_columns(
    path: Path, position: str | None = None, rotation: str | None = None, vfov: str | None = None
) -> CameraColumns:
    """Choose the path's parts for a camera (see the module docstring); refuses what is
    missing or ambiguous, naming what there is."""
    groups = path.groups
    gname = position or ("position" if "position" in groups else None)
    if gname is None:
        three = [g for g, m in groups.items() if len(m) == 3]
        gname = three[0] if len(three) == 1 else None
    if gname is None and position is None and all(n in path.channel_names for n in "xyz"):
        return _rest(path, ("x", "y", "z"), rotation, vfov)
    if gname is None or gname not in groups:
        known = ", ".join(f"{g} ({len(m)} channels)" for g, m in groups.items()) or "none"
        raise InputError(
            f"{path.source}: a camera needs a group of 3 translation channels: give "
            f"`groups: {{position: [x, y, z]}}`, channels x, y, z, or --position GROUP "
            f"(groups: {known})"
        )
    members = groups[gname]
    if len(members) != 3:
        raise InputError(f"group {gname!r} has {len(members)} channels; a translation needs 3")
    return _rest(path, tuple(members), rotation, vfov)


def _rest(path: Path, members: tuple, rotation: str | None, vfov: str | None) -> CameraColumns:
    names = {r.name for r in path.rotations}
    rot_group = rot_channels = None
    if rotation is not None:
        if rotation not in names:
            raise InputError(
                f"--rotation {rotation!r} is not a rotation group of {path.source} "
                f"(rotation groups: {', '.join(sorted(names)) or 'none'})"
            )
        rot_group = rotation
    elif len(names) == 1:
        rot_group = next(iter(names))
    elif len(names) > 1:
        raise InputError(
            f"{path.source} has several rotation groups ({', '.join(sorted(names))}): "
            "name one with --rotation"
        )
    elif all(n in path.channel_names for n in ("rx", "ry", "rz")):
        rot_channels = ("rx", "ry", "rz")
    if vfov is not None and vfov not in path.channel_names:
        raise InputError(f"--vfov {vfov!r} is not a channel of {path.source}")
    if vfov is None and "vfov" in path.channel_names:
        vfov = "vfov"
    return CameraColumns(tuple(members), rot_group, rot_channels, vfov)


class FrameSampler:
    """A path's channels, produced channels and rotations at given times, under its time law."""

    def __init__(self, path: Path, rate_hz: float | None = None):
        self.path = path
        self.curves = build_curves(path)
        self.timed = timed_curve(path, self.curves, rate_hz)
        self.oriented = OrientedCurve(self.curves, self.timed)

    @property
    def interval(self) -> tuple[float, float]:
        return self.timed.interval

    def channels(self, time_s: np.ndarray) -> np.ndarray:
        return self.timed.evaluate(time_s)

    def quats(self, rotation: str, time_s: np.ndarray) -> np.ndarray:
        u, _ = self.timed.time_law(np.asarray(time_s, dtype=float), 0)
        for r in self.oriented.rotations:
            if r.name == rotation:
                return r.quats(u)
        raise KeyError(rotation)

    def columns(self) -> list[str]:
        """Every column a raw move may take: channels, then look-at and rotation outputs."""
        return list(self.path.channel_names) + self.oriented.names(0)

    def table(self, time_s: np.ndarray) -> np.ndarray:
        t = np.asarray(time_s, dtype=float)
        return np.hstack([self.channels(t), self.oriented.columns(t, 0)])


def frame_times(sampler: FrameSampler, rate: FrameRate) -> tuple[np.ndarray, np.ndarray]:
    """(frames (N,), playback times (N,)) of the whole frames within the path."""
    frames = rate.frames_in(sampler.interval)
    if frames.size == 0:
        lo, hi = sampler.interval
        raise InputError(
            f"no whole frame at {rate.fps:g} fps lies in the path's [{lo:g}, {hi:g}] s"
        )
    t = np.clip(rate.frame_time_s(frames), *sampler.interval)
    return frames, t


def nuke_from_path(up: str) -> np.ndarray:
    """The matrix W^-1 (3, 3) taking the path's axes to Nuke's (Y up, right-handed, a camera
    looking down its local -Z with +Y up): Z up -> the inverse of the glTF import's
    (x, y, z) -> (x, -z, y), i.e. (x, y, z)_path -> (x, z, -y)_nuke; Y up -> the identity.
    Rotations map as R_nuke = W^-1 R_path W, so a Z-up path's camera (looking along +Y, +Z up)
    is Nuke's camera looking down -Z, +Y up (docs/interop.md)."""
    if up not in ("y", "z"):
        raise InputError(f"--up must be y or z, got {up!r}")
    return Z_UP.T.copy() if up == "z" else np.eye(3)


def chan_angles(seq: str, quats: np.ndarray) -> np.ndarray:
    """Nuke's rx, ry, rz (N, 3) in degrees of quaternions (N, 4), rotation order `seq`
    (extrinsic, `euler_sequence`), unwrapped along the rows (no 360 degree jumps)."""
    angles = euler_from_quat(seq, quats, degrees=True)  # in the order of seq
    angles = np.unwrap(angles, axis=0, period=360.0)
    rot = np.empty_like(angles)
    for j, axis in enumerate(seq):
        rot[:, "xyz".index(axis)] = angles[:, j]
    return rot


def chan_quats(seq: str, rxyz_deg: np.ndarray) -> np.ndarray:
    """Quaternions (N, 4) of Nuke's rx, ry, rz (N, 3, degrees) in rotation order `seq`."""
    a = np.asarray(rxyz_deg, dtype=float)
    return quat_from_euler(seq, a[:, ["xyz".index(axis) for axis in seq]], degrees=True)


def chan_table(
    path: Path,
    rate: FrameRate,
    columns: CameraColumns,
    rotation_order: str = NUKE_DEFAULT_ORDER,
    up: str | None = None,
    units: str | None = None,
    chan_units: str | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(frames (N,), values (N, 6 or 7)) of the .chan of `path` at every whole frame, in
    Nuke's frame: Y up, lengths in `chan_units`. The path's frame is `up` and `units` (default:
    its `frame:`, else z and m, as the glTF export's); `chan_units` defaults to the path's
    units (Nuke has no unit of its own: 1 is whatever the scene says)."""
    seq = euler_sequence(rotation_order)
    up = up or (path.frame.up if path.frame else "z")
    units = units or (path.frame.units if path.frame else "m")
    to_nuke = nuke_from_path(up)
    scale = metres_per(units) / metres_per(chan_units or units)
    sampler = FrameSampler(path, rate.fps)
    frames, t = frame_times(sampler, rate)
    values = sampler.channels(t)
    pos = values[:, [path.index_of(n) for n in columns.position]]
    if up != "y":
        pos = pos @ to_nuke.T
    if scale != 1.0:
        pos = pos * scale
    q = None
    if columns.rotation_group is not None:
        q = sampler.quats(columns.rotation_group, t)
    elif columns.rotation_channels is not None:
        rot = values[:, [path.index_of(n) for n in columns.rotation_channels]]
        if up != "y":  # Nuke angles about the path's axes: turn them into Nuke's
            q = chan_quats(seq, rot)
    else:
        rot = np.zeros((t.size, 3))
    if q is not None:
        if up != "y":
            m = to_nuke @ matrix_from_quat(q) @ to_nuke.T
            q = quat_from_matrix(m)
        rot = chan_angles(seq, q)
    parts = [pos, rot]
    if columns.vfov is not None:
        parts.append(values[:, [path.index_of(columns.vfov)]])
    return frames, np.hstack(parts)


def raw_move_table(
    path: Path, rate: FrameRate, axes: list[str] | None = None
) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(column names, frames (N,), values (N, axes)) of a raw move at every whole frame: the
    named axes (channels, look-at channels or rotation output columns), default every channel."""
    sampler = FrameSampler(path, rate.fps)
    known = sampler.columns()
    names = list(axes) if axes else list(path.channel_names)
    for n in names:
        if n not in known:
            raise InputError(
                f"--axes: {n!r} is not a column of {path.source}; known: {', '.join(known)}"
            )
    frames, t = frame_times(sampler, rate)
    table = sampler.table(t)
    return names, frames, table[:, [known.index(n) for n in names]]
