"""What can go wrong between a camera pose and a rig's joints, each named with where and by how
much: a pose the rig cannot reach (and the distance or angle it misses by), a pose at or near a
singularity (and the joint speed it would demand), a target at the camera.

All derive from `KinematicsError` (a `MotionPathError` and a `ValueError`). `index` is the
sample, `time_s` its time when the caller gave times (None otherwise).
"""

from __future__ import annotations

from motionpath.errors import MotionPathError


def _when(index: int, time_s: float | None) -> str:
    return f"at t={time_s:.4f} s" if time_s is not None else f"at sample {index}"


class KinematicsError(MotionPathError, ValueError):
    """A camera pose and a rig's joints do not agree."""

    def __init__(self, message: str, index: int, time_s: float | None):
        super().__init__(message)
        self.message = message
        self.index = index
        self.time_s = time_s


class UnreachablePoseError(KinematicsError):
    """The rig cannot reach the pose: it misses by `miss` (length unit) and `miss_deg`."""

    def __init__(self, rig: str, index: int, time_s, miss: float, miss_deg: float, why: str = ""):
        self.miss, self.miss_deg = float(miss), float(miss_deg)
        parts = []
        if miss > 0:
            parts.append(f"{miss:.4g} mm")
        if miss_deg > 0:
            parts.append(f"{miss_deg:.4g} deg")
        by = " and ".join(parts) or "an unknown amount"
        why = f" ({why})" if why else ""
        super().__init__(
            f"{_when(index, time_s)} the {rig} cannot reach the camera pose: it misses by {by}"
            f"{why}",
            index,
            time_s,
        )


class SingularPoseError(KinematicsError):
    """The pose is within `distance_deg` of a singularity of the rig, where `joint` would have
    to turn at `speed` (deg/s, or None without times)."""

    def __init__(
        self,
        rig: str,
        index: int,
        time_s,
        what: str,
        distance_deg: float,
        margin_deg: float,
        joint: str,
        speed: float | None,
    ):
        self.distance_deg, self.joint, self.speed = float(distance_deg), joint, speed
        demand = (
            f"; {joint} would turn at {speed:.4g} deg/s there"
            if speed is not None
            else f"; {joint} is undetermined there"
        )
        super().__init__(
            f"{_when(index, time_s)} the {rig} is {distance_deg:.4g} deg from its singularity "
            f"({what}; margin {margin_deg:g} deg){demand}",
            index,
            time_s,
        )


class TargetAtCameraError(KinematicsError):
    """The target is at (or within `min_distance` of) the camera: no direction to look."""

    def __init__(self, index: int, time_s, distance: float, min_distance: float):
        self.distance = float(distance)
        super().__init__(
            f"{_when(index, time_s)} the target is {distance:.4g} mm from the camera (nearer "
            f"than {min_distance:g}), so there is no direction to look",
            index,
            time_s,
        )
