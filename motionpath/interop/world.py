"""The camera's world pose played by a rig: forward kinematics of joints -> a pose table.

A `space: world` path (`rig:`, docs/kinematics.md) names its rig model; FK of joint values gives
the camera pose in world space. `export --world` writes it as a table of

    t, x, y, z, qx, qy, qz, qw, pan, tilt, roll        (WORLD_COLUMNS)

(position in the rig's length unit, the orientation as a scalar-last quaternion and as the
camera's pan/tilt/roll in degrees, docs/orientation.md), from either

* the path's own joints (`path_world_table`): the produced joint channels sampled under the
  time law at a rate, i.e. FK(IK(pose)), the round trip `check` reports;
* a stream log's measured joints (`log_world_table`): where the rig really put the camera.
"""

from __future__ import annotations

import numpy as np

from motionpath.curves.build import build_curves
from motionpath.curves.oriented import OrientedCurve
from motionpath.errors import InputError
from motionpath.model.path import Path
from motionpath.orientation import pan_tilt_roll_from_quat
from motionpath.sampling.samples import sample_times
from motionpath.timing.laws import timed_curve

WORLD_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw", "pan", "tilt", "roll")


def world_rig(path: Path):
    """The path's `WorldRig`, or an InputError naming the file when it has no `rig:`."""
    if getattr(path, "rig", None) is None:
        raise InputError(
            f"{path.source or path.name}: no `rig:` section (space: world), so no rig to play "
            "the joints by; see docs/kinematics.md"
        )
    return path.rig


def pose_table(rig, time_s: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """(N, len(WORLD_COLUMNS)): times and FK of `joints` (N, J) in the rig's joint order."""
    pose = rig.kinematics.fk(joints)
    angles = pan_tilt_roll_from_quat(pose.quat)
    return np.hstack([np.asarray(time_s, dtype=float)[:, None], pose.position, pose.quat, angles])


def path_world_table(path: Path, rate_hz: float, law=None) -> np.ndarray:
    """The camera pose played by the path's own joints at `rate_hz` under its time law."""
    world_rig(path)
    curves = build_curves(path)
    timed = timed_curve(path, curves, rate_hz, law or path.timing)
    oriented = OrientedCurve(curves, timed)
    t = sample_times(timed.interval, rate_hz)
    return pose_table(path.rig, t, oriented.rig.evaluate(t, 0))


def log_world_table(
    path: Path, channels: tuple[str, ...], time_s: np.ndarray, values: np.ndarray
) -> np.ndarray:
    """The camera pose played by a stream log's joint values (rows (N, len(channels)) of the
    log's `channels`, e.g. its measured rows), with the path's rig."""
    rig = world_rig(path)
    cols = []
    for joint, p in zip(rig.joint_names, rig.produced, strict=True):
        if p.name not in channels:
            raise InputError(
                f"the log has no channel {p.name!r} (the rig's joint {joint!r}); its channels: "
                f"{', '.join(channels)}"
            )
        cols.append(channels.index(p.name))
    return pose_table(rig, time_s, np.asarray(values, dtype=float)[:, cols])
