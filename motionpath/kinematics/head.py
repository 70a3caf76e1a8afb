"""A pan/tilt(/roll) head: the camera's nodal point offset from the head's axes, the head
mounted anywhere (docs/kinematics.md has the picture).

Joints [pan, tilt(, roll)] in degrees, the camera convention of docs/orientation.md: relative
to its mount the camera is turned by R = Rz(pan) Rx(tilt) Ry(roll), so at zero it looks along
the mount's +Y with the mount's +Z up, +pan turns left, +tilt up, +roll clockwise from behind.
The tilt axis crosses the pan axis `tilt_height` above the mount's origin, the roll axis
crosses the tilt axis there too, and the camera's entrance pupil (the nodal point, the pose's
position) sits at `nodal_offset` from that crossing in the camera frame (x right, y forward,
z up). Forward kinematics, in the mount's parent frame:

    position = mount.p + mount.R (tilt_height e_z + R nodal_offset)
    orientation = mount.R R

Inverse kinematics of a whole pose is closed form: the orientation alone gives the angles
(two families, (pan, tilt, roll) and (pan + 180, 180 - tilt, roll + 180)); a two-axis head
reaches the view axis and misses the roll, and a head alone reaches only the positions its
offsets allow (both reported as misses). `aim` is the head's own closed form for a target:
the angles whose view ray from the offset nodal point passes through the target.

Singularity: tilt at +-90 degrees, where the pan (and roll) axes line up and pan is
undetermined; `singularity` gives the distance from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from motionpath.errors import InputError
from motionpath.kinematics.failures import TargetAtCameraError
from motionpath.kinematics.frames import Frame, Pose, mtm, mv, rot_x, rot_y, rot_z, rows, vector
from motionpath.kinematics.rig import Branches, IKResult, Rig, wrap180

_LOCK = 1e-9


@dataclass(frozen=True, eq=False)
class PanTiltHead(Rig):
    """A pan/tilt head, with a roll axis when `roll` (see the module docstring)."""

    mount: Frame = field(default_factory=Frame)
    tilt_height: float = 0.0
    nodal_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    roll: bool = False
    over_the_top: bool = True
    singular_margin_deg: float = 1.0
    names: tuple[str, ...] = ()
    kind = "pan/tilt head"

    def __post_init__(self) -> None:
        if not isinstance(self.mount, Frame):
            raise InputError("`mount` must be a Frame")
        n = vector(self.nodal_offset, "nodal_offset")
        object.__setattr__(self, "nodal_offset", tuple(float(x) for x in n))
        if not np.isfinite(self.tilt_height):
            raise InputError("`tilt_height` must be finite")
        names = tuple(self.names) or (("pan", "tilt", "roll") if self.roll else ("pan", "tilt"))
        if len(names) != 2 + int(self.roll) or len(set(names)) != len(names):
            raise InputError(
                f"`names` must be {2 + int(self.roll)} different joint names, got {names!r}"
            )
        object.__setattr__(self, "names", names)
        if self.singular_margin_deg < 0:
            raise InputError("`singular_margin_deg` must be >= 0")

    @property
    def joint_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return self.names

    @property
    def angular(self) -> tuple[bool, ...]:  # type: ignore[override]
        return (True,) * len(self.names)

    @property
    def kind_name(self) -> str:
        return "pan/tilt/roll head" if self.roll else "pan/tilt head"

    # --- the head's geometry in its mount's parent frame -------------------------------------

    def relative(self, joints: np.ndarray) -> np.ndarray:
        """R = Rz(pan) Rx(tilt) Ry(roll) (N, 3, 3) for head joints (N, 2|3) in degrees."""
        a = np.radians(joints)
        r = rot_z(a[:, 0]) @ rot_x(a[:, 1])
        return r @ rot_y(a[:, 2]) if self.roll else r

    def camera_offset(self, relative: np.ndarray) -> np.ndarray:
        """tilt_height e_z + R nodal_offset (N, 3): the nodal point from the mount's origin, in
        the mount frame."""
        return np.array([0.0, 0.0, self.tilt_height]) + mv(relative, np.asarray(self.nodal_offset))

    def local(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(position (N, 3), rotation (N, 3, 3)) of the camera in the mount's parent frame."""
        rel = self.relative(joints)
        m = self.mount
        return m.p + mv(m.R, self.camera_offset(rel)), m.R @ rel

    def fk(self, joints) -> Pose:
        p, r = self.local(self.joints(joints))
        return Pose.from_matrix(p, r)

    # --- inverse kinematics ------------------------------------------------------------------

    def angles(self, relative: np.ndarray, branches: Branches, cols: list[int]) -> np.ndarray:
        """Head joints (N, 2|3) for the wanted rotation relative to the mount (N, 3, 3): the
        family and turn chosen by `branches` for the rig's joint columns `cols`."""
        R = relative
        ct = np.hypot(R[:, 0, 1], R[:, 1, 1])
        st = R[:, 2, 1]
        lock = ct < _LOCK
        pan = np.degrees(np.arctan2(-R[:, 0, 1], R[:, 1, 1]))
        tilt = np.degrees(np.arctan2(st, ct))
        if np.any(lock):
            pan = _hold(pan, lock, branches.ref(cols[:1]), branches.along_path)
        c0 = [pan, tilt]
        c1 = [pan + 180.0, 180.0 - tilt]
        if self.roll:
            roll = np.degrees(np.arctan2(-R[:, 2, 0], R[:, 2, 2]))
            if np.any(lock):
                s = np.sign(st)
                both = np.degrees(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
                roll = np.where(lock, wrap180(s * (both - pan)), roll)
            c0.append(roll)
            c1.append(roll + 180.0)
        k = len(c0)
        return branches.pick([np.stack(c0, 1), np.stack(c1, 1)], cols, [True] * k)

    def solve(self, pose: Pose, branches: Branches) -> np.ndarray:
        rel = mtm(self.mount.R, pose.matrix)
        return self.angles(rel, branches, list(range(self.joint_count)))

    def singularity(self, joints: np.ndarray) -> tuple[np.ndarray, str, list[int]]:
        return (
            tilt_singularity(joints[:, 1]),
            "tilt at +-90 deg: pan undetermined",
            [0] + ([2] if self.roll else []),
        )

    def aim(
        self,
        target,
        roll_deg=0.0,
        reference=None,
        *,
        along_path: bool = False,
        min_distance: float = 1.0,
        time_s=None,
    ) -> IKResult:
        """The joints that put `target` (N, 3) or (3,) (the mount's parent frame) on the view
        axis, the nodal offset included, rolled by `roll_deg` (a head without roll: 0).

        Closed form: the pan puts the target in the plane of the view axis (`cos(pan - a) =
        m_x / rho` for the target at azimuth a and horizontal radius rho from the pan axis, m
        the rolled nodal offset), the tilt turns the offset view ray onto it. A target nearer
        the pan axis than the offset's sideways part cannot be aimed at (a miss); one within
        `min_distance` of (or behind) the nodal point is refused. The miss is the distance of
        the target from the achieved view ray."""
        tgt = np.array(target, dtype=float)
        n = 1 if tgt.ndim == 1 else tgt.shape[0]
        tgt = rows(np.broadcast_to(tgt, (n, 3)) if tgt.ndim == 1 else tgt, 3, "target")
        roll = np.broadcast_to(np.asarray(roll_deg, dtype=float), (n,)).copy()
        if not self.roll and np.any(roll != 0):
            raise InputError("a head without a roll axis can only aim with roll 0")
        m = self.mount
        T = mv(m.R.T, tgt - m.p)
        mvec = mv(rot_y(np.radians(roll)), np.asarray(self.nodal_offset))
        rho = np.hypot(T[:, 0], T[:, 1])
        alpha = np.arctan2(T[:, 1], T[:, 0])
        ratio = mvec[:, 0] / np.maximum(rho, 1e-300)
        beta = np.arccos(np.clip(ratio, -1.0, 1.0))
        cands = []
        for pan in (alpha - beta, alpha + beta):
            ty = -np.sin(pan) * T[:, 0] + np.cos(pan) * T[:, 1]
            tz = T[:, 2] - self.tilt_height
            r2 = ty**2 + tz**2
            s = -mvec[:, 1] + np.sqrt(np.maximum(r2 - mvec[:, 2] ** 2, 0.0))
            tilt = np.arctan2(tz, ty) - np.arctan2(mvec[:, 2], mvec[:, 1] + s)
            cols = [np.degrees(pan), wrap180(np.degrees(tilt))]
            if self.roll:
                cols.append(roll)
            cands.append((np.stack(cols, 1), s))
        (c0, s0), (c1, _) = cands
        ref = None if reference is None else self._reference(reference, n)
        if along_path and ref is not None:
            ref = ref[:1]
        b = Branches(ref, along_path, self.over_the_top)
        k = self.joint_count
        joints = b.pick([c0, c1], list(range(k)), [True] * k)
        pos, rot = self.local(joints)
        d = tgt - pos
        dist = np.linalg.norm(d, axis=1)
        close = dist < min_distance
        if np.any(close):
            i = int(np.argmax(close))
            raise TargetAtCameraError(
                i,
                None if time_s is None else float(np.ravel(time_s)[i]),
                float(dist[i]),
                min_distance,
            )
        along = np.einsum("ij,ij->i", d, rot[:, :, 1])
        off = np.linalg.norm(d - along[:, None] * rot[:, :, 1], axis=1)
        miss = np.where(along > 0, off, dist)  # from the view ray (a target behind: from its start)
        return IKResult(joints, miss, np.degrees(np.arctan2(off, along)))


def tilt_singularity(tilt_deg: np.ndarray) -> np.ndarray:
    """Degrees from tilt +-90 (the pan/tilt head's gimbal lock)."""
    return np.degrees(np.arcsin(np.clip(np.abs(np.cos(np.radians(tilt_deg))), 0.0, 1.0)))


def _hold(pan: np.ndarray, undefined: np.ndarray, ref: np.ndarray | None, along_path: bool):
    """Pan where it is undetermined (tilt exactly +-90): the reference's (per sample), or the
    last determined pan along a path (the seed's, or 0, before the first)."""
    if not along_path:
        fill = ref[:, 0] if ref is not None else np.zeros_like(pan)
        return np.where(undefined, fill, pan)
    idx = np.where(~undefined, np.arange(pan.size), -1)
    np.maximum.accumulate(idx, out=idx)
    start = ref[0, 0] if ref is not None else (pan[~undefined][0] if np.any(~undefined) else 0.0)
    return np.where(idx < 0, start, pan[np.maximum(idx, 0)])
