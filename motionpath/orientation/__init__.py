"""Orientation numerics: quaternion curves, conversions for devices, look-at, angle unwrapping.

QUATERNIONS ARE SCALAR-LAST [x, y, z, w] (Hamilton), as scipy.spatial.transform.Rotation.
Conventions and continuity of each family: docs/orientation.md.
"""

from motionpath.orientation.conversions import (
    camera_view_axis,
    check_euler_seq,
    euler_from_quat,
    freed_from_pan_tilt_roll,
    freed_from_quat,
    matrix_from_quat,
    pan_tilt_roll_from_quat,
    quat_from_euler,
    quat_from_freed,
    quat_from_matrix,
    quat_from_pan_tilt_roll,
    quat_from_rotvec,
    rotvec_from_quat,
)
from motionpath.orientation.interpolate import FAMILIES, FRAMES, OrientationCurve
from motionpath.orientation.lookat import LookAtAngles, look_at
from motionpath.orientation.quat_hermite import KEY_FAMILIES, QuaternionKeyCurve
from motionpath.orientation.wrap import unwrap_keys, wrap_deg

#: Every rotation family a rotation group may use: on the sphere (`OrientationCurve`, FAMILIES)
#: and on the quaternion's components as glTF defines them (`QuaternionKeyCurve`: hermite, step).
ROTATION_FAMILIES = (*FAMILIES, *KEY_FAMILIES)

__all__ = [
    "FAMILIES",
    "FRAMES",
    "LookAtAngles",
    "OrientationCurve",
    "QuaternionKeyCurve",
    "ROTATION_FAMILIES",
    "camera_view_axis",
    "check_euler_seq",
    "euler_from_quat",
    "freed_from_pan_tilt_roll",
    "freed_from_quat",
    "look_at",
    "matrix_from_quat",
    "pan_tilt_roll_from_quat",
    "quat_from_euler",
    "quat_from_freed",
    "quat_from_matrix",
    "quat_from_pan_tilt_roll",
    "quat_from_rotvec",
    "rotvec_from_quat",
    "unwrap_keys",
    "wrap_deg",
]
