"""Poses, mountings and the small rotation helpers every rig model shares.

Conventions (docs/orientation.md, docs/kinematics.md): world right-handed, Z up; quaternions
scalar-last [x, y, z, w]; the camera frame is x = right, y = forward (view axis), z = up, so an
identity orientation looks along +Y. Lengths are in the rig's length unit (mm in every example),
joint angles in degrees. Everything is vectorized over poses: positions (N, 3), quaternions
(N, 4), joints (N, J), rotation matrices (N, 3, 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motionpath.errors import InputError
from motionpath.kinematics.failures import TargetAtCameraError
from motionpath.orientation import (
    look_at,
    matrix_from_quat,
    quat_from_matrix,
    quat_from_pan_tilt_roll,
)
from motionpath.orientation import quaternion as qt


def rows(values, width: int, name: str) -> np.ndarray:
    """`values` (N, width) or one row (width,) as a float64 copy (N, width), finite."""
    v = np.array(values, dtype=float)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != width:
        raise InputError(f"`{name}` must have shape (N, {width}), got {np.shape(values)}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"`{name}` must be finite")
    return v


def vector(values, name: str, width: int = 3) -> np.ndarray:
    """A finite (width,) vector, or an InputError naming `name`."""
    v = np.array(values, dtype=float)
    if v.shape != (width,) or not np.all(np.isfinite(v)):
        raise InputError(f"`{name}` must be {width} finite numbers, got {values!r}")
    return v


@dataclass(frozen=True, eq=False)
class Pose:
    """Camera poses: `position` (N, 3) (the lens entrance pupil) and `quat` (N, 4) scalar-last,
    the camera frame in the world."""

    position: np.ndarray
    quat: np.ndarray

    def __post_init__(self) -> None:
        p = rows(self.position, 3, "position")
        q = qt.as_quats(self.quat, "quat")
        if q.shape[0] == 1 and p.shape[0] > 1:
            q = np.repeat(q, p.shape[0], axis=0)
        if p.shape[0] != q.shape[0]:
            raise InputError(f"`position` has {p.shape[0]} rows but `quat` has {q.shape[0]}")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quat", q)

    def __len__(self) -> int:
        return self.position.shape[0]

    @property
    def matrix(self) -> np.ndarray:
        """(N, 3, 3) rotation matrices of the camera frame (columns: right, forward, up)."""
        return matrix_from_quat(self.quat)

    @property
    def view_axis(self) -> np.ndarray:
        """(N, 3) the forward axis in world coordinates."""
        return self.matrix[:, :, 1]

    def __getitem__(self, index) -> Pose:
        return Pose(self.position[index].reshape(-1, 3), self.quat[index].reshape(-1, 4))

    @classmethod
    def from_matrix(cls, position: np.ndarray, matrix: np.ndarray) -> Pose:
        return cls(position, quat_from_matrix(matrix))


def pose_error(a: Pose, b: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(distance (N,), angle (N,) in degrees) between two sets of poses."""
    dist = np.linalg.norm(a.position - b.position, axis=1)
    return dist, np.degrees(qt.angle_between(a.quat, b.quat))


def pose_looking_at(
    position,
    target,
    roll_deg=0.0,
    *,
    min_distance: float = 1.0,
    time_s: np.ndarray | None = None,
    over_the_top: bool = False,
) -> Pose:
    """Camera poses at `position` (N, 3) looking at `target` (N, 3) or (3,), rolled by
    `roll_deg` (scalar or (N,)) about the view axis: the orientation of
    `motionpath.orientation.look_at` (pan = atan2(-d_x, d_y), tilt = atan2(d_z, |d_xy|)).

    A target nearer than `min_distance` (length unit) to the camera is refused with a
    `TargetAtCameraError` naming the sample (and its time when `time_s` is given).
    """
    p = rows(position, 3, "position")
    t = np.array(target, dtype=float)
    t = np.broadcast_to(t, p.shape) if t.shape == (3,) else rows(t, 3, "target")
    if t.shape != p.shape:
        raise InputError(f"`target` must be (3,) or match `position` {p.shape}, got {t.shape}")
    dist = np.linalg.norm(t - p, axis=1)
    close = dist < min_distance
    if np.any(close):
        i = int(np.argmax(close))
        raise TargetAtCameraError(
            i, None if time_s is None else float(time_s[i]), dist[i], min_distance
        )
    angles = look_at(p, t, over_the_top=over_the_top).as_array()
    angles[:, 2] = np.broadcast_to(np.asarray(roll_deg, dtype=float), angles[:, 2].shape)
    return Pose(p, quat_from_pan_tilt_roll(angles))


@dataclass(frozen=True, eq=False)
class Frame:
    """A rigid placement: `position` (3,) and orientation `quat` (4,) scalar-last of a child
    frame in its parent (a head on its tripod, a slider in the world, a camera on a flange)."""

    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        p = vector(self.position, "position")
        q = vector(self.quat, "quat", 4)
        if np.linalg.norm(q) < 1e-12:
            raise InputError("`quat` of a frame must not be zero")
        object.__setattr__(self, "position", tuple(float(x) for x in p))
        object.__setattr__(self, "quat", tuple(float(x) for x in q / np.linalg.norm(q)))

    @classmethod
    def from_pan_tilt_roll(cls, position=(0.0, 0.0, 0.0), pan_tilt_roll_deg=(0, 0, 0)) -> Frame:
        """A frame turned like a camera by (pan, tilt, roll) degrees (docs/orientation.md)."""
        q = quat_from_pan_tilt_roll(vector(pan_tilt_roll_deg, "pan_tilt_roll_deg"))[0]
        return cls(tuple(position), tuple(q))

    @property
    def p(self) -> np.ndarray:
        return np.asarray(self.position)

    @property
    def R(self) -> np.ndarray:
        """(3, 3) rotation matrix."""
        return matrix_from_quat(np.asarray(self.quat))[0]


def rot_x(angle_rad: np.ndarray) -> np.ndarray:
    """(N, 3, 3) rotations about x by `angle_rad` (N,)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack(
        [np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], axis=-2
    )


def rot_y(angle_rad: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], axis=-2
    )


def rot_z(angle_rad: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    o, z = np.ones_like(c), np.zeros_like(c)
    return np.stack(
        [np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], axis=-2
    )


def mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Matrix (N, 3, 3) or (3, 3) times vectors (N, 3) or (3,) -> (N, 3)."""
    return np.einsum("...ij,...j->...i", m, v)


def mtm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a^T b for (N, 3, 3) or (3, 3) stacks."""
    return np.einsum("...ji,...jk->...ik", a, b)
